#include "core/plane_fit.h"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <random>
#include <vector>

namespace ttv {
namespace {

std::vector<Eigen::Vector3d> PointsOnPlane(std::mt19937_64& rng,
                                           const Eigen::Vector3d& centre,
                                           const Eigen::Vector3d& normal,
                                           int n,
                                           double sigma = 0.0) {
  const Eigen::Vector3d u = normal.unitOrthogonal();
  const Eigen::Vector3d v = normal.cross(u);
  std::uniform_real_distribution<double> angle(0.0, 2.0 * M_PI);
  std::normal_distribution<double> noise(0.0, sigma > 0.0 ? sigma : 1.0);
  std::vector<Eigen::Vector3d> points;
  for (int i = 0; i < n; ++i) {
    const double a = angle(rng);
    // Around a racket-sized ellipse (0.075 m x 0.090 m), as the racket pipeline will give.
    Eigen::Vector3d p = centre + 0.075 * std::cos(a) * u + 0.090 * std::sin(a) * v;
    if (sigma > 0.0) p += noise(rng) * normal;
    points.push_back(p);
  }
  return points;
}

TEST(FitPlane, ExactOnExactPointsIncludingAnUprightBlade) {
  std::mt19937_64 rng(21);
  std::uniform_real_distribution<double> unit(-1.0, 1.0);
  std::vector<Eigen::Vector3d> normals = {Eigen::Vector3d::UnitX(), Eigen::Vector3d::UnitY(),
                                          Eigen::Vector3d::UnitZ()};
  for (int i = 0; i < 200; ++i) normals.push_back(Eigen::Vector3d(unit(rng), unit(rng), unit(rng)));
  for (const Eigen::Vector3d& raw : normals) {
    const Eigen::Vector3d normal = raw.normalized();
    const Eigen::Vector3d centre(unit(rng), unit(rng), 0.5 + unit(rng));
    const std::vector<Eigen::Vector3d> points = PointsOnPlane(rng, centre, normal, 50);
    const std::optional<PlaneFit> fit = FitPlane(points);
    ASSERT_TRUE(fit.has_value());
    EXPECT_NEAR(std::abs(fit->normal.dot(normal)), 1.0, 1e-12);
    EXPECT_NEAR(fit->normal.norm(), 1.0, 1e-12);
    EXPECT_LT(fit->rms_residual, 1e-12);
    Eigen::Vector3d mean = Eigen::Vector3d::Zero();
    for (const auto& p : points) mean += p;
    EXPECT_LT((fit->centroid - mean / 50.0).norm(), 1e-12);
  }
}

TEST(FitPlane, RmsResidualMeasuresTheNoise) {
  std::mt19937_64 rng(22);
  const std::vector<Eigen::Vector3d> points =
      PointsOnPlane(rng, {0.1, 0.2, 0.3}, Eigen::Vector3d(1, 1, 0).normalized(), 4000, 0.002);
  const std::optional<PlaneFit> fit = FitPlane(points);
  ASSERT_TRUE(fit.has_value());
  EXPECT_NEAR(fit->rms_residual, 0.002, 0.0002);
  EXPECT_NEAR(std::abs(fit->normal.dot(Eigen::Vector3d(1, 1, 0).normalized())), 1.0, 1e-4);
}

TEST(FitPlane, RefusesTooFewOrCollinearPoints) {
  EXPECT_FALSE(FitPlane(std::vector<Eigen::Vector3d>{{0, 0, 0}, {1, 0, 0}}).has_value());
  EXPECT_FALSE(
      FitPlane(std::vector<Eigen::Vector3d>{{0, 0, 0}, {1, 1, 1}, {2, 2, 2}, {3, 3, 3}})
          .has_value());
  EXPECT_FALSE(
      FitPlane(std::vector<Eigen::Vector3d>{{1, 2, 3}, {1, 2, 3}, {1, 2, 3}}).has_value());
}

}  // namespace
}  // namespace ttv
