// Per-stage speed of the ball pipeline on simulated 1280x1024 frames (ball_flights, noise on):
// detection in one camera over the full frame and in the tracked window, fusion + EKF + forecast,
// and a whole frame set through the pipeline. Single-threaded (cv::setNumThreads(1)).
// Run: build-bench/server/pipeline/pipeline_benchmark (README, "Speed").
#include <benchmark/benchmark.h>

#include <opencv2/core/utility.hpp>

#include "ball/detector.h"
#include "ball/fusion.h"
#include "ball/tracker.h"
#include "pipeline/pipeline.h"
#include "sim/simulator.h"

namespace ttv {
namespace {

struct Frames {
  std::unique_ptr<sim::Simulator> simulator;
  std::vector<sim::FrameSet> sets;  // consecutive frames with the ball in flight in cam0
  cv::Mat background;               // cam0's frame before them
};

const Frames& Data() {
  static const Frames* frames = [] {
    cv::setNumThreads(1);
    auto* f = new Frames;
    sim::SimulatorOptions options = sim::LoadScenario("ball_flights").value();
    options.scene.duration_s = 3.0;
    options.time_offset_max_s = 0.0;
    f->simulator = sim::Simulator::Create(options).value();
    uint64_t first = 0;
    for (uint64_t k = 0; k < f->simulator->num_frames(); ++k) {
      const double t = *f->simulator->ExposureEnd(0, k);
      const auto ball = f->simulator->scene().At(t).ball;
      if (ball && ball->velocity.norm() > 5.0 && ball->position.x() > 0.5) {
        first = k;
        break;
      }
    }
    f->background = f->simulator->Render(first - 1).images[0];
    for (uint64_t k = first; k < first + 30; ++k) f->sets.push_back(f->simulator->Render(k));
    return f;
  }();
  return *frames;
}

ball::DetectionHint HintOf(const sim::Simulator& simulator, const sim::FrameSet& set, size_t camera) {
  const RigCamera& c = simulator.rig().cameras[camera];
  const double t = 1e-9 * static_cast<double>(set.timestamps_ns[camera] - simulator.options().start_time_ns);
  const auto end = simulator.scene().At(t).ball, start = simulator.scene().At(t - c.exposure_s).ball;
  ball::DetectionHint hint;
  hint.position_px = *c.model.Project(end->position);
  hint.streak_px = hint.position_px - *c.model.Project(start->position);
  hint.radius_px = c.model.fx * 0.02 / c.model.CamFromTable(end->position).z();
  return hint;
}

void Detect(benchmark::State& state, bool roi, ball::CentreMethod method = ball::CentreMethod::kMoments) {
  const Frames& data = Data();
  const RigCamera& camera = data.simulator->rig().cameras[0];
  ball::BallDetectorOptions options;
  options.centre_method = method;
  auto detector = ball::BallDetector::Create(options, camera.pixel_format, camera.model.image_width,
                                             camera.model.image_height).value();
  detector->Detect(data.background, std::nullopt);
  std::vector<ball::DetectionHint> hints;
  for (const sim::FrameSet& set : data.sets) hints.push_back(HintOf(*data.simulator, set, 0));
  size_t k = 0, found = 0, windows = 0, frames = 0;
  for (auto _ : state) {
    const auto balls = detector->Detect(data.sets[k].images[0], roi ? std::optional(hints[k]) : std::nullopt);
    found += balls.empty() ? 0 : 1;
    windows += detector->last_used_roi() ? 1 : 0;
    ++frames;
    k = (k + 1) % data.sets.size();
  }
  state.counters["found"] = static_cast<double>(found) / static_cast<double>(frames);
  state.counters["in_window"] = static_cast<double>(windows) / static_cast<double>(frames);
}
void BM_DetectFullFrame(benchmark::State& state) { Detect(state, false); }
void BM_DetectTrackedWindow(benchmark::State& state) { Detect(state, true); }
BENCHMARK(BM_DetectFullFrame)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_DetectTrackedWindow)->Unit(benchmark::kMicrosecond);
// The tracked window with each centre method (README table: moments, seed_lsq, fit_ellipse, ams,
// direct).
void BM_DetectTrackedWindowMethod(benchmark::State& state) {
  Detect(state, true, static_cast<ball::CentreMethod>(state.range(0)));
  state.SetLabel(std::string(ball::CentreMethodName(static_cast<ball::CentreMethod>(state.range(0)))));
}
BENCHMARK(BM_DetectTrackedWindowMethod)->DenseRange(0, 4)->Unit(benchmark::kMicrosecond);

// Fusion of the two ball cameras' detections, one EKF update and one forecast, per frame.
void BM_FuseTrackForecast(benchmark::State& state) {
  const Frames& data = Data();
  const Rig& rig = data.simulator->rig();
  std::vector<std::vector<ball::CameraBalls>> frames;
  std::vector<std::unique_ptr<ball::BallDetector>> detectors;
  for (size_t i = 0; i < 2; ++i) {
    detectors.push_back(ball::BallDetector::Create({}, rig.cameras[i].pixel_format,
                                                   rig.cameras[i].model.image_width,
                                                   rig.cameras[i].model.image_height).value());
  }
  for (const sim::FrameSet& set : data.sets) {
    std::vector<ball::CameraBalls> views;
    for (size_t i = 0; i < 2; ++i) {
      views.push_back({&rig.cameras[i].model, set.timestamps_ns[i],
                       detectors[i]->Detect(set.images[i], HintOf(*data.simulator, set, i))});
    }
    frames.push_back(std::move(views));
  }
  auto tracker = ball::BallTracker::Create({}).value();
  size_t k = 0;
  for (auto _ : state) {
    if (k == frames.size()) {
      state.PauseTiming();
      tracker = ball::BallTracker::Create({}).value();
      k = 0;
      state.ResumeTiming();
    }
    std::optional<ball::MotionPrior> prior;
    if (const auto p = tracker->PredictTo(frames[k][0].timestamp_ns)) {
      prior = ball::MotionPrior{frames[k][0].timestamp_ns, p->position, p->velocity};
    }
    const auto fused = ball::FuseBall({}, frames[k], prior);
    if (fused) {
      ball::BallObservation o;
      o.frame = k;
      o.timestamp_ns = fused->timestamp_ns;
      o.position_in_table = fused->position_in_table;
      o.covariance = fused->covariance;
      o.num_cameras = fused->num_cameras;
      benchmark::DoNotOptimize(tracker->Update(o));
      benchmark::DoNotOptimize(tracker->Forecast());
    }
    ++k;
  }
}
BENCHMARK(BM_FuseTrackForecast)->Unit(benchmark::kMicrosecond);

// A whole 4-camera frame set (two ball cameras detect), threads = 1 and 2.
void BM_PipelineFrameSet(benchmark::State& state) {
  const Frames& data = Data();
  PipelineOptions options;
  options.threads = static_cast<int>(state.range(0));
  cv::setNumThreads(options.threads);
  auto pipeline = Pipeline::Create(options, data.simulator->rig()).value();
  size_t k = 0;
  for (auto _ : state) {
    const sim::FrameSet& set = data.sets[k];
    PipelineInput input;
    input.frame = set.frame;
    input.timestamps_ns = set.timestamps_ns;
    for (const cv::Mat& image : set.images) input.images.push_back(&image);
    benchmark::DoNotOptimize(pipeline->Process(input));
    k = (k + 1) % data.sets.size();
  }
  cv::setNumThreads(1);
}
BENCHMARK(BM_PipelineFrameSet)->Arg(1)->Arg(2)->Unit(benchmark::kMicrosecond)->UseRealTime();

}  // namespace
}  // namespace ttv
