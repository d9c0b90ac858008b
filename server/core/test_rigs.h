// Random rigs for tests and benchmarks: cameras 2.5-3.5 m from the table centre, looking at
// it, 1280x1024, f 1000-1400 px, mild distortion, as in the README's `corners4` preset.
#pragma once

#include <Eigen/Geometry>
#include <cmath>
#include <random>
#include <string>

#include "core/camera.h"

namespace ttv::testing {

// cam_from_table rotation of a camera at `center` looking at `target` with table +z up.
inline Eigen::Matrix3d LookAtRotation(const Eigen::Vector3d& center,
                                      const Eigen::Vector3d& target,
                                      double roll_rad = 0.0) {
  const Eigen::Vector3d z = (target - center).normalized();
  const Eigen::Vector3d x = z.cross(Eigen::Vector3d::UnitZ()).normalized();
  const Eigen::Vector3d y = z.cross(x);
  Eigen::Matrix3d r;
  r.row(0) = x.transpose();
  r.row(1) = y.transpose();
  r.row(2) = z.transpose();
  return Eigen::AngleAxisd(roll_rad, Eigen::Vector3d::UnitZ()).toRotationMatrix() * r;
}

inline CameraModel RandomCamera(std::mt19937_64& rng, const std::string& name,
                                bool distortion = true) {
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  CameraModel camera;
  camera.name = name;
  camera.image_width = 1280;
  camera.image_height = 1024;
  camera.fx = 1000.0 + 400.0 * unit(rng);
  camera.fy = camera.fx * (0.995 + 0.01 * unit(rng));
  camera.cx = 640.0 + 20.0 * (unit(rng) - 0.5);
  camera.cy = 512.0 + 20.0 * (unit(rng) - 0.5);
  if (distortion) {
    camera.distortion = {-0.2 + 0.3 * unit(rng), 0.1 * (unit(rng) - 0.5),
                         1e-3 * (unit(rng) - 0.5), 1e-3 * (unit(rng) - 0.5),
                         0.02 * (unit(rng) - 0.5)};
  }
  const double azimuth = 2.0 * M_PI * unit(rng);
  const double distance = 2.5 + unit(rng);
  const double height = 1.0 + unit(rng);
  const double horizontal = std::sqrt(distance * distance - height * height);
  const Eigen::Vector3d center(horizontal * std::cos(azimuth), horizontal * std::sin(azimuth),
                               height);
  const Eigen::Vector3d target(0.3 * (unit(rng) - 0.5), 0.3 * (unit(rng) - 0.5),
                               0.2 * unit(rng));
  camera.rotation_cam_from_table = LookAtRotation(center, target, 0.2 * (unit(rng) - 0.5));
  camera.translation_cam_from_table = -camera.rotation_cam_from_table * center;
  return camera;
}

// A point in the volume above the table that rallies use, metres.
inline Eigen::Vector3d RandomPointAboveTable(std::mt19937_64& rng) {
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  return {1.2 * (2.0 * unit(rng) - 1.0), 0.7 * (2.0 * unit(rng) - 1.0), 0.5 * unit(rng)};
}

}  // namespace ttv::testing
