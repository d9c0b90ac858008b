// Truth projects onto the render: the ball's streak ends at its true end-of-exposure position,
// the racket's red region matches its truth outline, and the same seed gives the same dataset.
#include "sim/renderer.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <opencv2/calib3d.hpp>
#include <opencv2/imgproc.hpp>
#include <sstream>

#include "core/time.h"
#include "sim/rig_presets.h"
#include "sim/simulator.h"

namespace ttv::sim {
namespace {

namespace fs = std::filesystem;

SimulatorOptions Clean(ScenarioType type, int width, double duration) {
  SimulatorOptions options;
  options.scene.type = type;
  options.scene.duration_s = duration;
  options.scene.seed = 21;
  options.rig.image_width = width;
  options.rig.image_height = width * 4 / 5;
  options.render.noise = false;
  options.render.exposure_drift = 0.0;
  options.render.white_balance_drift = 0.0;
  options.timestamp_jitter_s = 0.0;
  return options;
}

// Pixels where the render differs from the static background.
cv::Mat Changed(const cv::Mat& image, const cv::Mat& background) {
  cv::Mat diff;
  cv::absdiff(image, background, diff);
  cv::Mat gray;
  cv::cvtColor(diff, gray, cv::COLOR_BGR2GRAY);
  return gray > 2;
}

TEST(Renderer, BallStreakEndsAtTheTruePositionAtEndOfExposure) {
  SimulatorOptions options = Clean(ScenarioType::kBallFlights, 640, 7.0);
  const auto blurred = std::move(Simulator::Create(options)).value();
  options.render.motion_samples = 1;
  const auto sharp = std::move(Simulator::Create(options)).value();
  // cam0's static background, as its renderer caches it (noise and drift are off).
  const CameraRenderer reference(blurred->rig().cameras[0], options.render, 21 * 131);
  int checked = 0;
  for (uint64_t frame = 0; frame < blurred->num_frames() && checked < 12; ++frame) {
    const double t = *blurred->ExposureEnd(0, frame);
    const std::optional<BallState> ball = blurred->scene().At(t).ball;
    const std::optional<BallState> start =
        blurred->scene().At(t - blurred->rig().cameras[0].exposure_s).ball;
    if (!ball || !start || ball->velocity.norm() < 4.0) continue;
    const CameraModel& camera = blurred->rig().cameras[0].model;
    const auto end_px = camera.Project(ball->position), start_px = camera.Project(start->position);
    if (!end_px || !start_px || !camera.InImage(*end_px) || !camera.InImage(*start_px)) continue;
    if ((*end_px - *start_px).norm() < 4.0) continue;  // want a real streak
    const FrameSet streak_set = blurred->Render(frame), disk_set = sharp->Render(frame);
    const cv::Mat streak = Changed(streak_set.images[0], reference.background());
    const cv::Mat disk = Changed(disk_set.images[0], reference.background());
    // Keep what is near the ball (the racket and player are elsewhere in cam0 anyway).
    const cv::Rect near(static_cast<int>(std::min(end_px->x(), start_px->x())) - 30,
                        static_cast<int>(std::min(end_px->y(), start_px->y())) - 30,
                        static_cast<int>(std::abs(end_px->x() - start_px->x())) + 60,
                        static_cast<int>(std::abs(end_px->y() - start_px->y())) + 60);
    const cv::Rect roi = near & cv::Rect(0, 0, streak.cols, streak.rows);
    const Eigen::Vector2d u = (*end_px - *start_px).normalized();
    double disk_sum_x = 0, disk_sum_y = 0, disk_count = 0;
    double disk_lead = -1e9, streak_lead = -1e9;
    int disk_outside_streak = 0;
    for (int y = roi.y; y < roi.y + roi.height; ++y) {
      for (int x = roi.x; x < roi.x + roi.width; ++x) {
        const double along = u.dot(Eigen::Vector2d(x, y));
        if (disk.at<uint8_t>(y, x)) {
          disk_sum_x += x;
          disk_sum_y += y;
          ++disk_count;
          disk_lead = std::max(disk_lead, along);
          disk_outside_streak += streak.at<uint8_t>(y, x) == 0;
        }
        if (streak.at<uint8_t>(y, x)) streak_lead = std::max(streak_lead, along);
      }
    }
    // Skip a ball partly hidden (net, table edge, player): its visible part is off-centre.
    const double radius_px = camera.fx * kBallRadius / camera.CamFromTable(ball->position).z();
    if (disk_count < 0.85 * M_PI * radius_px * radius_px || disk_count < 12) continue;
    const double margin = radius_px + 2.0;  // and one cut by the image border
    if (end_px->x() < margin || end_px->y() < margin || end_px->x() > camera.image_width - margin ||
        end_px->y() > camera.image_height - margin) {
      continue;
    }
    const Eigen::Vector2d centroid(disk_sum_x / disk_count, disk_sum_y / disk_count);
    EXPECT_LT((centroid - *end_px).norm(), 0.5) << "frame " << frame;
    EXPECT_NEAR(streak_lead, disk_lead, 0.75) << "frame " << frame;  // pixel edges
    EXPECT_LE(disk_outside_streak, disk_count * 0.05) << "frame " << frame;
    ++checked;
  }
  EXPECT_GE(checked, 5);
}

TEST(Renderer, RedRegionMatchesTheTruthRacketOutline) {
  SimulatorOptions options = Clean(ScenarioType::kRacketPoses, 1280, 1.0);
  options.scene.racket_poses = 10;
  const auto simulator = std::move(Simulator::Create(options)).value();
  int checked = 0;
  for (uint64_t frame = 5; frame < simulator->num_frames(); frame += 30) {
    const FrameSet set = simulator->Render(frame);
    const RacketState racket = *simulator->scene().At(*simulator->ExposureEnd(0, frame)).racket;
    for (size_t c = 0; c < set.images.size(); ++c) {
      const CameraModel& camera = simulator->rig().cameras[c].model;
      // Seen face-on enough to have an outline (a grazing view is a sliver of a few pixels).
      if (racket.normal().dot((camera.CenterInTable() - racket.position).normalized()) < 0.3) {
        continue;
      }
      // Truth outline: the red rubber inside the blade's wooden edge.
      std::vector<cv::Point> outline;
      bool inside = true;
      const Eigen::Vector3d x = racket.tip_direction(), y = racket.normal().cross(x);
      for (int k = 0; k < 90; ++k) {
        const double a = 2 * M_PI * k / 90;
        const Eigen::Vector3d p = racket.position +
                                  0.977 * (kBladeSemiAlong * std::cos(a) * x +
                                           kBladeSemiAcross * std::sin(a) * y);
        const auto pixel = camera.Project(p);
        if (!pixel || !camera.InImage(*pixel)) inside = false;
        if (pixel) outline.emplace_back(static_cast<int>(std::lround(pixel->x())),
                                        static_cast<int>(std::lround(pixel->y())));
      }
      if (!inside) continue;
      if (cv::contourArea(outline) < 400.0) continue;  // too small to compare outlines
      cv::Mat truth_mask = cv::Mat::zeros(set.images[c].size(), CV_8U);
      cv::fillPoly(truth_mask, std::vector<std::vector<cv::Point>>{outline}, 255);
      cv::Mat red_mask = cv::Mat::zeros(set.images[c].size(), CV_8U);
      for (int v = 0; v < red_mask.rows; ++v) {
        for (int u = 0; u < red_mask.cols; ++u) {
          const cv::Vec3b px = set.images[c].at<cv::Vec3b>(v, u);
          red_mask.at<uint8_t>(v, u) = px[2] > 80 && px[2] > 2 * px[1] && px[2] > 2 * px[0] ? 255 : 0;
        }
      }
      cv::Mat both, either;
      cv::bitwise_and(truth_mask, red_mask, both);
      cv::bitwise_or(truth_mask, red_mask, either);
      const double iou = cv::countNonZero(both) / std::max(1.0, double(cv::countNonZero(either)));
      EXPECT_GT(iou, 0.9) << "frame " << frame << " camera " << camera.name
                           << " truth px " << cv::countNonZero(truth_mask);
      ++checked;
    }
  }
  EXPECT_GE(checked, 4);
}

std::string Slurp(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  std::stringstream text;
  text << in.rdbuf();
  return text.str();
}

TEST(Simulator, SameSeedSameDataset) {
  SimulatorOptions options;
  options.scene.duration_s = 0.15;
  options.rig.image_width = 320;
  options.rig.image_height = 256;
  options.time_offset_max_s = 0.003;
  options.drop_probability = 0.05;
  const fs::path dir = fs::temp_directory_path() / ("ttv_sim_test_" + std::to_string(::getpid()));
  fs::remove_all(dir);
  for (const char* name : {"a", "b"}) {
    const auto simulator = std::move(Simulator::Create(options)).value();
    ASSERT_TRUE(WriteDataset(*simulator, (dir / name).string()).ok());
  }
  size_t files = 0;
  for (const auto& entry : fs::recursive_directory_iterator(dir / "a")) {
    if (!entry.is_regular_file()) continue;
    const fs::path other = dir / "b" / fs::relative(entry.path(), dir / "a");
    ASSERT_TRUE(fs::exists(other)) << other;
    EXPECT_EQ(Slurp(entry.path()), Slurp(other)) << entry.path();
    ++files;
  }
  EXPECT_GT(files, 10u);
  // Cameras are not synchronised: their timestamps differ.
  std::ifstream frames(dir / "a" / "frames.csv");
  std::string header, row;
  std::getline(frames, header);
  std::getline(frames, row);
  EXPECT_EQ(header, "frame,cam0_ns,cam1_ns,cam2_ns,cam3_ns");
  std::stringstream cells(row);
  std::string frame, t0, t1;
  std::getline(cells, frame, ',');
  std::getline(cells, t0, ',');
  std::getline(cells, t1, ',');
  EXPECT_NE(t0, t1);
  // A second write into a non-empty folder is refused, and no temporary folder is left.
  const auto simulator = std::move(Simulator::Create(options)).value();
  EXPECT_FALSE(WriteDataset(*simulator, (dir / "a").string()).ok());
  EXPECT_FALSE(fs::exists(dir / "a.tmp"));
  fs::remove_all(dir);
}

TEST(Simulator, ScenarioFilesLoadAndBadOnesNameTheProblem) {
  for (const char* name :
       {"rally", "strokes", "ball_flights", "racket_poses", "calibration_board",
        "calibration_intrinsics", "calibration_extrinsics", "calibration_table"}) {
    const Result<SimulatorOptions> options = LoadScenario(name);
    EXPECT_TRUE(options.ok()) << name << ": " << options.status().ToString();
  }
  const fs::path bad = fs::temp_directory_path() / ("ttv_bad_scenario_" + std::to_string(::getpid()) + ".yaml");
  {
    std::ofstream out(bad);
    out << "type: rally\nrig:\n  preset: corners4\n  frame_rate: -5\n";
  }
  const Result<SimulatorOptions> options = LoadScenario(bad.string());
  ASSERT_FALSE(options.ok());
  EXPECT_NE(options.status().message().find(":4: rig.frame_rate: must be > 0"), std::string::npos)
      << options.status().message();
  EXPECT_EQ(LoadScenario("no_such_scenario").status().code(), StatusCode::kNotFound);
  fs::remove(bad);
}

// Calibration scenes on corners4 at 1280x1024, rendered without noise or drift.
SceneOptions CalibrationScene(CalibrationMode mode, const Rig& rig) {
  SceneOptions options;
  options.type = ScenarioType::kCalibrationBoard;
  options.duration_s = 0.0;
  options.seed = 5;
  options.calibration_mode = mode;
  for (const RigCamera& camera : rig.cameras) options.cameras.push_back(camera.model);
  return options;
}

RenderOptions NoNoise() {
  RenderOptions render;
  render.noise = false;
  render.exposure_drift = 0.0;
  render.white_balance_drift = 0.0;
  return render;
}

// The image of the board's pattern (its outer corners), shrunk by `inset` pixels.
cv::Mat PatternMask(const CameraModel& camera, const BoardPose& board, double z, int inset) {
  std::vector<cv::Point> quad;
  for (const Eigen::Vector3d& corner :
       {Eigen::Vector3d(0, 0, z), Eigen::Vector3d(board.width_m(), 0, z),
        Eigen::Vector3d(board.width_m(), board.height_m(), z),
        Eigen::Vector3d(0, board.height_m(), z)}) {
    const Eigen::Vector2d p = *camera.Project(board.InTable(corner));
    quad.emplace_back(static_cast<int>(std::lround(p.x())), static_cast<int>(std::lround(p.y())));
  }
  cv::Mat mask = cv::Mat::zeros(camera.image_height, camera.image_width, CV_8U);
  cv::fillPoly(mask, std::vector<std::vector<cv::Point>>{quad}, 255);
  cv::erode(mask, mask, cv::Mat(), cv::Point(-1, -1), inset);
  return mask;
}

// The board is printed on one side: seen from behind it is a plain grey backing.
TEST(Renderer, BoardBackIsPlainGreyAndThePrintIsNot) {
  const Rig rig = MakePresetRig(RigPresetOptions()).value();
  const Result<Scene> scene = Scene::Build(CalibrationScene(CalibrationMode::kExtrinsics, rig));
  ASSERT_TRUE(scene.ok()) << scene.status().ToString();
  int backs = 0, prints = 0;
  std::vector<std::unique_ptr<CameraRenderer>> renderers;
  for (size_t c = 0; c < rig.cameras.size(); ++c) {
    renderers.push_back(std::make_unique<CameraRenderer>(rig.cameras[c], NoNoise(), 3 + c));
  }
  for (const CalibrationPlanRow& row : scene->calibration_plan()) {
    if (backs >= 2 && prints >= 2) break;
    const double t = 0.5 * (row.start_s + row.end_s);
    const BoardPose board = *scene->At(t).board;
    for (size_t c = 0; c < rig.cameras.size(); ++c) {
      const CameraModel& camera = rig.cameras[c].model;
      const BoardView view = ViewBoard(camera, board);
      const bool edge_on =
          view.view_angle_rad > 70.0 * M_PI / 180.0 && view.view_angle_rad < 110.0 * M_PI / 180.0;
      if (!view.inside_image || !view.unoccluded || view.area_fraction < 0.01 || edge_on) {
        continue;
      }
      cv::Mat image, gray;
      renderers[c]->Render(*scene, t, 0, &image);
      cv::cvtColor(image, gray, cv::COLOR_BGR2GRAY);
      const cv::Mat mask =
          PatternMask(camera, board, view.printed_side ? 0.0 : board.thickness_m, 3);
      ASSERT_GT(cv::countNonZero(mask), 1000);
      cv::Scalar mean, sigma;
      cv::meanStdDev(gray, mean, sigma, mask);
      if (view.printed_side) {
        EXPECT_GT(sigma[0], 60.0) << camera.name << " sees the print";
        ++prints;
      } else {
        EXPECT_LT(sigma[0], 1.0) << camera.name << " sees the back";
        EXPECT_GT(mean[0], 60.0);
        EXPECT_LT(mean[0], 130.0);
        ++backs;
      }
    }
  }
  EXPECT_GE(backs, 2);
  EXPECT_GE(prints, 2);
}

// The anti-aliased checkerboard: OpenCV finds its 9x6 inner corners where the truth projects
// them, the top-left square black, in every intrinsics view (sensor noise on).
TEST(Renderer, CheckerboardCornersAreWhereTheTruthProjects) {
  const Rig rig = MakePresetRig(RigPresetOptions()).value();
  SceneOptions options = CalibrationScene(CalibrationMode::kIntrinsics, rig);
  options.board_cameras = {"cam0"};
  options.intrinsics_views = 3;
  const Result<Scene> scene = Scene::Build(options);
  ASSERT_TRUE(scene.ok()) << scene.status().ToString();
  RenderOptions render;
  render.noise_sigma = 2.0;
  const CameraRenderer renderer(rig.cameras[0], render, 7);
  const CameraModel& camera = rig.cameras[0].model;
  double sum2 = 0.0, worst = 0.0;
  int corners_checked = 0;
  for (const CalibrationPlanRow& row : scene->calibration_plan()) {
    const double t = 0.5 * (row.start_s + row.end_s);
    const BoardPose board = *scene->At(t).board;
    cv::Mat image, gray;
    renderer.Render(*scene, t, 0, &image);
    cv::cvtColor(image, gray, cv::COLOR_BGR2GRAY);
    std::vector<cv::Point2f> found;
    ASSERT_TRUE(cv::findChessboardCornersSB(gray, cv::Size(9, 6), found, cv::CALIB_CB_ACCURACY))
        << "view at " << row.start_s;
    for (const cv::Point2f& corner : found) {
      double best = 1e9;
      for (int r = 1; r < board.rows; ++r) {
        for (int c = 1; c < board.cols; ++c) {
          const Eigen::Vector2d p =
              *camera.Project(board.InTable({c * board.square_m, r * board.square_m, 0.0}));
          best = std::min(best, (p - Eigen::Vector2d(corner.x, corner.y)).norm());
        }
      }
      sum2 += best * best;
      worst = std::max(worst, best);
      ++corners_checked;
    }
    // The top-left square is black, its neighbours white.
    const auto grey_at = [&](double x, double y) {
      const Eigen::Vector2d p =
          *camera.Project(board.InTable({x * board.square_m, y * board.square_m, 0.0}));
      return gray.at<uint8_t>(static_cast<int>(std::lround(p.y())),
                              static_cast<int>(std::lround(p.x())));
    };
    EXPECT_LT(grey_at(0.5, 0.5), 60);
    EXPECT_GT(grey_at(1.5, 0.5), 120);
    EXPECT_GT(grey_at(0.5, 1.5), 120);
  }
  const double rms = std::sqrt(sum2 / corners_checked);
  std::printf("checkerboard corners: rms %.3f px, max %.3f px over %d corners\n", rms, worst,
              corners_checked);
  EXPECT_EQ(corners_checked, 3 * 54);
  EXPECT_LT(rms, 0.15);
  EXPECT_LT(worst, 0.5);
}

// calibration_plan.csv: one row per held-still interval, on the frames' clock; truth.jsonl
// carries the board.
TEST(Simulator, CalibrationPlanFileMatchesTheScene) {
  SimulatorOptions options;
  options.scene.type = ScenarioType::kCalibrationBoard;
  options.scene.duration_s = 0.0;
  options.scene.seed = 5;
  options.rig.image_width = 320;
  options.rig.image_height = 256;
  options.rig.frame_rate = 10.0;
  options.scene.intrinsics_views = 9;
  options.scene.extrinsics_views = 8;
  const auto simulator = std::move(Simulator::Create(options)).value();
  const std::vector<CalibrationPlanRow>& plan = simulator->scene().calibration_plan();
  ASSERT_EQ(plan.size(), 4u * 9 + 8 + 1);  // one table placement (the default)
  EXPECT_NEAR(simulator->scene().duration_s(), plan.back().end_s + options.scene.board_hold_s,
              1e-9);
  const fs::path dir = fs::temp_directory_path() / ("ttv_plan_test_" + std::to_string(::getpid()));
  fs::remove_all(dir);
  ASSERT_TRUE(WriteDataset(*simulator, dir.string(), {}, false).ok());
  std::ifstream in(dir / "calibration_plan.csv");
  std::string line;
  std::getline(in, line);
  EXPECT_EQ(line, "start_s,end_s,step,camera,placement");
  size_t rows = 0;
  for (; std::getline(in, line); ++rows) {
    ASSERT_LT(rows, plan.size());
    const CalibrationPlanRow& row = plan[rows];
    std::stringstream cells(line);
    std::string start, end, step, camera, placement;
    std::getline(cells, start, ',');
    std::getline(cells, end, ',');
    std::getline(cells, step, ',');
    std::getline(cells, camera, ',');
    std::getline(cells, placement, ',');
    const double epoch = NanosToSeconds(options.start_time_ns);
    EXPECT_NEAR(std::stod(start) - epoch, row.start_s, 1e-6) << line;
    EXPECT_NEAR(std::stod(end) - epoch, row.end_s, 1e-6) << line;
    EXPECT_EQ(step, CalibrationStepName(row.step));
    EXPECT_EQ(camera, row.camera >= 0
                          ? simulator->rig().cameras[static_cast<size_t>(row.camera)].model.name
                          : "");
    EXPECT_EQ(std::stoi(placement), row.placement);
    EXPECT_EQ(row.step == CalibrationStep::kIntrinsics, !camera.empty());
    EXPECT_EQ(row.step == CalibrationStep::kTable, row.placement >= 0);
    if (rows > 0) {
      EXPECT_GT(row.start_s, plan[rows - 1].end_s);
    }
  }
  EXPECT_EQ(rows, plan.size());
  // Truth: the board on every frame, the same pose over a held-still interval.
  std::ifstream truth(dir / "truth.jsonl");
  std::getline(truth, line);
  EXPECT_NE(line.find("\"board\": {\"type\": \"checkerboard\", \"columns\": 10, \"rows\": 7, "
                      "\"square_m\": 0.06, \"position\": ["),
            std::string::npos)
      << line;
  EXPECT_NE(line.find("\"visible_in\": [\"cam0\""), std::string::npos)
      << line;  // cam0's intrinsics first
  EXPECT_NE(line.find("\"orientation\": ["), std::string::npos);
  std::string second;
  std::getline(truth, second);  // frame 1 (0.11 s) is in the first interval too
  EXPECT_EQ(line.substr(line.find("\"board\"")), second.substr(second.find("\"board\"")));
  fs::remove_all(dir);
}

}  // namespace
}  // namespace ttv::sim
