#include "ball/flight_scoring.h"

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <random>
#include <sstream>

#include "core/test_temp_dir.h"

namespace ttv::ball {
namespace {

namespace fs = std::filesystem;

// A folder of `n` simulated flights in the real-flights format: served balls with topspin or
// backspin, sampled every 6.93 ms with 0.5 mm noise, one located bounce each, spin measured.
fs::path WriteFlights(const std::string& name, int n) {
  const fs::path dir = ttv::testing::ProcessTempDir("ttv_flight_scoring") / name;
  fs::create_directories(dir);
  const FlightModel model;
  std::mt19937_64 rng(7);
  std::normal_distribution<double> noise(0.0, 0.0005);
  std::ostringstream index;
  index.precision(10);
  index << "{\"frame\": \"test\", \"trajectories\": [";
  for (int k = 0; k < n; ++k) {
    BallState ball;
    ball.position = {2.4, 0.05 * k, 0.40};
    ball.velocity = {-6.5 - 0.2 * k, -0.2, 1.2};
    ball.spin = {0.0, (k % 2 ? 100.0 : -80.0), 10.0 * k};
    const double bounce_s = *Propagate(model, ball, 1.0, 1).bounce_dt_s;
    const Eigen::Vector3d at = Propagate(model, ball, bounce_s, 0).state.position;
    std::ofstream csv(dir / ("f" + std::to_string(k) + ".csv"));
    csv.precision(10);
    csv << "t,x,y,z\n";
    for (int i = 0; i * 0.00693 < bounce_s + 0.15; ++i) {
      const double t = i * 0.00693;
      const Eigen::Vector3d p = Propagate(model, ball, t, 1).state.position;
      csv << 1.0 + t << "," << p.x() + noise(rng) << "," << p.y() + noise(rng) << ","
          << p.z() + noise(rng) << "\n";
    }
    index << (k ? ", " : "") << "{\"name\": \"f" << k << "\", \"rows\": 1, \"spin\": ["
          << ball.spin.x() << ", " << ball.spin.y() << ", " << ball.spin.z()
          << "], \"bounces\": [{\"t\": " << 1.0 + bounce_s << ", \"position\": [" << at.x()
          << ", " << at.y() << ", " << at.z() << "], \"refined\": true}], \"extra\": 1}";
  }
  index << "]}";
  std::ofstream(dir / "index.json") << index.str();
  return dir;
}

TEST(FlightScoring, SimulatedFlightsArePredicted) {
  const fs::path dir = WriteFlights("good", 6);
  const Result<std::vector<RecordedFlight>> flights = ReadFlightSet(dir.string());
  ASSERT_TRUE(flights.ok()) << flights.status().ToString();
  ASSERT_EQ(flights->size(), 6u);
  EXPECT_EQ((*flights)[1].name, "f1");
  ASSERT_TRUE((*flights)[1].spin.has_value());
  EXPECT_EQ((*flights)[1].bounces.size(), 1u);
  std::vector<FlightTrace> traces;
  int progress = 0;
  const Result<FlightScores> scores =
      ScoreFlights({}, {}, *flights, &traces, [&](int done) { progress = done; });
  ASSERT_TRUE(scores.ok()) << scores.status().ToString();
  EXPECT_EQ(progress, 6);
  EXPECT_EQ(scores->flights, 6);
  EXPECT_EQ(scores->bounces, 6);
  ASSERT_EQ(scores->horizons.size(), 3u);
  for (const HorizonScore& h : scores->horizons) {
    EXPECT_EQ(h.bounces, 6) << h.horizon_s;
    EXPECT_EQ(static_cast<int>(h.landing_m.size()) + h.no_track + h.no_bounce, h.bounces);
    ASSERT_GE(h.landing_m.size(), 4u) << h.horizon_s;
    // The tracker's model is the simulated one: only the noise and the spin's estimate remain.
    EXPECT_LT(MedianOf(h.landing_m), 0.025) << h.horizon_s;
    EXPECT_LT(MedianOf(h.time_s), 0.006) << h.horizon_s;
  }
  for (const PathScore& p : scores->paths) {
    EXPECT_GT(p.error_m.size(), 50u);
    EXPECT_LT(MedianOf(p.error_m), 0.03) << p.lead_s;
  }
  ASSERT_FALSE(scores->spin.empty());
  EXPECT_FALSE(scores->spin[2].magnitude_error.empty());
  const std::string json = FlightScoresJson(*scores);
  EXPECT_NE(json.find("\"landing_median_m\""), std::string::npos);
  EXPECT_NE(json.find("\"coverage_95\""), std::string::npos);
  EXPECT_NE(FlightScoresText(*scores).find("ms before the bounce"), std::string::npos);
  const std::string svg = FlightPlotSvg(*flights, traces, 3);
  EXPECT_EQ(svg.rfind("<svg", 0), 0u);
  EXPECT_NE(svg.find("<ellipse"), std::string::npos);
  EXPECT_NE(svg.find("f0 top"), std::string::npos);
  const std::string errors = FlightErrorPlotSvg(*scores, "t");
  EXPECT_EQ(errors.rfind("<svg", 0), 0u);
  EXPECT_NE(errors.find("100 ms before: median"), std::string::npos);
  ASSERT_EQ(scores->horizons[0].observed_s.size(), scores->horizons[0].landing_m.size());
  EXPECT_GT(scores->horizons[0].observed_s[0], 0.1);
  EXPECT_EQ(LandingSeenFor(scores->horizons[0], 0.0).size(), scores->horizons[0].landing_m.size());

  // Folds add up.
  FlightScores merged;
  for (const RecordedFlight& f : *flights) MergeScores(*ScoreFlights({}, {}, {f}), &merged);
  EXPECT_EQ(merged.flights, 6);
  EXPECT_EQ(merged.horizons[0].landing_m.size(), scores->horizons[0].landing_m.size());
}

TEST(FlightScoring, BadFoldersNameTheProblem) {
  const fs::path dir = ttv::testing::ProcessTempDir("ttv_flight_scoring") / "bad";
  fs::create_directories(dir);
  Result<std::vector<RecordedFlight>> read = ReadFlightSet(dir.string());
  ASSERT_FALSE(read.ok());
  EXPECT_NE(read.status().message().find("index.json"), std::string::npos);

  std::ofstream(dir / "index.json") << "{\"trajectories\": [";
  read = ReadFlightSet(dir.string());
  ASSERT_FALSE(read.ok());
  EXPECT_NE(read.status().message().find("not valid JSON"), std::string::npos);

  std::ofstream(dir / "index.json") << "{\"flights\": []}";
  EXPECT_NE(ReadFlightSet(dir.string()).status().message().find("trajectories"), std::string::npos);

  std::ofstream(dir / "index.json") << "{\"trajectories\": [{\"name\": \"a\"}]}";
  read = ReadFlightSet(dir.string());
  ASSERT_FALSE(read.ok());
  EXPECT_NE(read.status().message().find("a.csv"), std::string::npos);

  std::ofstream(dir / "a.csv") << "t,x,y,z\n1,0,0,0.2\n1.01,0.1,zero,0.2\n";
  read = ReadFlightSet(dir.string());
  ASSERT_FALSE(read.ok());
  EXPECT_NE(read.status().message().find("a.csv:3"), std::string::npos) << read.status().message();

  std::ofstream(dir / "a.csv") << "t,x,y,z\n1,0,0,0.2\n";
  std::ofstream(dir / "index.json")
      << "{\"trajectories\": [{\"name\": \"a\", \"bounces\": [{\"t\": 1.2, \"position\": [0, 1]}]}]}";
  read = ReadFlightSet(dir.string());
  ASSERT_FALSE(read.ok());
  EXPECT_NE(read.status().message().find("bounces[0].position"), std::string::npos);

  std::ofstream(dir / "index.json") << "{\"trajectories\": [{\"name\": \"../a\"}]}";
  EXPECT_NE(ReadFlightSet(dir.string()).status().message().find("not a file name"),
            std::string::npos);

  FlightScoringOptions options;
  options.horizons_s = {0.1, -0.2};
  EXPECT_EQ(options.Check().field(), "horizons_s");
  EXPECT_FALSE(ScoreFlights({}, options, {}).ok());
}

}  // namespace
}  // namespace ttv::ball
