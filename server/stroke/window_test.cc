// Windows of exact synthetic motion: the layout, the time resampling (the same window from 100,
// 150 and 200 fps) and the gaps.
#include "stroke/window.h"

#include <gtest/gtest.h>

#include <cmath>
#include <vector>

namespace ttv::stroke {
namespace {

// A racket moving at constant velocity while its normal turns about z.
PoseSample At(double t_s) {
  PoseSample p;
  p.timestamp_ns = static_cast<int64_t>(std::llround(t_s * 1e9));
  p.position = Eigen::Vector3d(-1.8 + 3.0 * t_s, 0.2 - 1.0 * t_s, 0.3 + 0.5 * t_s);
  p.normal = Eigen::Vector3d(std::cos(0.4 * t_s), std::sin(0.4 * t_s), 0.0);
  return p;
}

std::vector<PoseSample> Sampled(double fps, double duration_s) {
  std::vector<PoseSample> poses;
  for (int k = 0; k * (1.0 / fps) <= duration_s; ++k) poses.push_back(At(k / fps));
  return poses;
}

TEST(StrokeWindow, LayoutIsFrameMajorAndRelativeToTheLastPose) {
  const WindowOptions options;
  const std::vector<PoseSample> poses = Sampled(150.0, 1.0);
  const int64_t end = poses[100].timestamp_ns;
  const std::optional<Eigen::VectorXf> w = MakeWindow(options, poses, end);
  ASSERT_TRUE(w.has_value());
  ASSERT_EQ(w->size(), 180);
  for (int c = 0; c < 3; ++c) EXPECT_NEAR((*w)[29 * 6 + c], 0.0f, 1e-7f);  // the last sample
  // The oldest sample is 29 periods before: 29/150 s of the constant velocity back.
  EXPECT_NEAR((*w)[0], -3.0 * 29.0 / 150.0, 1e-6);
  EXPECT_NEAR((*w)[1], 1.0 * 29.0 / 150.0, 1e-6);
  EXPECT_NEAR((*w)[29 * 6 + 3], std::cos(0.4 * 100.0 / 150.0), 1e-6);
  WindowOptions position = options;
  position.features = WindowFeatures::kPosition;
  const std::optional<Eigen::VectorXf> p = MakeWindow(position, poses, end);
  ASSERT_TRUE(p.has_value());
  ASSERT_EQ(p->size(), 90);
  EXPECT_FLOAT_EQ((*p)[3], (*w)[6]);  // sample 1's x
  WindowOptions orientation = options;
  orientation.features = WindowFeatures::kOrientation;
  const std::optional<Eigen::VectorXf> o = MakeWindow(orientation, poses, end);
  ASSERT_TRUE(o.has_value());
  EXPECT_FLOAT_EQ((*o)[0], (*w)[3]);
}

TEST(StrokeWindow, RatesShareOneWindow) {
  const WindowOptions options;
  const double end_s = 0.6;
  std::optional<Eigen::VectorXf> reference;
  for (const double fps : {100.0, 150.0, 200.0}) {
    const std::optional<Eigen::VectorXf> w =
        MakeWindow(options, Sampled(fps, 1.0), static_cast<int64_t>(std::llround(end_s * 1e9)));
    ASSERT_TRUE(w.has_value()) << fps;
    if (!reference) {
      reference = w;
      continue;
    }
    // Linear motion is interpolated exactly; the turning normal to the nlerp's error.
    EXPECT_LT((*w - *reference).cwiseAbs().maxCoeff(), 2e-5f) << fps;
  }
}

TEST(StrokeWindow, GapsAndShortHistoriesGiveNoWindow) {
  const WindowOptions options;
  std::vector<PoseSample> poses = Sampled(150.0, 1.0);
  EXPECT_FALSE(MakeWindow(options, poses, poses[10].timestamp_ns).has_value()) << "not 30 frames of history";
  poses.erase(poses.begin() + 80, poses.begin() + 90);  // 67 ms without a pose
  EXPECT_FALSE(MakeWindow(options, poses, poses[95].timestamp_ns).has_value());
  EXPECT_TRUE(MakeWindow(options, poses, poses[130].timestamp_ns).has_value());
  EXPECT_FALSE(MakeWindow(options, poses, poses.back().timestamp_ns + 5'000'000).has_value()) << "after the last pose";
  WindowOptions bad;
  bad.samples = 1;
  EXPECT_EQ(bad.Check().field(), "samples");
}

}  // namespace
}  // namespace ttv::stroke
