// The joint bundle adjustment of calibration.h: cameras (pose and intrinsics) and board poses by
// Levenberg-Marquardt on the reprojection error, with a Huber loss, exact derivatives by forward
// automatic differentiation, and a sparse Cholesky solve of the damped normal equations.
#include <algorithm>
#include <cmath>
#include <map>
#include <numeric>
#include <set>

#include <Eigen/Cholesky>
#include <Eigen/SparseCholesky>
#include <unsupported/Eigen/AutoDiff>
#include <opencv2/calib3d.hpp>
#include <opencv2/core/eigen.hpp>

#include "calib/calibration.h"
#include "core/logging.h"

namespace ttv::calib {
namespace {

// Parameters of one observation: camera pose increment (6), intrinsics (9), board pose
// increment (6).
constexpr int kCamPose = 0, kIntr = 6, kBoardPose = 15, kObsParams = 21;
using Jet = Eigen::AutoDiffScalar<Eigen::Matrix<double, kObsParams, 1>>;

Eigen::Matrix3d Skew(const Eigen::Vector3d& w) {
  Eigen::Matrix3d s;
  s << 0, -w.z(), w.y(), w.z(), 0, -w.x(), -w.y(), w.x(), 0;
  return s;
}

Eigen::Matrix3d ExpSo3(const Eigen::Vector3d& w) {
  const double theta = w.norm();
  if (theta < 1e-12) return Eigen::Matrix3d::Identity() + Skew(w);
  return Eigen::AngleAxisd(theta, w / theta).toRotationMatrix();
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
  // Right-multiplied rotation increment, additive translation.
  void Update(const double* d) {
    r = r * ExpSo3(Eigen::Vector3d(d[0], d[1], d[2]));
    t += Eigen::Vector3d(d[3], d[4], d[5]);
    // Keep r orthonormal against rounding over many steps.
    r = Eigen::Quaterniond(r).normalized().toRotationMatrix();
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
  void Index();
  double Iterate(double* lambda, bool* improved);
  double Cost(std::vector<double>* residual_norms) const;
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
  // Parameter indices: per camera 15 (pose 6, intrinsics 9), per pose 6; -1 when held.
  std::vector<std::array<int, 15>> cam_index_;
  std::vector<std::array<int, 6>> pose_index_;
  int parameters_ = 0;
  int iterations_ = 0;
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

void Bundle::Index() {
  parameters_ = 0;
  cam_index_.assign(cameras_.size(), {});
  pose_index_.assign(poses_.size(), {});
  std::vector<bool> cam_used(cameras_.size(), false), pose_used(poses_.size(), false);
  for (const Observation& o : obs_) {
    if (!o.inlier) continue;
    cam_used[o.camera] = true;
    pose_used[o.pose] = true;
  }
  for (size_t c = 0; c < cameras_.size(); ++c) {
    for (int i = 0; i < 15; ++i) {
      bool free = cam_used[c];
      if (i < 6 && cameras_[c].fixed_pose) free = false;
      if (i >= 6 && !options_.refine_intrinsics) free = false;
      if (i == 14 && options_.fix_k3) free = false;
      cam_index_[c][i] = free ? parameters_++ : -1;
    }
  }
  for (size_t p = 0; p < poses_.size(); ++p) {
    for (int i = 0; i < 6; ++i) pose_index_[p][i] = (pose_used[p] && !poses_[p].fixed) ? parameters_++ : -1;
  }
}

Eigen::Matrix<double, 2, 1> Bundle::Residual(const Observation& o) const {
  const CameraState& cam = cameras_[o.camera];
  const BoardPoseState& pose = poses_[o.pose];
  const Eigen::Vector3d in_ref = pose.ref_from_board.r * o.in_board + pose.ref_from_board.t;
  const Eigen::Vector3d in_cam = cam.cam_from_ref.r * in_ref + cam.cam_from_ref.t;
  if (in_cam.z() <= 1e-6) return {1e3, 1e3};
  return ProjectWith<double>(cam.k, in_cam) - o.pixel;
}

double Bundle::Cost(std::vector<double>* norms) const {
  double cost = 0.0;
  const double h = options_.huber_px;
  if (norms) norms->resize(obs_.size());
  for (size_t i = 0; i < obs_.size(); ++i) {
    const double n = Residual(obs_[i]).norm();
    if (norms) (*norms)[i] = n;
    if (!obs_[i].inlier) continue;
    cost += n <= h ? 0.5 * n * n : h * (n - 0.5 * h);
  }
  return cost;
}

double Bundle::Iterate(double* lambda, bool* improved) {
  const int n = parameters_;
  Eigen::VectorXd g = Eigen::VectorXd::Zero(n);
  std::vector<Eigen::Triplet<double>> triplets;
  triplets.reserve(obs_.size() * 2 * 21 * 21 / 4);
  const double huber = options_.huber_px;
  double cost = 0.0;
  for (const Observation& o : obs_) {
    if (!o.inlier) continue;
    const CameraState& cam = cameras_[o.camera];
    const BoardPoseState& pose = poses_[o.pose];
    using Vec3J = Eigen::Matrix<Jet, 3, 1>;
    using Mat3J = Eigen::Matrix<Jet, 3, 3>;
    auto seed = [](double value, int index) {
      Jet j(value);
      j.derivatives().setZero();
      j.derivatives()[index] = 1.0;
      return j;
    };
    Jet d[kObsParams];
    for (int i = 0; i < kObsParams; ++i) d[i] = seed(0.0, i);
    // R (I + [w]x) with w the increment: exact first derivatives at w = 0.
    auto rotate = [&](const Eigen::Matrix3d& r, int base) {
      Mat3J skew;
      skew << Jet(0.0), -d[base + 2], d[base + 1], d[base + 2], Jet(0.0), -d[base], -d[base + 1], d[base], Jet(0.0);
      Mat3J out = r.cast<Jet>() + r.cast<Jet>() * skew;
      return out;
    };
    const Mat3J r_pose = rotate(pose.ref_from_board.r, kBoardPose);
    const Vec3J t_pose(Jet(pose.ref_from_board.t.x()) + d[kBoardPose + 3], Jet(pose.ref_from_board.t.y()) + d[kBoardPose + 4],
                       Jet(pose.ref_from_board.t.z()) + d[kBoardPose + 5]);
    const Mat3J r_cam = rotate(cam.cam_from_ref.r, kCamPose);
    const Vec3J t_cam(Jet(cam.cam_from_ref.t.x()) + d[kCamPose + 3], Jet(cam.cam_from_ref.t.y()) + d[kCamPose + 4],
                      Jet(cam.cam_from_ref.t.z()) + d[kCamPose + 5]);
    Eigen::Matrix<Jet, 9, 1> k;
    for (int i = 0; i < 9; ++i) k[i] = Jet(cam.k[i]) + d[kIntr + i];
    const Vec3J in_ref = r_pose * o.in_board.cast<Jet>() + t_pose;
    const Vec3J in_cam = r_cam * in_ref + t_cam;
    if (in_cam.z().value() <= 1e-6) {
      // Behind the camera: the same fixed penalty as Cost(), not linearised.
      const double norm = std::sqrt(2.0) * 1e3;
      cost += norm <= huber ? 0.5 * norm * norm : huber * (norm - 0.5 * huber);
      continue;
    }
    const Eigen::Matrix<Jet, 2, 1> px = ProjectWith<Jet>(k, in_cam);
    const Eigen::Vector2d r(px.x().value() - o.pixel.x(), px.y().value() - o.pixel.y());
    Eigen::Matrix<double, 2, kObsParams> jac;
    jac.row(0) = px.x().derivatives().transpose();
    jac.row(1) = px.y().derivatives().transpose();
    const double norm = r.norm();
    const double w = norm <= huber ? 1.0 : huber / norm;
    cost += norm <= huber ? 0.5 * norm * norm : huber * (norm - 0.5 * huber);

    int index[kObsParams];
    for (int i = 0; i < 15; ++i) index[i] = cam_index_[o.camera][i];
    for (int i = 0; i < 6; ++i) index[kBoardPose + i] = pose_index_[o.pose][i];
    for (int a = 0; a < kObsParams; ++a) {
      if (index[a] < 0) continue;
      g[index[a]] += w * jac.col(a).dot(r);
      for (int b = 0; b < kObsParams; ++b) {
        if (index[b] < 0 || index[b] > index[a]) continue;
        triplets.emplace_back(index[a], index[b], w * jac.col(a).dot(jac.col(b)));
      }
    }
  }
  Eigen::SparseMatrix<double> h(n, n);
  h.setFromTriplets(triplets.begin(), triplets.end());  // sums duplicates; lower triangle
  Eigen::VectorXd diag = h.diagonal();

  // Try steps with growing damping until the cost falls.
  const std::vector<CameraState> cams_before = cameras_;
  const std::vector<BoardPoseState> poses_before = poses_;
  *improved = false;
  for (int attempt = 0; attempt < 10; ++attempt) {
    Eigen::SparseMatrix<double> damped = h;
    for (int i = 0; i < n; ++i) damped.coeffRef(i, i) += *lambda * std::max(diag[i], 1e-9);
    Eigen::SimplicialLDLT<Eigen::SparseMatrix<double>, Eigen::Lower> solver(damped);
    if (solver.info() != Eigen::Success) {
      *lambda *= 10;
      continue;
    }
    const Eigen::VectorXd step = solver.solve(-g);
    for (size_t c = 0; c < cameras_.size(); ++c) {
      double dp[6] = {0, 0, 0, 0, 0, 0};
      for (int i = 0; i < 6; ++i) dp[i] = cam_index_[c][i] >= 0 ? step[cam_index_[c][i]] : 0.0;
      cameras_[c].cam_from_ref.Update(dp);
      for (int i = 0; i < 9; ++i) {
        if (cam_index_[c][6 + i] >= 0) cameras_[c].k[i] += step[cam_index_[c][6 + i]];
      }
    }
    for (size_t p = 0; p < poses_.size(); ++p) {
      double dp[6] = {0, 0, 0, 0, 0, 0};
      for (int i = 0; i < 6; ++i) dp[i] = pose_index_[p][i] >= 0 ? step[pose_index_[p][i]] : 0.0;
      poses_[p].ref_from_board.Update(dp);
    }
    const double new_cost = Cost(nullptr);
    if (new_cost < cost) {
      *lambda = std::max(*lambda / 3, 1e-12);
      *improved = true;
      return cost - new_cost;
    }
    cameras_ = cams_before;
    poses_ = poses_before;
    *lambda *= 10;
  }
  return 0.0;
}

Result<BundleResult> Bundle::Solve() {
  TTV_RETURN_IF_ERROR(Initialise());
  // Two rounds: solve, drop outliers (beyond outlier_px), solve again.
  for (int round = 0; round < 2; ++round) {
    Index();
    double lambda = 1e-4;
    for (int it = 0; it < options_.max_iterations; ++it) {
      bool improved = false;
      const double before = Cost(nullptr);
      const double gain = Iterate(&lambda, &improved);
      ++iterations_;
      if (!improved || gain < 1e-10 * std::max(before, 1e-12)) break;
    }
    if (round == 1) break;
    std::vector<double> norms;
    Cost(&norms);
    int dropped = 0;
    for (size_t i = 0; i < obs_.size(); ++i) {
      if (norms[i] > options_.outlier_px) {
        obs_[i].inlier = false;
        ++dropped;
      }
    }
    if (dropped == 0) break;
  }
  return Report();
}

BundleResult Bundle::Report() const {
  BundleResult out;
  out.rig = rig_;
  out.iterations = iterations_;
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

  std::vector<double> norms;
  Cost(&norms);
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
