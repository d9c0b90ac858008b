// Per-stage speed of the racket pipeline on simulated 1280x1024 frames (strokes scenario, blur
// and noise on, the corners4 rig's two racket cameras), as the racket seed paper's Fig. 6:
// detection per image over the full frame and in the tracked window, the paper's stereo
// matching, the model fit, the tracker, and a stereo pair from images to pose, with and without
// the window. Single-threaded (cv::setNumThreads(1)).
// Run: build-bench/server/racket/racket_benchmark (README, "Figures").
#include <benchmark/benchmark.h>

#include <opencv2/core/utility.hpp>

#include "core/triangulation.h"
#include "racket/detector.h"
#include "racket/pose.h"
#include "racket/tracker.h"
#include "sim/simulator.h"

namespace ttv::racket {
namespace {

struct Frames {
  std::unique_ptr<sim::Simulator> simulator;
  std::vector<size_t> cameras;          // the racket cameras
  std::vector<sim::FrameSet> sets;      // consecutive frames of a swing, racket > 2 m/s
  std::vector<sim::FrameSet> warmup;    // frames before them (the backgrounds)
};

const Frames& Data() {
  static const Frames* frames = [] {
    cv::setNumThreads(1);
    auto* f = new Frames;
    sim::SimulatorOptions options = sim::LoadScenario("strokes").value();
    options.scene.duration_s = 6.0;
    options.time_offset_max_s = 0.0;
    f->simulator = sim::Simulator::Create(options).value();
    for (size_t i = 0; i < f->simulator->rig().cameras.size(); ++i) {
      if (f->simulator->rig().cameras[i].SeesRacket()) f->cameras.push_back(i);
    }
    uint64_t first = 40;
    for (uint64_t k = 40; k < f->simulator->num_frames(); ++k) {
      const auto racket = f->simulator->scene().At(*f->simulator->ExposureEnd(0, k)).racket;
      if (racket && racket->velocity.norm() > 2.0) {
        first = k;
        break;
      }
    }
    for (uint64_t k = first - 40; k < first; ++k) f->warmup.push_back(f->simulator->Render(k));
    for (uint64_t k = first; k < first + 20; ++k) f->sets.push_back(f->simulator->Render(k));
    return f;
  }();
  return *frames;
}

std::vector<std::unique_ptr<RacketDetector>> Detectors(const Frames& data) {
  std::vector<std::unique_ptr<RacketDetector>> detectors;
  for (size_t c : data.cameras) {
    const CameraModel& m = data.simulator->rig().cameras[c].model;
    RacketDetectorOptions o;
    o.near_m = 3.0;
    o.far_m = 6.5;
    detectors.push_back(RacketDetector::Create(o, PixelFormat::kBgr8, m.image_width, m.image_height, m.fx).value());
    for (const sim::FrameSet& set : data.warmup) detectors.back()->Detect(set.images[c], std::nullopt);
  }
  return detectors;
}

// The true racket as the tracker's hint would give it.
RacketHint HintOf(const Frames& data, const sim::FrameSet& set, size_t camera) {
  const RigCamera& c = data.simulator->rig().cameras[camera];
  const double t = 1e-9 * static_cast<double>(set.timestamps_ns[camera] - data.simulator->options().start_time_ns);
  const sim::RacketState end = *data.simulator->scene().At(t).racket;
  RacketHint hint;
  hint.centre_px = *c.model.Project(end.position);
  hint.motion_px = hint.centre_px - *c.model.Project(end.position - c.exposure_s * end.velocity);
  hint.radius_px = c.model.fx * 0.088 / c.model.CamFromTable(end.position).z();
  return hint;
}

void BM_DetectImage(benchmark::State& state, bool roi) {
  const Frames& data = Data();
  auto detectors = Detectors(data);
  size_t k = 0, found = 0, calls = 0;
  for (auto _ : state) {
    const sim::FrameSet& set = data.sets[k++ % data.sets.size()];
    const std::optional<RacketHint> hint = roi ? std::optional(HintOf(data, set, data.cameras[0])) : std::nullopt;
    found += detectors[0]->Detect(set.images[data.cameras[0]], hint).has_value() ? 1 : 0;
    ++calls;
  }
  state.counters["found"] = static_cast<double>(found) / std::max<size_t>(1, calls);
}
BENCHMARK_CAPTURE(BM_DetectImage, full_frame, false)->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_DetectImage, roi, true)->Unit(benchmark::kMillisecond);

// Detections of every frame set, for the matching and fit stages.
struct Detected {
  std::vector<std::vector<RacketImageDetection>> per_set;  // [set][camera]
};
const Detected& DetectedData() {
  static const Detected* detected = [] {
    const Frames& data = Data();
    auto detectors = Detectors(data);
    auto* d = new Detected;
    for (const sim::FrameSet& set : data.sets) {
      std::vector<RacketImageDetection> views;
      for (size_t i = 0; i < data.cameras.size(); ++i) {
        if (auto r = detectors[i]->Detect(set.images[data.cameras[i]], HintOf(data, set, data.cameras[i]))) views.push_back(*r);
      }
      if (views.size() == data.cameras.size()) d->per_set.push_back(std::move(views));
    }
    return d;
  }();
  return *detected;
}

std::vector<RacketView> ViewsOf(const Frames& data, const std::vector<RacketImageDetection>& detections) {
  std::vector<RacketView> views;
  for (size_t i = 0; i < detections.size(); ++i) {
    const RigCamera& c = data.simulator->rig().cameras[data.cameras[i]];
    views.push_back({&c.model, 0, c.exposure_s, &detections[i], nullptr, PixelFormat::kBgr8, nullptr});
  }
  return views;
}

void BM_PaperMatching(benchmark::State& state) {
  const Frames& data = Data();
  const Detected& detected = DetectedData();
  const RacketPoseOptions options;
  size_t k = 0, ok = 0, calls = 0;
  for (auto _ : state) {
    const auto& set = detected.per_set[k++ % detected.per_set.size()];
    const std::vector<RacketView> views = ViewsOf(data, set);
    // The centre as the pose stage gives it: the ellipses' centres triangulated.
    const std::vector<ViewObservation> centres = {{views[0].camera, views[0].detection->centre_px},
                                                  {views[1].camera, views[1].detection->centre_px}};
    const Eigen::Vector3d centre = Triangulate(TriangulationOptions{}, centres).value().point_in_table;
    const PaperMatch m = MatchPaper(options, views[0], views[1], centre);
    ok += m.ok ? 1 : 0;
    ++calls;
  }
  state.counters["pairs_ok"] = static_cast<double>(ok) / std::max<size_t>(1, calls);
}
BENCHMARK(BM_PaperMatching)->Unit(benchmark::kMicrosecond);

void BM_PoseEstimate(benchmark::State& state, bool refine) {
  const Frames& data = Data();
  const Detected& detected = DetectedData();
  RacketPoseOptions options;
  options.refine = refine;
  options.find_handle = false;
  size_t k = 0, ok = 0, calls = 0;
  for (auto _ : state) {
    const auto& set = detected.per_set[k++ % detected.per_set.size()];
    const std::vector<RacketView> views = ViewsOf(data, set);
    ok += EstimateRacketPose(options, views, std::nullopt).has_value() ? 1 : 0;
    ++calls;
  }
  state.counters["found"] = static_cast<double>(ok) / std::max<size_t>(1, calls);
  // What the time depends on: the sets every camera detected, their feature and edge points.
  double features = 0.0, edges = 0.0;
  for (const auto& set : detected.per_set) {
    for (const RacketImageDetection& d : set) {
      features += static_cast<double>(d.feature_points.size());
      edges += static_cast<double>(d.edge_points.size());
    }
  }
  const double views = static_cast<double>(std::max<size_t>(1, 2 * detected.per_set.size()));
  state.counters["sets"] = static_cast<double>(detected.per_set.size());
  state.counters["features"] = features / views;
  state.counters["edges"] = edges / views;
}
BENCHMARK_CAPTURE(BM_PoseEstimate, paper_and_model_fit, true)->Unit(benchmark::kMicrosecond);
BENCHMARK_CAPTURE(BM_PoseEstimate, paper_only, false)->Unit(benchmark::kMicrosecond);

void BM_TrackerUpdate(benchmark::State& state) {
  auto tracker = RacketTracker::Create(RacketTrackerOptions{}).value();
  RacketMeasurement m;
  m.normal = Eigen::Vector3d::UnitX();
  int64_t t = 0;
  for (auto _ : state) {
    t += 6'666'667;
    m.timestamp_ns = t;
    m.position = Eigen::Vector3d(-1.7 + 1e-9 * t, 0.1, 0.2);
    benchmark::DoNotOptimize(tracker->Update(m));
  }
}
BENCHMARK(BM_TrackerUpdate)->Unit(benchmark::kMicrosecond);

// A stereo pair from images to the pose: both detections (one after the other, as on one
// core) and the pose, as the paper's 10 ms "detection and matching".
void BM_StereoPair(benchmark::State& state, bool roi) {
  const Frames& data = Data();
  auto detectors = Detectors(data);
  RacketPoseOptions options;
  size_t k = 0, ok = 0, calls = 0;
  for (auto _ : state) {
    const sim::FrameSet& set = data.sets[k++ % data.sets.size()];
    std::vector<std::optional<RacketImageDetection>> found(data.cameras.size());
    std::vector<RacketView> views;
    for (size_t i = 0; i < data.cameras.size(); ++i) {
      const size_t c = data.cameras[i];
      found[i] = detectors[i]->Detect(set.images[c], roi ? std::optional(HintOf(data, set, c)) : std::nullopt);
    }
    for (size_t i = 0; i < data.cameras.size(); ++i) {
      if (!found[i]) continue;
      const RigCamera& c = data.simulator->rig().cameras[data.cameras[i]];
      views.push_back({&c.model, set.timestamps_ns[data.cameras[i]], c.exposure_s, &*found[i],
                       &set.images[data.cameras[i]], PixelFormat::kBgr8, detectors[i].get()});
    }
    ok += EstimateRacketPose(options, views, std::nullopt).has_value() ? 1 : 0;
    ++calls;
  }
  state.counters["found"] = static_cast<double>(ok) / std::max<size_t>(1, calls);
}
BENCHMARK_CAPTURE(BM_StereoPair, full_frame, false)->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_StereoPair, roi, true)->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace ttv::racket

BENCHMARK_MAIN();
