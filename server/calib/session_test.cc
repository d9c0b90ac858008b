#include <gtest/gtest.h>

#include <chrono>
#include <thread>

#include <nlohmann/json.hpp>

#include "calib/session.h"
#include "core/file_util.h"
#include "sim/simulator.h"

namespace ttv::calib {
namespace {

// A simulated calibration scene, rendered frame set by frame set.
std::unique_ptr<sim::Simulator> MakeSimulator(const std::string& scenario, int width, int height,
                                              const std::vector<std::string>& cameras, int intrinsics_views) {
  Result<sim::SimulatorOptions> options = sim::LoadScenario(scenario, ResolveConfigPath("config/scenarios"));
  TTV_CHECK(options.ok()) << options.status().ToString();
  options->rig.image_width = width;
  options->rig.image_height = height;
  options->rig.frame_rate = 10.0;
  options->scene.board_cameras = cameras;
  options->scene.intrinsics_views = intrinsics_views;
  options->scene.duration_s = 0.0;  // as long as the plan
  Result<std::unique_ptr<sim::Simulator>> simulator = sim::Simulator::Create(*options);
  TTV_CHECK(simulator.ok()) << simulator.status().ToString();
  return std::move(simulator).value();
}

// Offers every frame set and waits for the session to look at each (a live source would skip
// the ones the worker is too busy for).
void Feed(const sim::Simulator& simulator, CalibrationSession* session) {
  for (uint64_t f = 0; f < simulator.num_frames(); ++f) {
    sim::FrameSet rendered = simulator.Render(f);
    SourceFrameSet set;
    set.frame = f;
    set.images = rendered.images;
    set.timestamps_ns = rendered.timestamps_ns;
    const uint64_t examined = session->progress().frame_sets_examined;
    session->Offer(set);
    for (int i = 0; i < 5000 && session->progress().frame_sets_examined == examined; ++i) {
      std::this_thread::sleep_for(std::chrono::milliseconds(1));
    }
  }
}

SessionProgress WaitSolved(const CalibrationSession& session) {
  for (int i = 0; i < 600; ++i) {
    const SessionProgress p = session.progress();
    if (p.state != SessionState::kSolving) return p;
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
  }
  return session.progress();
}

TEST(Session, IntrinsicsFromTheLiveBoardWithoutHelp) {
  const std::unique_ptr<sim::Simulator> simulator = MakeSimulator("calibration_intrinsics", 480, 384, {"cam0"}, 12);
  SessionOptions options;
  options.mode = SessionMode::kIntrinsics;
  options.cameras = {"cam0"};
  options.intrinsics_views = 8;
  options.intrinsics_coverage = 0.4;
  Rig start = simulator->rig();
  start.cameras[0].model.fx *= 1.05;  // a poor guess
  start.cameras[0].model.fy *= 1.05;
  Result<std::unique_ptr<CalibrationSession>> session = CalibrationSession::Create("s1", options, start);
  ASSERT_TRUE(session.ok()) << session.status().ToString();
  int updates = 0;
  (*session)->SetListener([&](const SessionProgress&) { ++updates; });
  Feed(*simulator, session->get());
  SessionProgress p = (*session)->progress();
  ASSERT_EQ(p.cameras.size(), 1u);
  EXPECT_EQ(p.step, SessionStep::kDone) << p.message;
  EXPECT_GE(p.cameras[0].views, 8);
  EXPECT_GE(p.cameras[0].coverage, 0.4);
  EXPECT_GT(p.cameras[0].rms_px, 0.0);
  EXPECT_LT(p.cameras[0].rms_px, 0.3);
  EXPECT_GT(updates, 0);
  ASSERT_TRUE((*session)->Solve().ok());
  p = WaitSolved(**session);
  ASSERT_EQ(p.state, SessionState::kSolved) << p.message;
  Result<SessionSolution> solution = (*session)->solution();
  ASSERT_TRUE(solution.ok());
  const CameraModel& truth = simulator->rig().cameras[0].model;
  const CameraModel& solved = solution->rig.cameras[0].model;
  EXPECT_NEAR(solved.fx / truth.fx, 1.0, 0.003);
  EXPECT_NEAR(solved.cx, truth.cx, 2.0);
  EXPECT_NEAR(solved.cy, truth.cy, 2.0);
  // Other cameras and every pose are untouched.
  EXPECT_EQ(solution->rig.cameras[1].model.fx, start.cameras[1].model.fx);
  EXPECT_EQ(solved.translation_cam_from_table, start.cameras[0].model.translation_cam_from_table);
  const nlohmann::json report = nlohmann::json::parse(solution->report_json);
  EXPECT_EQ(report["intrinsics"][0]["camera"], "cam0");
  EXPECT_TRUE((*session)->MarkApplied().ok());
  EXPECT_EQ((*session)->progress().state, SessionState::kApplied);
  EXPECT_FALSE((*session)->Solve().ok());
}

TEST(Session, TableRegisteredFromTheBoardLaidAtThePlacements) {
  const std::unique_ptr<sim::Simulator> simulator = MakeSimulator("calibration_table", 1280, 1024, {}, 14);
  SessionOptions options;
  options.mode = SessionMode::kTable;
  options.table_views = 2;
  // The true calibration, the table moved under it by 5 cm and 2 degrees.
  Rig start = simulator->rig();
  Eigen::Isometry3d old_from_new = Eigen::Isometry3d::Identity();
  old_from_new.linear() = Eigen::AngleAxisd(2.0 * M_PI / 180, Eigen::Vector3d(0.2, 0.3, 1).normalized()).toRotationMatrix();
  old_from_new.translation() = Eigen::Vector3d(0.05, -0.02, 0.01);
  for (RigCamera& c : start.cameras) {
    Eigen::Isometry3d cam_from_table = Eigen::Isometry3d::Identity();
    cam_from_table.linear() = c.model.rotation_cam_from_table;
    cam_from_table.translation() = c.model.translation_cam_from_table;
    const Eigen::Isometry3d moved = cam_from_table * old_from_new;
    c.model.rotation_cam_from_table = moved.linear();
    c.model.translation_cam_from_table = moved.translation();
  }
  Result<std::unique_ptr<CalibrationSession>> session = CalibrationSession::Create("s2", options, start);
  ASSERT_TRUE(session.ok()) << session.status().ToString();
  Feed(*simulator, session->get());
  SessionProgress p = (*session)->progress();
  EXPECT_EQ(p.step, SessionStep::kDone) << p.message;
  ASSERT_EQ(p.placement_views.size(), 1u);
  EXPECT_GE(p.placement_views[0], 2);
  ASSERT_TRUE((*session)->Solve().ok());
  p = WaitSolved(**session);
  ASSERT_EQ(p.state, SessionState::kSolved) << p.message;
  Result<SessionSolution> solution = (*session)->solution();
  ASSERT_TRUE(solution.ok());
  for (const CameraTruthError& e : CompareToTruth(solution->rig, simulator->rig())) {
    // The whole rig moves rigidly; its poses relative to each other were the truth here.
    EXPECT_LT(e.rotation_deg, 0.05) << e.name;
    EXPECT_LT(e.centre_m, 0.005) << e.name;
  }
}

TEST(Session, CaptureWithoutFramesOrBoardSaysWhy) {
  const std::unique_ptr<sim::Simulator> simulator = MakeSimulator("calibration_intrinsics", 320, 256, {"cam0"}, 4);
  SessionOptions options;
  options.mode = SessionMode::kIntrinsics;
  options.auto_capture = false;
  options.board = SimCharuco();  // not the board the scene shows (its checkerboard)
  Result<std::unique_ptr<CalibrationSession>> session = CalibrationSession::Create("s3", options, simulator->rig());
  ASSERT_TRUE(session.ok());
  Result<std::vector<std::string>> none = (*session)->Capture(0.2);
  ASSERT_FALSE(none.ok());
  EXPECT_EQ(none.status().code(), StatusCode::kUnavailable);
  std::thread feeder([&] {
    for (int i = 0; i < 50; ++i) {
      sim::FrameSet rendered = simulator->Render(static_cast<uint64_t>(i));
      SourceFrameSet set;
      set.images = rendered.images;
      set.timestamps_ns = rendered.timestamps_ns;
      (*session)->Offer(set);
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
  });
  Result<std::vector<std::string>> missed = (*session)->Capture(2.0);
  feeder.join();

  ASSERT_FALSE(missed.ok());
  EXPECT_NE(missed.status().message().find("not found"), std::string::npos) << missed.status().ToString();
  EXPECT_EQ(missed.status().code(), StatusCode::kFailedPrecondition);
  ASSERT_TRUE((*session)->Solve().ok());
  const SessionProgress p = WaitSolved(**session);
  EXPECT_EQ(p.state, SessionState::kFailed);
  EXPECT_NE(p.message.find("no views"), std::string::npos) << p.message;
  EXPECT_FALSE((*session)->solution().ok());
  (*session)->Cancel();
  EXPECT_EQ((*session)->progress().state, SessionState::kCancelled);
}

TEST(Session, BadOptionsNameTheField) {
  Rig rig;
  RigCamera c;
  c.model.name = "cam0";
  c.model.image_width = 640;
  c.model.image_height = 512;
  c.model.fx = c.model.fy = 500;
  c.model.cx = 320;
  c.model.cy = 256;
  rig.cameras.push_back(c);
  SessionOptions options;
  options.cameras = {"cam7"};
  Result<std::unique_ptr<CalibrationSession>> s = CalibrationSession::Create("x", options, rig);
  ASSERT_FALSE(s.ok());
  EXPECT_NE(s.status().ToString().find("cam7"), std::string::npos);
  options.cameras.clear();
  options.mode = SessionMode::kExtrinsics;
  s = CalibrationSession::Create("x", options, rig);
  ASSERT_FALSE(s.ok());
  EXPECT_NE(s.status().ToString().find("two or more"), std::string::npos);
  options.mode = SessionMode::kIntrinsics;
  options.intrinsics_views = 2;
  s = CalibrationSession::Create("x", options, rig);
  ASSERT_FALSE(s.ok());
  EXPECT_EQ(s.status().field(), "intrinsics_views");
  SessionMode mode;
  EXPECT_TRUE(ParseSessionMode("table", &mode));
  EXPECT_EQ(mode, SessionMode::kTable);
  EXPECT_FALSE(ParseSessionMode("sideways", &mode));
}

}  // namespace
}  // namespace ttv::calib
