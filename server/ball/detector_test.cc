#include "ball/detector.h"

#include <gtest/gtest.h>

#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>
#include <Eigen/Geometry>
#include <random>

namespace ttv::ball {
namespace {

constexpr int kWidth = 320, kHeight = 256;

// A dark, slightly textured background with noise.
cv::Mat Background(uint64_t seed, double gain = 1.0) {
  cv::Mat image(kHeight, kWidth, CV_8UC3);
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> noise(0.0, 1.5);
  for (int y = 0; y < kHeight; ++y) {
    for (int x = 0; x < kWidth; ++x) {
      const double base = 30.0 + 10.0 * std::sin(x * 0.05) * std::cos(y * 0.07);
      cv::Vec3b& p = image.at<cv::Vec3b>(y, x);
      p = cv::Vec3b(cv::saturate_cast<uint8_t>(gain * (base + 20) + noise(rng)),
                    cv::saturate_cast<uint8_t>(gain * base + noise(rng)),
                    cv::saturate_cast<uint8_t>(gain * (base - 5) + noise(rng)));
    }
  }
  return image;
}

// A disk of `bgr` swept from `start` to `end` over the exposure (time-averaged coverage,
// 8x8 supersampling per pixel, 32 time samples).
void DrawStreak(cv::Mat* image, const Eigen::Vector2d& start, const Eigen::Vector2d& end,
                double radius, const cv::Vec3d& bgr) {
  const int x0 = static_cast<int>(std::min(start.x(), end.x()) - radius - 2);
  const int x1 = static_cast<int>(std::max(start.x(), end.x()) + radius + 2);
  const int y0 = static_cast<int>(std::min(start.y(), end.y()) - radius - 2);
  const int y1 = static_cast<int>(std::max(start.y(), end.y()) + radius + 2);
  for (int y = std::max(0, y0); y <= std::min(kHeight - 1, y1); ++y) {
    for (int x = std::max(0, x0); x <= std::min(kWidth - 1, x1); ++x) {
      double coverage = 0.0;
      for (int k = 0; k < 32; ++k) {
        const Eigen::Vector2d c = start + (end - start) * (k / 31.0);
        for (int sy = 0; sy < 8; ++sy) {
          for (int sx = 0; sx < 8; ++sx) {
            const Eigen::Vector2d q(x - 0.5 + (sx + 0.5) / 8, y - 0.5 + (sy + 0.5) / 8);
            coverage += (q - c).squaredNorm() <= radius * radius ? 1.0 : 0.0;
          }
        }
      }
      coverage /= 32.0 * 64.0;
      cv::Vec3b& p = image->at<cv::Vec3b>(y, x);
      for (int ch = 0; ch < 3; ++ch) {
        p[ch] = cv::saturate_cast<uint8_t>((1 - coverage) * p[ch] + coverage * bgr[ch]);
      }
    }
  }
}

const cv::Vec3d kOrange(28, 128, 246);

std::unique_ptr<BallDetector> MakeDetector(BallDetectorOptions options = {},
                                           PixelFormat format = PixelFormat::kBgr8) {
  return std::move(BallDetector::Create(options, format, kWidth, kHeight)).value();
}

TEST(FitEllipseSeed, RecoversAnExactEllipse) {
  for (const double angle : {0.0, 0.4, 1.2, -0.9}) {
    std::vector<Eigen::Vector2d> points;
    for (int i = 0; i < 40; ++i) {
      const double t = 2 * M_PI * i / 40;
      const Eigen::Vector2d local(9.0 * std::cos(t), 4.0 * std::sin(t));
      points.push_back(Eigen::Vector2d(101.3, 57.8) +
                       Eigen::Rotation2Dd(angle).toRotationMatrix() * local);
    }
    const std::optional<Ellipse> e = FitEllipseSeed(points);
    ASSERT_TRUE(e);
    EXPECT_NEAR(e->centre.x(), 101.3, 1e-9);
    EXPECT_NEAR(e->centre.y(), 57.8, 1e-9);
    EXPECT_NEAR(e->semi_major, 9.0, 1e-9);
    EXPECT_NEAR(e->semi_minor, 4.0, 1e-9);
    EXPECT_NEAR(std::remainder(e->angle_rad - angle, M_PI), 0.0, 1e-9);
  }
}

TEST(FitEllipseSeed, RefusesTooFewPointsAndLines) {
  EXPECT_FALSE(FitEllipseSeed({{0, 0}, {1, 1}, {2, 2}, {3, 3}}));
  std::vector<Eigen::Vector2d> line;
  for (int i = 0; i < 10; ++i) line.emplace_back(i, 2 * i);
  EXPECT_FALSE(FitEllipseSeed(line));
}

TEST(BallDetector, FindsAStaticBallAtSubPixelAccuracy) {
  for (const CentreMethod method : {CentreMethod::kMoments, CentreMethod::kSeedLsq,
                                    CentreMethod::kFitEllipse, CentreMethod::kAms, CentreMethod::kDirect}) {
    BallDetectorOptions options;
    options.centre_method = method;
    auto detector = MakeDetector(options);
    detector->Detect(Background(1), std::nullopt);
    cv::Mat frame = Background(2);
    const Eigen::Vector2d centre(150.37, 101.81);
    DrawStreak(&frame, centre, centre, 7.5, kOrange);
    const std::vector<BallCandidate> found = detector->Detect(frame, std::nullopt);
    ASSERT_EQ(found.size(), 1u) << CentreMethodName(method);
    EXPECT_LT((found[0].centre_px - centre).norm(), 0.15) << CentreMethodName(method);
    EXPECT_NEAR(found[0].radius_px, 7.5, 1.0) << CentreMethodName(method);
  }
}

TEST(BallDetector, StreakLeadingEndWithTheMotionHint) {
  auto detector = MakeDetector();
  detector->Detect(Background(1), std::nullopt);
  cv::Mat frame = Background(3);
  const Eigen::Vector2d start(90.2, 120.4), end(131.7, 104.1);  // 44 px streak
  DrawStreak(&frame, start, end, 7.0, kOrange);
  DetectionHint hint;
  hint.position_px = end + Eigen::Vector2d(2.0, -1.5);
  hint.streak_px = end - start;
  hint.radius_px = 7.0;
  const std::vector<BallCandidate> found = detector->Detect(frame, hint);
  ASSERT_EQ(found.size(), 1u);
  EXPECT_TRUE(detector->last_used_roi());
  EXPECT_TRUE(found[0].shadow_corrected);
  EXPECT_LT((found[0].midpoint_px - 0.5 * (start + end)).norm(), 0.2);
  EXPECT_LT((found[0].centre_px - end).norm(), 0.5);
  EXPECT_NEAR(found[0].radius_px, 7.0, 0.7);

  // Without shadow correction the midpoint is reported.
  BallDetectorOptions options;
  options.shadow_correction = false;
  auto plain = MakeDetector(options);
  plain->Detect(Background(1), std::nullopt);
  const std::vector<BallCandidate> mid = plain->Detect(frame, hint);
  ASSERT_EQ(mid.size(), 1u);
  EXPECT_FALSE(mid[0].shadow_corrected);
  EXPECT_LT((mid[0].centre_px - 0.5 * (start + end)).norm(), 0.2);
}

TEST(BallDetector, MotionFromThePreviousFrameWithoutAHint) {
  auto detector = MakeDetector();
  detector->Detect(Background(1), std::nullopt);
  cv::Mat first = Background(4);
  DrawStreak(&first, {60, 60}, {80, 70}, 6.0, kOrange);
  const std::vector<BallCandidate> a = detector->Detect(first, std::nullopt);
  ASSERT_EQ(a.size(), 1u);
  EXPECT_FALSE(a[0].shadow_corrected);  // no motion known yet
  cv::Mat second = Background(5);
  DrawStreak(&second, {100, 80}, {120, 90}, 6.0, kOrange);
  const std::vector<BallCandidate> b = detector->Detect(second, std::nullopt);
  ASSERT_EQ(b.size(), 1u);
  EXPECT_TRUE(b[0].shadow_corrected);
  EXPECT_LT((b[0].centre_px - Eigen::Vector2d(120, 90)).norm(), 0.6);
}

TEST(BallDetector, IgnoresExposureDriftRedObjectsAndStaticOrange) {
  auto detector = MakeDetector();
  cv::Mat first = Background(1);
  DrawStreak(&first, {200, 200}, {200, 200}, 12.0, kOrange);  // an orange thing that stays
  detector->Detect(first, std::nullopt);
  cv::Mat frame = Background(6, 1.25);                         // 25 % brighter
  DrawStreak(&frame, {200, 200}, {200, 200}, 12.0, kOrange * 1.25);
  DrawStreak(&frame, {60, 60}, {80, 64}, 9.0, cv::Vec3d(38, 34, 196));   // red rubber
  DrawStreak(&frame, {250, 60}, {250, 60}, 10.0, cv::Vec3d(128, 152, 184));  // skin
  EXPECT_TRUE(detector->Detect(frame, std::nullopt).empty());
}

TEST(BallDetector, FallsBackToTheFullFrameWhenTheHintMisses) {
  auto detector = MakeDetector();
  detector->Detect(Background(1), std::nullopt);
  cv::Mat frame = Background(7);
  DrawStreak(&frame, {40, 200}, {40, 200}, 6.0, kOrange);
  DetectionHint hint;
  hint.position_px = {280, 40};
  const std::vector<BallCandidate> found = detector->Detect(frame, hint);
  ASSERT_EQ(found.size(), 1u);
  EXPECT_FALSE(detector->last_used_roi());
  EXPECT_LT((found[0].centre_px - Eigen::Vector2d(40, 200)).norm(), 0.2);
}

// BayerRG8 (R G / G B) of a BGR image.
cv::Mat Mosaic(const cv::Mat& bgr) {
  cv::Mat raw(bgr.size(), CV_8UC1);
  for (int y = 0; y < bgr.rows; ++y) {
    for (int x = 0; x < bgr.cols; ++x) {
      const int c = (y % 2 == 0) ? (x % 2 == 0 ? 2 : 1) : (x % 2 == 0 ? 1 : 0);
      raw.at<uint8_t>(y, x) = bgr.at<cv::Vec3b>(y, x)[c];
    }
  }
  return raw;
}

TEST(BallDetector, WorksOnABayerMosaic) {
  auto detector = MakeDetector({}, PixelFormat::kBayerRg8);
  detector->Detect(Mosaic(Background(1)), std::nullopt);
  cv::Mat frame = Background(8);
  const Eigen::Vector2d centre(171.6, 88.3);
  DrawStreak(&frame, centre, centre, 8.0, kOrange);
  const std::vector<BallCandidate> found = detector->Detect(Mosaic(frame), std::nullopt);
  ASSERT_EQ(found.size(), 1u);
  EXPECT_LT((found[0].centre_px - centre).norm(), 0.3);
}

TEST(BallDetector, HsvColourSpaceFindsTheBallToo) {
  BallDetectorOptions options;
  options.colour_space = ColourSpace::kHsv;
  auto detector = MakeDetector(options);
  detector->Detect(Background(1), std::nullopt);
  cv::Mat frame = Background(9);
  DrawStreak(&frame, {120, 120}, {120, 120}, 7.0, kOrange);
  DrawStreak(&frame, {250, 60}, {250, 60}, 10.0, cv::Vec3d(128, 152, 184));  // skin
  const std::vector<BallCandidate> found = detector->Detect(frame, std::nullopt);
  ASSERT_EQ(found.size(), 1u);
  EXPECT_LT((found[0].centre_px - Eigen::Vector2d(120, 120)).norm(), 0.2);
}

TEST(BallDetector, RejectsBadOptionsAndMono) {
  BallDetectorOptions options;
  options.max_radius_px = 1.0;
  const auto bad = BallDetector::Create(options, PixelFormat::kBgr8, kWidth, kHeight);
  ASSERT_FALSE(bad.ok());
  EXPECT_NE(bad.status().ToString().find("max_radius_px"), std::string::npos);
  const auto mono = BallDetector::Create({}, PixelFormat::kMono8, kWidth, kHeight);
  ASSERT_FALSE(mono.ok());
  EXPECT_NE(mono.status().message().find("mono8"), std::string::npos);
}

}  // namespace
}  // namespace ttv::ball
