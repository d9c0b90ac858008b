// The seed paper's least-squares ellipse fit (A + C = 1), for the detector's centre method
// seed_lsq.
#include <Eigen/Dense>
#include <cmath>

#include "ball/detector.h"

namespace ttv::ball {

std::optional<Ellipse> FitEllipseSeed(const std::vector<Eigen::Vector2d>& points) {
  if (points.size() < 5) return std::nullopt;
  // Centred and scaled coordinates for conditioning; A + C = 1 is scale-invariant up to F.
  Eigen::Vector2d mean = Eigen::Vector2d::Zero();
  for (const Eigen::Vector2d& p : points) mean += p;
  mean /= static_cast<double>(points.size());
  double scale = 0.0;
  for (const Eigen::Vector2d& p : points) scale += (p - mean).norm();
  scale = scale > 0.0 ? scale / static_cast<double>(points.size()) : 1.0;
  // A x^2 + B xy + (1 - A) y^2 + D x + E y + F = 0:
  // A (x^2 - y^2) + B xy + D x + E y + F = -y^2, least squares in (A, B, D, E, F).
  Eigen::MatrixXd m(points.size(), 5);
  Eigen::VectorXd rhs(points.size());
  for (size_t i = 0; i < points.size(); ++i) {
    const Eigen::Vector2d q = (points[i] - mean) / scale;
    m.row(static_cast<Eigen::Index>(i)) << q.x() * q.x() - q.y() * q.y(), q.x() * q.y(), q.x(), q.y(), 1.0;
    rhs(static_cast<Eigen::Index>(i)) = -q.y() * q.y();
  }
  const Eigen::VectorXd p = m.colPivHouseholderQr().solve(rhs);
  const double a = p(0), b = p(1), c = 1.0 - a, d = p(2), e = p(3), f = p(4);
  const double det = 4 * a * c - b * b;
  if (!(det > 1e-12)) return std::nullopt;
  // Centre (eq. 2).
  const double x0 = (b * e - 2 * c * d) / det, y0 = (b * d - 2 * a * e) / det;
  // Semi-axes from the conic's quadratic form at the centre.
  const double f0 = a * x0 * x0 + b * x0 * y0 + c * y0 * y0 + d * x0 + e * y0 + f;
  Eigen::Matrix2d q;
  q << a, b / 2, b / 2, c;
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d> eig(q);
  const double l0 = eig.eigenvalues()(0), l1 = eig.eigenvalues()(1);
  if (!(l0 > 0) || !(-f0 / l0 > 0) || !(-f0 / l1 > 0)) return std::nullopt;
  Ellipse out;
  out.centre = mean + scale * Eigen::Vector2d(x0, y0);
  out.semi_major = scale * std::sqrt(-f0 / l0);  // the smaller eigenvalue: the longer axis
  out.semi_minor = scale * std::sqrt(-f0 / l1);
  const Eigen::Vector2d major = eig.eigenvectors().col(0);
  out.angle_rad = std::atan2(major.y(), major.x());
  return out;
}

}  // namespace ttv::ball
