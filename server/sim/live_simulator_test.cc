#include "sim/live_simulator.h"

#include <gtest/gtest.h>

#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <opencv2/calib3d.hpp>
#include <opencv2/imgproc.hpp>

#include "core/ball_physics.h"
#include "core/time.h"

namespace ttv::sim {
namespace {

SimulatorOptions Small(ScenarioType type, double duration) {
  SimulatorOptions options;
  options.name = ScenarioTypeName(type);
  options.scene.type = type;
  options.scene.duration_s = duration;
  options.rig.image_width = 320;
  options.rig.image_height = 256;
  return options;
}

TEST(LiveSimulator, StreamsInOrderLoopsAndSwitchesScenarioWhileRunning) {
  Result<std::unique_ptr<LiveSimulator>> live =
      LiveSimulator::Create(Small(ScenarioType::kBallFlights, 0.1));
  ASSERT_TRUE(live.ok()) << live.status().ToString();
  const int64_t now = NowMonotonicNs();
  int64_t previous = 0;
  for (int i = 0; i < 30; ++i) {  // longer than the scenario: it loops
    const FrameSet set = (*live)->Next();
    ASSERT_EQ(set.images.size(), 4u);
    EXPECT_GT(set.timestamps_ns[0], previous);  // cam0's clock only moves forward
    EXPECT_LT(std::abs(set.timestamps_ns[0] - now), 5 * kNanosPerSecond);  // host monotonic clock
    previous = set.timestamps_ns[0];
  }
  EXPECT_FALSE((*live)->SwitchScenario(Small(ScenarioType::kRally, -1.0)).ok());
  SimulatorOptions parallel = Small(ScenarioType::kRacketPoses, 1.0);
  parallel.rig.name = "parallel2";
  ASSERT_TRUE((*live)->SwitchScenario(parallel).ok());
  for (int i = 0; i < 2000 && (*live)->switching(); ++i) {
    (*live)->Next();  // keeps streaming while the new scenario is built
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
  }
  EXPECT_FALSE((*live)->switching());
  EXPECT_EQ((*live)->Next().images.size(), 2u);
  EXPECT_EQ((*live)->scenario(), "racket_poses");
}

TEST(Renderer, BayerOutputIsTheMosaicOfTheColourRender) {
  SimulatorOptions options = Small(ScenarioType::kRally, 2.0);
  const auto colour = std::move(Simulator::Create(options)).value();
  options.render.bayer = true;
  const auto bayer = std::move(Simulator::Create(options)).value();
  EXPECT_EQ(bayer->rig().cameras[0].pixel_format, PixelFormat::kBayerRg8);
  const FrameSet a = colour->Render(100), b = bayer->Render(100);
  for (size_t c = 0; c < a.images.size(); ++c) {
    if (a.images[c].empty()) continue;
    ASSERT_EQ(b.images[c].type(), CV_8UC1);
    for (int v = 0; v < a.images[c].rows; ++v) {
      for (int u = 0; u < a.images[c].cols; ++u) {
        const int channel = (v % 2 == 0) ? (u % 2 == 0 ? 2 : 1) : (u % 2 == 0 ? 1 : 0);
        ASSERT_EQ(b.images[c].at<uint8_t>(v, u), a.images[c].at<cv::Vec3b>(v, u)[channel]);
      }
    }
  }
}

// The calibration scene is usable by a real detector: OpenCV finds the checkerboard.
TEST(Renderer, CheckerboardIsFoundByOpenCv) {
  SimulatorOptions options = Small(ScenarioType::kCalibrationBoard, 4.0);
  options.rig.image_width = 1280;
  options.rig.image_height = 1024;
  const auto simulator = std::move(Simulator::Create(options)).value();
  int found = 0;
  for (uint64_t frame = 30; frame < simulator->num_frames(); frame += 120) {  // board still
    const FrameSet set = simulator->Render(frame);
    for (const cv::Mat& image : set.images) {
      cv::Mat gray;
      cv::cvtColor(image, gray, cv::COLOR_BGR2GRAY);
      std::vector<cv::Point2f> corners;
      found += cv::findChessboardCornersSB(gray, cv::Size(9, 6), corners) ? 1 : 0;  // 10x7 squares
    }
  }
  EXPECT_GE(found, 2);
}

}  // namespace
}  // namespace ttv::sim

namespace ttv::sim {
namespace {

SimulatorOptions Broadcast(double duration) {
  SimulatorOptions options;
  options.name = "broadcast";
  options.scene.type = ScenarioType::kRally;
  options.scene.duration_s = duration;
  options.scene.seed = 19;
  options.rig.name = "broadcast1";
  options.rig.image_width = 640;
  options.rig.image_height = 360;
  options.rig.frame_rate = 25.0;
  options.rig.exposure_s = 0.02;
  options.render.ball_color = BallColor::kWhite;
  options.render.white_clothes = true;
  return options;
}

TEST(Renderer, MonoIsTheColourRendersLumaAndJpegStaysClose) {
  SimulatorOptions options = Small(ScenarioType::kRally, 2.0);
  const auto colour = std::move(Simulator::Create(options)).value();
  options.render.mono = true;
  const auto mono = std::move(Simulator::Create(options)).value();
  EXPECT_EQ(mono->rig().cameras[0].pixel_format, PixelFormat::kMono8);
  options.render.compression = RenderOptions::Compression::kJpeg;
  options.render.jpeg_quality = 60;
  const auto jpeg = std::move(Simulator::Create(options)).value();
  const FrameSet a = colour->Render(100), b = mono->Render(100), c = jpeg->Render(100);
  ASSERT_FALSE(a.images[0].empty());
  ASSERT_EQ(b.images[0].type(), CV_8UC1);
  cv::Mat luma;
  cv::cvtColor(a.images[0], luma, cv::COLOR_BGR2GRAY);
  EXPECT_EQ(cv::norm(luma, b.images[0], cv::NORM_INF), 0.0);
  // Compressed: not the same pixels, but close on average.
  ASSERT_EQ(c.images[0].type(), CV_8UC1);
  const double mean_error = cv::norm(b.images[0], c.images[0], cv::NORM_L1) / b.images[0].total();
  EXPECT_GT(mean_error, 0.1);
  EXPECT_LT(mean_error, 6.0);
  // A mosaic is never compressed, nor mono.
  options.render.bayer = true;
  EXPECT_FALSE(Simulator::Create(options).ok());
}

TEST(Renderer, WhiteClothesAreBallWhite) {
  SimulatorOptions options = Broadcast(2.0);
  options.render.noise = false;
  const auto white = std::move(Simulator::Create(options)).value();
  options.render.white_clothes = false;
  const auto dark = std::move(Simulator::Create(options)).value();
  const FrameSet a = white->Render(20), b = dark->Render(20);
  // The player's body is the only thing that changes: brighter everywhere it differs.
  cv::Mat ga, gb, diff;
  cv::cvtColor(a.images[0], ga, cv::COLOR_BGR2GRAY);
  cv::cvtColor(b.images[0], gb, cv::COLOR_BGR2GRAY);
  cv::subtract(ga, gb, diff);
  EXPECT_GT(cv::countNonZero(diff > 60), 100);
  cv::subtract(gb, ga, diff);
  EXPECT_EQ(cv::countNonZero(diff > 5), 0);
}

TEST(RigPresets, BroadcastIsOneWideBallCameraWithAFivePixelBall) {
  SimulatorOptions options = Broadcast(1.0);
  options.rig.image_width = 1280;
  options.rig.image_height = 720;
  const auto simulator = std::move(Simulator::Create(options)).value();
  ASSERT_EQ(simulator->rig().cameras.size(), 1u);
  const RigCamera& c = simulator->rig().cameras[0];
  EXPECT_EQ(c.role, CameraRole::kBall);
  const double distance = c.model.CenterInTable().norm();
  EXPECT_NEAR(c.model.fx * 2.0 * kBallRadius / distance, 5.0, 0.5);  // at the table's centre
  options.rig.image_height = 1024;  // 5:4 is not the broadcast preset's
  const Result<std::unique_ptr<Simulator>> bad = Simulator::Create(options);
  ASSERT_FALSE(bad.ok());
  EXPECT_NE(bad.status().message().find("16:9"), std::string::npos) << bad.status().ToString();
}

TEST(Simulator, H264DatasetIsOneVideoPerCameraWithTwoDimensionalLabels) {
  SimulatorOptions options = Broadcast(3.0);  // the first launch and its bounce
  options.render.compression = RenderOptions::Compression::kH264;
  const auto simulator = std::move(Simulator::Create(options)).value();
  EXPECT_EQ(simulator->rig().cameras[0].source, "cam0.mkv");
  // In memory it cannot be rendered as written.
  EXPECT_FALSE(CheckRenderableInMemory(options).ok());
  EXPECT_FALSE(LiveSimulator::Create(options).ok());
  const std::filesystem::path dir =
      std::filesystem::temp_directory_path() / ("ttv_h264_" + std::to_string(::getpid()));
  std::filesystem::remove_all(dir);
  ASSERT_TRUE(WriteDataset(*simulator, dir.string()).ok());
  EXPECT_TRUE(std::filesystem::exists(dir / "cam0.mkv"));
  EXPECT_FALSE(std::filesystem::exists(dir / "cam0"));
  std::ifstream labels(dir / "labels_2d.csv");
  std::string line;
  std::getline(labels, line);
  EXPECT_EQ(line, "clip,frame_file,visible,u,v,radius_px");
  size_t rows = 0, visible = 0;
  while (std::getline(labels, line)) {
    ++rows;
    visible += line.find(",1,") != std::string::npos ? 1 : 0;
    EXPECT_EQ(line.rfind("sim,cam0/", 0), 0u) << line;
  }
  EXPECT_EQ(rows, simulator->num_frames());
  EXPECT_GT(visible, 0u);
  std::filesystem::remove_all(dir);
}

}  // namespace
}  // namespace ttv::sim

namespace ttv::sim {
namespace {

// The racket looks change what is drawn: the face's colour, the blade's size, the camera.
TEST(Renderer, RacketLooksChangeTheRacketNotItsPose) {
  SimulatorOptions options = Small(ScenarioType::kRacketPoses, 0.5);
  options.render.noise = false;
  options.scene.pose_hold_s = 0.5;
  const auto nominal = std::move(Simulator::Create(options)).value();
  auto with = [&](const std::string& look) {
    SimulatorOptions o = options;
    o.scene.racket_looks = {look};
    return std::move(Simulator::Create(o)).value();
  };
  const FrameSet a = nominal->Render(10);
  // The racket camera (cam2) sees the red face: count red and pink pixels.
  auto count = [](const cv::Mat& bgr, const cv::Scalar& lo, const cv::Scalar& hi) {
    cv::Mat mask;
    cv::inRange(bgr, lo, hi, mask);
    return cv::countNonZero(mask);
  };
  const cv::Scalar red_lo(0, 0, 100), red_hi(90, 90, 255);
  const int red = count(a.images[2], red_lo, red_hi);
  ASSERT_GT(red, 40);  // at 320x256
  const FrameSet pink = with("pink")->Render(10);
  EXPECT_LT(count(pink.images[2], red_lo, red_hi), red / 3);  // its blended rim only
  EXPECT_GT(count(pink.images[2], cv::Scalar(100, 40, 150), cv::Scalar(220, 140, 255)), red / 2);
  const FrameSet large = with("blade_large")->Render(10), small = with("blade_small")->Render(10);
  EXPECT_GT(count(large.images[2], red_lo, red_hi), count(small.images[2], red_lo, red_hi));
  // The camera's looks change the whole image.
  const FrameSet dark = with("underexposed")->Render(10);
  EXPECT_LT(cv::mean(dark.images[0])[1], 0.7 * cv::mean(a.images[0])[1]);
  // The truth names the look; the pose is the same.
  const std::string truth = with("tape_silver")->TruthJson(10);
  EXPECT_NE(truth.find("\"look\": \"tape_silver\""), std::string::npos) << truth;
  EXPECT_EQ(nominal->TruthJson(10).find("\"look\""), std::string::npos);
  EXPECT_EQ(truth.substr(0, truth.find("\"look\"")).substr(0, 200), nominal->TruthJson(10).substr(0, 200));
  // An unknown look is refused, naming the known ones.
  SimulatorOptions bad = options;
  bad.scene.racket_looks = {"plaid"};
  const Result<std::unique_ptr<Simulator>> refused = Simulator::Create(bad);
  ASSERT_FALSE(refused.ok());
  EXPECT_NE(refused.status().message().find("tape_black"), std::string::npos) << refused.status().ToString();
}

}  // namespace
}  // namespace ttv::sim
