#include "core/rig.h"

#include <gtest/gtest.h>
#include <yaml-cpp/yaml.h>

#include <Eigen/Geometry>
#include <filesystem>
#include <opencv2/calib3d.hpp>
#include <opencv2/core/eigen.hpp>

#include "core/file_util.h"
#include "core/test_rigs.h"

namespace ttv {
namespace {

namespace fs = std::filesystem;

Rig RandomRig(std::mt19937_64& rng, int cameras) {
  Rig rig;
  rig.frame_rate = 150.0 + static_cast<double>(rng() % 50);
  const CameraRole roles[] = {CameraRole::kBall, CameraRole::kRacket, CameraRole::kBoth};
  const PixelFormat formats[] = {PixelFormat::kBgr8, PixelFormat::kMono8, PixelFormat::kBayerRg8};
  for (int i = 0; i < cameras; ++i) {
    RigCamera camera;
    camera.model = testing::RandomCamera(rng, "cam" + std::to_string(i));
    camera.role = roles[rng() % 3];
    camera.pixel_format = formats[rng() % 3];
    camera.source = "cam" + std::to_string(i) + "/%06d.png";
    camera.exposure_s = 0.001 + 0.004 * std::uniform_real_distribution<double>(0, 1)(rng);
    rig.cameras.push_back(camera);
  }
  return rig;
}

void ExpectSameRig(const Rig& a, const Rig& b) {
  ASSERT_EQ(a.cameras.size(), b.cameras.size());
  EXPECT_EQ(a.frame_rate, b.frame_rate);
  for (size_t i = 0; i < a.cameras.size(); ++i) {
    const RigCamera& x = a.cameras[i];
    const RigCamera& y = b.cameras[i];
    EXPECT_EQ(x.model.name, y.model.name);
    EXPECT_EQ(x.role, y.role);
    EXPECT_EQ(x.source, y.source);
    EXPECT_EQ(x.exposure_s, y.exposure_s);
    EXPECT_EQ(x.pixel_format, y.pixel_format);
    EXPECT_EQ(x.model.image_width, y.model.image_width);
    EXPECT_EQ(x.model.image_height, y.model.image_height);
    EXPECT_EQ(x.model.fx, y.model.fx);
    EXPECT_EQ(x.model.fy, y.model.fy);
    EXPECT_EQ(x.model.cx, y.model.cx);
    EXPECT_EQ(x.model.cy, y.model.cy);
    EXPECT_EQ(x.model.distortion, y.model.distortion);
    EXPECT_EQ(x.model.rotation_cam_from_table, y.model.rotation_cam_from_table);
    EXPECT_EQ(x.model.translation_cam_from_table, y.model.translation_cam_from_table);
  }
}

class TempDir {
 public:
  TempDir() {
    path_ = fs::temp_directory_path() / ("ttv_rig_test_" + std::to_string(::getpid()));
    fs::create_directories(path_);
  }
  ~TempDir() { fs::remove_all(path_); }
  std::string File(const std::string& name) const { return (path_ / name).string(); }

 private:
  fs::path path_;
};

TEST(Rig, SaveLoadIsIdentical) {
  std::mt19937_64 rng(31);
  TempDir dir;
  for (int trial = 0; trial < 25; ++trial) {
    const Rig rig = RandomRig(rng, 1 + trial % 4);
    const std::string path = dir.File("rig.yaml");
    ASSERT_TRUE(WriteRig(rig, path).ok());
    const Result<Rig> loaded = ReadRig(path);
    ASSERT_TRUE(loaded.ok()) << loaded.status().ToString();
    ExpectSameRig(rig, *loaded);
    EXPECT_EQ(FormatRig(*loaded), *ReadFileToString(path));
  }
}

TEST(Rig, WrittenFileHasTheContractLayout) {
  std::mt19937_64 rng(32);
  const std::string text = FormatRig(RandomRig(rng, 2));
  EXPECT_EQ(text.rfind("%YAML:1.0\n---\n", 0), 0u) << text;
  for (const char* key : {"frame_rate:", "cameras:", "name: cam0", "role:", "source:",
                          "image_width: 1280", "image_height: 1024", "exposure_s:",
                          "pixel_format:", "camera_matrix: !!opencv-matrix",
                          "distortion_coefficients: !!opencv-matrix", "rotation: !!opencv-matrix",
                          "translation: !!opencv-matrix"}) {
    EXPECT_NE(text.find(key), std::string::npos) << key;
  }
}

constexpr char kContractExample[] = R"(%YAML:1.0
---
frame_rate: 150
cameras:
   - name: cam0
     role: both
     source: "cam0/%06d.png"
     image_width: 1280
     image_height: 1024
     exposure_s: 0.004
     pixel_format: bgr8
     camera_matrix: !!opencv-matrix {rows: 3, cols: 3, dt: d, data: [1200, 0, 640, 0, 1200, 512, 0, 0, 1]}
     distortion_coefficients: !!opencv-matrix {rows: 1, cols: 5, dt: d, data: [-0.1, 0.01, 0, 0, 0]}
     rotation: !!opencv-matrix {rows: 3, cols: 3, dt: d, data: [1, 0, 0, 0, 1, 0, 0, 0, 1]}
     translation: !!opencv-matrix {rows: 3, cols: 1, dt: d, data: [0, 0, 3]}
)";

TEST(Rig, ParsesTheContractExample) {
  const Result<Rig> rig = ParseRig(kContractExample);
  ASSERT_TRUE(rig.ok()) << rig.status().ToString();
  ASSERT_EQ(rig->cameras.size(), 1u);
  const RigCamera& camera = rig->cameras[0];
  EXPECT_EQ(rig->frame_rate, 150.0);
  EXPECT_EQ(camera.model.fx, 1200.0);
  EXPECT_EQ(camera.model.cy, 512.0);
  EXPECT_EQ(camera.model.distortion[0], -0.1);
  EXPECT_EQ(camera.model.translation_cam_from_table.z(), 3.0);
  EXPECT_EQ(camera.source, "cam0/%06d.png");
  EXPECT_EQ(camera.role, CameraRole::kBoth);
  EXPECT_NE(rig->Find("cam0"), nullptr);
  EXPECT_EQ(rig->Find("cam9"), nullptr);
}

std::string Replace(std::string text, const std::string& from, const std::string& to) {
  const size_t at = text.find(from);
  EXPECT_NE(at, std::string::npos) << from;
  return text.replace(at, from.size(), to);
}

TEST(Rig, MalformedRigsNameTheProblem) {
  const std::string good = kContractExample;
  const struct {
    std::string text;
    std::string expected;
  } cases[] = {
      {Replace(good, "frame_rate: 150\n", ""), "rig.yaml: frame_rate: missing"},
      {Replace(good, "role: both", "role: referee"), "cameras[0] (cam0): role: unknown role"},
      {Replace(good, "pixel_format: bgr8", "pixel_format: rgb48"), "pixel_format: unknown"},
      {Replace(good, "image_width: 1280", "image_width: wide"), "image_width: expected an integer"},
      {Replace(good, "{rows: 3, cols: 1, dt: d, data: [0, 0, 3]}",
               "{rows: 2, cols: 1, dt: d, data: [0, 0]}"),
       "translation: expected a 3x1 matrix, got 2x1"},
      {Replace(good, "data: [1, 0, 0, 0, 1, 0, 0, 0, 1]", "data: [1, 0, 0, 0, 2, 0, 0, 0, 1]"),
       "rotation: not a rotation matrix"},
      {Replace(good, "data: [-0.1, 0.01, 0, 0, 0]}", "data: [-0.1, 0.01, 0]}"),
       "distortion_coefficients"},
      {Replace(good, "1200, 0, 640", "-5, 0, 640"), "camera_matrix: focal lengths must be positive"},
      {Replace(good, "exposure_s: 0.004", "exposure_s: 2"), "exposure_s: must be in (0, 1) s"},
      {good + "   - name: cam0\n     image_width: 1\n", "cameras[1] (cam0): image_height: missing"},
      {"%YAML:1.0\n---\nframe_rate: [1, \n", "rig.yaml"},
  };
  for (const auto& c : cases) {
    const Result<Rig> rig = ParseRig(c.text);
    ASSERT_FALSE(rig.ok()) << c.expected;
    EXPECT_NE(rig.status().message().find(c.expected), std::string::npos)
        << "got: " << rig.status().message() << "\nwant: " << c.expected;
  }
  EXPECT_EQ(ReadRig("/nonexistent/rig.yaml").status().code(), StatusCode::kNotFound);
}

TEST(Rig, DuplicateNamesAreRefused) {
  std::mt19937_64 rng(33);
  Rig rig = RandomRig(rng, 2);
  rig.cameras[1].model.name = "cam0";
  const Status status = rig.Check();
  ASSERT_FALSE(status.ok());
  EXPECT_NE(status.ToString().find("duplicate camera name"), std::string::npos);
}

// Runs the calibration of OpenCV's samples/cpp/stereo_calib.cpp (same flags, same writer) on
// synthetic board views of a known rig, then imports its files.
TEST(Rig, ImportsOpenCvStereoCalibOutput) {
  std::mt19937_64 rng(34);
  const cv::Size image_size(1280, 1024);
  const double square_mm = 25.0;  // the sample's squareSize, here in millimetres
  const cv::Size board(9, 6);

  CameraModel truth[2];
  for (int i = 0; i < 2; ++i) {
    truth[i].fx = truth[i].fy = 1200.0;  // CALIB_SAME_FOCAL_LENGTH, CALIB_FIX_ASPECT_RATIO
    truth[i].cx = 640.0 + 5.0 * i;
    truth[i].cy = 512.0 - 4.0 * i;
    truth[i].distortion = {-0.12 + 0.02 * i, 0.05, 0.0, 0.0, 0.0};  // CALIB_ZERO_TANGENT_DIST
    truth[i].image_width = image_size.width;
    truth[i].image_height = image_size.height;
  }
  // cam2_from_cam1: 0.4 m baseline, a few degrees of convergence.
  const Eigen::Matrix3d r21 = Eigen::AngleAxisd(-0.08, Eigen::Vector3d::UnitY()).toRotationMatrix();
  const Eigen::Vector3d t21(-0.4, 0.01, 0.02);
  truth[1].rotation_cam_from_table = r21;
  truth[1].translation_cam_from_table = t21;

  std::vector<std::vector<cv::Point3f>> object_points;
  std::vector<std::vector<cv::Point2f>> image_points[2];
  std::vector<cv::Point3f> corners;
  for (int j = 0; j < board.height; ++j) {
    for (int i = 0; i < board.width; ++i) {
      corners.emplace_back(static_cast<float>(i * square_mm), static_cast<float>(j * square_mm), 0.f);
    }
  }
  std::uniform_real_distribution<double> unit(-1.0, 1.0);
  while (object_points.size() < 40) {  // covering the whole image, as a calibration should
    // Board pose in cam1, metres: 1.2-2 m ahead, tilted up to ~35 degrees.
    const Eigen::Matrix3d r = (Eigen::AngleAxisd(0.6 * unit(rng), Eigen::Vector3d::UnitX()) *
                               Eigen::AngleAxisd(0.6 * unit(rng), Eigen::Vector3d::UnitY()) *
                               Eigen::AngleAxisd(0.3 * unit(rng), Eigen::Vector3d::UnitZ()))
                                  .toRotationMatrix();
    const Eigen::Vector3d t(0.75 * unit(rng) - 0.1, 0.6 * unit(rng) - 0.06, 1.6 + 0.4 * unit(rng));
    std::vector<cv::Point2f> views[2];
    bool visible = true;
    for (const cv::Point3f& corner : corners) {
      const Eigen::Vector3d in_cam1 = r * Eigen::Vector3d(corner.x, corner.y, corner.z) * 1e-3 + t;
      for (int c = 0; c < 2 && visible; ++c) {
        const std::optional<Eigen::Vector2d> pixel = truth[c].Project(in_cam1);
        if (!pixel || !truth[c].InImage(*pixel)) {
          visible = false;
          break;
        }
        views[c].emplace_back(static_cast<float>(pixel->x()), static_cast<float>(pixel->y()));
      }
    }
    if (!visible) continue;
    object_points.push_back(corners);
    image_points[0].push_back(views[0]);
    image_points[1].push_back(views[1]);
  }

  cv::Mat camera_matrix[2], dist_coeffs[2];
  // The sample passes aspectRatio 0 here; with CALIB_FIX_ASPECT_RATIO that freezes whatever
  // fx/fy the initial guess has, so a square-pixel guess is used.
  camera_matrix[0] = cv::initCameraMatrix2D(object_points, image_points[0], image_size, 1.0);
  camera_matrix[1] = cv::initCameraMatrix2D(object_points, image_points[1], image_size, 1.0);
  // stereoCalibrate from initCameraMatrix2D's guess alone stalls near 0.4 px even on exact
  // data; start it, as users commonly do, from each camera's own calibration.
  const int mono_flags = cv::CALIB_USE_INTRINSIC_GUESS + cv::CALIB_FIX_ASPECT_RATIO +
                         cv::CALIB_ZERO_TANGENT_DIST + cv::CALIB_RATIONAL_MODEL +
                         cv::CALIB_FIX_K3 + cv::CALIB_FIX_K4 + cv::CALIB_FIX_K5;
  for (int c = 0; c < 2; ++c) {
    std::vector<cv::Mat> rvecs, tvecs;
    cv::calibrateCamera(object_points, image_points[c], image_size, camera_matrix[c],
                        dist_coeffs[c], rvecs, tvecs, mono_flags);
  }
  cv::Mat r_mat, t_mat, e_mat, f_mat;
  const double rms = cv::stereoCalibrate(
      object_points, image_points[0], image_points[1], camera_matrix[0], dist_coeffs[0],
      camera_matrix[1], dist_coeffs[1], image_size, r_mat, t_mat, e_mat, f_mat,
      cv::CALIB_FIX_ASPECT_RATIO + cv::CALIB_ZERO_TANGENT_DIST + cv::CALIB_USE_INTRINSIC_GUESS +
          cv::CALIB_SAME_FOCAL_LENGTH + cv::CALIB_RATIONAL_MODEL + cv::CALIB_FIX_K3 +
          cv::CALIB_FIX_K4 + cv::CALIB_FIX_K5,
      cv::TermCriteria(cv::TermCriteria::COUNT + cv::TermCriteria::EPS, 100, 1e-5));
  EXPECT_LT(rms, 0.01);
  cv::Mat r1, r2, p1, p2, q;
  cv::stereoRectify(camera_matrix[0], dist_coeffs[0], camera_matrix[1], dist_coeffs[1],
                    image_size, r_mat, t_mat, r1, r2, p1, p2, q);

  TempDir dir;
  {
    cv::FileStorage fs(dir.File("intrinsics.yml"), cv::FileStorage::WRITE);
    fs << "M1" << camera_matrix[0] << "D1" << dist_coeffs[0] << "M2" << camera_matrix[1] << "D2"
       << dist_coeffs[1];
    fs.open(dir.File("extrinsics.yml"), cv::FileStorage::WRITE);
    fs << "R" << r_mat << "T" << t_mat << "R1" << r1 << "R2" << r2 << "P1" << p1 << "P2" << p2
       << "Q" << q;
  }
  // The rational model: k1 k2 p1 p2 k3 k4 k5 k6 (OpenCV 4.6 returns 14, the rest zero).
  ASSERT_GE(dist_coeffs[0].total(), 8u);

  StereoCalibImportOptions options;
  options.image_width = image_size.width;
  options.image_height = image_size.height;
  options.metres_per_unit = 0.001;
  options.name1 = "left";
  options.name2 = "right";
  const Result<Rig> rig =
      ImportStereoCalib(dir.File("intrinsics.yml"), dir.File("extrinsics.yml"), options);
  ASSERT_TRUE(rig.ok()) << rig.status().ToString();
  ASSERT_EQ(rig->cameras.size(), 2u);
  EXPECT_EQ(rig->cameras[0].model.name, "left");
  for (int c = 0; c < 2; ++c) {
    const CameraModel& got = rig->cameras[static_cast<size_t>(c)].model;
    EXPECT_NEAR(got.fx, truth[c].fx, 0.5);
    EXPECT_NEAR(got.cx, truth[c].cx, 0.5);
    EXPECT_NEAR(got.cy, truth[c].cy, 0.5);
    EXPECT_NEAR(got.distortion[0], truth[c].distortion[0], 2e-3);
  }
  const CameraModel& right = rig->cameras[1].model;
  EXPECT_LT((right.translation_cam_from_table - t21).norm(), 1e-4);  // metres
  EXPECT_LT((right.rotation_cam_from_table - r21).norm(), 1e-4);
  EXPECT_EQ(rig->cameras[0].model.rotation_cam_from_table, Eigen::Matrix3d::Identity());

  // A D1 whose extra coefficients matter is refused, naming D1.
  {
    cv::Mat strong = dist_coeffs[0].clone();
    strong.at<double>(7) = 0.5;  // k6
    cv::FileStorage fs(dir.File("intrinsics.yml"), cv::FileStorage::WRITE);
    fs << "M1" << camera_matrix[0] << "D1" << strong << "M2" << camera_matrix[1] << "D2"
       << dist_coeffs[1];
  }
  const Result<Rig> refused =
      ImportStereoCalib(dir.File("intrinsics.yml"), dir.File("extrinsics.yml"), options);
  ASSERT_FALSE(refused.ok());
  EXPECT_NE(refused.status().message().find("D1"), std::string::npos)
      << refused.status().message();
  EXPECT_FALSE(ImportStereoCalib(dir.File("missing.yml"), dir.File("extrinsics.yml"), options).ok());
}

TEST(Rig, ExportsRosCameraInfo) {
  std::mt19937_64 rng(35);
  const CameraModel camera = testing::RandomCamera(rng, "cam3");
  const YAML::Node info = YAML::Load(FormatRosCameraInfo(camera));
  EXPECT_EQ(info["camera_name"].as<std::string>(), "cam3");
  EXPECT_EQ(info["image_width"].as<int>(), 1280);
  EXPECT_EQ(info["image_height"].as<int>(), 1024);
  EXPECT_EQ(info["distortion_model"].as<std::string>(), "plumb_bob");
  const auto k = info["camera_matrix"]["data"].as<std::vector<double>>();
  ASSERT_EQ(k.size(), 9u);
  EXPECT_EQ(k[0], camera.fx);
  EXPECT_EQ(k[2], camera.cx);
  EXPECT_EQ(k[4], camera.fy);
  EXPECT_EQ(k[5], camera.cy);
  const auto d = info["distortion_coefficients"]["data"].as<std::vector<double>>();
  ASSERT_EQ(d.size(), 5u);
  for (size_t i = 0; i < 5; ++i) EXPECT_EQ(d[i], camera.distortion[i]);
  EXPECT_EQ(info["projection_matrix"]["cols"].as<int>(), 4);
  EXPECT_EQ(info["projection_matrix"]["data"].as<std::vector<double>>().size(), 12u);
  EXPECT_EQ(info["rectification_matrix"]["data"].as<std::vector<double>>()[4], 1.0);
}

}  // namespace
}  // namespace ttv
