// The per-frame pipeline that `ttvision process` and `ttvision serve` both run: per-camera ball
// detection (in parallel), multi-camera fusion, tracking and prediction. Stateful (background
// models, tracks): one instance per rig, frames in time order. Deterministic: the same frames
// give the same results whatever the thread timing.
#pragma once

#include <cstdint>
#include <memory>
#include <optional>
#include <vector>

#include "ball/detector.h"
#include "ball/fusion.h"
#include "ball/tracker.h"
#include "core/rig.h"
#include "core/status.h"

namespace cv {
class Mat;
}

namespace ttv {

struct PipelineOptions {
  ball::BallDetectorOptions detector;
  ball::FusionOptions fusion;
  ball::BallTrackerOptions tracker;
  bool ball_roi = true;  // search around the track's prediction first
  int threads = 2;       // per-camera detection in parallel

  Status Check() const;
};

// One frame set: an image per rig camera (empty where dropped) and its end of exposure.
struct PipelineInput {
  uint64_t frame = 0;
  std::vector<const cv::Mat*> images;  // per rig camera; nullptr or empty Mat: no image
  std::vector<int64_t> timestamps_ns;  // per rig camera; -1 where dropped
};

struct CameraResult {
  size_t camera = 0;  // index into the rig
  uint64_t frame = 0;
  int64_t timestamp_ns = 0;
  std::vector<ball::BallCandidate> balls;
  std::vector<bool> used;  // per ball: contributed to the fused position
  double processing_s = 0.0;
  bool roi = false;  // the search stayed in the predicted window
};

struct PipelineResult {
  uint64_t frame = 0;
  std::vector<CameraResult> cameras;  // cameras that had an image and detect balls
  std::optional<ball::BallTrackState> ball;
  std::optional<ball::BallForecast> forecast;
};

class Pipeline {
 public:
  virtual ~Pipeline() = default;
  static Result<std::unique_ptr<Pipeline>> Create(const PipelineOptions& options, const Rig& rig);
  // Fails only on input that does not match the rig (wrong count, size or format).
  virtual Result<PipelineResult> Process(const PipelineInput& input) = 0;
  virtual const Rig& rig() const = 0;
};

}  // namespace ttv
