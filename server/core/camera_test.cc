#include "core/camera.h"

#include <gtest/gtest.h>

#include "core/test_rigs.h"

namespace ttv {
namespace {

TEST(CameraModel, UndistortInvertsDistortOverTheImage) {
  std::mt19937_64 rng(3);
  for (int trial = 0; trial < 50; ++trial) {
    const CameraModel camera = testing::RandomCamera(rng, "cam");
    for (double u = 0.0; u < camera.image_width; u += 79.0) {
      for (double v = 0.0; v < camera.image_height; v += 67.0) {
        const Eigen::Vector2d pixel(u, v);
        const std::optional<Eigen::Vector2d> ideal = camera.Undistort(pixel);
        ASSERT_TRUE(ideal.has_value());
        const Eigen::Vector2d back = camera.NormalizedToPixel(camera.Distort(*ideal));
        EXPECT_LT((back - pixel).norm(), 1e-9);
      }
    }
  }
}

TEST(CameraModel, ProjectJacobianMatchesFiniteDifferences) {
  std::mt19937_64 rng(4);
  for (int trial = 0; trial < 100; ++trial) {
    const CameraModel camera = testing::RandomCamera(rng, "cam");
    const Eigen::Vector3d point = testing::RandomPointAboveTable(rng);
    Eigen::Matrix<double, 2, 3> jacobian;
    const Eigen::Vector2d pixel = *camera.Project(point, &jacobian);
    for (int k = 0; k < 3; ++k) {
      const double h = 1e-6;
      Eigen::Vector3d plus = point, minus = point;
      plus[k] += h;
      minus[k] -= h;
      const Eigen::Vector2d numeric = (*camera.Project(plus) - *camera.Project(minus)) / (2 * h);
      EXPECT_NEAR(jacobian(0, k), numeric.x(), 1e-4 * (1.0 + std::abs(numeric.x())));
      EXPECT_NEAR(jacobian(1, k), numeric.y(), 1e-4 * (1.0 + std::abs(numeric.y())));
    }
    EXPECT_TRUE(pixel.allFinite());
  }
}

TEST(CameraModel, PointsBehindTheCameraDoNotProject) {
  std::mt19937_64 rng(5);
  const CameraModel camera = testing::RandomCamera(rng, "cam");
  const Eigen::Vector3d center = camera.CenterInTable();
  const Eigen::Vector3d forward = camera.rotation_cam_from_table.row(2).transpose();
  EXPECT_FALSE(camera.Project(center - forward).has_value());
  EXPECT_FALSE(camera.Project(center).has_value());
  EXPECT_TRUE(camera.Project(center + forward).has_value());
}

TEST(CameraModel, RayThroughProjectionPassesThroughThePoint) {
  std::mt19937_64 rng(6);
  for (int trial = 0; trial < 100; ++trial) {
    const CameraModel camera = testing::RandomCamera(rng, "cam");
    const Eigen::Vector3d point = testing::RandomPointAboveTable(rng);
    const Eigen::Vector3d ray = *camera.RayInTable(*camera.Project(point));
    const Eigen::Vector3d to_point = (point - camera.CenterInTable()).normalized();
    EXPECT_GT(ray.dot(to_point), 1.0 - 1e-12);
  }
}

TEST(CameraModel, PrincipalPointMapsToTheOpticalAxis) {
  CameraModel camera;
  camera.fx = camera.fy = 1000.0;
  camera.cx = 639.5;
  camera.cy = 511.5;
  camera.distortion = {-0.1, 0.01, 0.0, 0.0, 0.0};
  const Eigen::Vector2d pixel = *camera.Project(Eigen::Vector3d(0.0, 0.0, 3.0));
  EXPECT_DOUBLE_EQ(pixel.x(), 639.5);
  EXPECT_DOUBLE_EQ(pixel.y(), 511.5);
  camera.image_width = 1280;
  camera.image_height = 1024;
  EXPECT_TRUE(camera.InImage({-0.5, -0.5}));
  EXPECT_TRUE(camera.InImage({1279.4, 1023.4}));
  EXPECT_FALSE(camera.InImage({1279.5, 10.0}));
}

}  // namespace
}  // namespace ttv
