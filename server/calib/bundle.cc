// The joint bundle adjustment of calibration.h as a ceres::Problem (COLMAP's bundle adjustment is
// the model): a reprojection functor with automatic derivatives, quaternion manifolds on the
// rotations, a Huber loss, the gauge fixed with SetParameterBlockConstant, and ceres::Covariance
// for the standard deviations of what was solved.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <map>
#include <memory>
#include <numeric>
#include <set>

#include <ceres/ceres.h>
#include <opencv2/calib3d.hpp>
#include <opencv2/core/eigen.hpp>

#include "calib/calibration.h"
#include "core/logging.h"

namespace ttv::calib {
namespace {

Eigen::Matrix3d Skew(const Eigen::Vector3d& w) {
  Eigen::Matrix3d s;
  s << 0, -w.z(), w.y(), w.z(), 0, -w.x(), -w.y(), w.x(), 0;
  return s;
}

struct Pose {
  Eigen::Matrix3d r = Eigen::Matrix3d::Identity();
  Eigen::Vector3d t = Eigen::Vector3d::Zero();
  Eigen::Isometry3d Iso() const {
    Eigen::Isometry3d m = Eigen::Isometry3d::Identity();
    m.linear() = r;
    m.translation() = t;
    return m;
  }
  static Pose From(const Eigen::Isometry3d& m) { return {m.linear(), m.translation()}; }
};

// A pose as Ceres' parameter blocks: a unit quaternion (Eigen's x y z w order, on
// ceres::EigenQuaternionManifold) and a translation.
struct PoseBlocks {
  std::array<double, 4> q{0, 0, 0, 1};
  std::array<double, 3> t{0, 0, 0};
  static PoseBlocks From(const Pose& pose) {
    PoseBlocks b;
    const Eigen::Quaterniond q(pose.r);
    b.q = {q.x(), q.y(), q.z(), q.w()};
    b.t = {pose.t.x(), pose.t.y(), pose.t.z()};
    return b;
  }
  Pose ToPose() const {
    return {Eigen::Quaterniond(q[3], q[0], q[1], q[2]).normalized().toRotationMatrix(), Eigen::Vector3d(t[0], t[1], t[2])};
  }
};

using Intrinsics = Eigen::Matrix<double, 9, 1>;  // fx fy cx cy k1 k2 p1 p2 k3

Intrinsics IntrinsicsOf(const CameraModel& m) {
  Intrinsics k;
  k << m.fx, m.fy, m.cx, m.cy, m.distortion[0], m.distortion[1], m.distortion[2], m.distortion[3],
      m.distortion[4];
  return k;
}

void SetIntrinsics(const Intrinsics& k, CameraModel* m) {
  m->fx = k[0];
  m->fy = k[1];
  m->cx = k[2];
  m->cy = k[3];
  for (int i = 0; i < 5; ++i) m->distortion[static_cast<size_t>(i)] = k[4 + i];
}

template <typename T>
Eigen::Matrix<T, 2, 1> ProjectWith(const Eigen::Matrix<T, 9, 1>& k, const Eigen::Matrix<T, 3, 1>& p) {
  const T x = p.x() / p.z(), y = p.y() / p.z();
  const T r2 = x * x + y * y;
  const T radial = T(1.0) + k[4] * r2 + k[5] * r2 * r2 + k[8] * r2 * r2 * r2;
  const T xd = x * radial + T(2.0) * k[6] * x * y + k[7] * (r2 + T(2.0) * x * x);
  const T yd = y * radial + k[6] * (r2 + T(2.0) * y * y) + T(2.0) * k[7] * x * y;
  return {k[0] * xd + k[2], k[1] * yd + k[3]};
}

// The reprojection error of one board corner in one camera: board -> reference frame (the table,
// or the reference camera) -> camera -> pixel. Parameter blocks: cam_from_ref (q, t),
// ref_from_board (q, t), the camera's intrinsics (fx fy cx cy k1 k2 p1 p2 k3).
struct ReprojectionError {
  Eigen::Vector3d in_board;
  Eigen::Vector2d pixel;

  template <typename T>
  bool operator()(const T* cam_q, const T* cam_t, const T* board_q, const T* board_t, const T* k,
                  T* residual) const {
    const Eigen::Map<const Eigen::Quaternion<T>> q_cam(cam_q), q_board(board_q);
    const Eigen::Map<const Eigen::Matrix<T, 3, 1>> t_cam(cam_t), t_board(board_t);
    const Eigen::Matrix<T, 3, 1> in_cam = q_cam * (q_board * in_board.cast<T>() + t_board) + t_cam;
    if (in_cam.z() <= T(1e-6)) {  // behind the camera: a fixed penalty, as in Residual()
      residual[0] = residual[1] = T(1e3);
      return true;
    }
    const Eigen::Matrix<T, 2, 1> px = ProjectWith<T>(Eigen::Map<const Eigen::Matrix<T, 9, 1>>(k), in_cam);
    residual[0] = px.x() - T(pixel.x());
    residual[1] = px.y() - T(pixel.y());
    return true;
  }

  static ceres::CostFunction* Create(const Eigen::Vector3d& in_board, const Eigen::Vector2d& pixel) {
    return new ceres::AutoDiffCostFunction<ReprojectionError, 2, 4, 3, 4, 3, 9>(
        new ReprojectionError{in_board, pixel});
  }
};

struct Observation {
  int camera = 0;
  int pose = 0;  // index into the solver's poses
  int view = 0;  // index into the views given
  Eigen::Vector3d in_board;
  Eigen::Vector2d pixel;
  bool inlier = true;
};

struct BoardPoseState {
  int pose_id = 0;
  Pose ref_from_board;
  bool fixed = false;  // a known placement (ref = table)
  bool initialised = false;
};

struct CameraState {
  Pose cam_from_ref;
  Intrinsics k;
  bool initialised = false;
  bool fixed_pose = false;
};

std::string Join(const std::vector<std::string>& names) {
  std::string out;
  for (const std::string& n : names) out += (out.empty() ? "" : ", ") + n;
  return out;
}

// cam_from_board of one view by PnP with the camera's current intrinsics.
std::optional<Eigen::Isometry3d> SolveViewPnp(const BoardSpec& board, const CameraModel& model,
                                              const View& view) {
  if (view.detection.ids.size() < 6) return std::nullopt;
  std::vector<cv::Point3d> object;
  std::vector<cv::Point2d> image;
  for (size_t i = 0; i < view.detection.ids.size(); ++i) {
    const Eigen::Vector3d p = board.CornerInBoard(view.detection.ids[i]);
    object.emplace_back(p.x(), p.y(), p.z());
    image.emplace_back(view.detection.pixels[i].x(), view.detection.pixels[i].y());
  }
  cv::Mat k, d;
  cv::eigen2cv(model.CameraMatrix(), k);
  d = (cv::Mat_<double>(1, 5) << model.distortion[0], model.distortion[1], model.distortion[2],
       model.distortion[3], model.distortion[4]);
  cv::Mat rvec, tvec;
  try {
    if (!cv::solvePnP(object, image, k, d, rvec, tvec, false, cv::SOLVEPNP_IPPE)) return std::nullopt;
    cv::solvePnPRefineLM(object, image, k, d, rvec, tvec);
  } catch (const cv::Exception&) {
    return std::nullopt;
  }
  cv::Mat r;
  cv::Rodrigues(rvec, r);
  Eigen::Matrix3d re;
  cv::cv2eigen(r, re);
  Eigen::Isometry3d m = Eigen::Isometry3d::Identity();
  m.linear() = re;
  m.translation() = Eigen::Vector3d(tvec.at<double>(0), tvec.at<double>(1), tvec.at<double>(2));
  if (m.translation().z() <= 0) return std::nullopt;
  return m;
}

class Bundle {
 public:
  Bundle(const BoardSpec& board, const BundleOptions& options, const Rig& rig,
         const std::vector<View>& views)
      : board_(board), options_(options), rig_(rig), views_(views) {}

  Result<BundleResult> Solve();

 private:
  Status Initialise();
  // Builds the problem over the inlier observations from the current states, solves it and
  // takes the solution back into the states.
  std::unique_ptr<ceres::Problem> Run(ceres::Solver::Summary* summary);
  // One standard deviation of each solved camera's parameters (Report() fills them in).
  void Uncertainty(ceres::Problem* problem, const ceres::Solver::Summary& summary);
  Eigen::Matrix<double, 2, 1> Residual(const Observation& o) const;
  BundleResult Report() const;

  const BoardSpec& board_;
  const BundleOptions& options_;
  const Rig& rig_;
  const std::vector<View>& views_;

  std::vector<CameraState> cameras_;
  std::vector<BoardPoseState> poses_;
  std::vector<Observation> obs_;
  std::vector<std::optional<Eigen::Isometry3d>> view_cam_from_board_;
  std::vector<std::string> view_reject_;
  bool table_gauge_ = false;
  int ref_camera_ = -1;
  std::string message_;
  // Ceres' parameter blocks of the last Run() (the problem points into them).
  std::vector<PoseBlocks> cam_blocks_, pose_blocks_;
  std::vector<std::array<double, 9>> k_blocks_;
  std::vector<bool> cam_solved_;
  std::vector<CameraUncertainty> uncertainty_;
  std::string termination_;
  std::string solver_message_;
  bool covariance_ok_ = false;
  int iterations_ = 0;
  double solve_s_ = 0.0;
  std::unique_ptr<ceres::HuberLoss> loss_;
  ceres::EigenQuaternionManifold quaternion_;
  ceres::SubsetManifold without_k3_{9, {8}};
};

Status Bundle::Initialise() {
  const int n_cams = static_cast<int>(rig_.cameras.size());
  cameras_.resize(static_cast<size_t>(n_cams));
  for (int c = 0; c < n_cams; ++c) cameras_[c].k = IntrinsicsOf(rig_.cameras[c].model);
  view_cam_from_board_.resize(views_.size());
  view_reject_.assign(views_.size(), "");

  std::map<int, int> pose_of_id;
  bool any_placed = false;
  for (size_t v = 0; v < views_.size(); ++v) {
    const View& view = views_[v];
    if (view.camera < 0 || view.camera >= n_cams) {
      return Status::Invalid(StrCat("view ", v, ": camera index ", view.camera, " is not in the rig"));
    }
    if (view.detection.ids.size() != view.detection.pixels.size()) {
      return Status::Invalid(StrCat("view ", v, ": ids and pixels differ in count"));
    }
    view_cam_from_board_[v] = SolveViewPnp(board_, rig_.cameras[view.camera].model, view);
    if (!view_cam_from_board_[v]) {
      view_reject_[v] = view.detection.ids.size() < 6 ? "fewer than 6 corners" : "no board pose (PnP failed)";
      continue;
    }
    auto [it, inserted] = pose_of_id.emplace(view.pose_id, static_cast<int>(poses_.size()));
    if (inserted) {
      BoardPoseState state;
      state.pose_id = view.pose_id;
      poses_.push_back(state);
    }
    if (view.table_from_board && options_.register_table) {
      any_placed = true;
      poses_[it->second].fixed = true;
      poses_[it->second].ref_from_board = Pose::From(*view.table_from_board);
    }
  }
  table_gauge_ = any_placed;

  // Seed: with placements, every camera that saw one; else the first camera with views.
  if (table_gauge_) {
    for (auto& p : poses_) p.initialised = p.fixed;
  } else {
    for (size_t v = 0; v < views_.size(); ++v) {
      if (view_cam_from_board_[v] && (ref_camera_ < 0 || views_[v].camera < ref_camera_)) ref_camera_ = views_[v].camera;
    }
    if (ref_camera_ < 0) return Status::Invalid("no view with a usable board pose");
    cameras_[ref_camera_].initialised = true;
    cameras_[ref_camera_].fixed_pose = true;
  }

  // Breadth-first over the view graph; each link takes the view with the most corners.
  for (bool changed = true; changed;) {
    changed = false;
    std::map<int, std::pair<size_t, size_t>> best_cam;   // camera -> (corners, view)
    std::map<int, std::pair<size_t, size_t>> best_pose;  // pose -> (corners, view)
    for (size_t v = 0; v < views_.size(); ++v) {
      if (!view_cam_from_board_[v]) continue;
      const int c = views_[v].camera, p = pose_of_id.at(views_[v].pose_id);
      const size_t n = views_[v].detection.ids.size();
      if (poses_[p].initialised && !cameras_[c].initialised) {
        auto& b = best_cam[c];
        if (n > b.first) b = {n, v};
      }
      if (cameras_[c].initialised && !poses_[p].initialised) {
        auto& b = best_pose[p];
        if (n > b.first) b = {n, v};
      }
    }
    for (const auto& [c, b] : best_cam) {
      const size_t v = b.second;
      const int p = pose_of_id.at(views_[v].pose_id);
      cameras_[c].cam_from_ref = Pose::From(*view_cam_from_board_[v] * poses_[p].ref_from_board.Iso().inverse());
      cameras_[c].initialised = true;
      changed = true;
    }
    for (const auto& [p, b] : best_pose) {
      const size_t v = b.second;
      const int c = views_[v].camera;
      if (!cameras_[c].initialised) continue;
      poses_[p].ref_from_board = Pose::From(cameras_[c].cam_from_ref.Iso().inverse() * *view_cam_from_board_[v]);
      poses_[p].initialised = true;
      changed = true;
    }
  }

  std::vector<std::string> unlinked;
  for (int c = 0; c < n_cams; ++c) {
    bool has_views = false;
    for (const View& v : views_) has_views |= v.camera == c;
    if (has_views && !cameras_[c].initialised) unlinked.push_back(rig_.cameras[c].model.name);
  }
  if (!unlinked.empty()) {
    message_ = StrCat("not linked to the others by a board pose both saw, left as they were: ",
                      Join(unlinked));
  }

  for (size_t v = 0; v < views_.size(); ++v) {
    if (!view_cam_from_board_[v]) continue;
    const int c = views_[v].camera, p = pose_of_id.at(views_[v].pose_id);
    if (!cameras_[c].initialised || !poses_[p].initialised) {
      view_reject_[v] = "its camera is not linked to the others";
      continue;
    }
    for (size_t i = 0; i < views_[v].detection.ids.size(); ++i) {
      Observation o;
      o.camera = c;
      o.pose = p;
      o.view = static_cast<int>(v);
      o.in_board = board_.CornerInBoard(views_[v].detection.ids[i]);
      o.pixel = views_[v].detection.pixels[i];
      obs_.push_back(o);
    }
  }
  if (obs_.empty()) return Status::Invalid("no observation left to solve with");
  return Status::Ok();
}

Eigen::Matrix<double, 2, 1> Bundle::Residual(const Observation& o) const {
  const CameraState& cam = cameras_[o.camera];
  const BoardPoseState& pose = poses_[o.pose];
  const Eigen::Vector3d in_ref = pose.ref_from_board.r * o.in_board + pose.ref_from_board.t;
  const Eigen::Vector3d in_cam = cam.cam_from_ref.r * in_ref + cam.cam_from_ref.t;
  if (in_cam.z() <= 1e-6) return {1e3, 1e3};
  return ProjectWith<double>(cam.k, in_cam) - o.pixel;
}

std::unique_ptr<ceres::Problem> Bundle::Run(ceres::Solver::Summary* summary) {
  cam_blocks_.assign(cameras_.size(), {});
  k_blocks_.assign(cameras_.size(), {});
  pose_blocks_.assign(poses_.size(), {});
  cam_solved_.assign(cameras_.size(), false);
  std::vector<bool> pose_used(poses_.size(), false);
  for (size_t c = 0; c < cameras_.size(); ++c) {
    cam_blocks_[c] = PoseBlocks::From(cameras_[c].cam_from_ref);
    std::copy_n(cameras_[c].k.data(), 9, k_blocks_[c].begin());
  }
  for (size_t p = 0; p < poses_.size(); ++p) pose_blocks_[p] = PoseBlocks::From(poses_[p].ref_from_board);

  ceres::Problem::Options problem_options;
  problem_options.loss_function_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;  // one loss, many blocks
  problem_options.manifold_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
  auto problem = std::make_unique<ceres::Problem>(problem_options);
  if (!loss_) loss_ = std::make_unique<ceres::HuberLoss>(options_.huber_px);
  for (const Observation& o : obs_) {
    if (!o.inlier) continue;
    PoseBlocks& cam = cam_blocks_[o.camera];
    PoseBlocks& pose = pose_blocks_[o.pose];
    problem->AddResidualBlock(ReprojectionError::Create(o.in_board, o.pixel), loss_.get(), cam.q.data(),
                              cam.t.data(), pose.q.data(), pose.t.data(), k_blocks_[o.camera].data());
    cam_solved_[o.camera] = true;
    pose_used[o.pose] = true;
  }
  for (size_t c = 0; c < cameras_.size(); ++c) {
    if (!cam_solved_[c]) continue;
    problem->SetManifold(cam_blocks_[c].q.data(), &quaternion_);
    if (cameras_[c].fixed_pose) {  // the gauge without a table: the reference camera
      problem->SetParameterBlockConstant(cam_blocks_[c].q.data());
      problem->SetParameterBlockConstant(cam_blocks_[c].t.data());
    }
    if (!options_.refine_intrinsics) {
      problem->SetParameterBlockConstant(k_blocks_[c].data());
    } else if (options_.fix_k3) {
      problem->SetManifold(k_blocks_[c].data(), &without_k3_);
    }
  }
  for (size_t p = 0; p < poses_.size(); ++p) {
    if (!pose_used[p]) continue;
    problem->SetManifold(pose_blocks_[p].q.data(), &quaternion_);
    if (poses_[p].fixed) {  // the gauge with a table: the boards laid at known places
      problem->SetParameterBlockConstant(pose_blocks_[p].q.data());
      problem->SetParameterBlockConstant(pose_blocks_[p].t.data());
    }
  }

  ceres::Solver::Options solver_options;
  solver_options.linear_solver_type = ceres::SPARSE_SCHUR;
  if (!ceres::IsSparseLinearAlgebraLibraryTypeAvailable(solver_options.sparse_linear_algebra_library_type)) {
    solver_options.linear_solver_type = ceres::DENSE_SCHUR;
  }
  solver_options.max_num_iterations = options_.max_iterations;
  solver_options.function_tolerance = 1e-12;
  solver_options.gradient_tolerance = 1e-12;
  solver_options.parameter_tolerance = 1e-12;
  solver_options.num_threads = 1;
  solver_options.logging_type = ceres::SILENT;
  ceres::Solve(solver_options, problem.get(), summary);

  for (size_t c = 0; c < cameras_.size(); ++c) {
    if (!cam_solved_[c]) continue;
    cameras_[c].cam_from_ref = cam_blocks_[c].ToPose();
    std::copy_n(k_blocks_[c].begin(), 9, cameras_[c].k.data());
  }
  for (size_t p = 0; p < poses_.size(); ++p) {
    if (pose_used[p]) poses_[p].ref_from_board = pose_blocks_[p].ToPose();
  }
  return problem;
}

void Bundle::Uncertainty(ceres::Problem* problem, const ceres::Solver::Summary& summary) {
  uncertainty_.assign(cameras_.size(), {});
  std::vector<std::pair<const double*, const double*>> blocks;
  for (size_t c = 0; c < cameras_.size(); ++c) {
    if (!cam_solved_[c]) continue;
    for (const double* b : {static_cast<const double*>(k_blocks_[c].data()), static_cast<const double*>(cam_blocks_[c].q.data()),
                            static_cast<const double*>(cam_blocks_[c].t.data())}) {
      if (!problem->IsParameterBlockConstant(b)) blocks.emplace_back(b, b);
    }
  }
  if (blocks.empty()) return;
  ceres::Covariance::Options covariance_options;
  covariance_options.algorithm_type = ceres::SPARSE_QR;
  covariance_options.num_threads = 1;
  ceres::Covariance covariance(covariance_options);
  covariance_ok_ = covariance.Compute(blocks, problem);
  if (!covariance_ok_) return;
  // Ceres assumes unit residual variance: scale by the estimate from the fit's own residuals.
  const int dof = summary.num_residuals_reduced - summary.num_effective_parameters_reduced;
  const double sigma2 = dof > 0 ? 2.0 * summary.final_cost / dof : 0.0;
  for (size_t c = 0; c < cameras_.size(); ++c) {
    if (!cam_solved_[c]) continue;
    CameraUncertainty& u = uncertainty_[c];
    u.available = true;
    if (!problem->IsParameterBlockConstant(k_blocks_[c].data())) {
      double k[81];
      covariance.GetCovarianceBlock(k_blocks_[c].data(), k_blocks_[c].data(), k);
      for (int i = 0; i < 9; ++i) u.intrinsics_std[static_cast<size_t>(i)] = std::sqrt(std::max(0.0, sigma2 * k[i * 9 + i]));
    }
    if (!problem->IsParameterBlockConstant(cam_blocks_[c].q.data())) {
      // The quaternion manifold's tangent: q' = [cos|d|, sin|d| d/|d|] * q, a rotation by 2|d|.
      double q[9];
      covariance.GetCovarianceBlockInTangentSpace(cam_blocks_[c].q.data(), cam_blocks_[c].q.data(), q);
      u.rotation_std_deg = 2.0 * std::sqrt(std::max(0.0, sigma2 * (q[0] + q[4] + q[8]))) * 180.0 / M_PI;
    }
    if (!problem->IsParameterBlockConstant(cam_blocks_[c].t.data())) {
      double t[9];
      covariance.GetCovarianceBlock(cam_blocks_[c].t.data(), cam_blocks_[c].t.data(), t);
      for (int i = 0; i < 3; ++i) u.translation_std_m[i] = std::sqrt(std::max(0.0, sigma2 * t[i * 3 + i]));
    }
  }
}

Result<BundleResult> Bundle::Solve() {
  TTV_RETURN_IF_ERROR(Initialise());
  const auto start = std::chrono::steady_clock::now();
  // Two rounds: solve, drop outliers (beyond outlier_px), solve again.
  std::unique_ptr<ceres::Problem> problem;
  ceres::Solver::Summary summary;
  for (int round = 0; round < 2; ++round) {
    summary = ceres::Solver::Summary();
    problem = Run(&summary);
    iterations_ += std::max(0, static_cast<int>(summary.iterations.size()) - 1);  // [0] is the start
    if (summary.termination_type == ceres::FAILURE) break;
    if (round == 1) break;
    int dropped = 0;
    for (Observation& o : obs_) {
      if (o.inlier && Residual(o).norm() > options_.outlier_px) {
        o.inlier = false;
        ++dropped;
      }
    }
    if (dropped == 0) break;
  }
  termination_ = ceres::TerminationTypeToString(summary.termination_type);
  solver_message_ = summary.message;
  solve_s_ = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  if (summary.termination_type == ceres::FAILURE) {
    return Status::Invalid("the bundle adjustment failed: " + summary.message);
  }
  Uncertainty(problem.get(), summary);
  return Report();
}

BundleResult Bundle::Report() const {
  BundleResult out;
  out.rig = rig_;
  out.iterations = iterations_;
  out.termination = termination_;
  out.solver_message = solver_message_;
  out.covariance_available = covariance_ok_;
  out.solve_s = solve_s_;
  out.table_registered = table_gauge_;
  out.message = message_;
  // ref -> table: the table itself, or where the initial rig put the reference camera.
  Eigen::Isometry3d ref_from_table = Eigen::Isometry3d::Identity();
  if (!table_gauge_ && ref_camera_ >= 0) {
    const CameraModel& m = rig_.cameras[ref_camera_].model;
    ref_from_table.linear() = m.rotation_cam_from_table;
    ref_from_table.translation() = m.translation_cam_from_table;
  }
  for (size_t c = 0; c < cameras_.size(); ++c) {
    if (!cameras_[c].initialised) continue;
    CameraModel& m = out.rig.cameras[c].model;
    const Eigen::Isometry3d cam_from_table = cameras_[c].cam_from_ref.Iso() * ref_from_table;
    m.rotation_cam_from_table = cam_from_table.linear();
    m.translation_cam_from_table = cam_from_table.translation();
    SetIntrinsics(cameras_[c].k, &m);
  }

  std::vector<double> norms(obs_.size());
  for (size_t i = 0; i < obs_.size(); ++i) norms[i] = Residual(obs_[i]).norm();
  // Per view, per camera and in all.
  std::vector<double> view_sq(views_.size(), 0.0);
  std::vector<int> view_n(views_.size(), 0), view_out(views_.size(), 0);
  double all_sq = 0.0;
  int all_n = 0;
  out.cameras.resize(cameras_.size());
  for (size_t c = 0; c < cameras_.size(); ++c) out.cameras[c].name = rig_.cameras[c].model.name;
  std::vector<double> cam_sq(cameras_.size(), 0.0);
  for (size_t i = 0; i < obs_.size(); ++i) {
    const Observation& o = obs_[i];
    CameraError& ce = out.cameras[o.camera];
    if (!o.inlier) {
      ++ce.outliers;
      ++view_out[o.view];
      continue;
    }
    const double sq = norms[i] * norms[i];
    view_sq[o.view] += sq;
    ++view_n[o.view];
    cam_sq[o.camera] += sq;
    ++ce.observations;
    all_sq += sq;
    ++all_n;
  }
  for (size_t c = 0; c < cameras_.size(); ++c) {
    CameraError& ce = out.cameras[c];
    if (c < uncertainty_.size()) ce.uncertainty = uncertainty_[c];
    ce.rms_px = ce.observations > 0 ? std::sqrt(cam_sq[c] / ce.observations) : 0.0;
  }
  out.rms_px = all_n > 0 ? std::sqrt(all_sq / all_n) : 0.0;
  for (size_t v = 0; v < views_.size(); ++v) {
    ViewError e;
    e.camera = views_[v].camera;
    e.pose_id = views_[v].pose_id;
    e.used = view_reject_[v].empty() && view_n[v] > 0;
    e.reason = view_reject_[v];
    if (e.reason.empty() && view_n[v] == 0) e.reason = "every corner an outlier";
    e.rms_px = view_n[v] > 0 ? std::sqrt(view_sq[v] / view_n[v]) : 0.0;
    if (e.used) {
      ++out.cameras[e.camera].views;
    } else {
      ++out.cameras[e.camera].views_rejected;
    }
    out.views.push_back(e);
  }
  // Pairs: board poses both cameras saw.
  for (size_t a = 0; a < cameras_.size(); ++a) {
    for (size_t b = a + 1; b < cameras_.size(); ++b) {
      if (!cameras_[a].initialised || !cameras_[b].initialised) continue;
      std::set<int> pa, pb;
      for (size_t v = 0; v < views_.size(); ++v) {
        if (!out.views[v].used) continue;
        if (views_[v].camera == static_cast<int>(a)) pa.insert(views_[v].pose_id);
        if (views_[v].camera == static_cast<int>(b)) pb.insert(views_[v].pose_id);
      }
      std::vector<int> both;
      std::set_intersection(pa.begin(), pa.end(), pb.begin(), pb.end(), std::back_inserter(both));
      if (both.empty()) continue;
      PairError pe;
      pe.camera_a = static_cast<int>(a);
      pe.camera_b = static_cast<int>(b);
      pe.views = static_cast<int>(both.size());
      double sq = 0.0;
      int n = 0;
      for (size_t i = 0; i < obs_.size(); ++i) {
        const Observation& o = obs_[i];
        if (!o.inlier || (o.camera != pe.camera_a && o.camera != pe.camera_b)) continue;
        if (!std::binary_search(both.begin(), both.end(), poses_[o.pose].pose_id)) continue;
        sq += norms[i] * norms[i];
        ++n;
      }
      pe.rms_px = n > 0 ? std::sqrt(sq / n) : 0.0;
      std::vector<View> used;
      for (size_t v = 0; v < views_.size(); ++v) {
        if (out.views[v].used) used.push_back(views_[v]);
      }
      pe.epipolar_px = EpipolarError(out.rig.cameras[a].model, out.rig.cameras[b].model, used, pe.camera_a, pe.camera_b);
      out.pairs.push_back(pe);
    }
  }
  return out;
}

}  // namespace

Status BundleOptions::Check() const {
  TTV_OPTION_GT(huber_px, 0.0);
  TTV_OPTION_GT(outlier_px, 0.0);
  TTV_OPTION_GE(max_iterations, 1);
  return Status::Ok();
}

Result<BundleResult> SolveBundle(const BoardSpec& board, const BundleOptions& options,
                                 const Rig& rig, const std::vector<View>& views) {
  TTV_RETURN_IF_ERROR(board.Check());
  TTV_RETURN_IF_ERROR(options.Check());
  if (rig.cameras.empty()) return Status::Invalid("the rig has no cameras");
  if (views.empty()) return Status::Invalid("no views");
  Bundle bundle(board, options, rig, views);
  return bundle.Solve();
}

double EpipolarError(const CameraModel& a, const CameraModel& b, const std::vector<View>& views,
                     int camera_a, int camera_b) {
  // b_from_a and the fundamental matrix of the ideal (undistorted) cameras.
  const Eigen::Matrix3d r = b.rotation_cam_from_table * a.rotation_cam_from_table.transpose();
  const Eigen::Vector3d t = b.translation_cam_from_table - r * a.translation_cam_from_table;
  const Eigen::Matrix3d f =
      b.CameraMatrix().inverse().transpose() * Skew(t) * r * a.CameraMatrix().inverse();
  std::map<int, const View*> in_a, in_b;
  for (const View& v : views) {
    if (v.camera == camera_a) in_a[v.pose_id] = &v;
    if (v.camera == camera_b) in_b[v.pose_id] = &v;
  }
  double sum = 0.0;
  int n = 0;
  for (const auto& [pose, va] : in_a) {
    auto it = in_b.find(pose);
    if (it == in_b.end()) continue;
    const View* vb = it->second;
    std::map<int, Eigen::Vector2d> pb;
    for (size_t i = 0; i < vb->detection.ids.size(); ++i) pb[vb->detection.ids[i]] = vb->detection.pixels[i];
    for (size_t i = 0; i < va->detection.ids.size(); ++i) {
      auto jt = pb.find(va->detection.ids[i]);
      if (jt == pb.end()) continue;
      const std::optional<Eigen::Vector2d> ua = a.UndistortPixel(va->detection.pixels[i]);
      const std::optional<Eigen::Vector2d> ub = b.UndistortPixel(jt->second);
      if (!ua || !ub) continue;
      const Eigen::Vector3d xa(ua->x(), ua->y(), 1.0), xb(ub->x(), ub->y(), 1.0);
      // The sample's figure: |x_a . l_a| + |x_b . l_b| with normalised lines, per corner pair.
      const Eigen::Vector3d lb = f * xa, la = f.transpose() * xb;
      sum += std::abs(xb.dot(lb)) / lb.head<2>().norm() + std::abs(xa.dot(la)) / la.head<2>().norm();
      ++n;
    }
  }
  return n > 0 ? sum / n : 0.0;
}

}  // namespace ttv::calib
