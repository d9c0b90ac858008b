#include "sim/scene.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cstdio>
#include <map>

#include "sim/rig_presets.h"
#include "sim/stroke.h"
#include "stroke/contact.h"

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
      if (stroke.planned == stroke.type) {
        EXPECT_LT(n.z(), 0.0);  // closed face
      }
      break;
    case StrokeType::kBackSpin:
      EXPECT_LT(v.z(), -0.2);
      EXPECT_GT(v.x(), 0.3);
      if (stroke.planned == stroke.type) {
        EXPECT_GT(n.z(), 0.0);  // open face
      }
      break;
  }
  EXPECT_GT(n.x(), 0.3) << "the red face looks towards the robot";
}

TEST(Scene, StrokesAreBalancedAndMoveAsTheirTypeSays) {
  const Result<Scene> scene = Scene::Build(Options(ScenarioType::kStrokes, 40.0));
  ASSERT_TRUE(scene.ok()) << scene.status().ToString();
  std::map<StrokeType, int> counts;
  for (const Stroke& stroke : scene->strokes()) {
    ++counts[stroke.planned];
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

// Every player style (issue 27): strokes labelled by CONTRACTS.md's definitions applied to the
// motion at the contact, most of them the type they were drawn for, and the styles differ in
// the way they were made to (speed, swing length, grip, hand).
TEST(Scene, EveryStyleLabelsItsStrokesByTheDefinitions) {
  std::map<std::string, std::pair<double, double>> speed_range;
  for (const std::string& style : PlayerStyleNames()) {
    SceneOptions options = Options(ScenarioType::kStrokes, 30.0, 5);
    options.player = style;
    const Result<Scene> scene = Scene::Build(options);
    ASSERT_TRUE(scene.ok()) << style << ": " << scene.status().ToString();
    ASSERT_GE(scene->strokes().size(), 12u) << style;
    int as_planned = 0, penhold = 0, left = 0;
    double lo = 1e9, hi = 0.0;
    for (const Stroke& stroke : scene->strokes()) {
      const RacketState at = stroke.At(stroke.contact_time_s);
      EXPECT_EQ(static_cast<int>(stroke.type), stroke::DefinedStrokeType(stroke::ContactOptions{}, at.velocity))
          << style << " at " << stroke.contact_time_s;
      ExpectMotionMatchesType(stroke);
      as_planned += stroke.type == stroke.planned ? 1 : 0;
      penhold += stroke.grip == Grip::kPenhold ? 1 : 0;
      left += stroke.left_handed ? 1 : 0;
      lo = std::min(lo, stroke.speed_mps);
      hi = std::max(hi, stroke.speed_mps);
      // The swing stays continuous: no jump between two samples 5 ms apart.
      for (double t = stroke.start_time_s(); t < stroke.end_time_s(); t += 0.005) {
        EXPECT_LT((stroke.At(t + 0.005).position - stroke.At(t).position).norm(), 0.06) << style;
      }
    }
    EXPECT_GE(as_planned, 0.85 * static_cast<double>(scene->strokes().size())) << style;
    if (style == "penhold") {
      EXPECT_EQ(penhold, static_cast<int>(scene->strokes().size()));
    }
    if (style == "lefty") {
      EXPECT_EQ(left, static_cast<int>(scene->strokes().size()));
    }
    speed_range[style] = {lo, hi};
  }
  EXPECT_LT(speed_range["veteran"].second, speed_range["looper"].second);
  EXPECT_FALSE(MakePlayerProfile("robot").ok());
  EXPECT_NE(MakePlayerProfile("robot").status().message().find("veteran"), std::string::npos);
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
  SceneOptions board_options = Options(ScenarioType::kCalibrationBoard, 5.0);
  const Rig rig = MakePresetRig(RigPresetOptions()).value();
  for (const RigCamera& camera : rig.cameras) board_options.cameras.push_back(camera.model);
  const Result<Scene> board = Scene::Build(board_options);
  ASSERT_TRUE(board.ok()) << board.status().ToString();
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

namespace ttv::sim {
namespace {

// Calibration scenes on the corners4 rig at 1280x1024.
SceneOptions CalibrationOptions(CalibrationMode mode, BoardType board = BoardType::kCheckerboard) {
  SceneOptions options;
  options.type = ScenarioType::kCalibrationBoard;
  options.duration_s = 0.0;  // as long as the plan
  options.seed = 5;
  options.board = board;
  options.calibration_mode = mode;
  const Rig rig = MakePresetRig(RigPresetOptions()).value();
  for (const RigCamera& camera : rig.cameras) options.cameras.push_back(camera.model);
  return options;
}

// The pose held over a plan row (the same at its start and end).
BoardPose HeldPose(const Scene& scene, const CalibrationPlanRow& row) {
  const BoardPose a = *scene.At(row.start_s).board, b = *scene.At(row.end_s - 1e-6).board;
  EXPECT_EQ(a.position, b.position);
  EXPECT_EQ(a.table_from_board.coeffs(), b.table_from_board.coeffs());
  return *scene.At(0.5 * (row.start_s + row.end_s)).board;
}

TEST(CalibrationScene, IntrinsicsPosesFillTheirCameraAndStayInside) {
  for (const BoardType type : {BoardType::kCheckerboard, BoardType::kCharuco}) {
    const Result<Scene> scene =
        Scene::Build(CalibrationOptions(CalibrationMode::kIntrinsics, type));
    ASSERT_TRUE(scene.ok()) << scene.status().ToString();
    const std::vector<CameraModel>& cameras = scene->options().cameras;
    std::vector<int> views(cameras.size(), 0);
    std::vector<double> min_width(cameras.size(), 1.0), max_width(cameras.size(), 0.0);
    std::vector<std::array<int, 9>> cells(cameras.size(), std::array<int, 9>{});
    for (const CalibrationPlanRow& row : scene->calibration_plan()) {
      ASSERT_EQ(row.step, CalibrationStep::kIntrinsics);
      ASSERT_GE(row.camera, 0);
      const CameraModel& camera = cameras[static_cast<size_t>(row.camera)];
      const BoardPose pose = HeldPose(*scene, row);
      const BoardView view = ViewBoard(camera, pose);
      EXPECT_TRUE(view.inside_image && view.printed_side && view.unoccluded) << camera.name;
      EXPECT_GE(view.width_fraction, 0.35) << camera.name;
      EXPECT_LE(view.width_fraction, 0.70) << camera.name;
      min_width[static_cast<size_t>(row.camera)] =
          std::min(min_width[static_cast<size_t>(row.camera)], view.width_fraction);
      max_width[static_cast<size_t>(row.camera)] =
          std::max(max_width[static_cast<size_t>(row.camera)], view.width_fraction);
      EXPECT_LE(view.view_angle_rad, 60.0 * M_PI / 180.0) << camera.name;
      EXPECT_TRUE(BoardClearOfTable(pose));
      // Which borders the board reaches (its outline, border included): the 3x3 grid's cell.
      double lo_u = 1e9, hi_u = -1e9, lo_v = 1e9, hi_v = -1e9;
      const double b = pose.margin_m(), x1 = pose.width_m() + b, y1 = pose.height_m() + b;
      for (int k = 0; k < 32; ++k) {
        const double s = (k % 8) / 8.0;
        const Eigen::Vector3d edge[4] = {{-b + s * (x1 + b), -b, 0},
                                         {x1, -b + s * (y1 + b), 0},
                                         {x1 - s * (x1 + b), y1, 0},
                                         {-b, y1 - s * (y1 + b), 0}};
        const Eigen::Vector2d p = *camera.Project(pose.InTable(edge[k / 8]));
        lo_u = std::min(lo_u, p.x());
        hi_u = std::max(hi_u, p.x());
        lo_v = std::min(lo_v, p.y());
        hi_v = std::max(hi_v, p.y());
      }
      const double w = camera.image_width, h = camera.image_height;
      const int cx = lo_u < 0.045 * w ? 0 : hi_u > 0.955 * w ? 2 : 1;
      const int cy = lo_v < 0.045 * h ? 0 : hi_v > 0.955 * h ? 2 : 1;
      ++cells[static_cast<size_t>(row.camera)][static_cast<size_t>(cy * 3 + cx)];
      ++views[static_cast<size_t>(row.camera)];
    }
    for (size_t c = 0; c < cameras.size(); ++c) {
      EXPECT_EQ(views[c], scene->options().intrinsics_views) << cameras[c].name;
      std::printf("%s %s: board width %.2f-%.2f of the image\n",
                  type == BoardType::kCharuco ? "charuco" : "checkerboard", cameras[c].name.c_str(),
                  min_width[c], max_width[c]);
      for (int cell = 0; cell < 9; ++cell) {
        EXPECT_GE(cells[c][static_cast<size_t>(cell)], 1) << cameras[c].name << " cell " << cell;
      }
    }
  }
}

TEST(CalibrationScene, ExtrinsicsPosesAreSeenByTwoCamerasAndLinkTheRig) {
  const Result<Scene> scene = Scene::Build(CalibrationOptions(CalibrationMode::kExtrinsics));
  ASSERT_TRUE(scene.ok()) << scene.status().ToString();
  const std::vector<CameraModel>& cameras = scene->options().cameras;
  std::vector<int> seen(cameras.size(), 0);
  int ball_and_racket = 0;  // corners4: cam0, cam1 watch the ball, cam2, cam3 the racket
  ASSERT_EQ(static_cast<int>(scene->calibration_plan().size()), scene->options().extrinsics_views);
  for (const CalibrationPlanRow& row : scene->calibration_plan()) {
    ASSERT_EQ(row.step, CalibrationStep::kExtrinsics);
    EXPECT_EQ(row.camera, -1);
    const BoardPose pose = HeldPose(*scene, row);
    EXPECT_TRUE(BoardClearOfTable(pose));
    const Eigen::Vector3d centre = pose.CentreInTable();
    EXPECT_LE(std::abs(centre.x()), 1.6);
    EXPECT_LE(std::abs(centre.y()), 0.7);
    EXPECT_GE(centre.z(), 0.1);
    EXPECT_LE(centre.z(), 0.9);
    int count = 0;
    bool ball = false, racket = false;
    for (size_t c = 0; c < cameras.size(); ++c) {
      const BoardView view = ViewBoard(cameras[c], pose);
      if (!view.whole() || view.view_angle_rad > kExtrinsicsMaxViewAngleRad ||
          view.area_fraction < kExtrinsicsMinAreaFraction) {
        continue;
      }
      ++count;
      ++seen[c];
      (c < 2 ? ball : racket) = true;
    }
    EXPECT_GE(count, 2);
    ball_and_racket += ball && racket;
  }
  for (size_t c = 0; c < cameras.size(); ++c) EXPECT_GE(seen[c], 6) << cameras[c].name;
  EXPECT_GE(ball_and_racket, 6);
}

TEST(CalibrationScene, TablePlacementMatchesTheFormula) {
  SceneOptions options = CalibrationOptions(CalibrationMode::kTable);
  options.cameras.clear();  // the table step needs no cameras
  options.table_placements = {{-0.685, 0.0, 0.0}, {0.685, 0.0, 0.0}, {0.75, -0.2, 30.0}};
  options.board_thickness_m = 0.004;
  const Result<Scene> scene = Scene::Build(options);
  ASSERT_TRUE(scene.ok()) << scene.status().ToString();
  ASSERT_EQ(scene->calibration_plan().size(), 3u);
  for (const CalibrationPlanRow& row : scene->calibration_plan()) {
    ASSERT_EQ(row.step, CalibrationStep::kTable);
    EXPECT_NEAR(row.end_s - row.start_s, 2 * options.board_hold_s, 1e-12);
    const BoardPlacement& placement = options.table_placements[static_cast<size_t>(row.placement)];
    const BoardPose pose = HeldPose(*scene, row);
    // The placement's formula, written out: board x = table x turned by yaw about +z, board
    // z = table -z, y = z x x; the pattern's centre at (x, y, thickness).
    const double yaw = placement.yaw_deg * M_PI / 180.0;
    const Eigen::Vector3d x(std::cos(yaw), std::sin(yaw), 0.0), z(0.0, 0.0, -1.0);
    const Eigen::Vector3d y(std::sin(yaw), -std::cos(yaw), 0.0);
    const Eigen::Matrix3d r = pose.table_from_board.toRotationMatrix();
    EXPECT_LT((r.col(0) - x).norm(), 1e-12);
    EXPECT_LT((r.col(1) - y).norm(), 1e-12);
    EXPECT_LT((r.col(2) - z).norm(), 1e-12);
    const Eigen::Vector3d centre(placement.x_m, placement.y_m, 0.004);
    EXPECT_LT((pose.CentreInTable() - centre).norm(), 1e-12);
    EXPECT_LT((pose.position + 0.3 * x + 0.21 * y - centre).norm(), 1e-12);
    EXPECT_TRUE(BoardClearOfTable(pose));
  }
}

TEST(CalibrationScene, FullPlanFollowsTheTimelineAndNeverCutsTheTable) {
  const SceneOptions options = CalibrationOptions(CalibrationMode::kFull);
  const Result<Scene> scene = Scene::Build(options);
  ASSERT_TRUE(scene.ok()) << scene.status().ToString();
  const std::vector<CalibrationPlanRow>& plan = scene->calibration_plan();
  const size_t cameras = options.cameras.size();
  const size_t intrinsics = cameras * static_cast<size_t>(options.intrinsics_views);
  ASSERT_EQ(plan.size(), intrinsics + options.extrinsics_views + options.table_placements.size());
  const double hold = options.board_hold_s;
  for (size_t i = 0; i < plan.size(); ++i) {
    const CalibrationPlanRow& row = plan[i];
    const CalibrationStep step = i < intrinsics ? CalibrationStep::kIntrinsics
                                 : i < intrinsics + options.extrinsics_views
                                     ? CalibrationStep::kExtrinsics
                                     : CalibrationStep::kTable;
    EXPECT_EQ(row.step, step) << i;
    EXPECT_EQ(row.camera, step == CalibrationStep::kIntrinsics
                              ? static_cast<int>(i / static_cast<size_t>(options.intrinsics_views))
                              : -1);
    EXPECT_EQ(row.placement, step == CalibrationStep::kTable
                                 ? static_cast<int>(i - intrinsics - options.extrinsics_views)
                                 : -1);
    EXPECT_NEAR(row.end_s - row.start_s, step == CalibrationStep::kTable ? 2 * hold : hold, 1e-9);
    HeldPose(*scene, row);
    if (i > 0) {
      // A move between two held poses (longer where the board goes round the table).
      EXPECT_GE(row.start_s - plan[i - 1].end_s, hold - 1e-9);
      const BoardPose moving = *scene->At(plan[i - 1].end_s + 0.5 * hold).board;
      EXPECT_GT((moving.position - scene->At(plan[i - 1].end_s).board->position).norm(), 1e-4);
    }
  }
  EXPECT_NEAR(scene->duration_s(), plan.back().end_s + hold, 1e-9);
  for (double t = 0.0; t < scene->duration_s(); t += 0.01) {
    ASSERT_TRUE(BoardClearOfTable(*scene->At(t).board)) << "t = " << t;
  }
  // A given duration cuts the plan; the same seed gives the same poses.
  SceneOptions cut = options;
  cut.duration_s = plan[3].start_s + 0.1;
  const Result<Scene> short_scene = Scene::Build(cut);
  ASSERT_TRUE(short_scene.ok());
  ASSERT_EQ(short_scene->calibration_plan().size(), 4u);
  EXPECT_NEAR(short_scene->calibration_plan().back().end_s, cut.duration_s, 1e-12);
  EXPECT_EQ(short_scene->At(plan[2].start_s).board->position,
            scene->At(plan[2].start_s).board->position);
}

TEST(CalibrationScene, BadCalibrationOptionsAreRefused) {
  SceneOptions options = CalibrationOptions(CalibrationMode::kIntrinsics);
  options.board_cameras = {"cam7"};
  EXPECT_EQ(Scene::Build(options).status().field(), "board_cameras");
  options.board_cameras = {"cam2"};
  const Result<Scene> one = Scene::Build(options);
  ASSERT_TRUE(one.ok());
  for (const CalibrationPlanRow& row : one->calibration_plan()) EXPECT_EQ(row.camera, 2);
  options.calibration_mode = CalibrationMode::kExtrinsics;
  EXPECT_EQ(Scene::Build(options).status().field(), "board_cameras");  // needs two cameras
  options.board_cameras.clear();
  options.cameras.clear();
  EXPECT_EQ(Scene::Build(options).status().field(), "cameras");
}

}  // namespace
}  // namespace ttv::sim
