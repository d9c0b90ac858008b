// Board specs and detection on synthetic views: a board drawn in code (checkerboard squares
// exactly, ChArUco from OpenCV's own drawing as the simulator prints it) seen by a known
// pinhole camera from a known pose, supersampled, with noise; the detected corners compared
// with the projected truth and solvePnP's pose with the true pose. Then the simulator's own
// renderings of both boards against the scene's truth.
#include "calib/board.h"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <cstdio>
#include <numbers>
#include <opencv2/aruco/charuco.hpp>
#include <opencv2/calib3d.hpp>
#include <opencv2/imgproc.hpp>
#include <random>

#include "sim/simulator.h"

namespace ttv::calib {
namespace {

constexpr double kPi = std::numbers::pi;

struct SynthCamera {
  int width = 1280;
  int height = 1024;
  double f = 1400.0;
  cv::Matx33d K() const {
    return {f, 0.0, (width - 1) / 2.0, 0.0, f, (height - 1) / 2.0, 0.0, 0.0, 1.0};
  }
};

// The board facing the camera (board axes along the camera's) with its pattern's centre at
// `centre_in_cam`, then turned about its centre: `roll_deg` about the camera's z (in the image),
// then tilted by `tilt_deg` about the axis at `tilt_axis_deg` in the image plane.
Eigen::Isometry3d CamFromBoard(const BoardSpec& board,
                               const Eigen::Vector3d& centre_in_cam,
                               double roll_deg,
                               double tilt_deg = 0.0,
                               double tilt_axis_deg = 0.0) {
  const double a = tilt_axis_deg * kPi / 180.0;
  const Eigen::Matrix3d r =
      (Eigen::AngleAxisd(tilt_deg * kPi / 180.0, Eigen::Vector3d(std::cos(a), std::sin(a), 0)) *
       Eigen::AngleAxisd(roll_deg * kPi / 180.0, Eigen::Vector3d::UnitZ()))
          .toRotationMatrix();
  const Eigen::Vector3d centre_in_board(board.columns * board.square_m / 2,
                                        board.rows * board.square_m / 2, 0.0);
  Eigen::Isometry3d cam_from_board = Eigen::Isometry3d::Identity();
  cam_from_board.linear() = r;
  cam_from_board.translation() = centre_in_cam - r * centre_in_board;
  return cam_from_board;
}

Eigen::Vector2d ProjectCorner(const SynthCamera& camera,
                              const Eigen::Isometry3d& cam_from_board,
                              const Eigen::Vector3d& point_in_board) {
  const Eigen::Vector3d p = cam_from_board * point_in_board;
  return {camera.f * p.x() / p.z() + (camera.width - 1) / 2.0,
          camera.f * p.y() / p.z() + (camera.height - 1) / 2.0};
}

// The print as the simulator makes it: 4 px per mm for ChArUco (OpenCV's draw), squares exact
// for the checkerboard (top-left square dark), a white border of half a square.
class Print {
 public:
  explicit Print(const BoardSpec& board) : board_(board) {
    if (board.kind == BoardKind::kCharuco) {
      const cv::Ptr<cv::aruco::CharucoBoard> charuco = cv::aruco::CharucoBoard::create(
          board.columns, board.rows, static_cast<float>(board.square_m),
          static_cast<float>(board.marker_m),
          cv::aruco::getPredefinedDictionary(cv::aruco::DICT_4X4_50));
      const int px = static_cast<int>(std::lround(board.square_m * 4000.0));
      charuco->draw(cv::Size(board.columns * px, board.rows * px), texture_, 0, 1);
    }
  }
  // Grey level at board point (x, y); negative outside the board (border included).
  double At(double x, double y) const {
    const double w = board_.columns * board_.square_m, h = board_.rows * board_.square_m;
    const double margin = 0.5 * board_.square_m;
    if (x < -margin || y < -margin || x >= w + margin || y >= h + margin) return -1.0;
    if (x < 0.0 || y < 0.0 || x >= w || y >= h) return kLight;
    if (board_.kind == BoardKind::kCheckerboard) {
      const int c = static_cast<int>(x / board_.square_m),
                r = static_cast<int>(y / board_.square_m);
      return (c + r) % 2 == 0 ? kDark : kLight;
    }
    const int c = std::min(texture_.cols - 1, static_cast<int>(x / w * texture_.cols));
    const int r = std::min(texture_.rows - 1, static_cast<int>(y / h * texture_.rows));
    return texture_.at<uint8_t>(r, c) < 128 ? kDark : kLight;
  }

 private:
  static constexpr double kDark = 30.0, kLight = 215.0;
  BoardSpec board_;
  cv::Mat texture_;
};

// 8-bit grey view of the board, `supersample`^2 samples per pixel, Gaussian noise.
cv::Mat Render(const BoardSpec& board,
               const SynthCamera& camera,
               const Eigen::Isometry3d& cam_from_board,
               double noise_sigma = 2.0,
               uint64_t seed = 1,
               int supersample = 3) {
  const Print print(board);
  const cv::Matx33d k = camera.K();
  const Eigen::Matrix3d r = cam_from_board.linear();
  const Eigen::Vector3d t = cam_from_board.translation();
  Eigen::Matrix3d h;
  h.col(0) = r.col(0);
  h.col(1) = r.col(1);
  h.col(2) = t;
  Eigen::Matrix3d km;
  for (int i = 0; i < 3; ++i) {
    for (int j = 0; j < 3; ++j) km(i, j) = k(i, j);
  }
  const Eigen::Matrix3d board_from_pixel = (km * h).inverse();
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> noise(0.0, noise_sigma);
  cv::Mat image(camera.height, camera.width, CV_8U);
  for (int v = 0; v < camera.height; ++v) {
    for (int u = 0; u < camera.width; ++u) {
      double sum = 0.0;
      for (int i = 0; i < supersample; ++i) {
        for (int j = 0; j < supersample; ++j) {
          const Eigen::Vector3d q =
              board_from_pixel * Eigen::Vector3d(u + (j + 0.5) / supersample - 0.5,
                                                 v + (i + 0.5) / supersample - 0.5, 1.0);
          double value = q.z() > 0.0 ? print.At(q.x() / q.z(), q.y() / q.z()) : -1.0;
          // The background: smooth diagonal stripes (a product of sines would be a faint
          // checkerboard, and is found as one).
          if (value < 0.0) value = 60.0 + 20.0 * std::sin(0.013 * u + 0.021 * v);
          sum += value;
        }
      }
      const double grey = sum / (supersample * supersample) + noise(rng);
      image.at<uint8_t>(v, u) = cv::saturate_cast<uint8_t>(grey);
    }
  }
  return image;
}

struct Errors {
  double max_px = 0.0, rms_px = 0.0, rotation_deg = 0.0, translation_m = 0.0;
};

// Detected corners against the truth, and solvePnP's pose against cam_from_board.
Errors Compare(const BoardSpec& board,
               const SynthCamera& camera,
               const Eigen::Isometry3d& cam_from_board,
               const BoardDetection& d) {
  Errors e;
  std::vector<cv::Point3d> object;
  std::vector<cv::Point2d> image;
  for (size_t i = 0; i < d.ids.size(); ++i) {
    const Eigen::Vector3d p = board.CornerInBoard(d.ids[i]);
    const double error = (d.pixels[i] - ProjectCorner(camera, cam_from_board, p)).norm();
    e.max_px = std::max(e.max_px, error);
    e.rms_px += error * error;
    object.emplace_back(p.x(), p.y(), p.z());
    image.emplace_back(d.pixels[i].x(), d.pixels[i].y());
  }
  e.rms_px = std::sqrt(e.rms_px / std::max<size_t>(1, d.ids.size()));
  cv::Mat rvec, tvec, rm;
  cv::solvePnP(object, image, camera.K(), cv::noArray(), rvec, tvec);
  cv::Rodrigues(rvec, rm);
  Eigen::Matrix3d r;
  for (int i = 0; i < 3; ++i) {
    for (int j = 0; j < 3; ++j) r(i, j) = rm.at<double>(i, j);
  }
  e.rotation_deg = Eigen::AngleAxisd(r.transpose() * cam_from_board.linear()).angle() * 180.0 / kPi;
  e.translation_m = (Eigen::Vector3d(tvec.at<double>(0), tvec.at<double>(1), tvec.at<double>(2)) -
                     cam_from_board.translation())
                        .norm();
  return e;
}

TEST(BoardSpec, SimBoardsAreValidAndDescribed) {
  EXPECT_TRUE(SimCheckerboard().Check().ok());
  EXPECT_TRUE(SimCharuco().Check().ok());
  EXPECT_EQ(SimCheckerboard().Describe(), "checkerboard 10x7 squares of 60 mm");
  EXPECT_EQ(SimCharuco().Describe(), "ChArUco 7x5 squares of 50 mm (37 mm markers, DICT_4X4_50)");
  EXPECT_EQ(SimCheckerboard().CornerCount(), 54);
  EXPECT_EQ(SimCharuco().CornerCount(), 24);
}

TEST(BoardSpec, CheckNamesTheField) {
  BoardSpec b = SimCheckerboard();
  b.columns = 2;
  EXPECT_EQ(b.Check().field(), "columns");
  b = SimCheckerboard();
  b.square_m = 0.0;
  EXPECT_EQ(b.Check().field(), "square_m");
  b = SimCharuco();
  b.marker_m = b.square_m;
  EXPECT_EQ(b.Check().field(), "marker_m");
  b = SimCharuco();
  b.dictionary = "DICT_4X4_51";
  EXPECT_EQ(b.Check().field(), "dictionary");
  EXPECT_NE(b.Check().message().find("DICT_APRILTAG_36h11"), std::string::npos);
  b = SimCharuco();
  b.columns = b.rows = 12;  // 72 markers, DICT_4X4_50 has 50
  EXPECT_EQ(b.Check().field(), "dictionary");
  b.dictionary = "DICT_4X4_100";
  EXPECT_TRUE(b.Check().ok());
  // A checkerboard ignores the marker fields.
  b = SimCheckerboard();
  b.dictionary = "nonsense";
  EXPECT_TRUE(b.Check().ok());
}

TEST(BoardSpec, CornersAreRowMajorFromTheTopLeft) {
  const BoardSpec b = SimCheckerboard();
  EXPECT_TRUE(b.CornerInBoard(0).isApprox(Eigen::Vector3d(0.06, 0.06, 0.0)));
  EXPECT_TRUE(b.CornerInBoard(1).isApprox(Eigen::Vector3d(0.12, 0.06, 0.0)));
  EXPECT_TRUE(b.CornerInBoard(9).isApprox(Eigen::Vector3d(0.06, 0.12, 0.0)));
  EXPECT_TRUE(b.CornerInBoard(53).isApprox(Eigen::Vector3d(0.54, 0.36, 0.0)));
}

// OpenCV 4.6's ChArUco corners are the board frame's (y down the print, origin top-left).
TEST(BoardSpec, CharucoCornersMatchOpenCv) {
  const BoardSpec b = SimCharuco();
  const cv::Ptr<cv::aruco::CharucoBoard> charuco = cv::aruco::CharucoBoard::create(
      b.columns, b.rows, static_cast<float>(b.square_m), static_cast<float>(b.marker_m),
      cv::aruco::getPredefinedDictionary(cv::aruco::DICT_4X4_50));
  ASSERT_EQ(static_cast<int>(charuco->chessboardCorners.size()), b.CornerCount());
  for (int id = 0; id < b.CornerCount(); ++id) {
    const cv::Point3f& p = charuco->chessboardCorners[static_cast<size_t>(id)];
    EXPECT_NEAR((b.CornerInBoard(id) - Eigen::Vector3d(p.x, p.y, p.z)).norm(), 0.0, 1e-6) << id;
  }
}

TEST(BoardDetectorOptions, Check) {
  EXPECT_TRUE(BoardDetectorOptions().Check().ok());
  BoardDetectorOptions o;
  o.min_corners = 3;
  EXPECT_EQ(o.Check().field(), "min_corners");
  o = {};
  o.downscale_above_width = 10;
  EXPECT_EQ(o.Check().field(), "downscale_above_width");
  // DetectBoard reports bad options as its message.
  const BoardDetection d = DetectBoard(SimCheckerboard(), o, cv::Mat(100, 100, CV_8U));
  EXPECT_FALSE(d.found());
  EXPECT_NE(d.message.find("downscale_above_width"), std::string::npos);
}

// The checkerboard turned in the image and tilted: ids always in the board frame (the turn by
// 180 degrees resolved by the black top-left square), corners within 0.3 px of the truth.
TEST(BoardDetect, CheckerboardIdsFollowTheBoardFrame) {
  const BoardSpec board = SimCheckerboard();
  const SynthCamera camera;
  struct Case {
    double roll, tilt, axis;
  };
  const Case cases[] = {{0, 0, 0},     {180, 0, 0},    {90, 0, 0},     {-90, 0, 0},
                        {30, 35, 10},  {150, 40, 100}, {-120, 45, 60}, {200, 30, -30},
                        {270, 25, 45}, {10, 50, 90}};
  double sum_sq = 0.0;
  int corners = 0;
  uint64_t seed = 1;
  for (const Case& c : cases) {
    const Eigen::Isometry3d pose =
        CamFromBoard(board, Eigen::Vector3d(0.05, -0.03, 1.5), c.roll, c.tilt, c.axis);
    const BoardDetection d = DetectBoard(board, {}, Render(board, camera, pose, 2.0, seed++));
    ASSERT_TRUE(d.found()) << "roll " << c.roll << " tilt " << c.tilt << ": " << d.message;
    ASSERT_EQ(static_cast<int>(d.ids.size()), board.CornerCount());
    const Errors e = Compare(board, camera, pose, d);
    std::printf(
        "checkerboard roll %.0f tilt %.0f: RMS %.3f px, max %.3f px, pose %.3f deg %.2f mm\n",
        c.roll, c.tilt, e.rms_px, e.max_px, e.rotation_deg, e.translation_m * 1e3);
    EXPECT_LT(e.max_px, 0.3) << "roll " << c.roll << " tilt " << c.tilt;
    EXPECT_LT(e.rotation_deg, 0.2) << "roll " << c.roll << " tilt " << c.tilt;
    EXPECT_LT(e.translation_m, 0.002) << "roll " << c.roll << " tilt " << c.tilt;
    sum_sq += e.rms_px * e.rms_px * static_cast<double>(d.ids.size());
    corners += static_cast<int>(d.ids.size());
  }
  const double rms = std::sqrt(sum_sq / corners);
  RecordProperty("corner_rms_px", std::to_string(rms));
  EXPECT_LT(rms, 0.1);
}

// Square counts both odd (or both even): a turn by 180 degrees cannot be told; corner 0 is the
// candidate nearest the image's top-left corner, whichever way the board is turned.
TEST(BoardDetect, SymmetricCheckerboardPutsCornerZeroNearestTheTopLeft) {
  BoardSpec board = SimCheckerboard();
  board.columns = 9;
  const SynthCamera camera;
  const int n = board.CornerCount();
  for (const double roll : {0.0, 180.0, 20.0, 200.0}) {
    const Eigen::Isometry3d pose = CamFromBoard(board, Eigen::Vector3d(0, 0, 1.5), roll, 20, 30);
    const BoardDetection d = DetectBoard(board, {}, Render(board, camera, pose));
    ASSERT_TRUE(d.found()) << d.message;
    const Eigen::Vector2d first = ProjectCorner(camera, pose, board.CornerInBoard(0));
    const Eigen::Vector2d last = ProjectCorner(camera, pose, board.CornerInBoard(n - 1));
    const bool turned = last.squaredNorm() < first.squaredNorm();
    EXPECT_EQ(turned, std::abs(roll - 190.0) < 20.0) << roll;
    for (int id = 0; id < n; ++id) {
      const int truth = turned ? n - 1 - id : id;
      EXPECT_LT((d.pixels[static_cast<size_t>(id)] -
                 ProjectCorner(camera, pose, board.CornerInBoard(truth)))
                    .norm(),
                0.5)
          << "roll " << roll << " id " << id;
    }
  }
}

// A square grid (8x8 squares: 7x7 corners) may come back transposed; quarter turns are told by
// the colour (7 is odd), the half turn by the top-left rule.
TEST(BoardDetect, SquareCheckerboardKeepsItsHandedness) {
  BoardSpec board = SimCheckerboard();
  board.columns = board.rows = 8;
  board.square_m = 0.05;
  const SynthCamera camera;
  const int nx = board.corners_x();
  for (const double roll : {0.0, 90.0, 180.0, 270.0, 60.0}) {
    const Eigen::Isometry3d pose = CamFromBoard(board, Eigen::Vector3d(0, 0, 1.5), roll, 25, 0);
    const BoardDetection d = DetectBoard(board, {}, Render(board, camera, pose));
    ASSERT_TRUE(d.found()) << d.message;
    // Either the ids are the board's, or the board's turned by 180 degrees.
    const auto error = [&](bool turned) {
      double worst = 0.0;
      for (int id = 0; id < board.CornerCount(); ++id) {
        const int truth = turned ? board.CornerCount() - 1 - id : id;
        worst = std::max(worst, (d.pixels[static_cast<size_t>(id)] -
                                 ProjectCorner(camera, pose, board.CornerInBoard(truth)))
                                    .norm());
      }
      return worst;
    };
    EXPECT_LT(std::min(error(false), error(true)), 0.5) << roll;
    // Handedness: x right, y down in the image for a board seen from its printed side.
    const Eigen::Vector2d dx = d.pixels[1] - d.pixels[0];
    const Eigen::Vector2d dy = d.pixels[static_cast<size_t>(nx)] - d.pixels[0];
    EXPECT_GT(dx.x() * dy.y() - dx.y() * dy.x(), 0.0) << roll;
  }
}

TEST(BoardDetect, BgrAndBayerImages) {
  const BoardSpec board = SimCheckerboard();
  const SynthCamera camera;
  const Eigen::Isometry3d pose = CamFromBoard(board, Eigen::Vector3d(0, 0, 1.6), 160, 30, 20);
  const cv::Mat grey = Render(board, camera, pose);
  // A warm tint, then the BayerRG8 mosaic (R G / G B) of it.
  cv::Mat bgr(grey.size(), CV_8UC3), bayer(grey.size(), CV_8U);
  for (int v = 0; v < grey.rows; ++v) {
    for (int u = 0; u < grey.cols; ++u) {
      const double g = grey.at<uint8_t>(v, u);
      const cv::Vec3b p(cv::saturate_cast<uint8_t>(0.85 * g), cv::saturate_cast<uint8_t>(g),
                        cv::saturate_cast<uint8_t>(1.1 * g));
      bgr.at<cv::Vec3b>(v, u) = p;
      bayer.at<uint8_t>(v, u) =
          v % 2 == 0 ? (u % 2 == 0 ? p[2] : p[1]) : (u % 2 == 0 ? p[1] : p[0]);
    }
  }
  for (const bool is_bayer : {false, true}) {
    const BoardDetection d = DetectBoard(board, {}, is_bayer ? bayer : bgr, is_bayer);
    ASSERT_TRUE(d.found()) << d.message;
    const Errors e = Compare(board, camera, pose, d);
    EXPECT_LT(e.max_px, is_bayer ? 0.5 : 0.3) << is_bayer;
  }
  // A colour image passed as Bayer is refused with the reason.
  const BoardDetection wrong = DetectBoard(board, {}, bgr, true);
  EXPECT_FALSE(wrong.found());
  EXPECT_NE(wrong.message.find("Bayer"), std::string::npos);
}

// An image wider than downscale_above_width is searched at a reduced size, then the corners are
// refined at full size: as accurate as a full-size search.
TEST(BoardDetect, DownscaledSearchRefinesAtFullSize) {
  const BoardSpec board = SimCheckerboard();
  SynthCamera camera;
  camera.width = 2048;
  camera.height = 1536;
  camera.f = 2200.0;
  const Eigen::Isometry3d pose = CamFromBoard(board, Eigen::Vector3d(0.1, 0, 1.8), 20, 35, 70);
  const cv::Mat image = Render(board, camera, pose, 2.0, 7, 2);
  BoardDetectorOptions full;
  full.downscale_above_width = 4096;
  const BoardDetection a = DetectBoard(board, {}, image);
  const BoardDetection b = DetectBoard(board, full, image);
  ASSERT_TRUE(a.found()) << a.message;
  ASSERT_TRUE(b.found()) << b.message;
  const Errors ea = Compare(board, camera, pose, a), eb = Compare(board, camera, pose, b);
  EXPECT_LT(ea.max_px, 0.3);
  EXPECT_LT(ea.rms_px, 0.1);
  EXPECT_LT(eb.rms_px, 0.1);
  // Without the refinement, the quarter-size search's corners are off by a pixel or more.
  BoardDetectorOptions coarse;
  coarse.refine_subpixel = false;
  const BoardDetection c = DetectBoard(board, coarse, image);
  ASSERT_TRUE(c.found()) << c.message;
  EXPECT_LT(Compare(board, camera, pose, c).max_px, 4.0);
}

TEST(BoardDetect, NothingFoundSaysWhy) {
  const BoardSpec board = SimCheckerboard();
  const SynthCamera camera;
  // Nothing but texture and noise.
  cv::Mat noise(camera.height, camera.width, CV_8U);
  cv::randu(noise, 0, 255);
  cv::GaussianBlur(noise, noise, cv::Size(0, 0), 2.0);
  BoardDetection d = DetectBoard(board, {}, noise);
  EXPECT_FALSE(d.found());
  EXPECT_NE(d.message.find("checkerboard 10x7"), std::string::npos) << d.message;
  // The board half out of the image: a checkerboard is found whole or not at all.
  const Eigen::Isometry3d pose = CamFromBoard(board, Eigen::Vector3d(0.7, 0, 1.5), 0, 20, 90);
  d = DetectBoard(board, {}, Render(board, camera, pose));
  EXPECT_FALSE(d.found());
  EXPECT_FALSE(d.message.empty());
  EXPECT_TRUE(d.pixels.empty());
  // No image at all; a ChArUco board in a checkerboard's view.
  d = DetectBoard(board, {}, cv::Mat());
  EXPECT_EQ(d.message, "empty image");
  d = DetectBoard(SimCharuco(), {}, Render(board, camera, CamFromBoard(board, {0, 0, 1.5}, 0)));
  EXPECT_FALSE(d.found());
  EXPECT_NE(d.message.find("DICT_4X4_50"), std::string::npos) << d.message;
}

// ChArUco as the simulator prints it (OpenCV 4.6's draw): ids map to the board frame, a board
// partly out of the image gives the corners that are in it, all with the right ids.
TEST(BoardDetect, CharucoIdsFollowTheBoardFrame) {
  const BoardSpec board = SimCharuco();
  const SynthCamera camera;
  struct Case {
    Eigen::Vector3d centre;
    double roll, tilt, axis;
    bool whole;
  };
  const Case cases[] = {{{0, 0, 1.2}, 0, 0, 0, true},
                        {{0, 0, 1.2}, 180, 30, 0, true},
                        {{0, 0, 1.3}, 75, 40, 120, true},
                        {{0.05, 0, 1.0}, -100, 35, 20, true},
                        {{0.42, 0.1, 1.1}, 10, 20, 90, false}};
  for (const Case& c : cases) {
    const Eigen::Isometry3d pose = CamFromBoard(board, c.centre, c.roll, c.tilt, c.axis);
    // 5x5 samples a pixel: with 3x3, edges along the pixel grid are drawn 0.1 px off.
    const BoardDetection d = DetectBoard(board, {}, Render(board, camera, pose, 2.0, 1, 5));
    ASSERT_TRUE(d.found()) << "roll " << c.roll << ": " << d.message;
    EXPECT_TRUE(std::is_sorted(d.ids.begin(), d.ids.end()));
    if (c.whole) {
      EXPECT_EQ(static_cast<int>(d.ids.size()), board.CornerCount()) << "roll " << c.roll;
    } else {
      EXPECT_LT(static_cast<int>(d.ids.size()), board.CornerCount());
      EXPECT_GE(static_cast<int>(d.ids.size()), 8);
    }
    const Errors e = Compare(board, camera, pose, d);
    std::printf("ChArUco roll %.0f: %zu corners, RMS %.3f px, max %.3f px, pose %.3f deg %.2f mm\n",
                c.roll, d.ids.size(), e.rms_px, e.max_px, e.rotation_deg, e.translation_m * 1e3);
    EXPECT_LT(e.max_px, 0.5) << "roll " << c.roll;
    EXPECT_LT(e.rotation_deg, 0.5) << "roll " << c.roll;
  }
}

// OpenCV 4.6's interpolateCornersCharuco returns corners about (+0.5, +0.5) px off (measured
// here: 0.46 to 0.51 px in each axis); DetectBoard's own cornerSubPix removes the offset.
TEST(BoardDetect, CharucoCornersHaveNoOffset) {
  const BoardSpec board = SimCharuco();
  const SynthCamera camera;
  for (const double roll : {0.0, 75.0}) {
    const Eigen::Isometry3d pose = CamFromBoard(board, Eigen::Vector3d(0, 0, 1.2), roll, 30, 20);
    const cv::Mat image = Render(board, camera, pose);
    for (const bool refine : {false, true}) {
      BoardDetectorOptions options;
      options.refine_subpixel = refine;
      const BoardDetection d = DetectBoard(board, options, image);
      ASSERT_TRUE(d.found()) << d.message;
      Eigen::Vector2d mean = Eigen::Vector2d::Zero();
      for (size_t i = 0; i < d.ids.size(); ++i) {
        mean += d.pixels[i] - ProjectCorner(camera, pose, board.CornerInBoard(d.ids[i]));
      }
      mean /= static_cast<double>(d.ids.size());
      std::printf("ChArUco roll %.0f, refine_subpixel %d: mean offset (%.3f, %.3f) px\n", roll,
                  refine, mean.x(), mean.y());
      if (refine) {
        EXPECT_LT(mean.norm(), 0.05) << roll;
      }
    }
  }
}

// A ChArUco board seen mirrored (from behind, were it printed through) does not decode.
TEST(BoardDetect, MirroredCharucoIsNotFound) {
  const BoardSpec board = SimCharuco();
  const SynthCamera camera;
  cv::Mat image = Render(board, camera, CamFromBoard(board, Eigen::Vector3d(0, 0, 1.2), 0, 20, 0));
  cv::flip(image, image, 1);
  const BoardDetection d = DetectBoard(board, {}, image);
  EXPECT_FALSE(d.found()) << d.ids.size() << " corners";
}

// The simulator's boards (sim/renderer.cc) against their truth: the intrinsics step of a
// calibration_board scene, each held pose of cam0 rendered (distortion, noise, anti-aliasing as
// the renderer does them), detected, and every corner compared with the projection of
// CornerInBoard through the scene's BoardPose and the rig's camera.
void CheckSimulatedViews(sim::BoardType type, const BoardSpec& board, double max_px) {
  sim::SimulatorOptions options;
  options.name = "calibration_board";
  options.scene.type = sim::ScenarioType::kCalibrationBoard;
  options.scene.calibration_mode = sim::CalibrationMode::kIntrinsics;
  options.scene.board = type;
  options.scene.intrinsics_views = 6;
  options.scene.duration_s = 0.0;
  options.scene.seed = 5;
  options.rig.frame_rate = 5.0;
  options.render.noise_sigma = 2.0;
  options.time_offset_max_s = 0.0;
  options.timestamp_jitter_s = 0.0;
  Result<std::unique_ptr<sim::Simulator>> created = sim::Simulator::Create(options);
  ASSERT_TRUE(created.ok()) << created.status().ToString();
  const sim::Simulator& simulator = **created;
  const CameraModel& camera = simulator.rig().cameras[0].model;
  int views = 0;
  double sum_sq = 0.0;
  int corners = 0;
  for (const sim::CalibrationPlanRow& row : simulator.scene().calibration_plan()) {
    if (row.step != sim::CalibrationStep::kIntrinsics || row.camera != 0) continue;
    // The first frame of cam0 inside the held interval.
    for (uint64_t k = 0; k < simulator.num_frames(); ++k) {
      const std::optional<double> t = simulator.ExposureEnd(0, k);
      if (!t || *t < row.start_s + 0.01 || *t > row.end_s - 0.01) continue;
      const std::optional<sim::BoardPose> truth = simulator.scene().At(*t).board;
      ASSERT_TRUE(truth);
      const sim::FrameSet frame = simulator.Render(k);
      const BoardDetection d = DetectBoard(board, {}, frame.images[0], options.render.bayer);
      EXPECT_TRUE(d.found()) << "frame " << k << ": " << d.message;
      double worst = 0.0;
      for (size_t i = 0; i < d.ids.size(); ++i) {
        const std::optional<Eigen::Vector2d> p =
            camera.Project(truth->InTable(board.CornerInBoard(d.ids[i])));
        ASSERT_TRUE(p);
        const double e = (d.pixels[i] - *p).norm();
        worst = std::max(worst, e);
        sum_sq += e * e;
        ++corners;
      }
      EXPECT_LT(worst, max_px) << board.Describe() << " frame " << k;
      ++views;
      break;
    }
  }
  EXPECT_GE(views, 4);
  std::printf("simulated %s: %d views, corner RMS %.3f px\n", board.Describe().c_str(), views,
              std::sqrt(sum_sq / std::max(1, corners)));
}

TEST(BoardDetect, SimulatedCheckerboardMatchesTheTruth) {
  CheckSimulatedViews(sim::BoardType::kCheckerboard, SimCheckerboard(), 0.5);
}

TEST(BoardDetect, SimulatedCharucoMatchesTheTruth) {
  CheckSimulatedViews(sim::BoardType::kCharuco, SimCharuco(), 0.5);
}

}  // namespace
}  // namespace ttv::calib
