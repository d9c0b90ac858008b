#include "calib/table_corners.h"

#include <Eigen/Dense>
#include <cmath>
#include <opencv2/calib3d.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/core/eigen.hpp>
#include <vector>

#include "core/ball_physics.h"

namespace ttv::calib {

std::array<Eigen::Vector3d, 4> TableCornersInTable() {
  const double x = 0.5 * kTableLength, y = 0.5 * kTableWidth;
  return {Eigen::Vector3d(-x, -y, 0.0), Eigen::Vector3d(x, -y, 0.0), Eigen::Vector3d(x, y, 0.0),
          Eigen::Vector3d(-x, y, 0.0)};
}

Result<CameraModel> RegisterTableFromCorners(const CameraModel& camera, const TableCornerPixels& corners,
                                             bool estimate_focal, double* rms_px) {
  if (camera.image_width <= 0 || camera.image_height <= 0) return Status::Invalid("the camera has no image size");
  for (size_t i = 0; i < 4; ++i) {
    if (!camera.InImage(corners[i])) {
      return Status::BadField("table_corners", StrCat("corner ", i + 1, " (", corners[i].x(), ", ", corners[i].y(),
                                                      ") is outside the ", camera.image_width, "x",
                                                      camera.image_height, " image"));
    }
  }
  // The quadrilateral must be simple and convex (a table seen from anywhere above it is).
  double sign = 0.0;
  for (size_t i = 0; i < 4; ++i) {
    const Eigen::Vector2d a = corners[(i + 1) % 4] - corners[i], b = corners[(i + 2) % 4] - corners[(i + 1) % 4];
    const double cross = a.x() * b.y() - a.y() * b.x();
    if (std::abs(cross) < 1e-6 || (sign != 0.0 && cross * sign < 0.0)) {
      return Status::BadField("table_corners", "the corners do not go round a convex table (order: one long side "
                                               "left to right, then the other right to left)");
    }
    sign = cross;
  }
  const std::array<Eigen::Vector3d, 4> table = TableCornersInTable();
  CameraModel out = camera;
  if (estimate_focal) {
    out.cx = 0.5 * (camera.image_width - 1);
    out.cy = 0.5 * (camera.image_height - 1);
    out.distortion = {};
    std::vector<cv::Point2f> src, dst;
    for (size_t i = 0; i < 4; ++i) {
      src.emplace_back(static_cast<float>(table[i].x()), static_cast<float>(table[i].y()));
      dst.emplace_back(static_cast<float>(corners[i].x() - out.cx), static_cast<float>(corners[i].y() - out.cy));
    }
    const cv::Mat Hcv = cv::getPerspectiveTransform(src, dst);
    Eigen::Matrix3d H;
    cv::cv2eigen(Hcv, H);
    // K = diag(f, f, 1): columns h1, h2 of K^-1 H orthogonal and of equal length, in w = 1/f^2:
    // a1 w + b1 = 0 and a2 w + b2 = 0, solved together.
    const double a1 = H(0, 0) * H(0, 1) + H(1, 0) * H(1, 1), b1 = H(2, 0) * H(2, 1);
    const double a2 = H(0, 0) * H(0, 0) + H(1, 0) * H(1, 0) - H(0, 1) * H(0, 1) - H(1, 1) * H(1, 1);
    const double b2 = H(2, 0) * H(2, 0) - H(2, 1) * H(2, 1);
    const double w = -(a1 * b1 + a2 * b2) / (a1 * a1 + a2 * a2);
    if (!(w > 0.0) || !std::isfinite(w)) {
      return Status::BadField("table_corners", "the corners give no focal length (a table seen straight on has "
                                               "no perspective): give the camera's focal length");
    }
    out.fx = out.fy = 1.0 / std::sqrt(w);
    if (out.fx < 0.2 * camera.image_width || out.fx > 20.0 * camera.image_width) {
      return Status::BadField("table_corners", StrCat("the corners give a focal length of ", out.fx,
                                                      " px, implausible for a ", camera.image_width,
                                                      " px wide image: check their order"));
    }
  }
  std::vector<cv::Point3d> object;
  std::vector<cv::Point2d> image;
  for (size_t i = 0; i < 4; ++i) {
    object.emplace_back(table[i].x(), table[i].y(), 0.0);
    image.emplace_back(corners[i].x(), corners[i].y());
  }
  cv::Mat K;
  cv::eigen2cv(out.CameraMatrix(), K);
  const cv::Mat dist(1, 5, CV_64F, const_cast<double*>(out.distortion.data()));
  cv::Mat rvec, tvec;
  if (!cv::solvePnP(object, image, K, dist, rvec, tvec, false, cv::SOLVEPNP_IPPE)) {
    return Status::BadField("table_corners", "no camera pose fits the corners");
  }
  cv::Mat Rcv;
  cv::Rodrigues(rvec, Rcv);
  Eigen::Matrix3d R;
  Eigen::Vector3d t;
  cv::cv2eigen(Rcv, R);
  cv::cv2eigen(tvec, t);
  out.rotation_cam_from_table = R;
  out.translation_cam_from_table = t;
  if (out.CenterInTable().z() <= 0.0) {
    return Status::BadField("table_corners", "the corners put the camera below the table: check their order "
                                             "(one long side left to right, then the other right to left)");
  }
  double sum = 0.0;
  for (size_t i = 0; i < 4; ++i) {
    const std::optional<Eigen::Vector2d> p = out.Project(table[i]);
    sum += p ? (*p - corners[i]).squaredNorm() : 1e6;
  }
  if (rms_px != nullptr) *rms_px = std::sqrt(sum / 4.0);
  return out;
}

}  // namespace ttv::calib
