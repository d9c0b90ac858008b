#include "sim/live_simulator.h"

#include <gtest/gtest.h>

#include <chrono>
#include <opencv2/calib3d.hpp>
#include <opencv2/imgproc.hpp>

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
  const int64_t now = NowRealtimeNs();
  int64_t previous = 0;
  for (int i = 0; i < 30; ++i) {  // longer than the scenario: it loops
    const FrameSet set = (*live)->Next();
    ASSERT_EQ(set.images.size(), 4u);
    EXPECT_GT(set.timestamps_ns[0], previous);  // cam0's clock only moves forward
    EXPECT_LT(std::abs(set.timestamps_ns[0] - now), 5 * kNanosPerSecond);  // host clock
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
