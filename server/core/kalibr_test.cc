#include "core/kalibr.h"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <random>
#include <yaml-cpp/yaml.h>

#include "core/file_util.h"

namespace ttv {
namespace {

constexpr char kStereo[] = "tests/fixtures/kalibr/camchain-stereo.yaml";

std::vector<double> Numbers(const YAML::Node& node) {
  std::vector<double> out;
  for (const YAML::Node& n : node) {
    if (n.IsSequence()) {
      for (const YAML::Node& m : n) out.push_back(m.as<double>());
    } else {
      out.push_back(n.as<double>());
    }
  }
  return out;
}

TEST(Kalibr, ReadsARealStereoCamchain) {
  const Result<Rig> rig = ReadKalibrCamchain(kStereo);
  ASSERT_TRUE(rig.ok()) << rig.status().ToString();
  ASSERT_EQ(rig->cameras.size(), 2u);
  const CameraModel& left = rig->cameras[0].model;
  const CameraModel& right = rig->cameras[1].model;
  EXPECT_EQ(left.name, "cam0");
  EXPECT_EQ(right.name, "cam1");
  EXPECT_EQ(left.image_width, 1920);
  EXPECT_EQ(left.image_height, 1080);
  EXPECT_EQ(left.fx, 874.7756769752957);
  EXPECT_EQ(left.cy, 574.9147170323885);
  EXPECT_EQ(right.distortion[0], -0.30647450034075296);
  EXPECT_EQ(right.distortion[3], -0.00016199661118514476);
  EXPECT_EQ(right.distortion[4], 0.0);
  // cam0 is the table frame until the table is registered; cam1 = T_cn_cnm1 from it.
  EXPECT_TRUE(left.rotation_cam_from_table.isIdentity(0.0));
  EXPECT_EQ(right.translation_cam_from_table.x(), -0.06826569753821157);
  EXPECT_EQ(right.rotation_cam_from_table(0, 2), 0.015575130180209843);
  // A 68 mm baseline, cam1 to the right of cam0.
  EXPECT_NEAR(right.CenterInTable().norm(), 0.0683, 1e-4);
  EXPECT_GT(right.CenterInTable().x(), 0.0);
}

TEST(Kalibr, TheRealFileRoundTripsToTheSameNumbers) {
  const Result<std::string> original = ReadFileToString(kStereo);
  ASSERT_TRUE(original.ok());
  const Result<Rig> rig = ParseKalibrCamchain(*original, kStereo);
  ASSERT_TRUE(rig.ok()) << rig.status().ToString();
  const Result<std::string> written = FormatKalibrCamchain(*rig);
  ASSERT_TRUE(written.ok()) << written.status().ToString();
  const YAML::Node a = YAML::Load(*original);
  const YAML::Node b = YAML::Load(*written);
  for (const char* cam : {"cam0", "cam1"}) {
    for (const char* key : {"intrinsics", "distortion_coeffs", "resolution"}) {
      EXPECT_EQ(Numbers(a[cam][key]), Numbers(b[cam][key])) << cam << "." << key;
    }
    EXPECT_EQ(b[cam]["camera_model"].as<std::string>(), "pinhole");
    EXPECT_EQ(b[cam]["distortion_model"].as<std::string>(), "radtan");
    EXPECT_EQ(Numbers(a[cam]["cam_overlaps"]), Numbers(b[cam]["cam_overlaps"]));
  }
  EXPECT_EQ(Numbers(a["cam1"]["T_cn_cnm1"]), Numbers(b["cam1"]["T_cn_cnm1"]));
  EXPECT_FALSE(b["cam0"]["T_cn_cnm1"].IsDefined());
  EXPECT_EQ(b["cam1"]["rostopic"].as<std::string>(), "/cam1/image_raw");
  // And what was written reads back as the same rig.
  const Result<Rig> again = ParseKalibrCamchain(*written, "again.yaml");
  ASSERT_TRUE(again.ok()) << again.status().ToString();
  EXPECT_EQ(FormatRig(*again), FormatRig(*rig));
}

TEST(Kalibr, RandomRigsRoundTrip) {
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> unit(-1.0, 1.0);
  for (int trial = 0; trial < 50; ++trial) {
    Rig rig;
    rig.frame_rate = 150.0;
    const int n = 2 + trial % 4;
    for (int i = 0; i < n; ++i) {
      RigCamera camera;
      CameraModel& m = camera.model;
      m.name = "c" + std::to_string(i);
      m.image_width = 1280;
      m.image_height = 1024;
      m.fx = 1400 + 200 * unit(rng);
      m.fy = m.fx * (1 + 1e-3 * unit(rng));
      m.cx = 640 + 20 * unit(rng);
      m.cy = 512 + 20 * unit(rng);
      m.distortion = {0.1 * unit(rng), 0.05 * unit(rng), 1e-3 * unit(rng), 1e-3 * unit(rng), 0.0};
      const Eigen::Vector3d axis = Eigen::Vector3d(unit(rng), unit(rng), unit(rng)).normalized();
      m.rotation_cam_from_table = Eigen::AngleAxisd(3.0 * unit(rng), axis).toRotationMatrix();
      m.translation_cam_from_table = Eigen::Vector3d(unit(rng), unit(rng), 3 + unit(rng));
      rig.cameras.push_back(camera);
    }
    KalibrImportOptions options;
    for (const RigCamera& c : rig.cameras) options.names.push_back(c.model.name);
    options.rotation_cam0_from_table = rig.cameras[0].model.rotation_cam_from_table;
    options.translation_cam0_from_table = rig.cameras[0].model.translation_cam_from_table;
    const Result<std::string> text = FormatKalibrCamchain(rig);
    ASSERT_TRUE(text.ok()) << text.status().ToString();
    const Result<Rig> back = ParseKalibrCamchain(*text, "random.yaml", options);
    ASSERT_TRUE(back.ok()) << back.status().ToString();
    ASSERT_EQ(back->cameras.size(), rig.cameras.size());
    for (size_t i = 0; i < rig.cameras.size(); ++i) {
      const CameraModel& a = rig.cameras[i].model;
      const CameraModel& b = back->cameras[i].model;
      EXPECT_EQ(a.name, b.name);
      EXPECT_EQ(a.fx, b.fx);
      EXPECT_EQ(a.cy, b.cy);
      EXPECT_EQ(a.distortion, b.distortion);
      EXPECT_LT((a.rotation_cam_from_table - b.rotation_cam_from_table).norm(), 1e-12) << trial << " " << i;
      EXPECT_LT((a.translation_cam_from_table - b.translation_cam_from_table).norm(), 1e-12) << trial << " " << i;
    }
  }
}

TEST(Kalibr, RefusesModelsItCannotHoldByName) {
  const Result<Rig> fisheye = ReadKalibrCamchain("tests/fixtures/kalibr/camchain-imucam-equidistant.yaml");
  ASSERT_FALSE(fisheye.ok());
  EXPECT_NE(fisheye.status().message().find("cam0.distortion_model: \"equidistant\""), std::string::npos)
      << fisheye.status().message();
  const Result<Rig> omni = ParseKalibrCamchain(
      "cam0: {camera_model: omni, intrinsics: [0.8, 400, 400, 320, 240], resolution: [640, 480]}\n", "o.yaml");
  ASSERT_FALSE(omni.ok());
  EXPECT_NE(omni.status().message().find("o.yaml: cam0.camera_model: \"omni\""), std::string::npos)
      << omni.status().message();
}

TEST(Kalibr, ErrorsNameTheCameraAndTheKey) {
  const std::string cam0 =
      "cam0: {camera_model: pinhole, distortion_model: radtan, distortion_coeffs: [0, 0, 0, 0], "
      "intrinsics: [800, 800, 320, 240], resolution: [640, 480]}\n";
  const std::string cam1_head =
      "cam1: {camera_model: pinhole, distortion_model: radtan, distortion_coeffs: [0, 0, 0, 0], "
      "intrinsics: [800, 800, 320, 240], resolution: [640, 480], ";
  struct Case {
    std::string text;
    std::string message;
  } cases[] = {
      {"", "expected a map of cameras"},
      {"cam1: {}\n", "no cam0"},
      {"[1, 2]\n", "expected a map of cameras"},
      {"cam0: {camera_model: pinhole, intrinsics: [800, 800, 320], resolution: [640, 480]}\n",
       "cam0.intrinsics: expected 4 numbers, got 3"},
      {"cam0: {camera_model: pinhole, intrinsics: [800, x, 320, 240], resolution: [640, 480]}\n",
       "cam0.intrinsics[1]: expected a number"},
      {"cam0: {camera_model: pinhole, intrinsics: [-800, 800, 320, 240], resolution: [640, 480]}\n",
       "must be positive"},
      {"cam0: {camera_model: pinhole, intrinsics: [800, 800, 320, 240], resolution: [640.5, 480]}\n",
       "cam0.resolution"},
      {"cam0: {camera_model: pinhole, intrinsics: [800, 800, 320, 240]}\n", "cam0.resolution: missing"},
      {cam0 + cam1_head + "}\n", "cam1.T_cn_cnm1: missing"},
      {cam0 + cam1_head + "T_cn_cnm1: [[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 1, 1]]}\n",
       "cam1.T_cn_cnm1: the last row must be [0, 0, 0, 1]"},
      {cam0 + cam1_head + "T_cn_cnm1: [[2, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]]}\n",
       "cam1.T_cn_cnm1: the upper-left 3x3 is not a rotation"},
      {cam0 + cam1_head + "T_cn_cnm1: [[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0]]}\n",
       "expected a 4x4 matrix"},
      {cam0 + "cam2: {}\n", "cam2 follows a gap"},
      {"cam0: {camera_model: pinhole, distortion_model: radtan, distortion_coeffs: [0, .nan, 0, 0], "
       "intrinsics: [800, 800, 320, 240], resolution: [640, 480]}\n",
       "cam0.distortion_coeffs[1]: not finite"},
  };
  for (const Case& c : cases) {
    const Result<Rig> rig = ParseKalibrCamchain(c.text, "chain.yaml");
    ASSERT_FALSE(rig.ok()) << c.text;
    EXPECT_NE(rig.status().message().find(c.message), std::string::npos)
        << c.text << " -> " << rig.status().message();
    EXPECT_EQ(rig.status().message().rfind("chain.yaml", 0), 0u) << rig.status().message();
  }
  KalibrImportOptions three_names;
  three_names.names = {"a", "b", "c"};
  const Result<Rig> rig = ParseKalibrCamchain(cam0, "chain.yaml", three_names);
  ASSERT_FALSE(rig.ok());
  EXPECT_NE(rig.status().message().find("1 cameras, but 3 names"), std::string::npos);
}

TEST(Kalibr, DistortionModelNoneIsNoDistortion) {
  const Result<Rig> rig = ParseKalibrCamchain(
      "cam0: {camera_model: pinhole, distortion_model: none, distortion_coeffs: [], "
      "intrinsics: [800, 810, 320, 240], resolution: [640, 480]}\n",
      "none.yaml");
  ASSERT_TRUE(rig.ok()) << rig.status().ToString();
  EXPECT_FALSE(rig->cameras[0].model.HasDistortion());
  EXPECT_EQ(rig->cameras[0].model.fy, 810.0);
}

TEST(Kalibr, ExportDropsASmallK3AndRefusesALargeOne) {
  Rig rig;
  RigCamera camera;
  CameraModel& m = camera.model;
  m.name = "cam0";
  m.image_width = 1280;
  m.image_height = 1024;
  m.fx = m.fy = 1400;
  m.cx = 640;
  m.cy = 512;
  m.distortion = {-0.1, 0.05, 0.0, 0.0, 0.002};
  rig.cameras.push_back(camera);
  std::array<double, 5> refitted{};
  const double small_px = RefitWithoutK3(m, &refitted);
  EXPECT_LT(small_px, 0.1);
  EXPECT_EQ(refitted[4], 0.0);
  const Result<std::string> text = FormatKalibrCamchain(rig);
  ASSERT_TRUE(text.ok()) << text.status().ToString();
  const Result<Rig> back = ParseKalibrCamchain(*text, "k3.yaml");
  ASSERT_TRUE(back.ok());
  // The refitted lens maps the image's pixels within the reported error.
  const CameraModel& b = back->cameras[0].model;
  for (const Eigen::Vector2d& pixel : {Eigen::Vector2d(0, 0), Eigen::Vector2d(1279, 1023), Eigen::Vector2d(900, 100)}) {
    const Eigen::Vector2d ideal = *m.Undistort(pixel);
    EXPECT_LT((b.NormalizedToPixel(b.Distort(ideal)) - pixel).norm(), small_px + 1e-9);
  }
  rig.cameras[0].model.distortion[4] = 0.5;
  const Result<std::string> refused = FormatKalibrCamchain(rig);
  ASSERT_FALSE(refused.ok());
  EXPECT_NE(refused.status().message().find("cam0: k3 = 0.5 cannot be dropped"), std::string::npos)
      << refused.status().message();
}

}  // namespace
}  // namespace ttv
