// Multi-camera ball fusion: associates each camera's candidates, triangulates with every camera
// that sees the ball (the ball seed paper's information fusion, section 4.3) and drops views
// whose reprojection error says they saw something else.
//
// Cameras need not be synchronised: each view keeps its own end of exposure t_i, and the point
// is solved for the latest of them, t_ref. With a motion prior (the tracker's velocity v), view
// i sees the ball at X(t_ref) - v (t_ref - t_i), which is the same as moving camera i by
// v (t_ref - t_i); without one the views are taken as simultaneous (first frames of a track).
#pragma once

#include <Eigen/Core>
#include <optional>
#include <span>
#include <vector>

#include "ball/detector.h"
#include "core/camera.h"
#include "core/status.h"

namespace ttv::ball {

struct FusionOptions {
  double pixel_sigma = 0.3;           // detection noise for the covariance, pixels
  double max_reprojection_px = 2.5;   // a view farther than this from the fused point is dropped
  double association_gate_px = 30.0;  // no prior: a pair's views must reproject within this
  double prior_gate_px = 40.0;        // with a prior: candidates this near its projection
  double max_prior_distance_m = 0.3;  // a fused point this far from the prior is not the ball

  Status Check() const;
};

// One camera's detections for one frame.
struct CameraBalls {
  const CameraModel* camera = nullptr;  // must outlive the call
  int64_t timestamp_ns = 0;             // end of exposure (a candidate's before_end_ns precedes it)
  std::vector<BallCandidate> candidates;
};

struct MotionPrior {
  int64_t timestamp_ns = 0;
  Eigen::Vector3d position_in_table = Eigen::Vector3d::Zero();
  Eigen::Vector3d velocity = Eigen::Vector3d::Zero();  // m/s
};

struct FusedBall {
  int64_t timestamp_ns = 0;  // t_ref: the latest end of exposure that contributed
  Eigen::Vector3d position_in_table = Eigen::Vector3d::Zero();
  Eigen::Matrix3d covariance = Eigen::Matrix3d::Zero();  // m^2
  std::vector<int> used;  // per camera: the candidate used, or -1
  int num_cameras = 0;
  double rms_px = 0.0;
};

// Empty when fewer than two cameras agree on a ball.
std::optional<FusedBall> FuseBall(const FusionOptions& options, std::span<const CameraBalls> cameras,
                                  const std::optional<MotionPrior>& prior);

}  // namespace ttv::ball
