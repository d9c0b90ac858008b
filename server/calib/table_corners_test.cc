// Registering one camera to the table from the image of the table's corners.
#include "calib/table_corners.h"

#include <gtest/gtest.h>

#include "sim/rig_presets.h"

namespace ttv::calib {
namespace {

CameraModel Broadcast() {
  sim::RigPresetOptions o;
  o.name = "broadcast1";
  o.image_width = 1280;
  o.image_height = 720;
  o.frame_rate = 25.0;
  o.exposure_s = 0.02;
  return sim::MakePresetRig(o).value().cameras[0].model;
}

TableCornerPixels Corners(const CameraModel& camera) {
  TableCornerPixels corners;
  const std::array<Eigen::Vector3d, 4> table = TableCornersInTable();
  for (size_t i = 0; i < 4; ++i) corners[i] = *camera.Project(table[i]);
  return corners;
}

TEST(TableCorners, ThePoseOfACalibratedCameraComesBack) {
  const CameraModel truth = Broadcast();
  CameraModel guess = truth;
  guess.rotation_cam_from_table.setIdentity();
  guess.translation_cam_from_table = Eigen::Vector3d(0.0, 0.0, 3.0);
  double rms = -1.0;
  const Result<CameraModel> registered = RegisterTableFromCorners(guess, Corners(truth), false, &rms);
  ASSERT_TRUE(registered.ok()) << registered.status().ToString();
  EXPECT_LT((registered->CenterInTable() - truth.CenterInTable()).norm(), 1e-3);
  EXPECT_LT(rms, 0.01);
}

TEST(TableCorners, APlainVideosFocalLengthComesFromTheCorners) {
  const CameraModel truth = Broadcast();  // f 850 px, a little distortion
  CameraModel unknown = truth;
  unknown.fx = unknown.fy = 1280.0;  // what a plain video starts with
  const Result<CameraModel> registered = RegisterTableFromCorners(unknown, Corners(truth), true);
  ASSERT_TRUE(registered.ok()) << registered.status().ToString();
  EXPECT_NEAR(registered->fx, 850.0, 0.02 * 850.0);
  EXPECT_LT((registered->CenterInTable() - truth.CenterInTable()).norm(), 0.15);
}

TEST(TableCorners, BadCornersAreRefusedWithTheReason) {
  const CameraModel truth = Broadcast();
  TableCornerPixels crossed = Corners(truth);
  std::swap(crossed[1], crossed[2]);
  const Result<CameraModel> a = RegisterTableFromCorners(truth, crossed, true);
  ASSERT_FALSE(a.ok());
  EXPECT_NE(a.status().message().find("convex"), std::string::npos) << a.status().message();
  TableCornerPixels outside = Corners(truth);
  outside[3] = Eigen::Vector2d(-50.0, 10.0);
  const Result<CameraModel> b = RegisterTableFromCorners(truth, outside, true);
  ASSERT_FALSE(b.ok());
  EXPECT_NE(b.status().message().find("corner 4"), std::string::npos) << b.status().message();
  // A rectangle of the table's proportions seen straight on: no perspective, no focal length.
  TableCornerPixels flat = {Eigen::Vector2d(366.0, 243.0), Eigen::Vector2d(914.0, 243.0), Eigen::Vector2d(914.0, 548.0),
                            Eigen::Vector2d(366.0, 548.0)};
  const Result<CameraModel> c = RegisterTableFromCorners(truth, flat, true);
  ASSERT_FALSE(c.ok());
  EXPECT_NE(c.status().message().find("focal length"), std::string::npos) << c.status().message();
}

}  // namespace
}  // namespace ttv::calib
