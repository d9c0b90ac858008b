#include "core/plane_fit.h"

#include <Eigen/SVD>
#include <cmath>

namespace ttv {

std::optional<PlaneFit> FitPlane(std::span<const Eigen::Vector3d> points) {
  const Eigen::Index n = static_cast<Eigen::Index>(points.size());
  if (n < 3) return std::nullopt;
  PlaneFit fit;
  for (const Eigen::Vector3d& p : points) fit.centroid += p;
  fit.centroid /= static_cast<double>(n);

  Eigen::Matrix<double, Eigen::Dynamic, 3> centred(n, 3);
  for (Eigen::Index i = 0; i < n; ++i) {
    centred.row(i) = (points[static_cast<size_t>(i)] - fit.centroid).transpose();
  }
  const Eigen::JacobiSVD<Eigen::Matrix<double, Eigen::Dynamic, 3>> svd(centred,
                                                                      Eigen::ComputeFullV);
  const Eigen::Vector3d singular = svd.singularValues();
  // Collinear (or coincident) points leave the plane undetermined.
  if (!(singular[1] > 1e-9 * singular[0])) return std::nullopt;
  fit.normal = svd.matrixV().col(2).normalized();
  fit.rms_residual = singular[2] / std::sqrt(static_cast<double>(n));
  return fit;
}

}  // namespace ttv
