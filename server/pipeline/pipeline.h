// The per-frame pipeline that `ttvision process` and `ttvision serve` both run: per-camera ball
// and racket detection (cameras in parallel), the ball's multi-camera fusion, tracking and
// prediction, the racket's pose (racket/pose.h) and tracking (racket/tracker.h), and the online
// stroke classification (stroke/online.h). Stateful
// (background models, tracks): one instance per rig, frames in time order. Deterministic: the
// same frames give the same results whatever the thread timing.
#pragma once

#include <cstdint>
#include <memory>
#include <optional>
#include <vector>

#include "ball/detector.h"
#include "ball/fusion.h"
#include "ball/monocular.h"
#include "ball/tracker.h"
#include "core/rig.h"
#include "core/status.h"
#include "racket/detector.h"
#include "racket/pose.h"
#include "racket/tracker.h"
#include "stroke/online.h"

namespace cv {
class Mat;
}

namespace ttv {

// The racket stage, on the cameras whose role is racket or both.
struct RacketStageOptions {
  bool enabled = true;
  bool roi = true;  // search around the track's prediction first
  racket::RacketDetectorOptions detector;
  racket::RacketPoseOptions pose;
  racket::RacketTrackerOptions tracker;
  // Where a racket can be (table frame, m): sets each camera's near and far distances for the
  // detector's area bounds (eq. 1).
  Eigen::Vector3d volume_min{-4.0, -2.0, -0.7};
  Eigen::Vector3d volume_max{-0.5, 2.0, 1.5};
  // Floors of the measurement noise given to the tracker (the fit's own covariance misses
  // blur, clock offsets and model errors).
  double min_position_sigma_m = 7e-4;
  double min_normal_sigma_rad = 0.01;
  // Ball candidates within handle_radius_m of the handle (from handle_from_m to handle_to_m
  // behind the face's centre, when the orientation is known) are dropped.
  double handle_from_m = 0.08;
  double handle_to_m = 0.21;
  double handle_radius_m = 0.035;
  // A fused ball nearer than blade_clearance_m to the blade's plane and within blade_reach_m of
  // its centre is the blade's edge, not a ball (whose centre stays 20 mm off the face).
  double blade_clearance_m = 0.012;
  double blade_reach_m = 0.11;

  Status Check() const;
};

// The stroke stage (stroke/online.h), on the racket's track and the ball's. The model paths go
// through ResolveConfigPath (core/file_util.h).
struct StrokeStageOptions {
  bool enabled = true;  // needs the racket stage
  std::string model_path = "config/models/strokes_pose.bin";
  std::string gate_path = "config/models/strokes_gate.bin";
  stroke::StrokeClassifierOptions classifier;

  Status Check() const;
};

struct PipelineOptions {
  RacketStageOptions racket;
  StrokeStageOptions stroke;
  ball::BallDetectorOptions detector;
  ball::FusionOptions fusion;
  ball::BallTrackerOptions tracker;
  // A rig with one ball camera, registered to the table, using the motion method: its bounces
  // (position, speed along the table) from the 2D track alone.
  ball::MonocularOptions monocular;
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

// An earlier image's ball, as the camera's 2D track decided at this frame.
struct BallRevisionResult {
  uint64_t frame = 0;
  int64_t timestamp_ns = 0;
  ball::BallCandidate ball;
};

struct CameraResult {
  size_t camera = 0;  // index into the rig
  uint64_t frame = 0;
  int64_t timestamp_ns = 0;
  std::vector<ball::BallCandidate> balls;
  std::vector<bool> used;  // per ball: contributed to the fused position
  std::vector<BallRevisionResult> revisions;  // motion method: earlier images' balls
  double processing_s = 0.0;
  bool roi = false;  // the search stayed in the predicted window
  std::optional<racket::RacketImageDetection> racket;  // racket cameras only
  bool racket_used = false;  // contributed to the racket's pose
  // The motion method's learnt ball appearance after this image (absent for the background
  // method).
  std::optional<ball::LearntAppearance> learnt;
  // What the racket detector learnt of the rubber's colour (racket cameras only).
  std::optional<racket::LearntRubberColour> rubber;
};

// A bounce one camera saw (monocular estimate).
struct MonocularBounceResult {
  size_t camera = 0;  // index into the rig
  ball::MonocularBounce bounce;
};

struct PipelineResult {
  uint64_t frame = 0;
  std::vector<CameraResult> cameras;  // cameras that had an image and detect (ball or racket)
  std::optional<ball::BallTrackState> ball;
  std::optional<ball::BallForecast> forecast;
  std::optional<racket::RacketTrackState> racket;         // measured or coasted
  std::optional<racket::RacketPoseEstimate> racket_pose;  // this frame's fit, if any
  std::optional<racket::LearntRacketShape> racket_shape;  // the learnt rubber outline (racket rigs)
  std::optional<stroke::StrokeEvent> stroke;              // a stroke classified at this frame
  std::vector<MonocularBounceResult> bounces;             // decided at this frame (a few frames late)
  // The last state of a track that ended at this frame (lost, or replaced by a new track).
  std::optional<ball::BallTrackState> ball_ended;
  std::optional<racket::RacketTrackState> racket_ended;
};

// Copies the options that running stages take without a rebuild (the PATCH /api/config live
// keys: detector thresholds, fusion's reprojection limit, the hitting plane and path horizon,
// the racket pose's RMS limit, the stroke thresholds) from `from` into `to`.
void CopyLiveOptions(const PipelineOptions& from, PipelineOptions* to);

class Pipeline {
 public:
  virtual ~Pipeline() = default;
  static Result<std::unique_ptr<Pipeline>> Create(const PipelineOptions& options, const Rig& rig);
  // Fails only on input that does not match the rig (wrong count, size or format).
  virtual Result<PipelineResult> Process(const PipelineInput& input) = 0;
  virtual const Rig& rig() const = 0;
  // The live options of `options` (CopyLiveOptions) taken over by the running stages: tracks,
  // background models and learnt values are kept. Checked first; an error changes nothing.
  virtual Status UpdateLive(const PipelineOptions& options) = 0;
  virtual const PipelineOptions& options() const = 0;
};

}  // namespace ttv
