// Dataset::Open on rig.yaml sources that are not image patterns: a source comes from outside
// input and must never reach printf (tests/fuzz found snprintf reading past its buffer).
#include "capture/dataset.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <opencv2/core/mat.hpp>
#include <opencv2/imgcodecs.hpp>

#include "core/rig.h"

namespace ttv {
namespace {

namespace fs = std::filesystem;

Rig OneCamera(const std::string& source) {
  Rig rig;
  RigCamera camera;
  camera.model.name = "cam0";
  camera.model.image_width = 8;
  camera.model.image_height = 8;
  camera.model.fx = camera.model.fy = 10.0;
  camera.model.cx = camera.model.cy = 4.0;
  camera.source = source;
  rig.cameras.push_back(camera);
  return rig;
}

fs::path DatasetDir(const std::string& name) {
  const fs::path dir = fs::temp_directory_path() / ("ttv_dataset_test_" + std::to_string(::getpid())) / name;
  fs::remove_all(dir);
  fs::create_directories(dir / "cam0");
  cv::imwrite((dir / "cam0" / "000000.png").string(), cv::Mat(8, 8, CV_8UC3, cv::Scalar(1, 2, 3)));
  cv::imwrite((dir / "cam0" / "100%_0001.png").string(), cv::Mat(8, 8, CV_8UC3, cv::Scalar(1, 2, 3)));
  std::ofstream(dir / "frames.csv") << "frame,cam0_ns\n0,1000\n";
  return dir;
}

TEST(Dataset, ImagePatternsExpandFrameNumbers) {
  const fs::path dir = DatasetDir("good");
  Result<Dataset> dataset = Dataset::FromRig(dir.string(), OneCamera("cam0/%06d.png"));
  ASSERT_TRUE(dataset.ok()) << dataset.status().ToString();
  std::vector<cv::Mat> images;
  ASSERT_TRUE(dataset->Load(0, &images).ok());
  ASSERT_EQ(images.size(), 1u);
  EXPECT_EQ(images[0].cols, 8);
  // %% is a percent sign; %4d pads with spaces, %04d with zeros.
  std::ofstream(dir / "frames.csv") << "frame,cam0_ns\n1,1000\n";
  dataset = Dataset::FromRig(dir.string(), OneCamera("cam0/100%%_%04d.png"));
  ASSERT_TRUE(dataset.ok()) << dataset.status().ToString();
  EXPECT_TRUE(dataset->Load(0, &images).ok());
}

TEST(Dataset, SourcesThatAreNotImagePatternsAreRefused) {
  const fs::path dir = DatasetDir("bad");
  for (const char* source : {"cam0/%s.png", "cam0/%n%d.png", "cam0/%d_%d.png", "cam0/%x.png",
                             "cam0/%99d.png", "cam0/%", "cam0/%0123456789012345678901234567890d.png"}) {
    const Result<Dataset> dataset = Dataset::FromRig(dir.string(), OneCamera(source));
    ASSERT_FALSE(dataset.ok()) << source;
    EXPECT_NE(dataset.status().message().find("not an image pattern"), std::string::npos)
        << source << ": " << dataset.status().ToString();
    EXPECT_NE(dataset.status().message().find("cam0"), std::string::npos) << dataset.status().ToString();
  }
}

}  // namespace
}  // namespace ttv
