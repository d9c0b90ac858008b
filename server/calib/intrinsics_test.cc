// CalibrateIntrinsics on exact synthetic corners (a known camera with distortion, random board
// poses, no noise or 0.1 px), its failures (too few views, parallel poses) and view rejection;
// on the simulator's intrinsics step (rendered, detected, calibrated, against the rig); and on
// OpenCV's own sample images (left01..14, right01..14 of samples/data), compared with the
// recipe of OpenCV's calibration samples. Also the table placements.
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <limits>
#include <numbers>
#include <opencv2/calib3d.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <random>

#include "calib/calibration.h"
#include "sim/simulator.h"

namespace ttv::calib {
namespace {

constexpr double kPi = std::numbers::pi;

CameraModel TruthCamera() {
  CameraModel m;
  m.name = "cam0";
  m.image_width = 1280;
  m.image_height = 1024;
  m.fx = 1400.0;
  m.fy = 1397.0;
  m.cx = 652.3;
  m.cy = 505.1;
  m.distortion = {-0.21, 0.12, 0.0007, -0.0004, -0.03};
  return m;  // cam_from_table identity: the table frame is the camera's
}

struct SyntheticViews {
  std::vector<View> views;
  std::vector<Eigen::Isometry3d> cam_from_board;  // per view
};

// `count` random board poses, each with the whole board in the image, tilted by
// up to `max_tilt_deg` (exactly `max_tilt_deg` = 0: all fronto-parallel); corners projected
// through `camera` with Gaussian noise of `noise_px`.
SyntheticViews MakeViews(const BoardSpec& board,
                         const CameraModel& camera,
                         int count,
                         double max_tilt_deg,
                         double noise_px,
                         uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> unit(-1.0, 1.0);
  std::normal_distribution<double> noise(0.0, noise_px);
  SyntheticViews out;
  const Eigen::Vector3d centre_in_board(board.columns * board.square_m / 2,
                                        board.rows * board.square_m / 2, 0.0);
  while (static_cast<int>(out.views.size()) < count) {
    // The board's centre anywhere in the middle 80 % of the image, 0.6 to 1.2 m away.
    const double z = 0.9 + 0.3 * unit(rng);
    const Eigen::Vector3d centre(0.4 * unit(rng) * camera.image_width / camera.fx * z,
                                 0.4 * unit(rng) * camera.image_height / camera.fy * z, z);
    const double axis = kPi * unit(rng);
    const double tilt = max_tilt_deg * (0.3 + 0.7 * std::abs(unit(rng))) * kPi / 180.0;
    const Eigen::Matrix3d r =
        (Eigen::AngleAxisd(tilt, Eigen::Vector3d(std::cos(axis), std::sin(axis), 0.0)) *
         Eigen::AngleAxisd(0.5 * unit(rng), Eigen::Vector3d::UnitZ()))
            .toRotationMatrix();
    Eigen::Isometry3d cam_from_board = Eigen::Isometry3d::Identity();
    cam_from_board.linear() = r;
    cam_from_board.translation() = centre - r * centre_in_board;
    View view;
    view.pose_id = static_cast<int>(out.views.size());
    bool inside = true;
    for (int id = 0; id < board.CornerCount() && inside; ++id) {
      const std::optional<Eigen::Vector2d> p =
          camera.Project(cam_from_board * board.CornerInBoard(id));
      inside = p && p->x() > 20 && p->y() > 20 && p->x() < camera.image_width - 21 &&
               p->y() < camera.image_height - 21;
      if (!inside) break;
      view.detection.ids.push_back(id);
      view.detection.pixels.push_back(*p + Eigen::Vector2d(noise(rng), noise(rng)));
    }
    if (!inside) continue;
    out.views.push_back(std::move(view));
    out.cam_from_board.push_back(cam_from_board);
  }
  return out;
}

CameraModel Blank(const CameraModel& truth) {
  CameraModel m;
  m.name = truth.name;
  m.image_width = truth.image_width;
  m.image_height = truth.image_height;
  return m;
}

TEST(IntrinsicsOptions, Check) {
  EXPECT_TRUE(IntrinsicsOptions().Check().ok());
  IntrinsicsOptions o;
  o.min_views = 2;
  EXPECT_EQ(o.Check().field(), "min_views");
  o = {};
  o.max_view_rms_px = 0.0;
  EXPECT_EQ(o.Check().field(), "max_view_rms_px");
}

TEST(IntrinsicsTablePlacement, BoardLiesFlatPrintedSideUp) {
  const BoardSpec board = SimCheckerboard();
  TablePlacement p;
  p.x_m = 0.7;
  p.y_m = -0.2;
  p.yaw_deg = 30.0;
  p.thickness_m = 0.004;
  const Eigen::Isometry3d t = p.TableFromBoard(board);
  EXPECT_NEAR(t.linear().determinant(), 1.0, 1e-12);
  EXPECT_TRUE(t.linear().isUnitary(1e-12));
  const Eigen::Vector3d centre = t * Eigen::Vector3d(0.3, 0.21, 0.0);
  EXPECT_TRUE(centre.isApprox(Eigen::Vector3d(0.7, -0.2, 0.004), 1e-12));
  EXPECT_TRUE((t.linear() * Eigen::Vector3d::UnitZ()).isApprox(-Eigen::Vector3d::UnitZ()));
  const double yaw = 30.0 * kPi / 180.0;
  EXPECT_TRUE((t.linear() * Eigen::Vector3d::UnitX())
                  .isApprox(Eigen::Vector3d(std::cos(yaw), std::sin(yaw), 0.0)));
  // Every corner on the printed face, thickness_m above the surface.
  for (int id = 0; id < board.CornerCount(); ++id) {
    EXPECT_NEAR((t * board.CornerInBoard(id)).z(), 0.004, 1e-12);
  }
  const std::vector<TablePlacement> defaults = DefaultTablePlacements();
  ASSERT_EQ(defaults.size(), 1u);  // the centre of the player's half
  EXPECT_DOUBLE_EQ(defaults[0].x_m, -0.685);
  EXPECT_DOUBLE_EQ(defaults[0].y_m, 0.0);
  EXPECT_DOUBLE_EQ(defaults[0].yaw_deg, 0.0);
}

// The largest distance between the model's and the truth's pixels of the same rays over the
// middle `fraction` of the image (the part the views cover), pixels.
double WorstPixelError(const CameraModel& model, const CameraModel& truth, double fraction) {
  double worst = 0.0;
  const double margin = (1.0 - fraction) / 2.0;
  for (double y = margin; y <= 1.0 - margin + 1e-9; y += fraction / 16) {
    for (double x = margin; x <= 1.0 - margin + 1e-9; x += fraction / 16) {
      const Eigen::Vector2d pixel(x * (truth.image_width - 1), y * (truth.image_height - 1));
      const std::optional<Eigen::Vector2d> ray = truth.Undistort(pixel);
      if (!ray) return std::numeric_limits<double>::infinity();
      const std::optional<Eigen::Vector2d> p =
          model.Project(Eigen::Vector3d(ray->x(), ray->y(), 1.0));
      if (!p) return std::numeric_limits<double>::infinity();
      worst = std::max(worst, (*p - pixel).norm());
    }
  }
  return worst;
}

// Without noise the solve is exact: the conventions (board frame, pixel centres, distortion
// order) agree with CameraModel's.
TEST(Intrinsics, RecoversAKnownCameraExactlyWithoutNoise) {
  const BoardSpec board = SimCheckerboard();
  const CameraModel truth = TruthCamera();
  const SyntheticViews s = MakeViews(board, truth, 15, 45.0, 0.0, 3);
  const Result<IntrinsicsResult> r = CalibrateIntrinsics(board, {}, Blank(truth), s.views);
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  const CameraModel& m = r->model;
  // calibrateCamera takes float pixels: exact to about 1e-4 px.
  EXPECT_NEAR(m.fx, truth.fx, 1e-3);
  EXPECT_NEAR(m.fy, truth.fy, 1e-3);
  EXPECT_NEAR(m.cx, truth.cx, 1e-3);
  EXPECT_NEAR(m.cy, truth.cy, 1e-3);
  for (size_t j = 0; j < 5; ++j) EXPECT_NEAR(m.distortion[j], truth.distortion[j], 5e-5) << j;
  EXPECT_LT(r->rms_px, 1e-4);
  ASSERT_EQ(r->cam_from_board.size(), 15u);
  for (const auto& [pose_id, pose] : r->cam_from_board) {
    const Eigen::Isometry3d& t = s.cam_from_board[static_cast<size_t>(pose_id)];
    EXPECT_LT(Eigen::AngleAxisd(pose.linear().transpose() * t.linear()).angle(), 1e-6);
    EXPECT_LT((pose.translation() - t.translation()).norm(), 1e-6);
  }
}

// 15 views, 0.1 px noise on each coordinate. fx and fy come within 0.1 %; the principal point
// is tied to the tangential coefficients, so with this board and this many views it is only
// good to calibrateCamera's standard deviation (0.6 to 0.9 px here, checked within 3 sigma);
// RecoversThePrincipalPointWithMoreData pins it within 0.5 px.
TEST(Intrinsics, RecoversAKnownCamera) {
  const BoardSpec board = SimCheckerboard();
  const CameraModel truth = TruthCamera();
  const SyntheticViews s = MakeViews(board, truth, 15, 50.0, 0.1, 3);
  const Result<IntrinsicsResult> r = CalibrateIntrinsics(board, {}, Blank(truth), s.views);
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  const CameraModel& m = r->model;
  EXPECT_EQ(m.name, "cam0");
  EXPECT_NEAR(m.fx / truth.fx, 1.0, 1e-3);
  EXPECT_NEAR(m.fy / truth.fy, 1.0, 1e-3);
  for (size_t j = 0; j < 4; ++j) {
    EXPECT_GT(r->std_dev[j], 0.0);
    EXPECT_LT(r->std_dev[j], 1.0);
  }
  EXPECT_LT(std::abs(m.fx - truth.fx), 3.0 * r->std_dev[0]);
  EXPECT_LT(std::abs(m.fy - truth.fy), 3.0 * r->std_dev[1]);
  EXPECT_LT(std::abs(m.cx - truth.cx), 3.0 * r->std_dev[2]);
  EXPECT_LT(std::abs(m.cy - truth.cy), 3.0 * r->std_dev[3]);
  EXPECT_NEAR(r->rms_px, 0.1 * std::sqrt(2.0), 0.02);
  EXPECT_LT(WorstPixelError(m, truth, 0.8), 0.5);
  ASSERT_EQ(r->views.size(), 15u);
  ASSERT_EQ(r->cam_from_board.size(), 15u);
  for (size_t i = 0; i < 15; ++i) {
    EXPECT_TRUE(r->views[i].used);
    EXPECT_TRUE(r->views[i].reason.empty());
    EXPECT_LT(r->views[i].rms_px, 0.25);
    const auto& [pose_id, pose] = r->cam_from_board[i];
    EXPECT_EQ(pose_id, s.views[i].pose_id);
    const Eigen::Isometry3d& t = s.cam_from_board[static_cast<size_t>(pose_id)];
    EXPECT_LT(Eigen::AngleAxisd(pose.linear().transpose() * t.linear()).angle() * 180.0 / kPi, 0.1);
    EXPECT_LT((pose.translation() - t.translation()).norm(), 0.002);
  }
}

// More corners (14x10 squares) and views (30): the principal point within 0.5 px.
TEST(Intrinsics, RecoversThePrincipalPointWithMoreData) {
  BoardSpec board = SimCheckerboard();
  board.columns = 14;
  board.rows = 10;
  board.square_m = 0.045;
  const CameraModel truth = TruthCamera();
  const SyntheticViews s = MakeViews(board, truth, 30, 50.0, 0.1, 11);
  const Result<IntrinsicsResult> r = CalibrateIntrinsics(board, {}, Blank(truth), s.views);
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  EXPECT_NEAR(r->model.fx / truth.fx, 1.0, 5e-4);
  EXPECT_NEAR(r->model.fy / truth.fy, 1.0, 5e-4);
  EXPECT_NEAR(r->model.cx, truth.cx, 0.5);
  EXPECT_NEAR(r->model.cy, truth.cy, 0.5);
  EXPECT_LT(WorstPixelError(r->model, truth, 0.8), 0.5);
}

TEST(Intrinsics, UsesAGuessAndHoldsK3) {
  const BoardSpec board = SimCheckerboard();
  CameraModel truth = TruthCamera();
  truth.distortion[4] = 0.0;
  const SyntheticViews s = MakeViews(board, truth, 12, 40.0, 0.1, 5);
  CameraModel guess = Blank(truth);
  guess.fx = guess.fy = 1300.0;
  guess.cx = 640.0;
  guess.cy = 512.0;
  IntrinsicsOptions options;
  options.fix_k3 = true;
  const Result<IntrinsicsResult> r = CalibrateIntrinsics(board, options, guess, s.views);
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  EXPECT_NEAR(r->model.fx / truth.fx, 1.0, 1e-3);
  EXPECT_LT(std::abs(r->model.cx - truth.cx), 3.0 * r->std_dev[2]);
  EXPECT_LT(std::abs(r->model.cy - truth.cy), 3.0 * r->std_dev[3]);
  EXPECT_EQ(r->model.distortion[4], 0.0);
  EXPECT_EQ(r->std_dev[8], 0.0);
  EXPECT_NEAR(r->model.distortion[0], truth.distortion[0], 0.01);
}

TEST(Intrinsics, ParallelPosesAreDegenerate) {
  const BoardSpec board = SimCheckerboard();
  const CameraModel truth = TruthCamera();
  const SyntheticViews s = MakeViews(board, truth, 15, 0.0, 0.1, 4);
  const Result<IntrinsicsResult> r = CalibrateIntrinsics(board, {}, Blank(truth), s.views);
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.status().code(), StatusCode::kFailedPrecondition);
  EXPECT_NE(r.status().message().find("degenerate"), std::string::npos) << r.status().message();
  EXPECT_NE(r.status().message().find("parallel"), std::string::npos);
}

TEST(Intrinsics, TooFewViews) {
  const BoardSpec board = SimCheckerboard();
  const CameraModel truth = TruthCamera();
  SyntheticViews s = MakeViews(board, truth, 5, 40.0, 0.1, 6);
  View lost;
  lost.detection.message = "not found whole";
  s.views.push_back(lost);
  const Result<IntrinsicsResult> r = CalibrateIntrinsics(board, {}, Blank(truth), s.views);
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.status().code(), StatusCode::kFailedPrecondition);
  EXPECT_NE(r.status().message().find("5 usable views"), std::string::npos) << r.status().message();
  EXPECT_NE(r.status().message().find("min_views 8"), std::string::npos);
}

// A view with a gross error (a row of corners 6 px off) is dropped with the reason; views with
// no usable detection are listed with theirs; the rest calibrate as before.
TEST(Intrinsics, RejectsBadViewsWithTheReason) {
  const BoardSpec board = SimCheckerboard();
  const CameraModel truth = TruthCamera();
  SyntheticViews s = MakeViews(board, truth, 14, 45.0, 0.1, 7);
  for (int id = 18; id < 27; ++id) {
    s.views[4].detection.pixels[static_cast<size_t>(id)] += Eigen::Vector2d(6.0, -3.0);
  }
  View lost;
  lost.pose_id = 100;
  lost.detection.message = "no markers";
  View line = s.views[0];  // corners of one row only
  line.pose_id = 101;
  line.detection.ids.resize(9);
  line.detection.pixels.resize(9);
  View few = s.views[1];
  few.pose_id = 102;
  few.detection.ids = {0, 1, 9, 10};
  few.detection.pixels = {few.detection.pixels[0], few.detection.pixels[1], few.detection.pixels[9],
                          few.detection.pixels[10]};
  s.views.push_back(lost);
  s.views.push_back(line);
  s.views.push_back(few);
  const Result<IntrinsicsResult> r = CalibrateIntrinsics(board, {}, Blank(truth), s.views);
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  ASSERT_EQ(r->views.size(), 17u);
  EXPECT_FALSE(r->views[4].used);
  EXPECT_NE(r->views[4].reason.find("max_view_rms_px"), std::string::npos) << r->views[4].reason;
  EXPECT_GT(r->views[4].rms_px, 1.5);
  EXPECT_EQ(r->views[14].reason, "board not found: no markers");
  EXPECT_EQ(r->views[15].reason, "corners all on one line of the board");
  EXPECT_EQ(r->views[16].reason, "only 4 corners (need 6)");
  int used = 0;
  for (const ViewError& e : r->views) used += e.used ? 1 : 0;
  EXPECT_EQ(used, 13);
  EXPECT_EQ(r->cam_from_board.size(), 13u);
  EXPECT_LT(r->rms_px, 0.2);
  EXPECT_NEAR(r->model.fx / truth.fx, 1.0, 1e-3);
  EXPECT_NEAR(r->model.cx, truth.cx, 0.5);
}

TEST(Intrinsics, RefusesBadInput) {
  const BoardSpec board = SimCheckerboard();
  const CameraModel truth = TruthCamera();
  SyntheticViews s = MakeViews(board, truth, 9, 40.0, 0.1, 8);
  s.views[3].camera = 1;
  Result<IntrinsicsResult> r = CalibrateIntrinsics(board, {}, Blank(truth), s.views);
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.status().code(), StatusCode::kInvalidArgument);
  EXPECT_NE(r.status().message().find("cameras 0 and 1"), std::string::npos);
  CameraModel no_size = Blank(truth);
  no_size.image_width = 0;
  r = CalibrateIntrinsics(board, {}, no_size, {});
  EXPECT_FALSE(r.ok());
  IntrinsicsOptions bad;
  bad.min_views = 0;
  r = CalibrateIntrinsics(board, bad, Blank(truth), {});
  EXPECT_EQ(r.status().field(), "min_views");
}

// The simulator's intrinsics step for cam0 (corners4 rig at 640x512, 14 poses of the 10x7
// checkerboard), detected and calibrated, against the rig's camera.
TEST(Intrinsics, SimulatedCamera) {
  sim::SimulatorOptions options;
  options.name = "calibration_board";
  options.scene.type = sim::ScenarioType::kCalibrationBoard;
  options.scene.calibration_mode = sim::CalibrationMode::kIntrinsics;
  options.scene.board_cameras = {"cam0"};
  options.scene.intrinsics_views = 14;
  options.scene.duration_s = 0.0;
  options.scene.seed = 5;
  options.rig.image_width = 640;
  options.rig.image_height = 512;
  options.rig.frame_rate = 5.0;
  options.render.noise_sigma = 2.0;
  options.time_offset_max_s = 0.0;
  options.timestamp_jitter_s = 0.0;
  Result<std::unique_ptr<sim::Simulator>> created = sim::Simulator::Create(options);
  ASSERT_TRUE(created.ok()) << created.status().ToString();
  const sim::Simulator& simulator = **created;
  const CameraModel& truth = simulator.rig().cameras[0].model;
  const BoardSpec board = SimCheckerboard();
  std::vector<View> views;
  for (const sim::CalibrationPlanRow& row : simulator.scene().calibration_plan()) {
    if (row.step != sim::CalibrationStep::kIntrinsics || row.camera != 0) continue;
    for (uint64_t k = 0; k < simulator.num_frames(); ++k) {
      const std::optional<double> t = simulator.ExposureEnd(0, k);
      if (!t || *t < row.start_s + 0.01 || *t > row.end_s - 0.01) continue;
      View view;
      view.pose_id = static_cast<int>(views.size());
      view.detection = DetectBoard(board, {}, simulator.Render(k).images[0]);
      views.push_back(view);
      break;
    }
  }
  ASSERT_EQ(views.size(), 14u);
  CameraModel initial;
  initial.name = truth.name;
  initial.image_width = truth.image_width;
  initial.image_height = truth.image_height;
  const Result<IntrinsicsResult> r = CalibrateIntrinsics(board, {}, initial, views);
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  const CameraModel& m = r->model;
  int used = 0;
  for (const ViewError& e : r->views) used += e.used ? 1 : 0;
  std::printf(
      "simulated cam0 640x512: %d of %zu views, RMS %.3f px; fx %.2f (truth %.2f) fy %.2f "
      "cx %.2f (%.2f) cy %.2f (%.2f) k1 %.4f (%.4f) k2 %.4f (%.4f); std fx %.2f cx %.2f\n",
      used, views.size(), r->rms_px, m.fx, truth.fx, m.fy, m.cx, truth.cx, m.cy, truth.cy,
      m.distortion[0], truth.distortion[0], m.distortion[1], truth.distortion[1], r->std_dev[0],
      r->std_dev[2]);
  EXPECT_EQ(used, 14);
  EXPECT_LT(r->rms_px, 0.2);
  EXPECT_NEAR(m.fx / truth.fx, 1.0, 1e-3);
  EXPECT_NEAR(m.fy / truth.fy, 1.0, 1e-3);
  EXPECT_NEAR(m.cx, truth.cx, 1.0);
  EXPECT_NEAR(m.cy, truth.cy, 1.0);
  EXPECT_LT(WorstPixelError(m, truth, 0.8), 0.5);
}

// OpenCV's samples/data stereo pairs (Debian: opencv-doc), 9x6 inner corners.
std::string SampleImage(const std::string& side, int i) {
  char name[32];
  std::snprintf(name, sizeof(name), "%s%02d.jpg", side.c_str(), i);
  return std::string("/usr/share/doc/opencv-doc/examples/data/") + name;
}

// The image at `path`, or at `path`.gz (decompressed with gzip); empty if neither is there.
cv::Mat ReadGrey(const std::string& path) {
  if (std::filesystem::exists(path)) return cv::imread(path, cv::IMREAD_GRAYSCALE);
  if (!std::filesystem::exists(path + ".gz")) return {};
  std::FILE* pipe = ::popen(("gzip -dc '" + path + ".gz'").c_str(), "r");
  if (pipe == nullptr) return {};
  std::vector<uint8_t> bytes;
  uint8_t buffer[65536];
  size_t n = 0;
  while ((n = std::fread(buffer, 1, sizeof(buffer), pipe)) > 0)
    bytes.insert(bytes.end(), buffer, buffer + n);
  ::pclose(pipe);
  return bytes.empty() ? cv::Mat() : cv::imdecode(bytes, cv::IMREAD_GRAYSCALE);
}

TEST(Intrinsics, OpenCvSampleImages) {
  BoardSpec board;
  board.columns = 10;
  board.rows = 7;
  board.square_m = 0.025;
  const cv::Size pattern(board.corners_x(), board.corners_y());
  int images = 0;
  for (const std::string side : {"left", "right"}) {
    std::vector<View> views;
    std::vector<std::vector<cv::Point3f>> object;
    std::vector<std::vector<cv::Point2f>> recipe;
    cv::Size size;
    for (int i = 1; i <= 14; ++i) {
      const cv::Mat grey = ReadGrey(SampleImage(side, i));
      if (grey.empty()) continue;  // left10/right10 are not in the set
      ++images;
      size = grey.size();
      View view;
      view.pose_id = i;
      view.detection = DetectBoard(board, {}, grey);
      EXPECT_TRUE(view.detection.found()) << side << i << ": " << view.detection.message;
      views.push_back(view);
      // OpenCV's samples (calibration.cpp, stereo_calib.cpp): the classic detector and
      // cornerSubPix with an 11x11 half-window.
      std::vector<cv::Point2f> corners;
      if (cv::findChessboardCorners(grey, pattern, corners,
                                    cv::CALIB_CB_ADAPTIVE_THRESH | cv::CALIB_CB_NORMALIZE_IMAGE)) {
        cv::cornerSubPix(
            grey, corners, cv::Size(11, 11), cv::Size(-1, -1),
            cv::TermCriteria(cv::TermCriteria::COUNT + cv::TermCriteria::EPS, 30, 0.01));
        recipe.push_back(corners);
        std::vector<cv::Point3f> o;
        for (int id = 0; id < board.CornerCount(); ++id) {
          const Eigen::Vector3d p = board.CornerInBoard(id);
          o.emplace_back(static_cast<float>(p.x()), static_cast<float>(p.y()), 0.f);
        }
        object.push_back(o);
      }
    }
    if (views.empty()) continue;
    CameraModel initial;
    initial.name = side;
    initial.image_width = size.width;
    initial.image_height = size.height;
    const Result<IntrinsicsResult> r = CalibrateIntrinsics(board, {}, initial, views);
    ASSERT_TRUE(r.ok()) << r.status().ToString();
    cv::Mat k, d;
    std::vector<cv::Mat> rvecs, tvecs;
    const double recipe_rms = cv::calibrateCamera(object, recipe, size, k, d, rvecs, tvecs);
    int used = 0;
    for (const ViewError& e : r->views) used += e.used ? 1 : 0;
    std::printf(
        "%s: %zu images; ours %d views RMS %.4f px fx %.2f fy %.2f cx %.2f cy %.2f "
        "(std %.2f %.2f %.2f %.2f) k1 %.4f; recipe %zu views RMS %.4f px fx %.2f fy %.2f "
        "cx %.2f cy %.2f k1 %.4f\n",
        side.c_str(), views.size(), used, r->rms_px, r->model.fx, r->model.fy, r->model.cx,
        r->model.cy, r->std_dev[0], r->std_dev[1], r->std_dev[2], r->std_dev[3],
        r->model.distortion[0], recipe.size(), recipe_rms, k.at<double>(0, 0), k.at<double>(1, 1),
        k.at<double>(0, 2), k.at<double>(1, 2), d.at<double>(0));
    RecordProperty(side + "_rms_px", std::to_string(r->rms_px));
    RecordProperty(side + "_recipe_rms_px", std::to_string(recipe_rms));
    EXPECT_EQ(used, static_cast<int>(views.size()));
    EXPECT_LT(r->rms_px, 0.5);
    EXPECT_NEAR(r->model.fx / k.at<double>(0, 0), 1.0, 0.02);
    EXPECT_NEAR(r->model.cx, k.at<double>(0, 2), 10.0);
  }
  if (images == 0) GTEST_SKIP() << "OpenCV's sample images (opencv-doc) are not installed";
}

}  // namespace
}  // namespace ttv::calib
