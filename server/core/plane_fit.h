// Plane fit by total least squares: the SVD of the centred points. The racket seed paper's
// z = ax + by + c form (eqs. 13-14) cannot represent an upright blade; this one can.
#pragma once

#include <Eigen/Core>
#include <optional>
#include <span>

namespace ttv {

struct PlaneFit {
  Eigen::Vector3d centroid = Eigen::Vector3d::Zero();  // same frame and unit as the points
  Eigen::Vector3d normal = Eigen::Vector3d::UnitZ();   // unit; its sign is arbitrary
  double rms_residual = 0.0;                           // RMS point-to-plane distance
};

// Empty with fewer than 3 points or when the points are (nearly) collinear.
std::optional<PlaneFit> FitPlane(std::span<const Eigen::Vector3d> points);

}  // namespace ttv
