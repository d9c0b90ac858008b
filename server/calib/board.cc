#include "calib/board.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <numeric>
#include <opencv2/aruco.hpp>
#include <opencv2/aruco/charuco.hpp>
#include <opencv2/calib3d.hpp>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

namespace ttv::calib {
namespace {

struct DictionaryName {
  const char* name;
  cv::aruco::PREDEFINED_DICTIONARY_NAME id;
  int size;  // markers in the dictionary
};

constexpr std::array<DictionaryName, 21> kDictionaries = {{
    {"DICT_4X4_50", cv::aruco::DICT_4X4_50, 50},
    {"DICT_4X4_100", cv::aruco::DICT_4X4_100, 100},
    {"DICT_4X4_250", cv::aruco::DICT_4X4_250, 250},
    {"DICT_4X4_1000", cv::aruco::DICT_4X4_1000, 1000},
    {"DICT_5X5_50", cv::aruco::DICT_5X5_50, 50},
    {"DICT_5X5_100", cv::aruco::DICT_5X5_100, 100},
    {"DICT_5X5_250", cv::aruco::DICT_5X5_250, 250},
    {"DICT_5X5_1000", cv::aruco::DICT_5X5_1000, 1000},
    {"DICT_6X6_50", cv::aruco::DICT_6X6_50, 50},
    {"DICT_6X6_100", cv::aruco::DICT_6X6_100, 100},
    {"DICT_6X6_250", cv::aruco::DICT_6X6_250, 250},
    {"DICT_6X6_1000", cv::aruco::DICT_6X6_1000, 1000},
    {"DICT_7X7_50", cv::aruco::DICT_7X7_50, 50},
    {"DICT_7X7_100", cv::aruco::DICT_7X7_100, 100},
    {"DICT_7X7_250", cv::aruco::DICT_7X7_250, 250},
    {"DICT_7X7_1000", cv::aruco::DICT_7X7_1000, 1000},
    {"DICT_ARUCO_ORIGINAL", cv::aruco::DICT_ARUCO_ORIGINAL, 1024},
    {"DICT_APRILTAG_16h5", cv::aruco::DICT_APRILTAG_16h5, 30},
    {"DICT_APRILTAG_25h9", cv::aruco::DICT_APRILTAG_25h9, 35},
    {"DICT_APRILTAG_36h10", cv::aruco::DICT_APRILTAG_36h10, 2320},
    {"DICT_APRILTAG_36h11", cv::aruco::DICT_APRILTAG_36h11, 587},
}};

const DictionaryName* FindDictionary(const std::string& name) {
  for (const DictionaryName& d : kDictionaries) {
    if (name == d.name) return &d;
  }
  return nullptr;
}

std::string DictionaryList() {
  std::string list;
  for (const DictionaryName& d : kDictionaries) {
    if (!list.empty()) list += ", ";
    list += d.name;
  }
  return list;
}

// 8-bit grey of a grey, BGR, BGRA or Bayer RG8 image; empty with `*error` set otherwise.
cv::Mat ToGrey(const cv::Mat& image, bool bayer, std::string* error) {
  if (image.empty()) {
    *error = "empty image";
    return {};
  }
  if (image.depth() != CV_8U) {
    *error = StrCat("unsupported image depth ", image.depth(), " (8-bit images only)");
    return {};
  }
  cv::Mat grey;
  if (bayer) {
    if (image.channels() != 1) {
      *error = StrCat("a Bayer image has one channel, got ", image.channels());
      return {};
    }
    // BayerRG8 (R G / G B) is OpenCV's "BayerBG" (named from the second row).
    cv::cvtColor(image, grey, cv::COLOR_BayerBG2GRAY);
  } else if (image.channels() == 1) {
    grey = image;
  } else if (image.channels() == 3) {
    cv::cvtColor(image, grey, cv::COLOR_BGR2GRAY);
  } else if (image.channels() == 4) {
    cv::cvtColor(image, grey, cv::COLOR_BGRA2GRAY);
  } else {
    *error = StrCat("unsupported image with ", image.channels(), " channels");
    return {};
  }
  return grey;
}

// The search copy: `grey` halved (area average) while wider than `max_width`. `*scale` is the
// factor from search to full-size pixels; `*finer` (if given) receives the copy before the last
// halving (left empty when that is `grey` itself).
cv::Mat SearchCopy(const cv::Mat& grey, int max_width, int* scale, cv::Mat* finer = nullptr) {
  cv::Mat search = grey;
  *scale = 1;
  while (search.cols > max_width && search.cols >= 32 && search.rows >= 32) {
    if (finer != nullptr && *scale > 1) *finer = search;
    cv::Mat half;
    cv::resize(search, half, cv::Size(search.cols / 2, search.rows / 2), 0.0, 0.0, cv::INTER_AREA);
    search = half;
    *scale *= 2;
  }
  return search;
}

// A search-copy pixel in full-size pixels (pixel centres at integers in both).
cv::Point2f ToFullSize(const cv::Point2f& p, int scale) {
  const float s = static_cast<float>(scale);
  return {(p.x + 0.5f) * s - 0.5f, (p.y + 0.5f) * s - 0.5f};
}

// The smallest distance between neighbouring corners of an nx x ny grid, pixels.
double MinSpacing(const std::vector<cv::Point2f>& c, int nx, int ny) {
  double best = std::numeric_limits<double>::infinity();
  for (int r = 0; r < ny; ++r) {
    for (int x = 0; x < nx; ++x) {
      const cv::Point2f& p = c[static_cast<size_t>(r * nx + x)];
      if (x + 1 < nx) best = std::min(best, cv::norm(c[static_cast<size_t>(r * nx + x + 1)] - p));
      if (r + 1 < ny) best = std::min(best, cv::norm(c[static_cast<size_t>((r + 1) * nx + x)] - p));
    }
  }
  return best;
}

// cornerSubPix at full size with a window well inside a square; a corner that moves by more than
// a quarter of the spacing keeps its first estimate.
void RefineCorners(const cv::Mat& grey, int nx, int ny, std::vector<cv::Point2f>* corners) {
  const double spacing = MinSpacing(*corners, nx, ny);
  const int half = std::clamp(static_cast<int>(0.35 * spacing), 2, 15);
  std::vector<cv::Point2f> refined = *corners;
  cv::cornerSubPix(grey, refined, cv::Size(half, half), cv::Size(-1, -1),
                   cv::TermCriteria(cv::TermCriteria::EPS + cv::TermCriteria::COUNT, 40, 0.001));
  for (size_t i = 0; i < refined.size(); ++i) {
    if (cv::norm(refined[i] - (*corners)[i]) <= 0.25 * spacing) (*corners)[i] = refined[i];
  }
}

// Mean grey level over a small square patch centred at `p` (clipped to the image).
double PatchMean(const cv::Mat& grey, const cv::Point2f& p, int half) {
  const int u = static_cast<int>(std::lround(p.x)), v = static_cast<int>(std::lround(p.y));
  const cv::Rect patch = cv::Rect(u - half, v - half, 2 * half + 1, 2 * half + 1) &
                         cv::Rect(0, 0, grey.cols, grey.rows);
  if (patch.area() <= 0) return 0.0;
  return cv::mean(grey(patch))[0];
}

// Reorders SB's nx x ny corners (row-major, rows of nx) into the board frame's order: (a) the
// handedness of a board seen from its printed side (image x right, y down), (b) the turn by the
// colour of the squares (square (0, 0) dark) where the counts allow it, else (and for the
// quarter turns of a square grid the colour cannot tell) corner 0 nearest the image's top-left.
std::vector<cv::Point2f> OrientCheckerboard(const cv::Mat& grey,
                                            int nx,
                                            int ny,
                                            std::vector<cv::Point2f> c) {
  const auto at = [&](int x, int r) -> cv::Point2f& { return c[static_cast<size_t>(r * nx + x)]; };
  // (a) Handedness: the outline 0 -> nx-1 -> N-1 -> N-nx must turn like x right, y down.
  const std::array<cv::Point2f, 4> outline = {at(0, 0), at(nx - 1, 0), at(nx - 1, ny - 1),
                                              at(0, ny - 1)};
  double area2 = 0.0;
  for (size_t i = 0; i < 4; ++i) {
    const cv::Point2f& a = outline[i];
    const cv::Point2f& b = outline[(i + 1) % 4];
    area2 += static_cast<double>(a.x) * b.y - static_cast<double>(b.x) * a.y;
  }
  if (area2 < 0.0) {
    for (int r = 0; r < ny; ++r) std::reverse(c.begin() + r * nx, c.begin() + (r + 1) * nx);
  }

  // Cell (x, r) between corners (x, r) and (x + 1, r + 1) is the board's square (x + 1, r + 1):
  // dark when x + r is even (the top-left square, (0, 0), is dark). `dark_minus_light` < 0 when
  // the current order has the dark squares where they belong.
  double sum[2] = {0.0, 0.0};
  int count[2] = {0, 0};
  for (int r = 0; r + 1 < ny; ++r) {
    for (int x = 0; x + 1 < nx; ++x) {
      const cv::Point2f a = at(x, r), b = at(x + 1, r), d = at(x, r + 1), e = at(x + 1, r + 1);
      const cv::Point2f centre = (a + b + d + e) * 0.25f;
      const double side = std::min({cv::norm(e - a), cv::norm(d - b)}) / std::sqrt(2.0);
      const int half = std::max(1, static_cast<int>(0.15 * side));
      sum[(x + r) % 2] += PatchMean(grey, centre, half);
      ++count[(x + r) % 2];
    }
  }
  const double even = count[0] > 0 ? sum[0] / count[0] : 0.0;
  const double odd = count[1] > 0 ? sum[1] / count[1] : 0.0;
  const double dark_minus_light = even - odd;

  // Candidates: turns of the index grid that keep the handedness (180 degrees; 90 and 270 too
  // when the grid is square). A turn moves cell parity by `parity`: odd means the colour tells
  // it apart from the current order.
  struct Candidate {
    int quarter_turns;
    int parity;
  };
  std::vector<Candidate> candidates = {{0, 0}, {2, (nx + ny) % 2}};
  if (nx == ny) {
    candidates.push_back({1, nx % 2});
    candidates.push_back({3, nx % 2});
  }
  const auto corner0 = [&](int quarter_turns) -> cv::Point2f {
    switch (quarter_turns) {
      case 1:
        return at(0, nx - 1);
      case 2:
        return at(nx - 1, ny - 1);
      case 3:
        return at(nx - 1, 0);
      default:
        return at(0, 0);
    }
  };
  // Keep the candidates whose colours fit (all of them when none does: a print with light
  // corner squares on a board the colour cannot orient), then the one whose corner 0 is
  // nearest the image's top-left corner.
  const int wanted_parity = dark_minus_light <= 0.0 ? 0 : 1;
  const bool any_fits = std::any_of(candidates.begin(), candidates.end(),
                                    [&](const Candidate& k) { return k.parity == wanted_parity; });
  int best = 0;
  double best_distance = std::numeric_limits<double>::infinity();
  for (const Candidate& k : candidates) {
    if (any_fits && k.parity != wanted_parity) continue;
    const cv::Point2f p = corner0(k.quarter_turns);
    const double distance = static_cast<double>(p.x) * p.x + static_cast<double>(p.y) * p.y;
    if (distance < best_distance) {
      best_distance = distance;
      best = k.quarter_turns;
    }
  }
  if (best == 0) return c;
  std::vector<cv::Point2f> out(c.size());
  for (int r = 0; r < ny; ++r) {
    for (int x = 0; x < nx; ++x) {
      cv::Point2f p;
      switch (best) {
        case 1:
          p = at(r, nx - 1 - x);
          break;
        case 2:
          p = at(nx - 1 - x, ny - 1 - r);
          break;
        default:
          p = at(nx - 1 - r, x);
          break;  // 3
      }
      out[static_cast<size_t>(r * nx + x)] = p;
    }
  }
  return out;
}

// cornerSubPix on each ChArUco corner with a window that stays clear of the markers. OpenCV
// 4.6's interpolateCornersCharuco leaves its corners about (+0.5, +0.5) px off (board_test
// measures it; its own cornerSubPix call gets the marker-clear size as the zero zone instead of
// the window).
void RefineCharucoCorners(const cv::Mat& grey,
                          const std::vector<std::vector<cv::Point2f>>& markers,
                          std::vector<cv::Point2f>* corners) {
  for (cv::Point2f& corner : *corners) {
    double nearest = std::numeric_limits<double>::infinity();
    for (const std::vector<cv::Point2f>& m : markers) {
      for (const cv::Point2f& p : m) nearest = std::min(nearest, cv::norm(p - corner));
    }
    // The window's corners, half * sqrt(2) away, short of the nearest marker corner.
    const int half = std::clamp(static_cast<int>(nearest / std::sqrt(2.0)) - 1, 2, 10);
    std::vector<cv::Point2f> one = {corner};
    cv::cornerSubPix(grey, one, cv::Size(half, half), cv::Size(-1, -1),
                     cv::TermCriteria(cv::TermCriteria::EPS + cv::TermCriteria::COUNT, 40, 0.001));
    if (cv::norm(one[0] - corner) <= 0.5 * half) corner = one[0];
  }
}

BoardDetection NotFound(std::string message) {
  BoardDetection d;
  d.message = std::move(message);
  return d;
}

BoardDetection DetectCheckerboard(const BoardSpec& board,
                                  const BoardDetectorOptions& options,
                                  const cv::Mat& grey) {
  const int nx = board.corners_x(), ny = board.corners_y();
  const cv::Size pattern(nx, ny);
  int scale = 1;
  cv::Mat finer;
  const cv::Mat search = SearchCopy(grey, options.downscale_above_width, &scale, &finer);
  const std::string where =
      scale == 1 ? std::string()
                 : StrCat(" (searched at ", search.cols, "x", search.rows, ", 1/", scale, ")");
  // Then SB on the search copy (its time grows with the pixels: about 55 ms at 640x512, 25 ms
  // at 480x384 on one core, found or not). SB misses some boards at one scale that it finds at
  // half of it (large squares): when checkChessboard (a few ms; it needs squares of 15 px or
  // more, so it cannot be the only gate) says a board is there, half the copy is tried too.
  // The classic detector is not used: it takes a second or more on a board partly in view.
  // A reduced search first asks checkChessboard on the copy twice its size: squares of 15 px
  // there are 7.5 px in the search copy, about the smallest SB finds, so this quick reject
  // (a few ms) loses little that the search would find.
  if (scale > 1 && cv::checkChessboard(scale == 2 ? grey : finer, pattern) == 0) {
    return NotFound(StrCat("no ", board.Describe(), " in the image", where));
  }
  std::vector<cv::Point2f> corners;
  // SB's exhaustive search costs ~250 ms on a 480x384 image without a board (~30 ms without
  // it): it runs only where a first quick search failed and checkChessboard sees a board (or
  // always, thorough).
  const int sb_flags = cv::CALIB_CB_NORMALIZE_IMAGE | cv::CALIB_CB_EXHAUSTIVE;
  bool found = cv::findChessboardCornersSB(search, pattern, corners, cv::CALIB_CB_NORMALIZE_IMAGE);
  const bool board_seen = !found && (options.thorough || cv::checkChessboard(search, pattern) != 0);
  if (!found && board_seen) found = cv::findChessboardCornersSB(search, pattern, corners, sb_flags);
  if (!found && board_seen && search.cols >= 320 && search.rows >= 240) {
    cv::Mat half;
    cv::resize(search, half, cv::Size(search.cols / 2, search.rows / 2), 0.0, 0.0, cv::INTER_AREA);
    found = cv::findChessboardCornersSB(half, pattern, corners, sb_flags);
    if (found) {
      for (cv::Point2f& p : corners) p = ToFullSize(p, 2);
    }
  }
  if (!found || static_cast<int>(corners.size()) != board.CornerCount()) {
    return NotFound(StrCat(board.Describe(), ": not found (all ", board.CornerCount(),
                           " corners must be in view)", where));
  }
  if (scale != 1) {
    for (cv::Point2f& p : corners) p = ToFullSize(p, scale);
  }
  if (options.refine_subpixel) RefineCorners(grey, nx, ny, &corners);
  corners = OrientCheckerboard(grey, nx, ny, std::move(corners));
  BoardDetection d;
  d.ids.reserve(corners.size());
  d.pixels.reserve(corners.size());
  for (const cv::Point2f& p : corners) {
    d.ids.push_back(static_cast<int>(d.pixels.size()));
    d.pixels.emplace_back(p.x, p.y);
  }
  return d;
}

BoardDetection DetectCharuco(const BoardSpec& board,
                             const BoardDetectorOptions& options,
                             const cv::Mat& grey) {
  const DictionaryName* name = FindDictionary(board.dictionary);
  const cv::Ptr<cv::aruco::Dictionary> dictionary = cv::aruco::getPredefinedDictionary(name->id);
  const cv::Ptr<cv::aruco::CharucoBoard> charuco =
      cv::aruco::CharucoBoard::create(board.columns, board.rows, static_cast<float>(board.square_m),
                                      static_cast<float>(board.marker_m), dictionary);
  // Markers at full size: the white gap between a marker and the corners of its square is
  // (square_m - marker_m) / 2 wide (6.5 mm on the sim board), and in a reduced copy it closes
  // and the markers' corners slide onto the chessboard's. (ArUco is fast: about 11 ms at
  // 1280x1024.)
  const cv::Ptr<cv::aruco::DetectorParameters> parameters = cv::aruco::DetectorParameters::create();
  parameters->cornerRefinementMethod =
      options.refine_subpixel ? cv::aruco::CORNER_REFINE_SUBPIX : cv::aruco::CORNER_REFINE_NONE;
  std::vector<std::vector<cv::Point2f>> markers, rejected;
  std::vector<int> marker_ids;
  cv::aruco::detectMarkers(grey, dictionary, markers, marker_ids, parameters, rejected);
  if (!marker_ids.empty()) {
    cv::aruco::refineDetectedMarkers(grey, charuco, markers, marker_ids, rejected);
  }
  if (marker_ids.empty()) {
    return NotFound(
        StrCat("no ", board.dictionary, " markers of the ", board.Describe(), " in the image"));
  }
  // Local homographies from the markers around each corner, then cornerSubPix at full size
  // (inside interpolateCornersCharuco). OpenCV 4.6's chessboardCorners are ours: corner id at
  // ((c + 1) s, (r + 1) s) with y down the printed image (board_test checks this).
  std::vector<cv::Point2f> corners;
  std::vector<int> ids;
  cv::aruco::interpolateCornersCharuco(markers, marker_ids, grey, charuco, corners, ids);
  if (static_cast<int>(ids.size()) < options.min_corners) {
    return NotFound(StrCat(board.Describe(), ": ", ids.size(), " corners found from ",
                           marker_ids.size(), " markers, fewer than min_corners ",
                           options.min_corners));
  }
  if (options.refine_subpixel) RefineCharucoCorners(grey, markers, &corners);
  std::vector<size_t> order(ids.size());
  std::iota(order.begin(), order.end(), 0);
  std::sort(order.begin(), order.end(), [&](size_t a, size_t b) { return ids[a] < ids[b]; });
  BoardDetection d;
  for (size_t i : order) {
    if (!d.ids.empty() && d.ids.back() == ids[i]) continue;
    d.ids.push_back(ids[i]);
    d.pixels.emplace_back(corners[i].x, corners[i].y);
  }
  return d;
}

}  // namespace

Status BoardSpec::Check() const {
  TTV_OPTION_GE(columns, 3);
  TTV_OPTION_GE(rows, 3);
  TTV_OPTION_LE(columns, 100);
  TTV_OPTION_LE(rows, 100);
  TTV_OPTION_GT(square_m, 0.0);
  TTV_OPTION_LE(square_m, 1.0);
  if (kind == BoardKind::kCharuco) {
    TTV_OPTION_GT(marker_m, 0.0);
    TTV_OPTION_LT(marker_m, square_m);
    const DictionaryName* d = FindDictionary(dictionary);
    if (d == nullptr) {
      return Status::BadField("dictionary", StrCat("unknown ArUco dictionary \"", dictionary,
                                                   "\"; one of ", DictionaryList()));
    }
    const int markers = columns * rows / 2;
    if (markers > d->size) {
      return Status::BadField(
          "dictionary", StrCat(dictionary, " has ", d->size, " markers, a ", columns, "x", rows,
                               " ChArUco board needs ", markers));
    }
  }
  return Status::Ok();
}

Eigen::Vector3d BoardSpec::CornerInBoard(int id) const {
  TTV_CHECK(id >= 0 && id < CornerCount())
      << "corner id " << id << " outside 0.." << CornerCount() - 1;
  const int c = id % corners_x(), r = id / corners_x();
  return {(c + 1) * square_m, (r + 1) * square_m, 0.0};
}

std::string BoardSpec::Describe() const {
  const std::string size = StrCat(columns, "x", rows, " squares of ", square_m * 1000.0, " mm");
  if (kind == BoardKind::kCheckerboard) return "checkerboard " + size;
  return StrCat("ChArUco ", size, " (", marker_m * 1000.0, " mm markers, ", dictionary, ")");
}

BoardSpec SimCheckerboard() {
  BoardSpec b;
  b.kind = BoardKind::kCheckerboard;
  b.columns = 10;
  b.rows = 7;
  b.square_m = 0.060;
  return b;
}

BoardSpec SimCharuco() {
  BoardSpec b;
  b.kind = BoardKind::kCharuco;
  b.columns = 7;
  b.rows = 5;
  b.square_m = 0.050;
  b.marker_m = 0.037;
  b.dictionary = "DICT_4X4_50";
  return b;
}

Status BoardDetectorOptions::Check() const {
  TTV_OPTION_GE(min_corners, 4);
  TTV_OPTION_GE(downscale_above_width, 64);
  return Status::Ok();
}

BoardDetection DetectBoard(const BoardSpec& board,
                           const BoardDetectorOptions& options,
                           const cv::Mat& image,
                           bool bayer) {
  if (const Status s = board.Check(); !s.ok()) return NotFound("board: " + s.ToString());
  if (const Status s = options.Check(); !s.ok()) return NotFound("options: " + s.ToString());
  try {
    std::string error;
    const cv::Mat grey = ToGrey(image, bayer, &error);
    if (grey.empty()) return NotFound(error);
    if (grey.cols < 16 || grey.rows < 16) {
      return NotFound(StrCat("image ", grey.cols, "x", grey.rows, " is too small"));
    }
    return board.kind == BoardKind::kCheckerboard ? DetectCheckerboard(board, options, grey)
                                                  : DetectCharuco(board, options, grey);
  } catch (const cv::Exception& e) {
    return NotFound(StrCat("OpenCV: ", e.what()));
  }
}

}  // namespace ttv::calib
