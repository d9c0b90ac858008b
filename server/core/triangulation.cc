#include "core/triangulation.h"

#include <Eigen/Dense>
#include <cmath>

namespace ttv {

Status TriangulationOptions::Check() const {
  TTV_OPTION_GE(max_iterations, 0);
  TTV_OPTION_GT(pixel_sigma, 0.0);
  TTV_OPTION_GE(min_ray_angle_rad, 0.0);
  return Status::Ok();
}

namespace {

// Sum of squared pixel residuals; false if the point is behind a camera.
bool ReprojectionCost(std::span<const ViewObservation> views,
                      const Eigen::Vector3d& point,
                      double* cost) {
  double sum = 0.0;
  for (const ViewObservation& view : views) {
    const std::optional<Eigen::Vector2d> projected = view.camera->Project(point);
    if (!projected) return false;
    sum += (*projected - view.pixel).squaredNorm();
  }
  *cost = sum;
  return true;
}

}  // namespace

Result<Triangulation> Triangulate(const TriangulationOptions& options,
                                  std::span<const ViewObservation> views) {
  if (views.size() < 2) {
    return Status::Invalid(StrCat("triangulation needs >= 2 views, got ", views.size()));
  }

  // Linear DLT in normalised coordinates: each view gives two rows of A X = 0.
  Eigen::Matrix4d ata = Eigen::Matrix4d::Zero();
  Eigen::Vector3d first_ray = Eigen::Vector3d::Zero();
  double max_ray_angle = 0.0;
  for (size_t i = 0; i < views.size(); ++i) {
    const CameraModel& camera = *views[i].camera;
    const std::optional<Eigen::Vector2d> ideal = camera.Undistort(views[i].pixel);
    if (!ideal) {
      return Status::Invalid(StrCat("pixel of view ", i, " (", camera.name,
                                    ") cannot be undistorted"));
    }
    Eigen::Matrix<double, 3, 4> pose;
    pose << camera.rotation_cam_from_table, camera.translation_cam_from_table;
    for (int row = 0; row < 2; ++row) {
      Eigen::Matrix<double, 1, 4> a = (*ideal)[row] * pose.row(2) - pose.row(row);
      a.normalize();
      ata.noalias() += a.transpose() * a;
    }
    const Eigen::Vector3d ray =
        (camera.rotation_cam_from_table.transpose() * ideal->homogeneous()).normalized();
    if (i == 0) {
      first_ray = ray;
    } else {
      max_ray_angle = std::max(max_ray_angle, std::acos(std::clamp(ray.dot(first_ray), -1.0, 1.0)));
    }
  }
  if (max_ray_angle < options.min_ray_angle_rad) {
    return Status::Invalid(StrCat("rays are nearly parallel (", max_ray_angle,
                                  " rad): no depth"));
  }
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix4d> solver(ata);
  const Eigen::Vector4d homogeneous = solver.eigenvectors().col(0);
  if (std::abs(homogeneous.w()) < 1e-15) {
    return Status::Invalid("DLT solution at infinity");
  }

  Triangulation result;
  Eigen::Vector3d point = homogeneous.head<3>() / homogeneous.w();
  double cost = 0.0;
  if (!ReprojectionCost(views, point, &cost)) {
    return Status::Invalid("DLT solution is behind a camera");
  }

  // Gauss-Newton with step halving on the pixel reprojection error.
  Eigen::Matrix3d jtj;
  for (int iteration = 0; iteration < options.max_iterations; ++iteration) {
    jtj.setZero();
    Eigen::Vector3d jtr = Eigen::Vector3d::Zero();
    for (const ViewObservation& view : views) {
      Eigen::Matrix<double, 2, 3> jacobian;
      const Eigen::Vector2d residual = *view.camera->Project(point, &jacobian) - view.pixel;
      jtj.noalias() += jacobian.transpose() * jacobian;
      jtr.noalias() += jacobian.transpose() * residual;
    }
    const Eigen::Vector3d step = jtj.ldlt().solve(-jtr);
    if (!step.allFinite()) break;
    double step_scale = 1.0;
    bool improved = false;
    for (int halving = 0; halving < 8; ++halving) {
      const Eigen::Vector3d candidate = point + step_scale * step;
      double candidate_cost = 0.0;
      if (ReprojectionCost(views, candidate, &candidate_cost) && candidate_cost <= cost) {
        point = candidate;
        cost = candidate_cost;
        improved = true;
        break;
      }
      step_scale *= 0.5;
    }
    result.iterations = iteration + 1;
    if (!improved || step_scale * step.norm() < 1e-14 * (1.0 + point.norm())) break;
  }

  // Final residuals and the covariance at the solution.
  jtj.setZero();
  result.residuals_px.reserve(views.size());
  double sum_squared = 0.0;
  for (const ViewObservation& view : views) {
    Eigen::Matrix<double, 2, 3> jacobian;
    const Eigen::Vector2d residual = *view.camera->Project(point, &jacobian) - view.pixel;
    jtj.noalias() += jacobian.transpose() * jacobian;
    result.residuals_px.push_back(residual.norm());
    sum_squared += residual.squaredNorm();
  }
  result.point_in_table = point;
  result.rms_px = std::sqrt(sum_squared / static_cast<double>(views.size()));
  result.covariance = options.pixel_sigma * options.pixel_sigma * jtj.inverse();
  return result;
}

}  // namespace ttv
