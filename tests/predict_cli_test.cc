// Runs the real ttvision binary: `predict` on good and bad observation CSVs, `fit-bounce` on bad
// input. What a user sees: exit codes, one-line errors naming the line, warnings, no half-written
// output.
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "cli_harness.h"

namespace {

namespace fs = std::filesystem;

using ttv::testing::Lines;
using ttv::testing::RunResult;
using ttv::testing::Slurp;

class PredictCli : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() /
           ("ttv_predict_cli_test_" + std::to_string(::getpid()) + "_" +
            ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }

  RunResult Ttvision(const std::string& args) { return ttv::testing::RunTtvision(dir_, args); }

  // A ball served towards the player's half, as CSV rows at 150 Hz (gravity only: the tracker
  // follows it whatever the drag).
  std::string Flight(int rows, double t0 = 10.0) const {
    std::ostringstream csv;
    csv.precision(12);
    for (int i = 0; i < rows; ++i) {
      const double t = i / 150.0;
      csv << t0 + t << "," << 1.3 - 6.0 * t << "," << 0.1 - 0.3 * t << ","
          << 0.3 + 0.8 * t - 4.905 * t * t << "\n";
    }
    return csv.str();
  }

  fs::path Write(const std::string& name, const std::string& text) const {
    const fs::path path = dir_ / name;
    std::ofstream(path) << text;
    return path;
  }

  RunResult Predict(const fs::path& csv, const std::string& extra = "") {
    return Ttvision("predict --observations " + csv.string() + " --out " +
                    (dir_ / "out.jsonl").string() + " " + extra);
  }

  fs::path dir_;
};

TEST_F(PredictCli, BallThenPredictionPerRow) {
  const RunResult run =
      Predict(Write("good.csv", "t,x,y,z\n" + Flight(30)), "--hitting-plane-x -1.0");
  ASSERT_EQ(run.exit_code, 0) << run.err;
  EXPECT_TRUE(run.err.empty()) << run.err;
  const std::string out = Slurp(dir_ / "out.jsonl");
  // 30 rows, the first two confirm the track: 28 ball + 28 prediction envelopes.
  EXPECT_EQ(Lines(out), 56u) << out.substr(0, 400);
  std::istringstream lines(out);
  std::string line;
  int i = 0;
  while (std::getline(lines, line)) {
    EXPECT_NE(line.find(i % 2 == 0 ? "\"ball\"" : "\"prediction\""), std::string::npos) << i;
    EXPECT_NE(line.find("\"seq\":\"" + std::to_string(i) + "\""), std::string::npos) << line;
    ++i;
  }
  EXPECT_NE(out.find("\"measured\":true"), std::string::npos);
  EXPECT_NE(out.find("\"nextBounce\""), std::string::npos);
  EXPECT_NE(out.find("\"hittingPlane\""), std::string::npos);
  EXPECT_NE(out.find("\"publishTimeNs\":\"10013333333\""), std::string::npos);
  EXPECT_NE(run.out.find("56 envelopes from 30 rows (0 skipped)"), std::string::npos) << run.out;
}

TEST_F(PredictCli, BadRowsAreSkippedWithAWarningNamingTheLine) {
  const std::string rows = Flight(30);
  std::istringstream in(rows);
  std::string csv = "t,x,y,z\r\n", line;
  int n = 0;
  while (std::getline(in, line)) {
    csv += line + "\n";
    if (++n == 10) {
      csv += "garbage\n";             // line 12
      csv += "10.07,1.0,,0.2\n";      // 13: missing value
      csv += "10.071,nan,0.0,0.2\n";  // 14: NaN
      csv += "10.0,1.3,0.1,0.3\n";    // 15: time going backwards
      csv += "10.072,1,2,3,4\n";      // 16: one value too many
      csv += "10.073,1.0,abc,0.2\n";  // 17: not a number
    }
  }
  const fs::path path = Write("bad_rows.csv", csv);
  RunResult run = Predict(path);
  ASSERT_EQ(run.exit_code, 0) << run.err;
  EXPECT_EQ(Lines(run.err), 6u) << run.err;
  for (const char* expected :
       {"bad_rows.csv:12: expected 4 values (t,x,y,z), got 1; row skipped",
        "bad_rows.csv:13: y: missing value", "bad_rows.csv:14: x: not finite",
        "bad_rows.csv:15: t = 10 s is before the previous row's", "bad_rows.csv:16: expected 4",
        "bad_rows.csv:17: y: not a number: \"abc\""}) {
    EXPECT_NE(run.err.find(expected), std::string::npos) << expected << "\n" << run.err;
  }
  EXPECT_NE(run.out.find("from 30 rows (6 skipped)"), std::string::npos) << run.out;
  // --strict: the first bad row is an error, and nothing is written.
  fs::remove(dir_ / "out.jsonl");
  run = Predict(path, "--strict");
  EXPECT_EQ(run.exit_code, 2);
  EXPECT_EQ(Lines(run.err), 1u) << run.err;
  EXPECT_NE(run.err.find("bad_rows.csv:12: expected 4 values"), std::string::npos) << run.err;
  EXPECT_FALSE(fs::exists(dir_ / "out.jsonl"));
}

TEST_F(PredictCli, MissingOrWrongHeaderAndBadOptionsAreErrors) {
  const std::vector<std::pair<std::string, std::string>> cases = {
      {"", "empty: expected the header t,x,y,z"},
      {"\n\n", "empty: expected the header t,x,y,z"},
      {Flight(5), ":1: expected the header t,x,y,z, got \"10,1.3,0.1,0.3\""},
      {"time,x,y,z\n" + Flight(5), ":1: expected the header t,x,y,z"},
      {"t,x,y\n" + Flight(5), ":1: expected the header t,x,y,z"},
  };
  int i = 0;
  for (const auto& [text, expected] : cases) {
    const RunResult run = Predict(Write("case" + std::to_string(i++) + ".csv", text));
    EXPECT_EQ(run.exit_code, 2) << expected;
    EXPECT_EQ(Lines(run.err), 1u) << run.err;
    EXPECT_NE(run.err.find(expected), std::string::npos) << run.err;
    EXPECT_FALSE(fs::exists(dir_ / "out.jsonl"));
  }
  const fs::path good = Write("good.csv", "t,x,y,z\n" + Flight(5));
  for (const char* args :
       {"--hitting-plane-x abc", "--bounce-model bouncy", "--position-sigma-m -1",
        "--config /nonexistent.yaml", "--bounce-coefficients /nonexistent.yaml"}) {
    const RunResult run = Predict(good, args);
    EXPECT_EQ(run.exit_code, 2) << args;
    EXPECT_EQ(Lines(run.err), 1u) << args << ": " << run.err;
  }
  const fs::path config = Write("bad.yaml", "process_noise_psd: -1\n");
  RunResult run = Predict(good, "--config " + config.string());
  EXPECT_EQ(run.exit_code, 2);
  EXPECT_NE(run.err.find("bad.yaml:1: process_noise_psd: must be >= 0"), std::string::npos)
      << run.err;
  run = Ttvision("predict --out x.jsonl");
  EXPECT_EQ(run.exit_code, 2);
  run = Ttvision("predict --observations /nonexistent.csv --out " + (dir_ / "o.jsonl").string());
  EXPECT_EQ(run.exit_code, 2);
  EXPECT_EQ(Lines(run.err), 1u) << run.err;
  EXPECT_EQ(Ttvision("predict --help").exit_code, 0);
}

TEST_F(PredictCli, FitBounceBadInput) {
  RunResult run = Ttvision("fit-bounce " + (dir_ / "missing.jsonl").string());
  EXPECT_EQ(run.exit_code, 2);
  EXPECT_EQ(Lines(run.err), 1u) << run.err;
  // A results file without bounces: a clear error, no coefficients file.
  ASSERT_EQ(Predict(Write("good.csv", "t,x,y,z\n" + Flight(20))).exit_code, 0);
  run = Ttvision("fit-bounce " + (dir_ / "out.jsonl").string() + " --out " +
                 (dir_ / "c.yaml").string());
  EXPECT_EQ(run.exit_code, 2);
  EXPECT_NE(run.err.find("need at least 3 bounces"), std::string::npos) << run.err;
  EXPECT_FALSE(fs::exists(dir_ / "c.yaml"));
  EXPECT_EQ(Ttvision("fit-bounce --help").exit_code, 0);
}

// A folder of recorded flights (the shared/data/real-flights format): `n` served balls under
// gravity and drag, each with one bounce (restitution 0.9), sampled every 7 ms.
fs::path WriteFlightFolder(const fs::path& dir, int n) {
  fs::create_directories(dir);
  std::ostringstream index;
  index.precision(10);
  index << "{\"trajectories\": [";
  for (int k = 0; k < n; ++k) {
    double p[3] = {1.2, 0.04 * k, 0.3}, v[3] = {-5.5 - 0.3 * k, -0.2, 0.4};
    std::ostringstream csv;
    csv.precision(10);
    csv << "t,x,y,z\n";
    double bounce_t = -1.0, bounce_x = 0.0, bounce_y = 0.0;
    const double h = 0.0001, c = 4.8e-4 / 2.7e-3;
    for (int step = 0; step * h < 0.6; ++step) {
      const double t = step * h;
      if (step % 70 == 0) csv << 1.0 + t << "," << p[0] << "," << p[1] << "," << p[2] << "\n";
      const double speed = std::sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]);
      for (int a = 0; a < 3; ++a) v[a] += h * (-c * speed * v[a] - (a == 2 ? 9.81 : 0.0));
      for (int a = 0; a < 3; ++a) p[a] += h * v[a];
      if (p[2] < 0.02 && v[2] < 0.0 && bounce_t < 0.0) {
        bounce_t = 1.0 + t, bounce_x = p[0], bounce_y = p[1];
        v[2] = -0.9 * v[2];
      }
    }
    std::ofstream(dir / ("flight" + std::to_string(k) + ".csv")) << csv.str();
    index << (k ? ", " : "") << "{\"name\": \"flight" << k
          << "\", \"spin\": [0, 0, 0], \"bounces\": [{\"t\": " << bounce_t
          << ", \"position\": [" << bounce_x << ", " << bounce_y << ", 0.02]}]}";
  }
  index << "]}";
  std::ofstream(dir / "index.json") << index.str();
  return dir;
}

TEST_F(PredictCli, FlightsFolderIsScoredWithAReportAndAPlot) {
  const fs::path flights = WriteFlightFolder(dir_ / "flights", 4);
  const RunResult run = Ttvision("predict --flights " + flights.string() + " --report " +
                                 (dir_ / "r.json").string() + " --plot " +
                                 (dir_ / "p.svg").string());
  ASSERT_EQ(run.exit_code, 0) << run.err;
  EXPECT_NE(run.out.find("4 flights, 4 recorded bounces"), std::string::npos) << run.out;
  EXPECT_NE(run.out.find("100 ms before the bounce: 4 of 4 predicted"), std::string::npos)
      << run.out;
  const std::string report = Slurp(dir_ / "r.json");
  EXPECT_NE(report.find("\"horizons\""), std::string::npos);
  EXPECT_NE(report.find("\"landing_median_m\""), std::string::npos);
  EXPECT_EQ(Slurp(dir_ / "p.svg").rfind("<svg", 0), 0u);
  // As one session: the same flights and bounces, one tracker.
  const RunResult session = Ttvision("predict --flights " + flights.string() + " --session");
  ASSERT_EQ(session.exit_code, 0) << session.err;
  EXPECT_NE(session.out.find("100 ms before the bounce: 4 of 4 predicted"), std::string::npos)
      << session.out;
}

TEST_F(PredictCli, FlightsFolderBadInputIsAnError) {
  fs::create_directories(dir_ / "empty");
  RunResult run = Ttvision("predict --flights " + (dir_ / "empty").string());
  EXPECT_EQ(run.exit_code, 2);
  EXPECT_NE(run.err.find("index.json"), std::string::npos) << run.err;
  EXPECT_EQ(Lines(run.err), 1u) << run.err;
  run = Ttvision("predict --flights " + (dir_ / "empty").string() + " --observations x.csv");
  EXPECT_EQ(run.exit_code, 2);
  EXPECT_NE(run.err.find("exclude each other"), std::string::npos) << run.err;
  run = Predict(Write("good.csv", "t,x,y,z\n" + Flight(10)), "--report r.json");
  EXPECT_EQ(run.exit_code, 2);
  EXPECT_NE(run.err.find("go with --flights"), std::string::npos) << run.err;
  run = Ttvision("fit-flight --flights " + (dir_ / "empty").string());
  EXPECT_EQ(run.exit_code, 2);
  EXPECT_NE(run.err.find("index.json"), std::string::npos) << run.err;
  run = Ttvision("fit-flight --flights " + (dir_ / "empty").string() + " --drag-kd 1,x");
  EXPECT_EQ(run.exit_code, 2);
  EXPECT_NE(run.err.find("--drag-kd"), std::string::npos) << run.err;
}

TEST_F(PredictCli, FitFlightWritesOptionsThatPredictReads) {
  const fs::path flights = WriteFlightFolder(dir_ / "flights", 4);
  const fs::path fitted = dir_ / "fitted.yaml";
  RunResult run = Ttvision("fit-flight --flights " + flights.string() +
                           " --folds 2 --drag-kd 3.8e-4,4.8e-4 --magnus-km 8e-6 "
                           "--spin-sigma 200 --model-sigma 0.25,1 --out " + fitted.string());
  ASSERT_EQ(run.exit_code, 0) << run.err;
  EXPECT_NE(run.out.find("cross-validated:"), std::string::npos) << run.out;
  EXPECT_NE(run.out.find("fold 2:"), std::string::npos) << run.out;
  const std::string yaml = Slurp(fitted);
  // The flights fly with 4.8e-4: the fit finds it.
  EXPECT_NE(yaml.find("drag_kd: 0.00048"), std::string::npos) << yaml;
  EXPECT_NE(yaml.find("forecast_model_sigma_mps2:"), std::string::npos) << yaml;
  run = Ttvision("predict --flights " + flights.string() + " --config " + fitted.string());
  EXPECT_EQ(run.exit_code, 0) << run.err;
}

TEST_F(PredictCli, FitBounceComparesModelsOnRecordedFlights) {
  // The flights bounce with restitution 0.9 and no friction.
  const fs::path flights = WriteFlightFolder(dir_ / "flights", 6);
  const fs::path fitted = dir_ / "bounce.yaml";
  RunResult run = Ttvision("fit-bounce --flights " + flights.string() + " --folds 2 --out " +
                           fitted.string());
  ASSERT_EQ(run.exit_code, 0) << run.err;
  EXPECT_NE(run.out.find("6 bounces, 2-fold cross-validation"), std::string::npos) << run.out;
  for (const char* model : {"physical, configured", "physical, restitution and friction fitted",
                            "linear, configured (seed Table 2)", "linear, least squares"}) {
    EXPECT_NE(run.out.find(model), std::string::npos) << model << "\n" << run.out;
  }
  EXPECT_NE(run.out.find("restitution 0.90"), std::string::npos) << run.out;
  const std::string yaml = Slurp(fitted);
  EXPECT_NE(yaml.find("bounce_model: "), std::string::npos) << yaml;
  run = Ttvision("predict --flights " + flights.string() + " --config " + fitted.string());
  EXPECT_EQ(run.exit_code, 0) << run.err;
  // Bad input names the problem.
  run = Ttvision("fit-bounce --flights " + flights.string() + " --folds 1");
  EXPECT_EQ(run.exit_code, 2);
  EXPECT_NE(run.err.find("--folds"), std::string::npos) << run.err;
  run = Ttvision("fit-bounce --flights " + flights.string() + " --folds 7");
  EXPECT_EQ(run.exit_code, 2);
  EXPECT_NE(run.err.find("fold 7 has no bounces"), std::string::npos) << run.err;
  run = Ttvision("fit-bounce " + flights.string() + " --flights " + flights.string());
  EXPECT_EQ(run.exit_code, 2);
  EXPECT_NE(run.err.find("not both"), std::string::npos) << run.err;
  run = Ttvision("fit-bounce");
  EXPECT_EQ(run.exit_code, 2);
  EXPECT_NE(run.err.find("--flights DIR is required"), std::string::npos) << run.err;
}

}  // namespace
