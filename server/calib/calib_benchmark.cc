// Calibration speed, single-threaded (cv::setNumThreads(1)).
// DetectBoard on simulator-rendered BGR frames of cam0 (corners4 rig) at 1280x1024 and 480x384:
// the board held close in front of the camera (the intrinsics step of a calibration_board scene,
// 35-70 % of the image width; each held pose in turn), and a rally frame without a board (what
// the live session sees most of the time). SolveBundle and CalibrateIntrinsics on a synthetic
// scene (four cameras, ~60 board poses of the simulator's 10x7 checkerboard, 54 corners a view,
// 0.1 px noise; as bundle_test.cc builds them).
// Run: build-bench/server/calib/calib_benchmark.
#include <benchmark/benchmark.h>

#include <cmath>
#include <map>
#include <memory>
#include <opencv2/core/utility.hpp>
#include <random>
#include <utility>

#include "calib/board.h"
#include "calib/calibration.h"
#include "core/test_rigs.h"
#include "sim/simulator.h"

namespace ttv::calib {
namespace {

struct Images {
  std::vector<cv::Mat> with_board;     // cam0, each held intrinsics pose
  std::vector<cv::Mat> without_board;  // cam0, rally frames
};

// cam0's frames of the intrinsics step, one per held pose (first frame inside the interval).
std::vector<cv::Mat> BoardFrames(sim::BoardType type, int width, int height) {
  cv::setNumThreads(1);
  sim::SimulatorOptions options;
  options.name = "calibration_board";
  options.scene.type = sim::ScenarioType::kCalibrationBoard;
  options.scene.calibration_mode = sim::CalibrationMode::kIntrinsics;
  options.scene.board = type;
  options.scene.board_cameras = {"cam0"};
  options.scene.intrinsics_views = 8;
  options.scene.duration_s = 0.0;
  options.scene.seed = 5;
  options.rig.image_width = width;
  options.rig.image_height = height;
  options.rig.frame_rate = 5.0;
  options.render.noise_sigma = 2.0;
  options.time_offset_max_s = 0.0;
  options.timestamp_jitter_s = 0.0;
  const auto simulator = std::move(sim::Simulator::Create(options)).value();
  std::vector<cv::Mat> frames;
  for (const sim::CalibrationPlanRow& row : simulator->scene().calibration_plan()) {
    if (row.step != sim::CalibrationStep::kIntrinsics || row.camera != 0) continue;
    for (uint64_t k = 0; k < simulator->num_frames(); ++k) {
      const std::optional<double> t = simulator->ExposureEnd(0, k);
      if (!t || *t < row.start_s + 0.01 || *t > row.end_s - 0.01) continue;
      frames.push_back(simulator->Render(k).images[0]);
      break;
    }
  }
  return frames;
}

std::vector<cv::Mat> RallyFrames(int width, int height) {
  cv::setNumThreads(1);
  sim::SimulatorOptions options;
  options.scene.type = sim::ScenarioType::kRally;
  options.scene.duration_s = 3.0;
  options.rig.image_width = width;
  options.rig.image_height = height;
  const auto simulator = std::move(sim::Simulator::Create(options)).value();
  std::vector<cv::Mat> frames;
  for (uint64_t k = 150; k < 158; ++k) frames.push_back(simulator->Render(k).images[0]);
  return frames;
}

const std::vector<cv::Mat>& Frames(const std::string& what, int width) {
  static std::map<std::pair<std::string, int>, std::vector<cv::Mat>> cache;
  auto it = cache.find({what, width});
  if (it == cache.end()) {
    const int height = width * 4 / 5;
    std::vector<cv::Mat> frames =
        what == "checkerboard" ? BoardFrames(sim::BoardType::kCheckerboard, width, height)
        : what == "charuco"    ? BoardFrames(sim::BoardType::kCharuco, width, height)
                               : RallyFrames(width, height);
    it = cache.emplace(std::make_pair(what, width), std::move(frames)).first;
  }
  return it->second;
}

// DetectBoard over `frames` in turn; fails the benchmark if the result is not `expect_found`.
void RunDetect(benchmark::State& state,
               const BoardSpec& board,
               const std::vector<cv::Mat>& frames,
               bool expect_found) {
  cv::setNumThreads(1);
  if (frames.empty()) {
    state.SkipWithError("no frames rendered");
    return;
  }
  const BoardDetectorOptions options;
  size_t i = 0, corners = 0, calls = 0;
  for (auto _ : state) {
    const BoardDetection d = DetectBoard(board, options, frames[i]);
    if (d.found() != expect_found) {
      state.SkipWithError(
          (expect_found ? "not found: " + d.message : std::string("found")).c_str());
      break;
    }
    corners += d.ids.size();
    ++calls;
    i = (i + 1) % frames.size();
  }
  state.counters["frames"] = static_cast<double>(frames.size());
  if (expect_found && calls > 0)
    state.counters["corners"] = static_cast<double>(corners) / static_cast<double>(calls);
  state.SetLabel(std::to_string(frames[0].cols) + "x" + std::to_string(frames[0].rows));
}

void BM_DetectCheckerboardFound(benchmark::State& state) {
  RunDetect(state, SimCheckerboard(), Frames("checkerboard", static_cast<int>(state.range(0))),
            true);
}
BENCHMARK(BM_DetectCheckerboardFound)->Arg(1280)->Arg(480)->Unit(benchmark::kMillisecond);

void BM_DetectCheckerboardNotFound(benchmark::State& state) {
  RunDetect(state, SimCheckerboard(), Frames("rally", static_cast<int>(state.range(0))), false);
}
BENCHMARK(BM_DetectCheckerboardNotFound)->Arg(1280)->Arg(480)->Unit(benchmark::kMillisecond);

void BM_DetectCharucoFound(benchmark::State& state) {
  RunDetect(state, SimCharuco(), Frames("charuco", static_cast<int>(state.range(0))), true);
}
BENCHMARK(BM_DetectCharucoFound)->Arg(1280)->Arg(480)->Unit(benchmark::kMillisecond);

void BM_DetectCharucoNotFound(benchmark::State& state) {
  RunDetect(state, SimCharuco(), Frames("rally", static_cast<int>(state.range(0))), false);
}
BENCHMARK(BM_DetectCharucoNotFound)->Arg(1280)->Arg(480)->Unit(benchmark::kMillisecond);

// The synthetic scene of bundle_test.cc with four cameras: 40 poses over the table seen whole by
// the cameras facing them, 5 close poses in front of each camera, DefaultTablePlacements().
struct Scene {
  Rig truth;
  Rig initial;  // intrinsics disturbed, poses unknown
  std::vector<View> views;
  int poses = 0;
};

void AddViews(const BoardSpec& board,
              const Rig& rig,
              const Eigen::Isometry3d& table_from_board,
              int pose_id,
              double noise_px,
              std::mt19937_64& rng,
              std::vector<View>* views) {
  std::normal_distribution<double> noise(0.0, noise_px);
  for (size_t c = 0; c < rig.cameras.size(); ++c) {
    const CameraModel& m = rig.cameras[c].model;
    const Eigen::Vector3d normal_in_cam =
        m.rotation_cam_from_table * table_from_board.linear().col(2);
    if (normal_in_cam.z() < 0.3) continue;
    View v;
    v.camera = static_cast<int>(c);
    v.pose_id = pose_id;
    bool inside = true;
    for (int id = 0; id < board.CornerCount() && inside; ++id) {
      const std::optional<Eigen::Vector2d> px =
          m.Project(table_from_board * board.CornerInBoard(id));
      inside = px && m.InImage(*px);
      if (inside) {
        v.detection.ids.push_back(id);
        v.detection.pixels.push_back(*px + Eigen::Vector2d(noise(rng), noise(rng)));
      }
    }
    if (inside) views->push_back(v);
  }
}

const Scene& SyntheticScene() {
  static const Scene* scene = [] {
    auto* s = new Scene;
    const BoardSpec board = SimCheckerboard();
    std::mt19937_64 rng(3);
    const Eigen::Vector3d centres[4] = {
        {-2.3, 1.6, 1.5}, {-2.3, -1.6, 1.5}, {2.4, 1.5, 1.5}, {2.4, -1.5, 1.5}};
    for (int i = 0; i < 4; ++i) {
      RigCamera c;
      c.model = testing::RandomCamera(rng, "cam" + std::to_string(i));
      c.model.rotation_cam_from_table = testing::LookAtRotation(centres[i], {0, 0, 0.2});
      c.model.translation_cam_from_table = -c.model.rotation_cam_from_table * centres[i];
      s->truth.cameras.push_back(c);
    }
    std::uniform_real_distribution<double> u(-1.0, 1.0);
    const Eigen::Vector3d half(board.columns * board.square_m / 2, board.rows * board.square_m / 2,
                               0);
    for (int p = 0; p < 40; ++p) {
      const Eigen::Matrix3d r = (Eigen::AngleAxisd(0.6 * u(rng), Eigen::Vector3d::UnitX()) *
                                 Eigen::AngleAxisd(0.6 * u(rng), Eigen::Vector3d::UnitY()) *
                                 Eigen::AngleAxisd(M_PI, Eigen::Vector3d::UnitX()) *
                                 Eigen::AngleAxisd(M_PI * u(rng), Eigen::Vector3d::UnitZ()))
                                    .toRotationMatrix();
      Eigen::Isometry3d table_from_board = Eigen::Isometry3d::Identity();
      table_from_board.linear() = r;
      table_from_board.translation() =
          Eigen::Vector3d(1.0 * u(rng), 0.5 * u(rng), 0.4 + 0.3 * u(rng)) - r * half;
      AddViews(board, s->truth, table_from_board, s->poses++, 0.1, rng, &s->views);
    }
    for (const RigCamera& c : s->truth.cameras) {
      for (int k = 0; k < 5; ++k) {
        Eigen::Isometry3d cam_from_board = Eigen::Isometry3d::Identity();
        cam_from_board.linear() = (Eigen::AngleAxisd(0.5 * u(rng), Eigen::Vector3d::UnitX()) *
                                   Eigen::AngleAxisd(0.5 * u(rng), Eigen::Vector3d::UnitY()) *
                                   Eigen::AngleAxisd(0.3 * u(rng), Eigen::Vector3d::UnitZ()))
                                      .toRotationMatrix();
        cam_from_board.translation() =
            Eigen::Vector3d(0.25 * u(rng), 0.2 * u(rng), 1.1 + 0.2 * u(rng)) -
            cam_from_board.linear() * half;
        Eigen::Isometry3d cam_from_table = Eigen::Isometry3d::Identity();
        cam_from_table.linear() = c.model.rotation_cam_from_table;
        cam_from_table.translation() = c.model.translation_cam_from_table;
        AddViews(board, s->truth, cam_from_table.inverse() * cam_from_board, s->poses++, 0.1, rng,
                 &s->views);
      }
    }
    const std::vector<TablePlacement> placements = DefaultTablePlacements();
    for (size_t k = 0; k < placements.size(); ++k) {
      const Eigen::Isometry3d table_from_board = placements[k].TableFromBoard(board);
      const size_t first = s->views.size();
      AddViews(board, s->truth, table_from_board, s->poses++, 0.1, rng, &s->views);
      for (size_t v = first; v < s->views.size(); ++v) {
        s->views[v].table_from_board = table_from_board;
        s->views[v].placement = static_cast<int>(k);
      }
    }
    s->initial = s->truth;
    for (RigCamera& c : s->initial.cameras) {
      CameraModel& m = c.model;
      m.fx *= 1.02;
      m.fy *= 0.985;
      m.cx += 6.0;
      m.cy -= 4.0;
      m.distortion = {m.distortion[0] * 0.7, 0.0, 0.0, 0.0, 0.0};
      m.rotation_cam_from_table.setIdentity();
      m.translation_cam_from_table.setZero();
    }
    return s;
  }();
  return *scene;
}

void BM_SolveBundle(benchmark::State& state) {
  cv::setNumThreads(1);
  const Scene& scene = SyntheticScene();
  const BoardSpec board = SimCheckerboard();
  const BundleOptions options;
  double rms = 0.0;
  int iterations = 0;
  for (auto _ : state) {
    Result<BundleResult> result = SolveBundle(board, options, scene.initial, scene.views);
    if (!result.ok()) {
      state.SkipWithError(result.status().ToString().c_str());
      break;
    }
    rms = result->rms_px;
    iterations = result->iterations;
    benchmark::DoNotOptimize(result);
  }
  size_t observations = 0;
  for (const View& v : scene.views) observations += v.detection.ids.size();
  state.counters["cameras"] = static_cast<double>(scene.truth.cameras.size());
  state.counters["poses"] = scene.poses;
  state.counters["views"] = static_cast<double>(scene.views.size());
  state.counters["corners"] = static_cast<double>(observations);
  state.counters["iterations"] = iterations;
  state.counters["rms_px"] = rms;
}
BENCHMARK(BM_SolveBundle)->Unit(benchmark::kMillisecond);

// One camera's intrinsics (cv::calibrateCamera with view rejection) from its views of the scene.
void BM_CalibrateIntrinsics(benchmark::State& state) {
  cv::setNumThreads(1);
  const Scene& scene = SyntheticScene();
  std::vector<View> views;
  for (const View& v : scene.views) {
    if (v.camera == 0) views.push_back(v);
  }
  CameraModel initial = scene.truth.cameras[0].model;
  initial.fx = 0.0;  // no guess
  const BoardSpec board = SimCheckerboard();
  const IntrinsicsOptions options;
  for (auto _ : state) {
    Result<IntrinsicsResult> result = CalibrateIntrinsics(board, options, initial, views);
    if (!result.ok()) {
      state.SkipWithError(result.status().ToString().c_str());
      break;
    }
    benchmark::DoNotOptimize(result);
  }
  state.counters["views"] = static_cast<double>(views.size());
}
BENCHMARK(BM_CalibrateIntrinsics)->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace ttv::calib
