// The racket's pose from its outlines in several cameras (racket seed paper, section 3.2, and
// what we add to it).
//
// The paper's stereo matching, on the pair of views with the most edge points:
// - the racket's centre: the fitted ellipses' centres triangulated (every view);
// - for each feature point of the first view (outline on the ellipse, detector.h), the points
//   where its epipolar line crosses the other view's outline are the candidates (Fig. 4); each
//   is triangulated, eqs. (8)-(9), and the one whose distance from the centre is within the
//   racket's size, eq. (10), and nearest the mean semi-axis is kept;
// - RANSAC homography between the matched pairs (eqs. 11-12, cv::findHomography, 3 px) removes
//   outliers; the inliers are triangulated and a plane fitted by total least squares
//   (CONTRACTS.md; core/plane_fit.h), its normal turned out of the red face (towards the
//   cameras that see red); the centre is the triangulated centre moved onto that plane.
//
// Beyond the paper (what makes it accurate): a model fit over every view. The rubber is an
// ellipse of known semi-axes in the blade's plane; its image in each camera is a conic. The
// pose (position, rotation) and a scale s of the model (near 1, with a prior: it absorbs how
// far inside the blade the red edge is seen) are fitted by Gauss-Newton with a Huber loss to
// every view's sub-pixel edge points, with the Sampson distance to the projected conic as the
// residual, in pixels. The paper's result (or the tracker's prediction) starts it; a coarse
// search over the in-plane angle comes first when that angle is not known.
// Time: each view's outline is the racket at that camera's mid-exposure (detector.h); with the
// tracker's motion (velocity, acceleration, angular velocity of the normal) the model is moved
// to each view's instant, so the fitted pose is the one at the latest end of exposure of the
// views (CONTRACTS.md): the blur is compensated and unsynchronised cameras are fused.
// In-plane orientation: the model's major axis is along the handle; which end holds the handle
// is decided from the image: pixels beyond the rim at either end that differ from the
// background and have the handle's (or the hand's) warm colour. Otherwise the prior's tip
// decides, or the orientation is reported as not known.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <optional>
#include <span>
#include <vector>

#include "core/camera.h"
#include "core/rig.h"
#include "core/status.h"
#include "racket/detector.h"
#include "racket/tracker.h"

namespace cv {
class Mat;
}

namespace ttv::racket {

struct RacketPoseOptions {
  // The red rubber's outline (semi-axes, m): the blade's 0.090 x 0.075 (CONTRACTS.md) less its
  // edge band.
  double rubber_semi_along_m = 0.088;
  double rubber_semi_across_m = 0.0733;
  // Eq. (10): the distance of a matched edge point from the centre, m (the paper: 75-90 mm,
  // widened by the errors of a first triangulation).
  double size_min_m = 0.060;
  double size_max_m = 0.105;
  double ransac_threshold_px = 3.0;  // eqs. (11)-(12)
  int min_pairs = 6;
  int min_edge_points = 16;  // per view

  bool refine = true;  // the model fit
  int refine_iterations = 15;
  double huber_px = 0.7;
  double scale_prior_sigma = 0.08;
  double pixel_sigma = 0.25;  // edge noise, for the covariances
  double max_rms_px = 1.5;    // a fit worse than this is no measurement
  double max_scale_error = 0.25;     // |s - 1| beyond this is no measurement
  // The outline's aspect e (semi-axes s (1 + e) along, s (1 - e) across): real blades differ
  // in shape, not only in size.
  double aspect_prior_sigma = 0.08;
  double max_aspect_error = 0.4;
  double min_coverage = 0.6;         // share of the rim each view's edge must support
  // The priors' centres: the scale and aspect the rubber is expected to have (1 and 0: the
  // model's size; RacketShapeLearner moves them to the player's racket).
  double scale_prior = 1.0;
  double aspect_prior = 0.0;
  // The rubber's shape learnt online (RacketShapeLearner): from poses of the coloured face with
  // an RMS of at most shape_max_rms_px and the racket slower than shape_max_speed_mps, used
  // once shape_min_poses were seen, the median over the last shape_memory of them.
  bool learn_shape = true;
  int shape_min_poses = 30;
  double shape_max_rms_px = 0.5;
  double shape_max_speed_mps = 1.0;
  int shape_memory = 600;
  // The seed paper's matching as the fall-back when the model fit is rejected (its RMS, scale,
  // aspect or inliers): with at least paper_fallback_min_inliers homography inliers and, while
  // tracked, within paper_fallback_max_jump_m and _deg of the track's prediction (without a
  // track twice the inliers). Its confidence is paper_fallback_confidence.
  bool paper_fallback = true;
  int paper_fallback_min_inliers = 16;
  double paper_fallback_max_jump_m = 0.03;
  double paper_fallback_max_jump_deg = 10.0;
  double paper_fallback_sigma_m = 0.005;
  double paper_fallback_sigma_deg = 3.0;
  float paper_fallback_confidence = 0.4f;

  // Handle: sampled from handle_from_m to handle_to_m beyond the centre along -x.
  bool find_handle = true;
  double handle_from_m = 0.105;
  double handle_to_m = 0.17;
  double handle_hue_min_deg = 12.0;  // warm (wood, skin), not red
  double handle_hue_max_deg = 60.0;
  double handle_saturation_min = 0.15;
  double handle_margin = 0.2;  // evidence difference needed between the two ends
  double black_confidence = 0.3;  // confidence factor of a black-side pose

  Status Check() const;
};

// One camera's detection, for the pose.
struct RacketView {
  const CameraModel* camera = nullptr;
  int64_t timestamp_ns = 0;  // end of exposure
  double exposure_s = 0.0;
  const RacketImageDetection* detection = nullptr;
  // For the handle test (may be null: no handle test in this view).
  const cv::Mat* image = nullptr;
  PixelFormat format = PixelFormat::kBgr8;
  const RacketDetector* detector = nullptr;
};

// The tracker's prediction at the fit's instant.
struct RacketPrior {
  Eigen::Vector3d position = Eigen::Vector3d::Zero();
  Eigen::Vector3d velocity = Eigen::Vector3d::Zero();
  Eigen::Vector3d acceleration = Eigen::Vector3d::Zero();
  Eigen::Vector3d normal = Eigen::Vector3d::UnitX();
  Eigen::Vector3d angular_velocity = Eigen::Vector3d::Zero();  // rad/s, of the normal
  std::optional<Eigen::Vector3d> tip;
};

// What the paper's matching gave (for the record and Table-1-style reports).
struct PaperMatch {
  bool ok = false;
  int feature_points = 0;  // of the first view
  int pairs = 0;           // after eq. (10)
  int inliers = 0;         // after the homography
  Eigen::Vector3d position = Eigen::Vector3d::Zero();
  Eigen::Vector3d normal = Eigen::Vector3d::UnitZ();
};

struct RacketPoseEstimate {
  int64_t timestamp_ns = 0;                            // latest end of exposure of the views used
  Eigen::Vector3d position = Eigen::Vector3d::Zero();  // red face's centre, table frame
  Eigen::Vector3d normal = Eigen::Vector3d::UnitZ();   // out of the red face
  Eigen::Vector3d axis = Eigen::Vector3d::UnitX();     // the model's x (along the handle), sign
                                                       // meaningful only when tip_known
  bool tip_known = false;
  double scale = 1.0;
  double aspect = 0.0;  // the fit's outline aspect (RacketPoseOptions::aspect_prior_sigma)
  double rms_px = 0.0;
  Eigen::Matrix3d position_covariance = Eigen::Matrix3d::Identity() * 1e-6;
  double normal_sigma_rad = 0.01;
  int num_cameras = 0;
  int edge_points = 0;  // used (Huber weight 1)
  float confidence = 0.f;
  bool black = false;      // from the black side's silhouette
  std::vector<bool> used;  // per view given
  PaperMatch paper;
  RacketPoseMethod method = RacketPoseMethod::kModelFit;
};

// What RacketShapeLearner holds, for the status.
struct LearntRacketShape {
  double semi_along_m = 0.0, semi_across_m = 0.0;  // the learnt outline's semi-axes
  int64_t poses = 0;                               // poses learnt from
};

// The rubber's outline learnt from confident poses (issue 26: players' blades differ in size
// and shape). Add each pose with the racket's speed; Apply gives the pose options with the
// learnt scale and aspect as the priors' centres.
class RacketShapeLearner {
 public:
  explicit RacketShapeLearner(const RacketPoseOptions& options) : options_(options) {}
  void Add(const RacketPoseEstimate& estimate, double speed_mps);
  // Unchanged until shape_min_poses were learnt (or learn_shape is off).
  RacketPoseOptions Apply(const RacketPoseOptions& options) const;
  int64_t poses() const { return poses_; }
  bool learnt() const { return options_.learn_shape && poses_ >= options_.shape_min_poses; }
  double scale() const { return scale_; }
  double aspect() const { return aspect_; }
  // The learnt outline's semi-axes, m.
  double semi_along_m() const { return options_.rubber_semi_along_m * scale_ * (1.0 + aspect_); }
  double semi_across_m() const { return options_.rubber_semi_across_m * scale_ * (1.0 - aspect_); }
  LearntRacketShape shape() const { return {semi_along_m(), semi_across_m(), poses_}; }

 private:
  RacketPoseOptions options_;
  int64_t poses_ = 0;
  std::vector<double> scales_, aspects_;  // the last shape_memory poses'
  std::vector<double> scratch_;           // for the medians
  double scale_ = 1.0, aspect_ = 0.0;
};

// Empty when fewer than two views have enough edge points or no fit converges within
// max_rms_px. Views' cameras must outlive the call.
// `black`: the views' outlines are the black side's silhouette (detection.dark): the normal
// (out of the red face) then points away from the cameras, and the confidence is low.
std::optional<RacketPoseEstimate> EstimateRacketPose(const RacketPoseOptions& options,
                                                     std::span<const RacketView> views,
                                                     const std::optional<RacketPrior>& prior,
                                                     bool black = false);

// The paper's matching alone (above), for two views; also used to start the fit.
PaperMatch MatchPaper(const RacketPoseOptions& options,
                      const RacketView& first,
                      const RacketView& second,
                      const Eigen::Vector3d& centre);

}  // namespace ttv::racket
