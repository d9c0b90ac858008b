#include "app/calibration_checks.h"

#include <gtest/gtest.h>

#include "sim/rig_presets.h"

namespace ttv {
namespace {

Rig Corners4(int width, int height) {
  sim::RigPresetOptions options;
  options.name = "corners4";
  options.image_width = width;
  options.image_height = height;
  Result<Rig> rig = sim::MakePresetRig(options);
  EXPECT_TRUE(rig.ok()) << rig.status().ToString();
  return rig.ok() ? *rig : Rig();
}

calib::SessionOptions Full() {
  calib::SessionOptions options;
  options.mode = calib::SessionMode::kFull;
  options.placements = calib::DefaultTablePlacements();
  return options;
}

// The 60 mm board laid on the table at 480x384 is 6 px at best (never found there): refused at
// the start with the sizes; 80 mm squares (8 px) and larger images pass.
TEST(CheckBoardSize, TheTableStepNeedsTheLaidBoardLargeEnough) {
  calib::SessionOptions options = Full();
  const Status small = CheckBoardSize(options, Corners4(480, 384));
  ASSERT_FALSE(small.ok());
  EXPECT_NE(small.message().find("placement 1"), std::string::npos) << small.ToString();
  EXPECT_NE(small.message().find("cam0 6.0 px"), std::string::npos) << small.ToString();
  EXPECT_NE(small.message().find("480x384"), std::string::npos) << small.ToString();
  EXPECT_TRUE(CheckBoardSize(options, Corners4(960, 768)).ok());
  options.board.square_m = 0.08;
  EXPECT_TRUE(CheckBoardSize(options, Corners4(480, 384)).ok());
  // Intrinsics alone never sees the board laid down; extrinsics does not lay it down.
  options.board.square_m = 0.06;
  options.mode = calib::SessionMode::kIntrinsics;
  EXPECT_TRUE(CheckBoardSize(options, Corners4(480, 384)).ok());
  options.mode = calib::SessionMode::kExtrinsics;
  EXPECT_TRUE(CheckBoardSize(options, Corners4(480, 384)).ok());
}

TEST(CheckBoardSize, AboveTheTableEveryCameraNeedsSevenPixels) {
  calib::SessionOptions options = Full();
  options.mode = calib::SessionMode::kExtrinsics;
  const Status small = CheckBoardSize(options, Corners4(320, 256));
  ASSERT_FALSE(small.ok());
  EXPECT_NE(small.message().find("320x256"), std::string::npos) << small.ToString();
  EXPECT_NE(small.message().find("7 px"), std::string::npos) << small.ToString();
}

// Cameras that are not in the rig are left to the session's own checks, which name them.
TEST(CheckBoardSize, UnknownCamerasAreNotJudgedHere) {
  calib::SessionOptions options = Full();
  options.cameras = {"cam9"};
  EXPECT_TRUE(CheckBoardSize(options, Corners4(480, 384)).ok());
}

}  // namespace
}  // namespace ttv
