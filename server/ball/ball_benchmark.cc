// One EKF update and one forecast per frame (tracker + prediction part of the per-frame budget),
// on a served ball at 150 Hz with 1.5 mm noise, the spin fit on. The tracker restarts when the
// flight ends.
#include <benchmark/benchmark.h>

#include <random>

#include "ball/tracker.h"

namespace ttv::ball {
namespace {

std::vector<BallObservation> Flight() {
  const FlightModel model;
  BallState ball;
  ball.position = {1.3, 0.15, 0.30};
  ball.velocity = {-6.0, -0.3, 0.9};
  ball.spin = {0.0, -60.0, 15.0};
  std::mt19937_64 rng(1);
  std::normal_distribution<double> noise(0.0, 0.0015);
  std::vector<BallObservation> observations;
  for (int i = 0; i < 75; ++i) {  // 0.5 s: through the bounce
    const double t = i / 150.0;
    BallObservation o;
    o.frame = static_cast<uint64_t>(i);
    o.timestamp_ns = 1'000'000'000 + static_cast<int64_t>(t * 1e9);
    o.position_in_table = Propagate(model, ball, t).state.position +
                          Eigen::Vector3d(noise(rng), noise(rng), noise(rng));
    o.covariance = Eigen::Matrix3d::Identity() * 0.0015 * 0.0015;
    o.num_cameras = 2;
    observations.push_back(o);
  }
  return observations;
}

// One EKF update per iteration (and a forecast when `forecast`), restarting the tracker when the
// flight ends.
void RunFlight(benchmark::State& state, bool forecast) {
  const std::vector<BallObservation> flight = Flight();
  std::unique_ptr<BallTracker> tracker = BallTracker::Create({}).value();
  size_t i = 0;
  for (auto _ : state) {
    if (i == flight.size()) {
      state.PauseTiming();
      tracker = BallTracker::Create({}).value();
      i = 0;
      state.ResumeTiming();
    }
    benchmark::DoNotOptimize(tracker->Update(flight[i++]));
    if (forecast) benchmark::DoNotOptimize(tracker->Forecast());
  }
}

void BM_TrackerUpdateAndForecast(benchmark::State& state) { RunFlight(state, true); }
BENCHMARK(BM_TrackerUpdateAndForecast);

void BM_TrackerUpdateOnly(benchmark::State& state) { RunFlight(state, false); }
BENCHMARK(BM_TrackerUpdateOnly);

void BM_Forecast(benchmark::State& state) {
  const FlightModel model;
  const ForecastOptions options;
  BallState ball;
  ball.position = {1.3, 0.15, 0.30};
  ball.velocity = {-6.0, -0.3, 0.9};
  ball.spin = {0.0, -60.0, 15.0};
  for (auto _ : state) benchmark::DoNotOptimize(ForecastFlight(model, options, ball, 0));
}
BENCHMARK(BM_Forecast);

}  // namespace
}  // namespace ttv::ball
