// Calibration solvers: per-camera intrinsics (cv::calibrateCamera with view rejection), the
// extrinsics of every camera jointly (a bundle adjustment over all cameras and views), and the
// table registration (cam_from_table) from a board laid flat at known places on the table.
// Values in, values out: no threads, files or sockets (the session and the CLI do those).
#pragma once

#include <array>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "calib/board.h"
#include "core/rig.h"
#include "core/status.h"

namespace ttv::calib {

// One camera's detection of the board at one moment. Views of the same board pose seen by
// several cameras share `pose_id` (one frame set, or one held-still board).
struct View {
  int camera = 0;        // index into the rig's cameras
  int pose_id = 0;       // the board pose this view belongs to
  int64_t timestamp_ns = 0;
  BoardDetection detection;
  // The board lies at a known place on the table: table_from_board (the placement). Views of
  // the same placement share pose_id.
  std::optional<Eigen::Isometry3d> table_from_board;
  int placement = -1;    // which placement (index into the session's list), -1: none
};

// A place on the table where the board is laid flat, printed side up: the board's centre at
// (x_m, y_m) on the surface, its x axis turned by yaw_deg from the table's +x about +z, its
// printed face `thickness_m` above the surface. Board z points down into the table.
struct TablePlacement {
  double x_m = 0.0;
  double y_m = 0.0;
  double yaw_deg = 0.0;
  double thickness_m = 0.003;
  Eigen::Isometry3d TableFromBoard(const BoardSpec& board) const;
};
// The default placement: the centre of the player's half (x = -0.685 m), board x along table +x.
std::vector<TablePlacement> DefaultTablePlacements();

struct IntrinsicsOptions {
  int min_views = 8;               // per camera
  double max_view_rms_px = 1.5;    // a view with a larger RMS after the first solve is dropped
  bool fix_k3 = false;             // k3 held at 0 (few or narrow views)
  bool fix_tangential = false;
  Status Check() const;
};

struct ViewError {
  int camera = 0;
  int pose_id = 0;
  double rms_px = 0.0;
  bool used = true;
  std::string reason;              // why it was rejected (empty when used)
};

struct IntrinsicsResult {
  CameraModel model;               // intrinsics filled in, pose untouched
  double rms_px = 0.0;             // over the views used
  std::vector<ViewError> views;    // every view given, used or not
  // One standard deviation of fx fy cx cy k1 k2 p1 p2 k3 as cv::calibrateCamera estimates it
  // from the residuals (0 for a parameter held fixed); pixels for the first four.
  std::array<double, 9> std_dev{};
  // Board poses of the used views (cam_from_board), keyed by pose_id.
  std::vector<std::pair<int, Eigen::Isometry3d>> cam_from_board;
};

// Calibrates one camera from its views (all of the same camera). `initial` gives the name and
// image size (and a guess, used when its focal length is positive). Fails with the reason: too
// few views, degenerate poses (all nearly parallel), solve failed.
Result<IntrinsicsResult> CalibrateIntrinsics(const BoardSpec& board,
                                             const IntrinsicsOptions& options,
                                             const CameraModel& initial,
                                             const std::vector<View>& views);

struct BundleOptions {
  bool refine_intrinsics = true;   // fx fy cx cy and distortion refined jointly
  bool fix_k3 = false;
  double huber_px = 1.0;           // robust loss scale
  double outlier_px = 3.0;         // observations farther than this after a first solve dropped
  int max_iterations = 100;
  // Register the table from views with table_from_board; without any, the table frame stays
  // where the initial rig puts the first camera (lowest index) with views (its cam_from_table kept).
  bool register_table = true;
  Status Check() const;
};

struct PairError {
  int camera_a = 0;
  int camera_b = 0;
  int views = 0;                   // board poses both saw
  double rms_px = 0.0;             // reprojection RMS of both cameras over those poses
  double epipolar_px = 0.0;        // mean distance of corners to the other camera's epipolar line
};

// One standard deviation of a camera's solved parameters, from ceres::Covariance at the solution
// with the residual variance estimated from the fit (0 for a parameter held fixed).
struct CameraUncertainty {
  bool available = false;
  std::array<double, 9> intrinsics_std{};  // fx fy cx cy (pixels) k1 k2 p1 p2 k3
  double rotation_std_deg = 0.0;           // of cam_from_table's rotation (all three axes together)
  Eigen::Vector3d translation_std_m = Eigen::Vector3d::Zero();  // of cam_from_table's translation
};

struct CameraError {
  std::string name;
  int views = 0;
  int views_rejected = 0;
  int observations = 0;
  int outliers = 0;
  double rms_px = 0.0;
  CameraUncertainty uncertainty;
};

struct BundleResult {
  Rig rig;                         // the initial rig with every solved camera's calibration
  double rms_px = 0.0;             // all observations used
  std::vector<CameraError> cameras;
  std::vector<PairError> pairs;
  std::vector<ViewError> views;
  int iterations = 0;
  std::string termination;         // Ceres' termination type: CONVERGENCE, NO_CONVERGENCE, ...
  std::string solver_message;      // and why it stopped, in Ceres' words
  bool covariance_available = false;  // false: a gauge freedom left (uncertainty not computed)
  double solve_s = 0.0;            // wall time of the solves (both rounds), seconds
  bool table_registered = false;
  std::string message;             // a warning (e.g. a camera not connected to the others)
};

// Every camera's pose (and, optionally, intrinsics) and every board pose jointly: a ceres::Problem
// on the reprojection error with a Huber loss (Levenberg-Marquardt, sparse Schur), solved, its
// outliers dropped, solved again, then ceres::Covariance for each camera's uncertainty. `rig` gives the cameras and
// initial intrinsics (e.g. from CalibrateIntrinsics). Cameras that share no board pose with the
// first camera's group are left as they were and named in `message`.
Result<BundleResult> SolveBundle(const BoardSpec& board, const BundleOptions& options,
                                 const Rig& rig, const std::vector<View>& views);

// The epipolar error of OpenCV's stereo_calib sample: for each board pose both cameras saw,
// the corners undistorted, and the mean over corners of the distance to the epipolar line of
// the matching corner in the other image (both directions), pixels.
double EpipolarError(const CameraModel& a, const CameraModel& b, const std::vector<View>& views,
                     int camera_a, int camera_b);

}  // namespace ttv::calib

namespace ttv::calib {

// A solved rig against the truth (the simulator's rig), per camera.
struct CameraTruthError {
  std::string name;
  double focal_error = 0.0;        // max |f / f_true - 1| over fx, fy (fraction)
  double principal_point_px = 0.0; // max |c - c_true| over cx, cy
  double rotation_deg = 0.0;       // angle of R * R_true^T
  double centre_m = 0.0;           // distance between the optical centres
  double reprojection_px = 0.0;    // RMS over truth points not used in the solve (below)
  int points = 0;
};

// Compares the cameras both rigs have. The reprojection figure projects random points of the
// play volume (x in [-1.8, 1.8] m, y in [-0.9, 0.9] m, z in [0, 1] m of the table frame) that the
// true camera sees, with both cameras, and takes the RMS pixel distance.
std::vector<CameraTruthError> CompareToTruth(const Rig& solved, const Rig& truth, int points = 2000,
                                             uint64_t seed = 1);

}  // namespace ttv::calib
