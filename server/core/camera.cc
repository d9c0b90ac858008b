#include "core/camera.h"

#include <Eigen/Dense>
#include <cmath>

namespace ttv {

Eigen::Matrix3d CameraModel::CameraMatrix() const {
  Eigen::Matrix3d k;
  k << fx, 0.0, cx, 0.0, fy, cy, 0.0, 0.0, 1.0;
  return k;
}

bool CameraModel::HasDistortion() const {
  for (double c : distortion) {
    if (c != 0.0) return true;
  }
  return false;
}

Eigen::Vector3d CameraModel::CenterInTable() const {
  return -rotation_cam_from_table.transpose() * translation_cam_from_table;
}

Eigen::Vector2d CameraModel::Distort(const Eigen::Vector2d& ideal,
                                     Eigen::Matrix2d* jacobian) const {
  const double k1 = distortion[0], k2 = distortion[1], p1 = distortion[2], p2 = distortion[3],
               k3 = distortion[4];
  const double x = ideal.x(), y = ideal.y();
  const double x2 = x * x, y2 = y * y, xy = x * y;
  const double r2 = x2 + y2;
  const double radial = 1.0 + r2 * (k1 + r2 * (k2 + r2 * k3));
  const Eigen::Vector2d distorted(x * radial + 2.0 * p1 * xy + p2 * (r2 + 2.0 * x2),
                                  y * radial + p1 * (r2 + 2.0 * y2) + 2.0 * p2 * xy);
  if (jacobian != nullptr) {
    // d(radial)/d(r2), then chain through r2 = x^2 + y^2.
    const double dradial_dr2 = k1 + r2 * (2.0 * k2 + 3.0 * k3 * r2);
    const double dradial_dx = 2.0 * x * dradial_dr2;
    const double dradial_dy = 2.0 * y * dradial_dr2;
    (*jacobian)(0, 0) = radial + x * dradial_dx + 2.0 * p1 * y + 6.0 * p2 * x;
    (*jacobian)(0, 1) = x * dradial_dy + 2.0 * p1 * x + 2.0 * p2 * y;
    (*jacobian)(1, 0) = y * dradial_dx + 2.0 * p1 * x + 2.0 * p2 * y;
    (*jacobian)(1, 1) = radial + y * dradial_dy + 6.0 * p1 * y + 2.0 * p2 * x;
  }
  return distorted;
}

std::optional<Eigen::Vector2d> CameraModel::Project(const Eigen::Vector3d& point_in_table,
                                                    Eigen::Matrix<double, 2, 3>* jacobian) const {
  const Eigen::Vector3d p = CamFromTable(point_in_table);
  if (!(p.z() > 1e-12)) return std::nullopt;
  const double inv_z = 1.0 / p.z();
  const Eigen::Vector2d ideal(p.x() * inv_z, p.y() * inv_z);
  Eigen::Matrix2d d_distort;
  const Eigen::Vector2d distorted = Distort(ideal, jacobian != nullptr ? &d_distort : nullptr);
  if (jacobian != nullptr) {
    Eigen::Matrix<double, 2, 3> d_ideal_d_cam;
    d_ideal_d_cam << inv_z, 0.0, -p.x() * inv_z * inv_z, 0.0, inv_z, -p.y() * inv_z * inv_z;
    Eigen::Matrix<double, 2, 2> d_pixel_d_distorted;
    d_pixel_d_distorted << fx, 0.0, 0.0, fy;
    *jacobian = d_pixel_d_distorted * d_distort * d_ideal_d_cam * rotation_cam_from_table;
  }
  return NormalizedToPixel(distorted);
}

std::optional<Eigen::Vector2d> CameraModel::Undistort(const Eigen::Vector2d& pixel) const {
  const Eigen::Vector2d distorted((pixel.x() - cx) / fx, (pixel.y() - cy) / fy);
  if (!HasDistortion()) return distorted;
  // Newton's method on Distort(ideal) = distorted, starting from the distorted point.
  Eigen::Vector2d ideal = distorted;
  for (int iteration = 0; iteration < 50; ++iteration) {
    Eigen::Matrix2d jacobian;
    const Eigen::Vector2d error = Distort(ideal, &jacobian) - distorted;
    if (error.squaredNorm() < 1e-30) return ideal;
    const double det = jacobian.determinant();
    if (!(std::abs(det) > 1e-12)) return std::nullopt;
    const Eigen::Vector2d step = jacobian.inverse() * error;
    ideal -= step;
    if (!ideal.allFinite()) return std::nullopt;
    if (step.squaredNorm() < 1e-32) break;
  }
  if ((Distort(ideal) - distorted).norm() > 1e-10) return std::nullopt;
  return ideal;
}

std::optional<Eigen::Vector2d> CameraModel::UndistortPixel(const Eigen::Vector2d& pixel) const {
  const std::optional<Eigen::Vector2d> ideal = Undistort(pixel);
  if (!ideal) return std::nullopt;
  return NormalizedToPixel(*ideal);
}

std::optional<Eigen::Vector3d> CameraModel::RayInTable(const Eigen::Vector2d& pixel) const {
  const std::optional<Eigen::Vector2d> ideal = Undistort(pixel);
  if (!ideal) return std::nullopt;
  return (rotation_cam_from_table.transpose() * ideal->homogeneous()).normalized();
}

}  // namespace ttv
