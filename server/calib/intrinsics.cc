// Per-camera intrinsics (cv::calibrateCamera, Zhang's method, five distortion coefficients) with
// view rejection, and the table placements of a board laid flat.
#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>
#include <opencv2/calib3d.hpp>
#include <opencv2/core.hpp>

#include "calib/calibration.h"

namespace ttv::calib {
namespace {

constexpr double kPi = std::numbers::pi;
// A view needs this many corners, not all on one line of the board (a homography needs four).
constexpr int kMinCornersPerView = 6;
// The board's normals must spread by more than this over the views used (Zhang's method needs
// planes that are not parallel), degrees.
constexpr double kMinNormalSpreadDeg = 5.0;

// Why a view cannot be used at all, or empty.
std::string CheckView(const BoardSpec& board, const View& view) {
  const BoardDetection& d = view.detection;
  if (!d.found()) {
    return d.message.empty() ? "board not found" : "board not found: " + d.message;
  }
  if (d.ids.size() != d.pixels.size()) {
    return StrCat(d.ids.size(), " ids for ", d.pixels.size(), " corners");
  }
  if (static_cast<int>(d.ids.size()) < kMinCornersPerView) {
    return StrCat("only ", d.ids.size(), " corners (need ", kMinCornersPerView, ")");
  }
  int min_c = board.corners_x(), max_c = -1, min_r = board.corners_y(), max_r = -1;
  for (size_t i = 0; i < d.ids.size(); ++i) {
    const int id = d.ids[i];
    if (id < 0 || id >= board.CornerCount()) {
      return StrCat("corner id ", id, " outside the board's 0..", board.CornerCount() - 1);
    }
    if (i > 0 && id <= d.ids[i - 1]) return "corner ids not ascending";
    if (!std::isfinite(d.pixels[i].x()) || !std::isfinite(d.pixels[i].y())) {
      return "corner pixel not finite";
    }
    const int c = id % board.corners_x(), r = id / board.corners_x();
    min_c = std::min(min_c, c);
    max_c = std::max(max_c, c);
    min_r = std::min(min_r, r);
    max_r = std::max(max_r, r);
  }
  if (min_c == max_c || min_r == max_r) return "corners all on one line of the board";
  return {};
}

// The board's normal in the camera, from the view's homography and an approximate camera
// matrix (distortion ignored): good enough to tell parallel board poses.
Eigen::Vector3d ApproximateNormal(const BoardSpec& board, const View& view, const cv::Matx33d& k) {
  std::vector<cv::Point2d> object, image;
  for (size_t i = 0; i < view.detection.ids.size(); ++i) {
    const Eigen::Vector3d p = board.CornerInBoard(view.detection.ids[i]);
    object.emplace_back(p.x(), p.y());
    image.emplace_back(view.detection.pixels[i].x(), view.detection.pixels[i].y());
  }
  const cv::Mat h = cv::findHomography(object, image, 0);
  if (h.empty()) return Eigen::Vector3d::Zero();
  const cv::Matx33d m = k.inv() * cv::Matx33d(h);
  const Eigen::Vector3d r1(m(0, 0), m(1, 0), m(2, 0)), r2(m(0, 1), m(1, 1), m(2, 1));
  return r1.cross(r2).normalized();
}

double AngleDeg(const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
  return std::acos(std::clamp(std::abs(a.dot(b)), 0.0, 1.0)) * 180.0 / kPi;
}

// The largest angle between any two normals (sign ignored), degrees.
double NormalSpreadDeg(const std::vector<Eigen::Vector3d>& normals) {
  double spread = 0.0;
  for (size_t i = 0; i < normals.size(); ++i) {
    for (size_t j = i + 1; j < normals.size(); ++j) {
      spread = std::max(spread, AngleDeg(normals[i], normals[j]));
    }
  }
  return spread;
}

Eigen::Isometry3d ToIsometry(const cv::Mat& rvec, const cv::Mat& tvec) {
  cv::Mat r;
  cv::Rodrigues(rvec, r);
  Eigen::Matrix3d rotation;
  for (int i = 0; i < 3; ++i) {
    for (int j = 0; j < 3; ++j) rotation(i, j) = r.at<double>(i, j);
  }
  Eigen::Isometry3d out = Eigen::Isometry3d::Identity();
  out.linear() = rotation;
  out.translation() = Eigen::Vector3d(tvec.at<double>(0), tvec.at<double>(1), tvec.at<double>(2));
  return out;
}

struct Solve {
  cv::Matx33d k;
  cv::Mat distortion;
  std::vector<cv::Mat> rvecs, tvecs;
  cv::Mat std_intrinsics;
  std::vector<double> view_rms;
  double rms = 0.0;
};

}  // namespace

Eigen::Isometry3d TablePlacement::TableFromBoard(const BoardSpec& board) const {
  const double yaw = yaw_deg * kPi / 180.0;
  const Eigen::Vector3d x(std::cos(yaw), std::sin(yaw), 0.0);
  const Eigen::Vector3d z(0.0, 0.0, -1.0);  // printed side up: board z into the table
  Eigen::Isometry3d table_from_board = Eigen::Isometry3d::Identity();
  table_from_board.linear().col(0) = x;
  table_from_board.linear().col(1) = z.cross(x);
  table_from_board.linear().col(2) = z;
  const Eigen::Vector3d centre_in_board(board.columns * board.square_m / 2.0,
                                        board.rows * board.square_m / 2.0, 0.0);
  table_from_board.translation() =
      Eigen::Vector3d(x_m, y_m, thickness_m) - table_from_board.linear() * centre_in_board;
  return table_from_board;
}

std::vector<TablePlacement> DefaultTablePlacements() {
  // The centre of the player's half (the table is 2.74 m long): in view of the corners4 rig's
  // ball cameras at about 57 degrees. A rig that sees other places better lists its own
  // (calibration.placements); more placements add views but one registers the table.
  TablePlacement near;
  near.x_m = -0.685;
  return {near};
}

Status IntrinsicsOptions::Check() const {
  TTV_OPTION_GE(min_views, 3);
  TTV_OPTION_GT(max_view_rms_px, 0.0);
  return Status::Ok();
}

Result<IntrinsicsResult> CalibrateIntrinsics(const BoardSpec& board,
                                             const IntrinsicsOptions& options,
                                             const CameraModel& initial,
                                             const std::vector<View>& views) {
  TTV_RETURN_IF_ERROR(board.Check().WithPrefix("board"));
  TTV_RETURN_IF_ERROR(options.Check());
  const std::string camera = initial.name.empty() ? std::string("camera") : initial.name;
  if (initial.image_width <= 0 || initial.image_height <= 0) {
    return Status::Invalid(StrCat(camera, ": image size ", initial.image_width, "x",
                                  initial.image_height, " is not positive"));
  }
  for (const View& v : views) {
    if (v.camera != views.front().camera) {
      return Status::Invalid(StrCat(camera, ": views of cameras ", views.front().camera, " and ",
                                    v.camera, " given; intrinsics take one camera's views"));
    }
  }

  IntrinsicsResult result;
  result.model = initial;
  result.views.resize(views.size());
  std::vector<size_t> usable;
  for (size_t i = 0; i < views.size(); ++i) {
    ViewError& e = result.views[i];
    e.camera = views[i].camera;
    e.pose_id = views[i].pose_id;
    e.reason = CheckView(board, views[i]);
    e.used = e.reason.empty();
    if (e.used) usable.push_back(i);
  }
  const auto too_few = [&](size_t n, const std::string& why) {
    return Status(StatusCode::kFailedPrecondition,
                  StrCat(camera, ": ", n, " usable views of the ", board.Describe(), why,
                         ", need min_views ", options.min_views));
  };
  if (static_cast<int>(usable.size()) < options.min_views) {
    return too_few(usable.size(), StrCat(" (", views.size() - usable.size(), " of ", views.size(),
                                         " views without a usable detection)"));
  }

  const cv::Size size(initial.image_width, initial.image_height);
  const bool guess = initial.fx > 0.0;
  cv::Matx33d k0 = cv::Matx33d::eye();
  if (guess) {
    k0 = cv::Matx33d(initial.fx, 0.0, initial.cx, 0.0, initial.fy > 0.0 ? initial.fy : initial.fx,
                     initial.cy, 0.0, 0.0, 1.0);
  } else {
    const double f = std::max(size.width, size.height);
    k0 =
        cv::Matx33d(f, 0.0, (size.width - 1) / 2.0, 0.0, f, (size.height - 1) / 2.0, 0.0, 0.0, 1.0);
  }
  // Parallel board poses leave the focal length undetermined (Zhang). Checked before the solve
  // on the homographies' normals through the guess (distortion ignored: it can make parallel
  // poses look tilted by several degrees), and after it on the solved poses.
  const auto degenerate = [&](double spread, size_t n) {
    return Status(StatusCode::kFailedPrecondition,
                  StrCat(camera, ": degenerate views: the board's ", n, " poses are all within ",
                         std::round(spread * 10.0) / 10.0,
                         " deg of parallel (need tilts differing by more than ",
                         kMinNormalSpreadDeg, " deg; tilt the board about both of its axes)"));
  };
  {
    std::vector<Eigen::Vector3d> normals;
    for (size_t i : usable) normals.push_back(ApproximateNormal(board, views[i], k0));
    const double spread = NormalSpreadDeg(normals);
    if (!(spread > kMinNormalSpreadDeg)) return degenerate(spread, usable.size());
  }

  int flags = 0;
  if (guess) flags |= cv::CALIB_USE_INTRINSIC_GUESS;
  if (options.fix_k3) flags |= cv::CALIB_FIX_K3;
  if (options.fix_tangential) flags |= cv::CALIB_ZERO_TANGENT_DIST;
  cv::Mat d0(1, 5, CV_64F);
  for (int j = 0; j < 5; ++j)
    d0.at<double>(j) = guess ? initial.distortion[static_cast<size_t>(j)] : 0.0;
  if (options.fix_k3) d0.at<double>(4) = 0.0;  // held at 0, not at the guess's
  if (options.fix_tangential) d0.at<double>(2) = d0.at<double>(3) = 0.0;

  const auto solve = [&](const std::vector<size_t>& used) -> Result<Solve> {
    std::vector<std::vector<cv::Point3f>> object;
    std::vector<std::vector<cv::Point2f>> image;
    for (size_t i : used) {
      const BoardDetection& d = views[i].detection;
      std::vector<cv::Point3f> o;
      std::vector<cv::Point2f> p;
      for (size_t j = 0; j < d.ids.size(); ++j) {
        const Eigen::Vector3d q = board.CornerInBoard(d.ids[j]);
        o.emplace_back(static_cast<float>(q.x()), static_cast<float>(q.y()), 0.f);
        p.emplace_back(static_cast<float>(d.pixels[j].x()), static_cast<float>(d.pixels[j].y()));
      }
      object.push_back(std::move(o));
      image.push_back(std::move(p));
    }
    Solve s;
    cv::Mat k(k0);
    s.distortion = d0.clone();
    cv::Mat std_extrinsics, view_errors;
    try {
      s.rms = cv::calibrateCamera(object, image, size, k, s.distortion, s.rvecs, s.tvecs,
                                  s.std_intrinsics, std_extrinsics, view_errors, flags,
                                  cv::TermCriteria(cv::TermCriteria::COUNT + cv::TermCriteria::EPS,
                                                   100, std::numeric_limits<double>::epsilon()));
    } catch (const cv::Exception& e) {
      return Status::Internal(StrCat(camera, ": calibrateCamera failed: ", e.what()));
    }
    s.k = cv::Matx33d(k);
    bool finite = std::isfinite(s.rms) && s.k(0, 0) > 0.0 && s.k(1, 1) > 0.0;
    for (int j = 0; j < 9; ++j) finite = finite && std::isfinite(s.k.val[j]);
    for (int j = 0; j < s.distortion.cols * s.distortion.rows; ++j) {
      finite = finite && std::isfinite(s.distortion.at<double>(j));
    }
    if (!finite) {
      return Status::Internal(StrCat(camera, ": calibrateCamera gave no finite solution"));
    }
    for (int j = 0; j < view_errors.rows * view_errors.cols; ++j) {
      s.view_rms.push_back(view_errors.at<double>(j));
    }
    return s;
  };

  // Solve, drop the worst view while any is above max_view_rms_px (one at a time: a gross error
  // inflates the others until it is gone), solve again.
  std::vector<size_t> used = usable;
  Result<Solve> solved = solve(used);
  int round = 1;
  while (solved.ok()) {
    const std::vector<double>& rms = solved->view_rms;
    const size_t worst =
        static_cast<size_t>(std::max_element(rms.begin(), rms.end()) - rms.begin());
    if (!(rms[worst] > options.max_view_rms_px)) break;
    ViewError& e = result.views[used[worst]];
    e.used = false;
    e.rms_px = rms[worst];
    e.reason = StrCat("RMS ", std::round(rms[worst] * 100.0) / 100.0, " px > max_view_rms_px ",
                      options.max_view_rms_px, " (solve ", round, ")");
    used.erase(used.begin() + static_cast<std::ptrdiff_t>(worst));
    if (static_cast<int>(used.size()) < options.min_views) {
      return too_few(used.size(), StrCat(" left after dropping ", usable.size() - used.size(),
                                         " with RMS > max_view_rms_px ", options.max_view_rms_px));
    }
    solved = solve(used);
    ++round;
  }
  if (!solved.ok()) return solved.status();
  const Solve& s = *solved;
  {
    std::vector<Eigen::Vector3d> normals;
    for (size_t u = 0; u < used.size(); ++u) {
      normals.push_back(ToIsometry(s.rvecs[u], s.tvecs[u]).linear().col(2));
    }
    const double spread = NormalSpreadDeg(normals);
    if (!(spread > kMinNormalSpreadDeg)) return degenerate(spread, used.size());
  }

  CameraModel& m = result.model;
  m.fx = s.k(0, 0);
  m.fy = s.k(1, 1);
  m.cx = s.k(0, 2);
  m.cy = s.k(1, 2);
  for (size_t j = 0; j < 5; ++j) m.distortion[j] = s.distortion.at<double>(static_cast<int>(j));
  result.rms_px = s.rms;
  for (int j = 0; j < 9 && j < s.std_intrinsics.rows; ++j) {
    result.std_dev[static_cast<size_t>(j)] = s.std_intrinsics.at<double>(j);
  }
  for (size_t u = 0; u < used.size(); ++u) {
    result.views[used[u]].rms_px = s.view_rms[u];
    result.cam_from_board.emplace_back(views[used[u]].pose_id, ToIsometry(s.rvecs[u], s.tvecs[u]));
  }
  // Views dropped for their RMS: rms_px under the final intrinsics (board pose by solvePnP);
  // the reason keeps the RMS they were dropped with.
  const cv::Mat k(s.k);
  for (size_t i = 0; i < views.size(); ++i) {
    ViewError& e = result.views[i];
    if (e.used || std::find(usable.begin(), usable.end(), i) == usable.end()) continue;
    const BoardDetection& d = views[i].detection;
    std::vector<cv::Point3f> o;
    std::vector<cv::Point2f> p, q;
    for (size_t j = 0; j < d.ids.size(); ++j) {
      const Eigen::Vector3d b = board.CornerInBoard(d.ids[j]);
      o.emplace_back(static_cast<float>(b.x()), static_cast<float>(b.y()), 0.f);
      p.emplace_back(static_cast<float>(d.pixels[j].x()), static_cast<float>(d.pixels[j].y()));
    }
    cv::Mat rvec, tvec;
    try {
      if (!cv::solvePnP(o, p, k, s.distortion, rvec, tvec)) continue;
      cv::projectPoints(o, rvec, tvec, k, s.distortion, q);
    } catch (const cv::Exception&) {
      continue;
    }
    double sum = 0.0;
    for (size_t j = 0; j < p.size(); ++j) {
      const cv::Point2f r = p[j] - q[j];
      sum += static_cast<double>(r.x) * r.x + static_cast<double>(r.y) * r.y;
    }
    e.rms_px = std::sqrt(sum / static_cast<double>(p.size()));
  }
  return result;
}

}  // namespace ttv::calib
