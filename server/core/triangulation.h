// Multi-view triangulation: linear DLT on undistorted normalised coordinates, then Gauss-Newton
// on the reprojection error in pixels (distortion included) over all views.
#pragma once

#include <Eigen/Core>
#include <span>
#include <vector>

#include "core/camera.h"
#include "core/status.h"

namespace ttv {

struct TriangulationOptions {
  int max_iterations = 10;          // Gauss-Newton iterations after the DLT
  double pixel_sigma = 0.5;         // detection noise, pixels; scales `covariance`
  double min_ray_angle_rad = 1e-4;  // below this the views carry no depth

  Status Check() const;
};

// One camera's sighting of the point. `camera` must outlive the call.
struct ViewObservation {
  const CameraModel* camera = nullptr;
  Eigen::Vector2d pixel = Eigen::Vector2d::Zero();  // distorted (raw image) pixel
};

struct Triangulation {
  Eigen::Vector3d point_in_table = Eigen::Vector3d::Zero();  // metres
  std::vector<double> residuals_px;  // per view, |projection - observation|, same order
  double rms_px = 0.0;               // RMS of the residual vectors over views
  // First-order covariance of point_in_table for isotropic pixel noise of
  // options.pixel_sigma, m^2: sigma^2 (J^T J)^-1.
  Eigen::Matrix3d covariance = Eigen::Matrix3d::Zero();
  int iterations = 0;
};

// Needs >= 2 views. Fails (kInvalidArgument) with fewer views, rays that are nearly parallel,
// or a solution behind any of the cameras.
Result<Triangulation> Triangulate(const TriangulationOptions& options,
                                  std::span<const ViewObservation> views);

}  // namespace ttv
