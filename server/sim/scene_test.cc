#include "sim/scene.h"

#include <gtest/gtest.h>

#include <map>

#include "sim/rig_presets.h"

namespace ttv::sim {
namespace {

SceneOptions Options(ScenarioType type, double duration, uint64_t seed = 3) {
  SceneOptions options;
  options.type = type;
  options.duration_s = duration;
  options.seed = seed;
  return options;
}

// CONTRACTS.md's stroke definitions, seen from the player facing +x.
void ExpectMotionMatchesType(const Stroke& stroke) {
  const RacketState at = stroke.At(stroke.contact_time_s);
  const Eigen::Vector3d v = at.velocity.normalized();
  const Eigen::Vector3d n = at.normal();
  switch (stroke.type) {
    case StrokeType::kCounterHit:
      EXPECT_GT(v.x(), 0.85);
      break;
    case StrokeType::kLeftSpin:
      EXPECT_GT(v.y(), 0.6);
      break;
    case StrokeType::kRightSpin:
      EXPECT_LT(v.y(), -0.6);
      break;
    case StrokeType::kTopSpin:
      EXPECT_GT(v.z(), 0.3);
      EXPECT_GT(v.x(), 0.3);
      EXPECT_LT(n.z(), 0.0);  // closed face
      break;
    case StrokeType::kBackSpin:
      EXPECT_LT(v.z(), -0.2);
      EXPECT_GT(v.x(), 0.3);
      EXPECT_GT(n.z(), 0.0);  // open face
      break;
  }
  EXPECT_GT(n.x(), 0.3) << "the red face looks towards the robot";
}

TEST(Scene, StrokesAreBalancedAndMoveAsTheirTypeSays) {
  const Result<Scene> scene = Scene::Build(Options(ScenarioType::kStrokes, 40.0));
  ASSERT_TRUE(scene.ok()) << scene.status().ToString();
  std::map<StrokeType, int> counts;
  for (const Stroke& stroke : scene->strokes()) {
    ++counts[stroke.type];
    ExpectMotionMatchesType(stroke);
    // The contact is the swing's peak speed.
    const double contact_speed = stroke.At(stroke.contact_time_s).velocity.norm();
    // (Tremor and the path's curvature add a little: within 5 % and 0.2 m/s.)
    EXPECT_NEAR(contact_speed, stroke.speed_mps, 0.2);
    for (double t = stroke.start_time_s(); t < stroke.end_time_s(); t += 0.005) {
      EXPECT_LE(stroke.At(t).velocity.norm(), 1.05 * contact_speed + 0.2);
    }
  }
  ASSERT_EQ(counts.size(), 5u);
  int lo = 1 << 30, hi = 0;
  for (const auto& [type, count] : counts) {
    lo = std::min(lo, count);
    hi = std::max(hi, count);
  }
  EXPECT_LE(hi - lo, 1);
  EXPECT_GE(lo, 5);
}

TEST(Scene, RallyBallsBounceOnThePlayersHalfAndAreStruckBack) {
  const Result<Scene> scene = Scene::Build(Options(ScenarioType::kRally, 30.0));
  ASSERT_TRUE(scene.ok()) << scene.status().ToString();
  int hits = 0;
  for (const SceneEvent& hit : scene->EventsBetween(0.0, 30.0)) {
    if (hit.type != "hit") continue;
    ++hits;
    EXPECT_LT(hit.position.x(), -1.3);
    const std::optional<BallState> after = scene->At(hit.time_s + 0.01).ball;
    ASSERT_TRUE(after.has_value());
    EXPECT_GT(after->velocity.x(), 0.2) << "struck back towards the robot";
    // Just before: coming from the robot after a bounce on the player's half.
    bool bounced = false;
    for (const SceneEvent& e : scene->EventsBetween(hit.time_s - 0.5, hit.time_s)) {
      bounced |= e.type == "bounce" && e.position.x() < 0.0;
    }
    EXPECT_TRUE(bounced);
  }
  EXPECT_GE(hits, 8);
  EXPECT_EQ(static_cast<size_t>(hits), scene->strokes().size());
}

TEST(Scene, RacketMovesContinuously) {
  const Result<Scene> scene = Scene::Build(Options(ScenarioType::kRally, 12.0));
  ASSERT_TRUE(scene.ok());
  Eigen::Vector3d previous = scene->At(0.0).racket->position;
  for (double t = 0.001; t < 12.0; t += 0.001) {
    const Eigen::Vector3d p = scene->At(t).racket->position;
    EXPECT_LT((p - previous).norm(), 0.02) << "t = " << t;  // < 20 m/s
    previous = p;
  }
}

TEST(Scene, SameSeedSameWorld) {
  const Result<Scene> a = Scene::Build(Options(ScenarioType::kRally, 8.0, 11));
  const Result<Scene> b = Scene::Build(Options(ScenarioType::kRally, 8.0, 11));
  const Result<Scene> c = Scene::Build(Options(ScenarioType::kRally, 8.0, 12));
  ASSERT_TRUE(a.ok() && b.ok() && c.ok());
  for (double t = 0.0; t < 8.0; t += 0.0371) {
    const SceneSample x = a->At(t), y = b->At(t);
    ASSERT_EQ(x.ball.has_value(), y.ball.has_value());
    if (x.ball) {
      EXPECT_EQ(x.ball->position, y.ball->position);
    }
    EXPECT_EQ(x.racket->position, y.racket->position);
  }
  EXPECT_NE(a->EventsBetween(0, 8).size() + 1000 * a->strokes().size(),
            c->EventsBetween(0, 8).size() + 1000 * c->strokes().size() + 1);
}

TEST(Scene, RacketPosesAreStaticAndBoardScenesHaveABoard) {
  SceneOptions options = Options(ScenarioType::kRacketPoses, 1.0);
  options.racket_poses = 50;
  const Result<Scene> poses = Scene::Build(options);
  ASSERT_TRUE(poses.ok());
  EXPECT_NEAR(poses->duration_s(), 1.0, 1e-9);  // as many poses as the duration holds
  options.duration_s = 50 * options.pose_hold_s;
  EXPECT_NEAR(Scene::Build(options)->duration_s(), 50 * options.pose_hold_s, 1e-9);
  const SceneSample a = poses->At(0.05), b = poses->At(0.15);
  EXPECT_EQ(a.racket->position, b.racket->position);
  EXPECT_FALSE(a.body.has_value());
  const Result<Scene> board = Scene::Build(Options(ScenarioType::kCalibrationBoard, 5.0));
  ASSERT_TRUE(board.ok());
  EXPECT_TRUE(board->At(1.0).board.has_value());
  EXPECT_FALSE(board->At(1.0).ball.has_value());
}

TEST(RigPresets, BuildAndScale) {
  RigPresetOptions options;
  for (const char* name : {"corners4", "parallel2"}) {
    options.name = name;
    options.image_width = 320;
    options.image_height = 256;
    const Result<Rig> rig = MakePresetRig(options);
    ASSERT_TRUE(rig.ok()) << rig.status().ToString();
    for (const RigCamera& camera : rig->cameras) {
      // The table centre is in view of every camera.
      const auto pixel = camera.model.Project(Eigen::Vector3d(0.0, 0.0, 0.0));
      ASSERT_TRUE(pixel.has_value()) << camera.model.name;
      EXPECT_TRUE(camera.model.InImage(*pixel)) << camera.model.name;
    }
  }
  options.name = "corners5";
  EXPECT_FALSE(MakePresetRig(options).ok());
  options.name = "corners4";
  options.image_width = 300;
  EXPECT_EQ(MakePresetRig(options).status().field(), "image_width");
}

}  // namespace
}  // namespace ttv::sim

namespace ttv::sim {
namespace {

// The racket's reported velocity is its position's derivative everywhere (strokes, the blends
// between them, the ready pose): the eval's speed bins and the tracker's tests rest on it.
TEST(Scene, RacketVelocityIsThePositionsDerivative) {
  for (const ScenarioType type : {ScenarioType::kRally, ScenarioType::kStrokes}) {
    SceneOptions options;
    options.type = type;
    options.duration_s = 20.0;
    options.seed = 3;
    const Result<Scene> scene = Scene::Build(options);
    ASSERT_TRUE(scene.ok());
    double worst = 0.0;
    for (double t = 0.05; t < 19.9; t += 0.0037) {
      const double h = 1e-5;
      const Eigen::Vector3d p0 = scene->At(t - h).racket->position, p1 = scene->At(t + h).racket->position;
      const Eigen::Vector3d v = scene->At(t).racket->velocity;
      worst = std::max(worst, (v - (p1 - p0) / (2 * h)).norm());
    }
    EXPECT_LT(worst, 0.05) << ScenarioTypeName(type);
  }
}

}  // namespace
}  // namespace ttv::sim
