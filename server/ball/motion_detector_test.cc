// The motion method on synthetic footage: a white ball's blur streaks in flight, a bright logo
// that never moves, a bright "shoe" that shuffles slowly, and sensor noise.
#include "ball/motion_detector.h"

#include <gtest/gtest.h>

#include <opencv2/imgproc.hpp>
#include <random>

namespace ttv::ball {
namespace {

constexpr int kWidth = 320, kHeight = 240;

// Where the ball is at time t (frames), pixels: a parabola across the view.
Eigen::Vector2d BallAt(double t) { return {20.0 + 14.0 * t, 60.0 + 2.0 * t + 0.25 * t * t}; }

// Frame `k`: the ball swept over the first half of the frame period (its streak's middle is the
// ball at k + 0.25), a logo, a slow shoe, noise.
cv::Mat Frame(int k, std::mt19937* rng, Eigen::Vector2d* midpoint) {
  cv::Mat coverage(kHeight, kWidth, CV_32F, cv::Scalar(0));
  constexpr int kSamples = 24;
  for (int s = 0; s < kSamples; ++s) {
    const Eigen::Vector2d p = BallAt(k + 0.5 * (s + 0.5) / kSamples);
    cv::Mat disk(kHeight, kWidth, CV_32F, cv::Scalar(0));
    cv::circle(disk, cv::Point(static_cast<int>(std::lround(p.x() * 16)), static_cast<int>(std::lround(p.y() * 16))),
               3 * 16, cv::Scalar(1.0), cv::FILLED, cv::LINE_AA, 4);
    coverage += disk / kSamples;
  }
  *midpoint = BallAt(k + 0.25);
  cv::Mat image(kHeight, kWidth, CV_8UC3, cv::Scalar(45, 50, 55));
  cv::rectangle(image, cv::Rect(250, 20, 30, 12), cv::Scalar(235, 235, 235), cv::FILLED);  // the logo
  const int shoe_x = 60 + 3 * k;  // the shoe: 3 px per frame
  cv::rectangle(image, cv::Rect(shoe_x, 200, 14, 8), cv::Scalar(220, 220, 225), cv::FILLED);
  std::normal_distribution<double> noise(0.0, 2.0);
  for (int y = 0; y < kHeight; ++y) {
    for (int x = 0; x < kWidth; ++x) {
      cv::Vec3b& px = image.at<cv::Vec3b>(y, x);
      const float c = coverage.at<float>(y, x);
      for (int ch = 0; ch < 3; ++ch) {
        const double v = px[ch] + (240.0 - px[ch]) * c + noise(*rng);
        px[ch] = cv::saturate_cast<uint8_t>(v);
      }
    }
  }
  return image;
}

struct Tally {
  int marked = 0, wrong = 0, frames = 0, revised = 0;
  double worst_px = 0.0;
};

Tally Detect(PixelFormat format) {
  BallDetectorOptions options;
  options.method = DetectionMethod::kMotion;
  options.colour = BallColour::kWhite;
  options.shadow_correction = false;
  Result<std::unique_ptr<BallDetector>> created = BallDetector::Create(options, format, kWidth, kHeight);
  EXPECT_TRUE(created.ok()) << created.status().ToString();
  std::unique_ptr<BallDetector> detector = std::move(created).value();
  std::mt19937 rng(7);
  Tally run;
  std::vector<Eigen::Vector2d> truth;
  for (int k = 0; k < 18; ++k) {
    Eigen::Vector2d midpoint;
    cv::Mat image = Frame(k, &rng, &midpoint);
    truth.push_back(midpoint);
    if (format == PixelFormat::kMono8) cv::cvtColor(image, image, cv::COLOR_BGR2GRAY);
    const std::vector<BallCandidate> found = detector->Detect(image, std::nullopt);
    int balls = 0;
    for (const BallCandidate& c : found) {
      if (!c.is_ball) continue;
      ++balls;
      const double error = (c.centre_px - midpoint).norm();
      if (error > 2.0) ++run.wrong;
      run.worst_px = std::max(run.worst_px, error);
      EXPECT_GT(c.track_id, 0u);
      EXPECT_GT(c.velocity_px_per_frame.x(), 10.0);
    }
    EXPECT_LE(balls, 1) << "frame " << k;
    run.marked += balls;
    ++run.frames;
    for (const auto& [back, c] : detector->revisions()) {
      EXPECT_GT(back, 0);
      if (back <= 0 || back > k) continue;
      EXPECT_LT((c.centre_px - truth[static_cast<size_t>(k - back)]).norm(), 2.0);
      ++run.revised;
    }
  }
  return run;
}

TEST(MotionDetector, MarksTheMovingBallNotTheStillOrSlowBrightThings) {
  const Tally run = Detect(PixelFormat::kBgr8);
  // Two frames to fill the three-frame difference and three for a track: marked from frame 4 on.
  EXPECT_GE(run.marked, run.frames - 5);
  EXPECT_EQ(run.wrong, 0);
  EXPECT_LT(run.worst_px, 1.0);
  EXPECT_GT(run.revised, 0);  // the track's first frames, marked once it was confirmed
}

TEST(MotionDetector, Mono8IsAccepted) {
  const Tally run = Detect(PixelFormat::kMono8);
  EXPECT_GE(run.marked, run.frames - 5);
  EXPECT_EQ(run.wrong, 0);
}

TEST(MotionDetector, BackgroundMethodStillRefusesMono8) {
  BallDetectorOptions options;
  const auto created = BallDetector::Create(options, PixelFormat::kMono8, kWidth, kHeight);
  ASSERT_FALSE(created.ok());
  EXPECT_NE(created.status().message().find("method: motion"), std::string::npos);
}

TEST(MotionDetector, LearnsTheBallsLook) {
  BallDetectorOptions options;
  options.method = DetectionMethod::kMotion;
  options.colour = BallColour::kWhite;
  std::unique_ptr<BallDetector> detector = std::move(BallDetector::Create(options, PixelFormat::kBgr8, kWidth, kHeight)).value();
  std::mt19937 rng(3);
  for (int k = 0; k < 18; ++k) {
    Eigen::Vector2d midpoint;
    detector->Detect(Frame(k, &rng, &midpoint), std::nullopt);
  }
  const LearntAppearance learnt = detector->learnt();
  EXPECT_GT(learnt.samples, 4);
  EXPECT_NEAR(learnt.width_px, 6.0, 1.5);  // the disk's diameter
  // The streak covers half of the frame's step (the exposure is half the frame period).
  EXPECT_NEAR(learnt.exposure_fraction, 0.5, 0.15);
}

}  // namespace
}  // namespace ttv::ball
