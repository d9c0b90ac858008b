// The detector on synthetic images: a red ellipse on a grey background, exact answers.
#include "racket/detector.h"

#include <gtest/gtest.h>

#include <opencv2/imgproc.hpp>

namespace ttv::racket {
namespace {

cv::Mat Background(int w, int h) { return cv::Mat(h, w, CV_8UC3, cv::Scalar(60, 70, 80)); }

// The rubber's colour blended by its exact coverage of each pixel (8 x 8 samples), so that
// the 50 % level is the true outline (cv::ellipse fills about half a pixel too wide).
void DrawRubber(cv::Mat* image, cv::Point2f centre, cv::Size2f axes, float angle_deg,
                const cv::Vec3d& red = cv::Vec3d(38, 34, 196)) {
  const double c = std::cos(angle_deg * CV_PI / 180.0), s = std::sin(angle_deg * CV_PI / 180.0);
  const double reach = std::max(axes.width, axes.height) + 2.0;
  for (int y = static_cast<int>(centre.y - reach); y <= static_cast<int>(centre.y + reach); ++y) {
    for (int x = static_cast<int>(centre.x - reach); x <= static_cast<int>(centre.x + reach); ++x) {
      int inside = 0;
      for (int j = 0; j < 8; ++j) {
        for (int i = 0; i < 8; ++i) {
          const double px = x - 0.5 + (i + 0.5) / 8.0 - centre.x,
                       py = y - 0.5 + (j + 0.5) / 8.0 - centre.y;
          const double u = px * c + py * s, v = -px * s + py * c;
          if (u * u / (axes.width * axes.width) + v * v / (axes.height * axes.height) <= 1.0)
            ++inside;
        }
      }
      if (inside == 0) continue;
      const double a = inside / 64.0;
      cv::Vec3b& p = image->at<cv::Vec3b>(y, x);
      for (int k = 0; k < 3; ++k) p[k] = cv::saturate_cast<uint8_t>(a * red[k] + (1.0 - a) * p[k]);
    }
  }
}

std::unique_ptr<RacketDetector> MakeDetector(PixelFormat format = PixelFormat::kBgr8) {
  return std::move(RacketDetector::Create(RacketDetectorOptions{}, format, 640, 512, 700.0))
      .value();
}

TEST(RacketDetector, FindsTheEllipseAndItsSubPixelEdge) {
  const auto detector = MakeDetector();
  const cv::Mat empty = Background(640, 512);
  for (int i = 0; i < 40; ++i) detector->Detect(empty, std::nullopt);  // learns the background
  cv::Mat image = empty.clone();
  DrawRubber(&image, {300.3f, 200.6f}, {40.f, 30.f}, 25.f);
  const std::optional<RacketImageDetection> d = detector->Detect(image, std::nullopt);
  ASSERT_TRUE(d.has_value());
  EXPECT_NEAR(d->centre_px.x(), 300.3, 0.3);
  EXPECT_NEAR(d->centre_px.y(), 200.6, 0.3);
  EXPECT_NEAR(d->semi_major_px, 40.0, 1.0);
  EXPECT_NEAR(d->semi_minor_px, 30.0, 1.0);
  EXPECT_NEAR(d->angle_rad, 25.0 * CV_PI / 180.0, 0.05);
  EXPECT_GT(d->overlap, 0.3);
  EXPECT_FALSE(d->feature_points.empty());
  ASSERT_GT(d->edge_points.size(), 50u);
  // Edge points lie on the drawn ellipse (anti-aliased: its 50 % level).
  const double c = std::cos(25.0 * CV_PI / 180.0), s = std::sin(25.0 * CV_PI / 180.0);
  double worst = 0.0;
  for (const Eigen::Vector2d& p : d->edge_points) {
    const double u = (p.x() - 300.3) * c + (p.y() - 200.6) * s,
                 v = -(p.x() - 300.3) * s + (p.y() - 200.6) * c;
    const double rho = std::sqrt(u * u / (40.0 * 40.0) + v * v / (30.0 * 30.0));
    // Distance from the ellipse, to first order: (rho - 1) / |grad rho|.
    const double g = std::hypot(u / (40.0 * 40.0), v / (30.0 * 30.0)) / rho;
    worst = std::max(worst, std::abs(rho - 1.0) / g);
  }
  EXPECT_LT(worst, 0.15);
}

// The coloured rubbers allowed since 2021: found when their colour is the configured prior;
// with the default red prior, found as their own colour and learnt once confirmed; never taken
// for red when learning is off.
TEST(RacketDetector, ColouredRubbersByPriorOrLearnt) {
  const std::pair<const char*, cv::Vec3d> rubbers[] = {{"pink", {160, 90, 225}}, {"blue", {190, 90, 30}},
                                                       {"green", {60, 160, 40}}, {"violet", {160, 40, 110}}};
  const cv::Mat empty = Background(640, 512);
  for (const auto& [name, bgr] : rubbers) {
    cv::Mat image = empty.clone();
    DrawRubber(&image, {300.3f, 200.6f}, {40.f, 30.f}, 25.f, bgr);
    RacketDetectorOptions configured;
    ASSERT_TRUE(ParseRubberColour(name, &configured.rubber_hue_deg)) << name;
    const int colour = NearestRubberColour(configured.rubber_hue_deg);
    EXPECT_EQ(RubberColourName(colour), name);
    RacketDetectorOptions red_only;
    red_only.learn_colour = false;
    for (const auto& [options, mode] : {std::pair{configured, "configured"}, std::pair{RacketDetectorOptions{}, "learnt"},
                                        std::pair{red_only, "red only"}}) {
      auto detector = std::move(RacketDetector::Create(options, PixelFormat::kBgr8, 640, 512, 700.0)).value();
      for (int i = 0; i < 40; ++i) detector->Detect(empty, std::nullopt);
      const std::optional<RacketImageDetection> d = detector->Detect(image, std::nullopt);
      if (!options.learn_colour) {
        EXPECT_FALSE(d.has_value()) << name << " taken for red";
        continue;
      }
      ASSERT_TRUE(d.has_value()) << name << ", " << mode;
      EXPECT_EQ(d->colour, colour) << name << ", " << mode;
      EXPECT_NEAR(d->centre_px.x(), 300.3, 0.3) << name;
      EXPECT_NEAR(d->centre_px.y(), 200.6, 0.3) << name;
      EXPECT_NEAR(d->semi_major_px, 40.0, 1.0) << name;
      EXPECT_TRUE(detector->Foreground(image, 300, 200)) << name;
      EXPECT_FALSE(detector->Foreground(empty, 100, 100)) << name;
      // Learnt only once the pose stage confirms it; then it is the colour searched first.
      EXPECT_EQ(detector->learnt_colour().colour, std::string_view(mode) == "configured" ? colour : 0);
      detector->Confirm(*d);
      const LearntRubberColour learnt = detector->learnt_colour();
      EXPECT_EQ(learnt.colour, colour) << name;
      EXPECT_EQ(learnt.confirmed, 1);
      EXPECT_LE(std::abs(std::remainder(learnt.hue_deg - RubberColourHue(colour), 360.0)),
                options.colour_learn_max_deg + 1e-9);
      EXPECT_NEAR(std::remainder(d->hue_deg - learnt.hue_deg, 360.0), 0.0,
                  std::string_view(mode) == "configured" ? 60.0 : 1e-6);
    }
  }
  double hue = 0.0;
  EXPECT_FALSE(ParseRubberColour("plaid", &hue));
}

// A shirt of the rubber's hue but less saturated (the player's dark-blue shirt, a blue rubber):
// found while the rubber's saturation is not learnt yet, not once it is.
TEST(RacketDetector, LearntSaturationKeepsAShirtOfTheRubbersHueOut) {
  RacketDetectorOptions options;
  ASSERT_TRUE(ParseRubberColour("blue", &options.rubber_hue_deg));
  options.colour_other_after_frames = 0;  // the pink rubber below at once
  auto detector = std::move(RacketDetector::Create(options, PixelFormat::kBgr8, 640, 512, 700.0)).value();
  const cv::Mat empty = Background(640, 512);
  for (int i = 0; i < 40; ++i) detector->Detect(empty, std::nullopt);
  cv::Mat rubber = empty.clone(), shirt = empty.clone();
  DrawRubber(&rubber, {300.f, 200.f}, {40.f, 30.f}, 25.f, {190, 90, 30});  // HSV S 215
  DrawRubber(&shirt, {300.f, 200.f}, {40.f, 30.f}, 25.f, {90, 60, 40});    // HSV S 142
  const std::optional<RacketImageDetection> taken = detector->Detect(shirt, std::nullopt);
  ASSERT_TRUE(taken.has_value());  // nothing learnt: taken
  double rubber_saturation = 0.0;
  for (int i = 0; i < options.colour_saturation_after; ++i) {
    const std::optional<RacketImageDetection> d = detector->Detect(rubber, std::nullopt);
    ASSERT_TRUE(d.has_value());
    rubber_saturation = d->saturation;  // of the window turned to red
    detector->Confirm(*d);
  }
  EXPECT_GT(rubber_saturation, taken->saturation + options.colour_saturation_margin);
  EXPECT_NEAR(detector->learnt_colour().saturation, rubber_saturation, 2.0);
  EXPECT_FALSE(detector->Detect(shirt, std::nullopt).has_value());
  EXPECT_TRUE(detector->Detect(rubber, std::nullopt).has_value());
  // Another colour confirmed: its saturation is learnt afresh.
  cv::Mat pink = empty.clone();
  DrawRubber(&pink, {300.f, 200.f}, {40.f, 30.f}, 25.f, {160, 90, 225});
  const std::optional<RacketImageDetection> p = detector->Detect(pink, std::nullopt);
  ASSERT_TRUE(p.has_value());
  detector->Confirm(*p);
  EXPECT_EQ(RubberColourName(detector->learnt_colour().colour), "pink");
  EXPECT_EQ(detector->learnt_colour().saturation, 0.0);
  EXPECT_TRUE(detector->Detect(pink, std::nullopt).has_value());
}

// A tracked red rubber turned away for a moment: a blue thing is not taken for it until red
// has been away for colour_other_after_frames.
TEST(RacketDetector, AnotherColourOnlyOnceTheLearntOneIsAway) {
  RacketDetectorOptions options;
  auto detector = std::move(RacketDetector::Create(options, PixelFormat::kBgr8, 640, 512, 700.0)).value();
  const cv::Mat empty = Background(640, 512);
  for (int i = 0; i < 40; ++i) detector->Detect(empty, std::nullopt);
  cv::Mat red = empty.clone();
  DrawRubber(&red, {300.f, 200.f}, {40.f, 30.f}, 25.f, {40, 40, 200});
  const std::optional<RacketImageDetection> r = detector->Detect(red, std::nullopt);
  ASSERT_TRUE(r.has_value());
  for (int i = 0; i < 50; ++i) detector->Confirm(*r);  // established
  int first_found = -1;
  for (int i = 0; i < 2 * options.colour_other_after_frames && first_found < 0; ++i) {
    cv::Mat blue = empty.clone();  // moving, so never background
    DrawRubber(&blue, {150.f + 8.f * i, 250.f}, {40.f, 30.f}, 25.f, {190, 90, 30});
    RacketHint tracked;  // the red racket's predicted place
    tracked.centre_px = {300.0, 200.0};
    tracked.radius_px = 40.0;
    if (detector->Detect(blue, tracked)) first_found = i;
  }
  EXPECT_EQ(first_found, options.colour_other_after_frames);
  // Untracked, another colour at once.
  cv::Mat green = empty.clone();
  DrawRubber(&green, {500.f, 400.f}, {40.f, 30.f}, 25.f, {60, 170, 40});
  const std::optional<RacketImageDetection> untracked = detector->Detect(green, std::nullopt);
  EXPECT_TRUE(untracked.has_value());
  EXPECT_EQ(RubberColourName(detector->learnt_colour().colour), "red");  // not confirmed
}

// A dark rubber over a dark background that was learnt at another exposure: the background is
// not rubber-coloured, so the rubber is foreground even where it differs from it by less than
// foreground_diff.
TEST(RacketDetector, DarkRubberOverABackgroundOfAnotherExposure) {
  const auto detector = MakeDetector();
  cv::Mat bright(512, 640, CV_8UC3, cv::Scalar(60, 60, 60));
  for (int i = 0; i < 40; ++i) detector->Detect(bright, std::nullopt);
  cv::Mat dark(512, 640, CV_8UC3, cv::Scalar(30, 30, 30));
  DrawRubber(&dark, {320.f, 260.f}, {40.f, 30.f}, 10.f, {32, 30, 88});  // within 30 of the old background
  const std::optional<RacketImageDetection> d = detector->Detect(dark, std::nullopt);
  ASSERT_TRUE(d.has_value());
  EXPECT_NEAR(d->semi_major_px, 40.0, 1.5);
  EXPECT_NEAR(d->area_px, 3.14159 * 40 * 30, 0.1 * 3.14159 * 40 * 30);
}

TEST(RacketDetector, RejectsStaticRedThingsAndWrongShapes) {
  RacketDetectorOptions options;
  options.static_learn_frames = 20;
  options.far_m = 5.0;  // eq. (1)'s lower bound: 47 px at f = 700 px
  const auto detector =
      std::move(RacketDetector::Create(options, PixelFormat::kBgr8, 640, 512, 700.0)).value();
  cv::Mat scene = Background(640, 512);
  DrawRubber(&scene, {100.f, 100.f}, {40.f, 30.f}, 0.f);  // a red chair: always there
  // Found at first (a racket held still since the start looks the same), learnt as background
  // once it has not moved for static_learn_frames.
  EXPECT_TRUE(detector->Detect(scene, std::nullopt).has_value());
  for (int i = 0; i < 80; ++i) detector->Detect(scene, std::nullopt);
  EXPECT_FALSE(detector->Detect(scene, std::nullopt).has_value());
  cv::Mat stripe = scene.clone();
  cv::rectangle(stripe, cv::Rect(300, 100, 200, 12), cv::Scalar(38, 34, 196),
                cv::FILLED);  // eq. (2)
  EXPECT_FALSE(detector->Detect(stripe, std::nullopt).has_value());
  cv::Mat speck = scene.clone();
  cv::circle(speck, {400, 300}, 3, cv::Scalar(38, 34, 196), cv::FILLED);  // eq. (1)
  EXPECT_FALSE(detector->Detect(speck, std::nullopt).has_value());
}

TEST(RacketDetector, HueWrapsAroundZero) {
  const auto detector = MakeDetector();
  const cv::Mat empty = Background(640, 512);
  for (int i = 0; i < 40; ++i) detector->Detect(empty, std::nullopt);
  for (const cv::Scalar& red :
       {cv::Scalar(60, 30, 200), cv::Scalar(30, 60, 200)}) {  // hue -> 350, 10 degrees
    cv::Mat image = empty.clone();
    cv::ellipse(image, cv::RotatedRect({320.f, 260.f}, {80.f, 60.f}, 0.f), red, cv::FILLED);
    EXPECT_TRUE(detector->Detect(image, std::nullopt).has_value());
  }
}

TEST(RacketDetector, HintWindowAndBayer) {
  const auto detector = MakeDetector(PixelFormat::kBayerRg8);
  cv::Mat bgr = Background(640, 512);
  DrawRubber(&bgr, {420.f, 300.f}, {36.f, 28.f}, -40.f);
  // BGR -> BayerRG8 (R G / G B).
  cv::Mat bayer(512, 640, CV_8U);
  for (int y = 0; y < 512; ++y) {
    for (int x = 0; x < 640; ++x) {
      const cv::Vec3b p = bgr.at<cv::Vec3b>(y, x);
      bayer.at<uint8_t>(y, x) =
          (y % 2 == 0) ? (x % 2 == 0 ? p[2] : p[1]) : (x % 2 == 0 ? p[1] : p[0]);
    }
  }
  RacketHint hint;
  hint.centre_px = {424.0, 296.0};
  hint.radius_px = 38.0;
  const std::optional<RacketImageDetection> d = detector->Detect(bayer, hint);
  ASSERT_TRUE(d.has_value());
  EXPECT_TRUE(d->roi);
  EXPECT_NEAR(d->centre_px.x(), 420.0, 1.0);
  EXPECT_NEAR(d->centre_px.y(), 300.0, 1.0);
}

TEST(RacketDetector, BlackSideSilhouetteWithAHint) {
  const auto detector = MakeDetector();
  const cv::Mat empty(512, 640, CV_8UC3, cv::Scalar(120, 110, 100));  // the player's shirt behind
  for (int i = 0; i < 40; ++i) detector->Detect(empty, std::nullopt);
  cv::Mat image = empty.clone();
  cv::ellipse(image, cv::RotatedRect({300.f, 250.f}, {80.f, 64.f}, 10.f), cv::Scalar(30, 28, 29), cv::FILLED);
  const auto unhinted = MakeDetector();
  for (int i = 0; i < 40; ++i) unhinted->Detect(empty, std::nullopt);
  EXPECT_FALSE(unhinted->Detect(image, std::nullopt).has_value()) << "no hint: dark blobs are not searched";
  RacketHint hint;
  hint.centre_px = {302.0, 248.0};
  hint.radius_px = 40.0;
  const std::optional<RacketImageDetection> d = detector->Detect(image, hint);
  ASSERT_TRUE(d.has_value());
  EXPECT_TRUE(d->dark);
  EXPECT_NEAR(d->centre_px.x(), 300.0, 1.0);
  EXPECT_NEAR(d->centre_px.y(), 250.0, 1.0);
  EXPECT_GT(d->edge_points.size(), 50u);
}

TEST(RacketDetector, OverlapDegreeOfAnExactOutlineIsHigh) {
  std::vector<Eigen::Vector2f> outline;
  cv::Mat m(200, 200, CV_8U, cv::Scalar(0));
  cv::ellipse(m, cv::RotatedRect({100.f, 100.f}, {120.f, 80.f}, 30.f), cv::Scalar(255), cv::FILLED);
  std::vector<std::vector<cv::Point>> contours;
  cv::findContours(m, contours, cv::RETR_EXTERNAL, cv::CHAIN_APPROX_NONE);
  for (const cv::Point& p : contours[0]) outline.emplace_back(p.x, p.y);
  const double on = OverlapDegree(outline, {100.0, 100.0}, 60.0, 40.0, 30.0 * CV_PI / 180.0);
  const double off = OverlapDegree(outline, {103.0, 100.0}, 60.0, 40.0, 30.0 * CV_PI / 180.0);
  EXPECT_GT(on, 0.4);
  EXPECT_LT(off, on);
}

TEST(RacketDetector, OptionsAndFormatsAreChecked) {
  RacketDetectorOptions bad;
  bad.aspect_max = 0.1;
  const auto r = RacketDetector::Create(bad, PixelFormat::kBgr8, 640, 512, 700.0);
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.status().field(), "aspect_max");
  const auto mono =
      RacketDetector::Create(RacketDetectorOptions{}, PixelFormat::kMono8, 640, 512, 700.0);
  ASSERT_FALSE(mono.ok());
  EXPECT_NE(mono.status().message().find("mono8"), std::string::npos);
}

}  // namespace
}  // namespace ttv::racket
