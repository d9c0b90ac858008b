// Calibration boards: a checkerboard (cv::findChessboardCornersSB) or a ChArUco board (OpenCV
// 4.6's contrib aruco API), their corners in the board frame, and their detection in an image.
//
// Board frame (the same as the simulator's BoardPose, sim/scene.h): origin at the top-left
// corner of the printed pattern, x along the columns, y along the rows (both in the printed
// image's pixel directions), z into the board; metres. Seen from its printed side the board's
// x, y, z form a right-handed frame like a camera's.
//
// Corner ids: inner corners, row-major, id = row * (columns - 1) + column, corner (c, r) at
// ((c + 1) * square_m, (r + 1) * square_m, 0). A checkerboard is found whole or not at all; a
// ChArUco board may be found in part (any subset of ids).
//
// Orientation. A checkerboard whose column and row counts are both odd or both even (9x7, 8x6)
// looks the same turned by 180 degrees, so two cameras may number its corners differently;
// boards for multi-camera calibration need one even and one odd count (10x7: 9x6 inner corners,
// as OpenCV's samples). DetectBoard resolves the 180-degree turn from the square colours (the
// top-left square is black); a symmetric board gets corner 0 nearest the image's top-left. A
// checkerboard is assumed seen from its printed side (a mirrored one looks like the board
// turned); a mirrored ChArUco view is not found (its markers do not decode).
// OpenCV 4.6 and ChArUco: 4.6.0 changed how boards with an even number of rows are laid out:
// the chessboard pattern under the markers is shifted by one square from OpenCV <= 4.5, so an
// old board with even rows is not read by 4.6 (nor by 4.7+, which kept 4.6's layout and added
// CharucoBoard::setLegacyPattern for old boards; 4.6 has no such switch). Odd row counts are
// the same in every version; ttvision's own boards (7x5) use them.
#pragma once

#include <string>
#include <vector>

#include <Eigen/Core>

#include "core/status.h"

namespace cv {
class Mat;
}

namespace ttv::calib {

enum class BoardKind { kCheckerboard, kCharuco };

struct BoardSpec {
  BoardKind kind = BoardKind::kCheckerboard;
  int columns = 10;         // squares along x (inner corners: columns - 1)
  int rows = 7;             // squares along y
  double square_m = 0.060;  // side of a square, metres
  double marker_m = 0.0;    // ChArUco: side of a marker, metres (< square_m)
  std::string dictionary = "DICT_4X4_50";  // ChArUco: cv::aruco predefined dictionary name

  Status Check() const;
  int corners_x() const { return columns - 1; }
  int corners_y() const { return rows - 1; }
  int CornerCount() const { return corners_x() * corners_y(); }
  // Corner `id` in the board frame, metres (z = 0).
  Eigen::Vector3d CornerInBoard(int id) const;
  // "checkerboard 10x7 squares of 60 mm" (for reports and errors).
  std::string Describe() const;
};

// The boards the simulator draws (sim/renderer.cc): checkerboard 10x7 squares of 60 mm;
// ChArUco 7x5 squares of 50 mm with 37 mm markers, DICT_4X4_50.
BoardSpec SimCheckerboard();
BoardSpec SimCharuco();

struct BoardDetectorOptions {
  int min_corners = 8;          // ChArUco: fewer corners found counts as not found
  // cornerSubPix at full size after detection (ChArUco: also the markers' corners). Off: the
  // search's corners as they are (checkerboard: SB's, scaled up from the search copy).
  bool refine_subpixel = true;
  // Checkerboard: search a copy halved while wider than this (pixels), then refine at full
  // size. 1280x1024 is searched at 640x512 (squares of 14 px or more at full size are found);
  // ChArUco markers are always found at full size.
  int downscale_above_width = 800;
  // Checkerboard: SB's exhaustive search even where cv::checkChessboard sees no board (it needs
  // squares of ~15 px): finds small, oblique boards (the table step) at ~250 ms per 480x384
  // image without a board instead of ~30 ms.
  bool thorough = false;
  Status Check() const;
};

struct BoardDetection {
  std::vector<int> ids;                  // corner ids, ascending
  std::vector<Eigen::Vector2d> pixels;   // the corners, pixels (OpenCV convention)
  std::string message;                   // why nothing was found (empty when found)
  bool found() const { return !ids.empty(); }
};

// Finds the board in an 8-bit grey, BGR or Bayer RG image (`bayer` true: a raw Bayer RG8
// frame, demosaiced first). Never throws; an empty detection carries the reason.
BoardDetection DetectBoard(const BoardSpec& board, const BoardDetectorOptions& options,
                           const cv::Mat& image, bool bayer = false);

}  // namespace ttv::calib
