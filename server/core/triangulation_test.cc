#include "core/triangulation.h"

#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <vector>

#include "core/test_rigs.h"

namespace ttv {
namespace {

// A random rig of `n` cameras that all see `point` inside their images.
std::vector<CameraModel> RigSeeing(std::mt19937_64& rng, const Eigen::Vector3d& point, int n) {
  std::vector<CameraModel> cameras;
  while (static_cast<int>(cameras.size()) < n) {
    CameraModel camera = testing::RandomCamera(rng, "cam" + std::to_string(cameras.size()));
    const std::optional<Eigen::Vector2d> pixel = camera.Project(point);
    if (pixel && camera.InImage(*pixel)) cameras.push_back(std::move(camera));
  }
  return cameras;
}

TEST(Triangulate, ExactRoundTripOverRandomRigs) {
  std::mt19937_64 rng(11);
  const TriangulationOptions options;
  double worst = 0.0;
  for (int trial = 0; trial < 1200; ++trial) {
    const int views = 2 + trial % 3;  // 2, 3 and 4 views
    const Eigen::Vector3d point = testing::RandomPointAboveTable(rng);
    const std::vector<CameraModel> cameras = RigSeeing(rng, point, views);
    std::vector<ViewObservation> observations;
    for (const CameraModel& camera : cameras) {
      observations.push_back({&camera, *camera.Project(point)});
    }
    const Result<Triangulation> result = Triangulate(options, observations);
    ASSERT_TRUE(result.ok()) << result.status().ToString();
    const double error = (result->point_in_table - point).norm();
    worst = std::max(worst, error);
    EXPECT_LT(error, 1e-9) << "trial " << trial << " with " << views << " views";
    ASSERT_EQ(result->residuals_px.size(), static_cast<size_t>(views));
    EXPECT_LT(result->rms_px, 1e-6);
  }
  RecordProperty("worst_error_m", StrCat(worst));
}

// With Gaussian pixel noise the error follows the first-order covariance: the Mahalanobis
// distance is chi-square with 3 degrees of freedom, the summed squared residuals chi-square
// with 2n - 3.
TEST(Triangulate, NoisyErrorsMatchTheirCovariance) {
  std::mt19937_64 rng(12);
  std::normal_distribution<double> noise(0.0, 0.5);
  TriangulationOptions options;
  options.pixel_sigma = 0.5;
  const int trials = 3000;
  double sum_mahalanobis = 0.0;
  double sum_residual_ratio = 0.0;
  int beyond_95 = 0;
  double sum_error_mm = 0.0;
  for (int trial = 0; trial < trials; ++trial) {
    const int views = 2 + trial % 3;
    const Eigen::Vector3d point = testing::RandomPointAboveTable(rng);
    const std::vector<CameraModel> cameras = RigSeeing(rng, point, views);
    std::vector<ViewObservation> observations;
    for (const CameraModel& camera : cameras) {
      observations.push_back(
          {&camera, *camera.Project(point) + Eigen::Vector2d(noise(rng), noise(rng))});
    }
    const Result<Triangulation> result = Triangulate(options, observations);
    ASSERT_TRUE(result.ok()) << result.status().ToString();
    const Eigen::Vector3d error = result->point_in_table - point;
    const double mahalanobis = error.dot(result->covariance.inverse() * error);
    sum_mahalanobis += mahalanobis;
    beyond_95 += mahalanobis > 7.8147;  // chi-square(3) 95 % quantile
    const double squared_residuals =
        result->rms_px * result->rms_px * static_cast<double>(views);
    sum_residual_ratio += squared_residuals / (0.25 * (2 * views - 3));
    sum_error_mm += 1000.0 * error.norm();
  }
  const double mean_mahalanobis = sum_mahalanobis / trials;
  const double fraction_beyond = static_cast<double>(beyond_95) / trials;
  const double mean_residual_ratio = sum_residual_ratio / trials;
  // Standard errors: sqrt(6 / 3000) = 0.045, sqrt(0.05 * 0.95 / 3000) = 0.004.
  EXPECT_NEAR(mean_mahalanobis, 3.0, 0.2);
  EXPECT_NEAR(fraction_beyond, 0.05, 0.015);
  EXPECT_NEAR(mean_residual_ratio, 1.0, 0.1);
  RecordProperty("mean_error_mm", std::to_string(sum_error_mm / trials));
  RecordProperty("mean_mahalanobis", std::to_string(mean_mahalanobis));
  RecordProperty("fraction_beyond_95", std::to_string(fraction_beyond));
  RecordProperty("mean_residual_ratio", std::to_string(mean_residual_ratio));
}

TEST(Triangulate, RefusesDegenerateInput) {
  std::mt19937_64 rng(13);
  const CameraModel camera = testing::RandomCamera(rng, "cam0");
  const Eigen::Vector3d point(0.1, 0.2, 0.3);
  const Eigen::Vector2d pixel = *camera.Project(point);
  const TriangulationOptions options;
  std::vector<ViewObservation> one = {{&camera, pixel}};
  EXPECT_FALSE(Triangulate(options, one).ok());
  std::vector<ViewObservation> same_camera = {{&camera, pixel}, {&camera, pixel}};
  const Result<Triangulation> parallel = Triangulate(options, same_camera);
  ASSERT_FALSE(parallel.ok());
  EXPECT_NE(parallel.status().message().find("parallel"), std::string::npos);
}

TEST(TriangulationOptions, CheckNamesTheField) {
  TriangulationOptions options;
  options.pixel_sigma = 0.0;
  const Status status = options.Check();
  ASSERT_FALSE(status.ok());
  EXPECT_EQ(status.field(), "pixel_sigma");
}

}  // namespace
}  // namespace ttv
