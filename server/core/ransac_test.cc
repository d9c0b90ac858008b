#include "core/ransac.h"

#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <random>
#include <vector>

namespace ttv {
namespace {

// 2D line a x + b y + c = 0 with (a, b) a unit normal.
struct LineEstimator {
  using Model = Eigen::Vector3d;
  static constexpr int kSampleSize = 2;
  const std::vector<Eigen::Vector2d>* points;

  std::optional<Model> Fit(std::span<const size_t> indices) const {
    Eigen::Vector2d mean = Eigen::Vector2d::Zero();
    for (size_t i : indices) mean += (*points)[i];
    mean /= static_cast<double>(indices.size());
    Eigen::Matrix2d scatter = Eigen::Matrix2d::Zero();
    for (size_t i : indices) {
      const Eigen::Vector2d d = (*points)[i] - mean;
      scatter += d * d.transpose();
    }
    if (scatter.trace() < 1e-18) return std::nullopt;
    const Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d> solver(scatter);
    const Eigen::Vector2d normal = solver.eigenvectors().col(0);
    return Model(normal.x(), normal.y(), -normal.dot(mean));
  }
  double Residual(const Model& line, size_t i) const {
    return std::abs(line.head<2>().dot((*points)[i]) + line.z());
  }
};

std::vector<Eigen::Vector2d> NoisyLineWithOutliers(uint64_t seed, int inliers, int outliers) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> along(-5.0, 5.0);
  std::normal_distribution<double> noise(0.0, 0.01);
  std::vector<Eigen::Vector2d> points;
  for (int i = 0; i < inliers; ++i) {
    const double t = along(rng);
    points.emplace_back(t, 0.5 * t + 1.0 + noise(rng));  // y = 0.5 x + 1
  }
  for (int i = 0; i < outliers; ++i) points.emplace_back(along(rng), along(rng));
  return points;
}

TEST(Ransac, FindsTheLineAmongOutliers) {
  const std::vector<Eigen::Vector2d> points = NoisyLineWithOutliers(1, 70, 30);
  RansacOptions options;
  options.max_error = 0.05;
  options.seed = 7;
  const LineEstimator estimator{&points};
  const RansacResult<Eigen::Vector3d> result = Ransac(options, estimator, points.size());
  ASSERT_TRUE(result.model.has_value());
  // Every true inlier is found; a few outliers may lie near the line by chance.
  for (size_t i = 0; i < 70; ++i) EXPECT_TRUE(result.inliers[i]) << i;
  EXPECT_GE(result.num_inliers, 70u);
  EXPECT_LE(result.num_inliers, 75u);
  const Eigen::Vector3d line = *result.model / -result.model->y();  // y = a x + c form
  EXPECT_NEAR(line.x(), 0.5, 0.01);
  EXPECT_NEAR(-line.z(), -1.0, 0.02);
  EXPECT_LT(result.iterations, options.max_iterations);
}

TEST(Ransac, SameSeedSameAnswer) {
  const std::vector<Eigen::Vector2d> points = NoisyLineWithOutliers(2, 40, 60);
  RansacOptions options;
  options.max_error = 0.05;
  options.seed = 99;
  const LineEstimator estimator{&points};
  const auto first = Ransac(options, estimator, points.size());
  const auto second = Ransac(options, estimator, points.size());
  ASSERT_TRUE(first.model && second.model);
  EXPECT_EQ(*first.model, *second.model);
  EXPECT_EQ(first.inliers, second.inliers);
  EXPECT_EQ(first.iterations, second.iterations);
}

TEST(Ransac, TooFewDataGiveNoModel) {
  const std::vector<Eigen::Vector2d> points = {{0.0, 0.0}};
  const LineEstimator estimator{&points};
  EXPECT_FALSE(Ransac(RansacOptions{}, estimator, points.size()).model.has_value());
}

TEST(Ransac, RequiredIterationsFollowTheFormula) {
  // w = 0.5, s = 2, p = 0.99: log(0.01) / log(0.75) = 16.0078 -> 17.
  EXPECT_EQ(RansacRequiredIterations(0.5, 2, 0.99, 1000), 17);
  EXPECT_EQ(RansacRequiredIterations(1.0, 4, 0.99, 1000), 1);
  EXPECT_EQ(RansacRequiredIterations(0.0, 4, 0.99, 1000), 1000);
  EXPECT_EQ(RansacRequiredIterations(0.05, 4, 0.999, 1000), 1000);
}

TEST(RansacOptions, CheckNamesTheField) {
  RansacOptions options;
  options.confidence = 1.0;
  EXPECT_EQ(options.Check().field(), "confidence");
}

}  // namespace
}  // namespace ttv
