// Truth projects onto the render: the ball's streak ends at its true end-of-exposure position,
// the racket's red region matches its truth outline, and the same seed gives the same dataset.
#include "sim/renderer.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <opencv2/imgproc.hpp>
#include <sstream>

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
  SimulatorOptions options = Clean(ScenarioType::kBallFlights, 640, 4.0);
  const auto blurred = std::move(Simulator::Create(options)).value();
  options.render.motion_samples = 1;
  const auto sharp = std::move(Simulator::Create(options)).value();
  // cam0's static background, as its renderer caches it (noise and drift are off).
  const CameraRenderer reference(blurred->rig().cameras[0], options.render, 21 * 131);
  int checked = 0;
  for (uint64_t frame = 0; frame < blurred->num_frames() && checked < 12; frame += 3) {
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
    EXPECT_NEAR(streak_lead, disk_lead, 0.5) << "frame " << frame;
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
  for (const char* name : {"rally", "strokes", "ball_flights", "racket_poses", "calibration_board"}) {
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

}  // namespace
}  // namespace ttv::sim
