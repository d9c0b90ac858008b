// Pinhole camera with OpenCV's five-coefficient distortion (k1 k2 p1 p2 k3) and its pose in the
// table frame (CONTRACTS.md): X_cam = R * X_table + t, camera looks along +z, x right, y down.
// Pixels follow OpenCV: (0, 0) is the centre of the top-left pixel.
#pragma once

#include <Eigen/Core>
#include <array>
#include <optional>
#include <string>

namespace ttv {

struct CameraModel {
  std::string name;
  int image_width = 0;   // pixels
  int image_height = 0;  // pixels
  double fx = 0.0;       // focal length, pixels
  double fy = 0.0;
  double cx = 0.0;  // principal point, pixels
  double cy = 0.0;
  std::array<double, 5> distortion{};  // k1 k2 p1 p2 k3, OpenCV order
  Eigen::Matrix3d rotation_cam_from_table = Eigen::Matrix3d::Identity();
  Eigen::Vector3d translation_cam_from_table = Eigen::Vector3d::Zero();  // metres

  Eigen::Matrix3d CameraMatrix() const;
  bool HasDistortion() const;

  Eigen::Vector3d CamFromTable(const Eigen::Vector3d& point_in_table) const {
    return rotation_cam_from_table * point_in_table + translation_cam_from_table;
  }
  // The optical centre in the table frame, metres.
  Eigen::Vector3d CenterInTable() const;

  // Ideal normalised coordinates (x/z, y/z) -> distorted normalised coordinates, and the
  // 2x2 Jacobian of that map when `jacobian` is not null.
  Eigen::Vector2d Distort(const Eigen::Vector2d& ideal,
                          Eigen::Matrix2d* jacobian = nullptr) const;
  Eigen::Vector2d NormalizedToPixel(const Eigen::Vector2d& distorted) const {
    return {fx * distorted.x() + cx, fy * distorted.y() + cy};
  }

  // Projects a table-frame point to a pixel (distortion applied). Empty when the point is not
  // in front of the camera. `jacobian` receives d(pixel)/d(point_in_table).
  std::optional<Eigen::Vector2d> Project(const Eigen::Vector3d& point_in_table,
                                         Eigen::Matrix<double, 2, 3>* jacobian = nullptr) const;

  // Pixel -> ideal normalised coordinates (distortion removed, Newton iterations). Empty when
  // the inversion does not converge (far outside the calibrated field of view).
  std::optional<Eigen::Vector2d> Undistort(const Eigen::Vector2d& pixel) const;
  // Pixel -> pixel of the ideal (distortion-free) camera with the same intrinsics.
  std::optional<Eigen::Vector2d> UndistortPixel(const Eigen::Vector2d& pixel) const;
  // Unit direction in the table frame of the ray through a pixel.
  std::optional<Eigen::Vector3d> RayInTable(const Eigen::Vector2d& pixel) const;

  bool InImage(const Eigen::Vector2d& pixel) const {
    return pixel.x() >= -0.5 && pixel.y() >= -0.5 && pixel.x() < image_width - 0.5 &&
           pixel.y() < image_height - 0.5;
  }
};

}  // namespace ttv
