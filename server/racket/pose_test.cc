// The racket's pose from rendered static poses (the racket_poses scenario) through the detector
// and the pose fit, compared with the scene's truth; and the paper's matching on its own.
#include "racket/pose.h"

#include <gtest/gtest.h>

#include <cstdlib>
#include <numbers>

#include "racket/detector.h"
#include "sim/simulator.h"

namespace ttv::racket {
namespace {

struct PoseErrors {
  int poses = 0, found = 0, paper_ok = 0, tip_known = 0, tip_right = 0;
  std::vector<double> position_mm, normal_deg, paper_position_mm, paper_normal_deg;
};

double Mean(const std::vector<double>& v) {
  double s = 0.0;
  for (double x : v) s += x;
  return v.empty() ? 0.0 : s / static_cast<double>(v.size());
}
double Max(const std::vector<double>& v) {
  return v.empty() ? 0.0 : *std::max_element(v.begin(), v.end());
}

double AngleDeg(const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
  return std::acos(std::clamp(a.normalized().dot(b.normalized()), -1.0, 1.0)) * 180.0 /
         std::numbers::pi;
}

// Renders `poses` static poses at `width` (the racket drawn with `look`, sim/racket_look.h) and
// estimates each from the racket cameras.
PoseErrors RunStaticPoses(int width, int poses, bool noise, const std::string& look = "nominal") {
  sim::SimulatorOptions options;
  options.scene.type = sim::ScenarioType::kRacketPoses;
  options.scene.racket_poses = poses;
  options.scene.pose_hold_s = 0.2;
  options.scene.duration_s = poses * 0.2;
  options.scene.seed = 4;
  options.rig.image_width = width;
  options.rig.image_height = width * 4 / 5;
  options.render.noise = noise;
  options.scene.racket_looks = {look};
  const auto simulator = std::move(sim::Simulator::Create(options)).value();
  const Rig& rig = simulator->rig();
  std::vector<size_t> cameras;
  std::vector<std::unique_ptr<RacketDetector>> detectors;
  RacketDetectorOptions detector_options;
  for (size_t i = 0; i < rig.cameras.size(); ++i) {
    if (!rig.cameras[i].SeesRacket()) continue;
    cameras.push_back(i);
    const CameraModel& m = rig.cameras[i].model;
    detectors.push_back(std::move(RacketDetector::Create(detector_options, PixelFormat::kBgr8,
                                                         m.image_width, m.image_height, m.fx))
                            .value());
  }
  PoseErrors errors;
  const RacketPoseOptions pose_options;
  for (int k = 0; k < poses; ++k) {
    const uint64_t frame = static_cast<uint64_t>(k * 30 + 15);
    const sim::FrameSet set = simulator->Render(frame);
    std::vector<std::optional<RacketImageDetection>> found(cameras.size());
    std::vector<RacketView> views;
    for (size_t c = 0; c < cameras.size(); ++c) {
      found[c] = detectors[c]->Detect(set.images[cameras[c]], std::nullopt);
    }
    for (size_t c = 0; c < cameras.size(); ++c) {
      if (!found[c]) continue;
      RacketView v;
      v.camera = &rig.cameras[cameras[c]].model;
      v.timestamp_ns = set.timestamps_ns[cameras[c]];
      v.exposure_s = rig.cameras[cameras[c]].exposure_s;
      v.detection = &*found[c];
      v.image = &set.images[cameras[c]];
      v.detector = detectors[c].get();
      views.push_back(v);
    }
    ++errors.poses;
    const std::optional<RacketPoseEstimate> pose =
        EstimateRacketPose(pose_options, views, std::nullopt);
    if (!pose) continue;
    ++errors.found;
    const double t = 1e-9 * static_cast<double>(pose->timestamp_ns - options.start_time_ns);
    const sim::RacketState truth = *simulator->scene().At(t).racket;
    errors.position_mm.push_back(1e3 * (pose->position - truth.position).norm());
    errors.normal_deg.push_back(AngleDeg(pose->normal, truth.normal()));
    if (pose->tip_known) {
      ++errors.tip_known;
      if (pose->axis.dot(truth.tip_direction()) > 0.9) ++errors.tip_right;
    }
    if (pose->paper.ok) {
      ++errors.paper_ok;
      errors.paper_position_mm.push_back(1e3 * (pose->paper.position - truth.position).norm());
      errors.paper_normal_deg.push_back(AngleDeg(pose->paper.normal, truth.normal()));
    }
  }
  std::printf(
      "static poses (%s) at %d px: found %d/%d, position mean %.2f max %.2f mm, normal mean %.2f max "
      "%.2f deg; "
      "tip known %d right %d; paper ok %d: %.2f mm %.2f deg\n",
      look.c_str(), width, errors.found, errors.poses, Mean(errors.position_mm), Max(errors.position_mm),
      Mean(errors.normal_deg), Max(errors.normal_deg), errors.tip_known, errors.tip_right,
      errors.paper_ok, Mean(errors.paper_position_mm), Mean(errors.paper_normal_deg));
  return errors;
}

// The black side: the same outlines read as the black silhouette give the normal turned away
// from the cameras (out of the red face, which they do not see) and a low confidence.
TEST(RacketPose, BlackSideTurnsTheNormalAway) {
  sim::SimulatorOptions options;
  options.scene.type = sim::ScenarioType::kRacketPoses;
  options.scene.duration_s = 0.4;
  options.rig.image_width = 640;
  options.rig.image_height = 512;
  const auto simulator = std::move(sim::Simulator::Create(options)).value();
  const Rig& rig = simulator->rig();
  const sim::FrameSet set = simulator->Render(10);
  std::vector<std::unique_ptr<RacketDetector>> detectors;
  std::vector<RacketImageDetection> found;
  std::vector<RacketView> views;
  for (size_t i = 0; i < rig.cameras.size(); ++i) {
    if (!rig.cameras[i].SeesRacket()) continue;
    const CameraModel& m = rig.cameras[i].model;
    detectors.push_back(std::move(RacketDetector::Create({}, PixelFormat::kBgr8, m.image_width, m.image_height, m.fx)).value());
    found.push_back(*detectors.back()->Detect(set.images[i], std::nullopt));
  }
  size_t k = 0;
  for (size_t i = 0; i < rig.cameras.size(); ++i) {
    if (!rig.cameras[i].SeesRacket()) continue;
    views.push_back({&rig.cameras[i].model, set.timestamps_ns[i], 0.004, &found[k++], nullptr, PixelFormat::kBgr8, nullptr});
  }
  const RacketPoseOptions o;
  const auto red = EstimateRacketPose(o, views, std::nullopt, false);
  const auto black = EstimateRacketPose(o, views, std::nullopt, true);
  ASSERT_TRUE(red && black);
  EXPECT_NEAR(red->normal.dot(black->normal), -1.0, 1e-6);
  EXPECT_NEAR((red->position - black->position).norm(), 0.0, 1e-6);
  EXPECT_TRUE(black->black);
  EXPECT_LT(black->confidence, 0.5f * red->confidence);
  const double t = 1e-9 * static_cast<double>(red->timestamp_ns - options.start_time_ns);
  EXPECT_GT(red->normal.dot(simulator->scene().At(t).racket->normal()), 0.99);
}

TEST(RacketPose, StaticPosesFromRenderedImages) {
  const char* dev = std::getenv("TTV_RACKET_DEV");
  const int width = dev != nullptr ? 1280 : 640;
  const int poses = dev != nullptr ? 50 : 12;
  const PoseErrors e = RunStaticPoses(width, poses, true);
  // Floors well below the measured figures (README): at 640 px, 1 px is about 7 mm.
  EXPECT_GE(e.found, poses - 1);
  EXPECT_LT(Mean(e.position_mm), 4.0);
  EXPECT_LT(Mean(e.normal_deg), 2.5);
  EXPECT_GE(e.tip_right, e.tip_known - 1);
  EXPECT_GE(e.paper_ok, poses / 2);
}

// Blades of other shapes and sizes than the model's: the fit's scale and aspect take them
// (with one scale only, a round blade's normal was 10 degrees off).
TEST(RacketPose, OtherBladeShapesAndSizes) {
  for (const char* look : {"blade_round", "blade_small", "blade_large"}) {
    const PoseErrors e = RunStaticPoses(640, 8, true, look);
    EXPECT_GE(e.found, 7) << look;
    EXPECT_LT(Mean(e.position_mm), 4.0) << look;
    EXPECT_LT(Mean(e.normal_deg), 2.5) << look;
  }
}

// Two racket views of one rendered static pose (640 px), their detections kept alive.
struct RenderedViews {
  std::unique_ptr<sim::Simulator> simulator;
  std::vector<std::unique_ptr<RacketDetector>> detectors;
  std::vector<RacketImageDetection> found;
  std::vector<RacketView> views;
  sim::RacketState truth;
};

RenderedViews RenderViews(const std::string& look = "nominal") {
  RenderedViews r;
  sim::SimulatorOptions options;
  options.scene.type = sim::ScenarioType::kRacketPoses;
  options.scene.duration_s = 0.4;
  options.scene.racket_looks = {look};
  options.rig.image_width = 640;
  options.rig.image_height = 512;
  r.simulator = std::move(sim::Simulator::Create(options)).value();
  const Rig& rig = r.simulator->rig();
  const sim::FrameSet set = r.simulator->Render(10);
  r.found.reserve(rig.cameras.size());
  for (size_t i = 0; i < rig.cameras.size(); ++i) {
    if (!rig.cameras[i].SeesRacket()) continue;
    const CameraModel& m = rig.cameras[i].model;
    r.detectors.push_back(std::move(RacketDetector::Create({}, PixelFormat::kBgr8, m.image_width, m.image_height, m.fx)).value());
    r.found.push_back(*r.detectors.back()->Detect(set.images[i], std::nullopt));
    r.views.push_back({&m, set.timestamps_ns[i], 0.004, &r.found.back(), nullptr, PixelFormat::kBgr8, nullptr});
  }
  r.truth = *r.simulator->scene().At(1e-9 * static_cast<double>(set.timestamps_ns[0] - options.start_time_ns)).racket;
  return r;
}

// The paper's matching stands in when the model fit is rejected: near the track's prediction,
// or without a track when it has twice the inliers; never when switched off or far from the
// prediction.
TEST(RacketPose, PaperMatchingWhenTheFitIsRejected) {
  const RenderedViews r = RenderViews();
  RacketPoseOptions o;
  const auto fit = EstimateRacketPose(o, r.views, std::nullopt);
  ASSERT_TRUE(fit);
  EXPECT_EQ(fit->method, RacketPoseMethod::kModelFit);
  ASSERT_TRUE(fit->paper.ok);
  o.max_rms_px = 1e-3;  // no fit passes
  RacketPrior prior;
  prior.position = r.truth.position;
  prior.normal = r.truth.normal();
  const auto paper = EstimateRacketPose(o, r.views, prior);
  ASSERT_TRUE(paper);
  EXPECT_EQ(paper->method, RacketPoseMethod::kPaperMatching);
  EXPECT_LT((paper->position - r.truth.position).norm(), 0.01);
  EXPECT_GT(paper->normal.dot(r.truth.normal()), std::cos(5.0 * std::numbers::pi / 180.0));
  EXPECT_LT(paper->confidence, fit->confidence);
  EXPECT_GT(paper->position_covariance.trace(), fit->position_covariance.trace());
  EXPECT_EQ(std::count(paper->used.begin(), paper->used.end(), true), 2);
  // Far from the prediction: nothing.
  RacketPrior far = prior;
  far.position += Eigen::Vector3d(0.1, 0.0, 0.0);
  EXPECT_FALSE(EstimateRacketPose(o, r.views, far).has_value());
  o.paper_fallback = false;
  EXPECT_FALSE(EstimateRacketPose(o, r.views, prior).has_value());
}

// A track whose tip is off by 90 degrees (a fit that once took the axes for each other) does not
// hand that on: the fit starts from the axis the outline prefers.
TEST(RacketPose, TrackedTipTurnedBy90DegreesIsNotHandedOn) {
  const RenderedViews r = RenderViews();
  RacketPoseOptions o;
  o.find_handle = false;  // the axis from the outline and the track alone
  const Eigen::Vector3d tip = r.truth.tip_direction();
  RacketPrior prior;
  prior.position = r.truth.position;
  prior.normal = r.truth.normal();
  prior.tip = tip;
  const auto right = EstimateRacketPose(o, r.views, prior);
  ASSERT_TRUE(right);
  EXPECT_GT(std::abs(right->axis.dot(tip)), std::cos(5.0 * std::numbers::pi / 180.0));
  prior.tip = prior.normal.cross(tip).normalized();  // turned by 90 degrees in the blade's plane
  const auto turned = EstimateRacketPose(o, r.views, prior);
  ASSERT_TRUE(turned);
  EXPECT_GT(std::abs(turned->axis.dot(tip)), std::cos(5.0 * std::numbers::pi / 180.0));
  EXPECT_NEAR(turned->aspect, right->aspect, 0.01);
}

// The shape learner: only confident, slow poses of the coloured face from the model fit count;
// once shape_min_poses are in, the fit's priors are centred on the learnt scale and aspect.
TEST(RacketPose, ShapeLearntFromConfidentPoses) {
  RacketPoseOptions o;
  o.learn_shape = true;
  o.shape_min_poses = 5;
  RacketShapeLearner learner(o);
  RacketPoseEstimate e;
  e.num_cameras = 2;
  e.rms_px = 0.3;
  e.scale = 0.9;
  e.aspect = 0.04;
  RacketPoseEstimate fast = e, rough = e, black = e, paper = e;
  rough.rms_px = 1.0;
  black.black = true;
  paper.method = RacketPoseMethod::kPaperMatching;
  for (int i = 0; i < 10; ++i) {
    learner.Add(fast, 3.0);
    learner.Add(rough, 0.1);
    learner.Add(black, 0.1);
    learner.Add(paper, 0.1);
  }
  EXPECT_EQ(learner.poses(), 0);
  EXPECT_DOUBLE_EQ(learner.Apply(o).scale_prior, 1.0);
  for (int i = 0; i < 4; ++i) learner.Add(e, 0.1);
  EXPECT_FALSE(learner.learnt());
  EXPECT_DOUBLE_EQ(learner.Apply(o).scale_prior, 1.0);
  learner.Add(e, 0.1);
  ASSERT_TRUE(learner.learnt());
  const RacketPoseOptions applied = learner.Apply(o);
  EXPECT_NEAR(applied.scale_prior, 0.9, 1e-9);
  EXPECT_NEAR(applied.aspect_prior, 0.04, 1e-9);
  EXPECT_NEAR(learner.shape().semi_along_m, o.rubber_semi_along_m * 0.9 * 1.04, 1e-12);
  EXPECT_NEAR(learner.shape().semi_across_m, o.rubber_semi_across_m * 0.9 * 0.96, 1e-12);
  EXPECT_EQ(learner.shape().poses, 5);
  o.learn_shape = false;
  RacketShapeLearner off(o);
  for (int i = 0; i < 10; ++i) off.Add(e, 0.1);
  EXPECT_DOUBLE_EQ(off.Apply(o).scale_prior, 1.0);
}

// Fits that took the blade's axes for each other (the outline turned by 90 degrees, an aspect
// near -0.2) do not move the learnt shape while they are the fewer; the memory forgets the old.
TEST(RacketPose, LearntShapeIgnoresTurnedFitsAndForgets) {
  RacketPoseOptions o;
  o.shape_min_poses = 5;
  o.shape_memory = 20;
  RacketShapeLearner learner(o);
  RacketPoseEstimate e;
  e.num_cameras = 2;
  e.rms_px = 0.3;
  e.scale = 1.02;
  e.aspect = 0.01;
  RacketPoseEstimate turned = e;
  turned.scale = 1.1;
  turned.aspect = -0.2;
  for (int i = 0; i < 12; ++i) learner.Add(e, 0.1);
  for (int i = 0; i < 8; ++i) learner.Add(turned, 0.1);
  EXPECT_NEAR(learner.aspect(), 0.01, 1e-12);
  EXPECT_NEAR(learner.scale(), 1.02, 1e-12);
  // A new racket: after the memory has turned over, its shape.
  RacketPoseEstimate other = e;
  other.aspect = 0.05;
  for (int i = 0; i < 20; ++i) learner.Add(other, 0.1);
  EXPECT_NEAR(learner.aspect(), 0.05, 1e-12);
  EXPECT_EQ(learner.poses(), 40);
}

// A small blade: a tight prior at the model's size pulls the fit towards 88 x 73 mm; centred on
// the learnt shape (what a weak prior's fit gave) it does not.
TEST(RacketPose, LearntShapeCentresThePrior) {
  const RenderedViews r = RenderViews("blade_small");
  RacketPoseOptions o;
  const auto learnt = EstimateRacketPose(o, r.views, std::nullopt);
  ASSERT_TRUE(learnt);
  o.scale_prior_sigma = o.aspect_prior_sigma = 0.01;
  const auto model = EstimateRacketPose(o, r.views, std::nullopt);
  o.scale_prior = learnt->scale;
  o.aspect_prior = learnt->aspect;
  const auto centred = EstimateRacketPose(o, r.views, std::nullopt);
  ASSERT_TRUE(model && centred);
  // blade_small's rubber: 76 x 72 mm less the 2 mm wooden edge.
  auto size_error = [&](const RacketPoseEstimate& e) {
    return std::hypot(o.rubber_semi_along_m * e.scale * (1.0 + e.aspect) - 0.0760 * 0.977,
                      o.rubber_semi_across_m * e.scale * (1.0 - e.aspect) - 0.0720 * 0.977);
  };
  EXPECT_LT(size_error(*centred), 0.002);
  EXPECT_LT(size_error(*centred), 0.5 * size_error(*model));
  EXPECT_LT((centred->position - r.truth.position).norm(), 0.003);
}

}  // namespace
}  // namespace ttv::racket
