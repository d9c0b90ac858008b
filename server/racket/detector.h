// Per-camera racket detection (racket seed paper, section 3.1, and the feature extraction of
// section 3.2): the red rubber's outline, its ellipse and the edge points the pose is fitted to.
//
// Steps, per image:
// - Background subtraction: a background image refreshed one slice of rows per frame (every
//   `background_slices`-th row), not under the racket's last window (unless it has not moved
//   for static_learn_frames: a red thing of the scene); a pixel is foreground
//   when some channel differs from the background by more than `foreground_diff`, or when its
//   background is not known yet (the racket was there since the first frame).
// - HSV threshold for the red rubber; red's hue wraps around 0, so the test is |hue| <=
//   hue_half_width_deg on the circle. A coarse pass (every `coarse_stride`-th pixel and row, on
//   the raw pixels) finds candidate windows; each window is converted to HSV, thresholded,
//   ANDed with the foreground and opened (morphology) at full resolution.
// - Contour conditions, eqs. (1)-(3): area, aspect ratio of the upright bounding box and extent.
//   The area bounds are not the paper's fixed 200-3000 px but the face-on area of the rubber at
//   the camera's far and near distances (or at the tracked distance when there is a hint),
//   times area_min_fraction (a blade seen obliquely) and area_max_fraction (blur). The largest
//   valid contour wins.
// - ROI: with a hint (the tracker's prediction: the paper predicts from the last two frames) the
//   search stays in a window around it; the full frame is searched when the window has none.
// - Bucket fill, eqs. (4)-(6): cv::floodFill from the blob's median colour with fixed HSV
//   ranges (the hue rotated by 90 degrees first, so that red does not wrap) refines the outline.
// - Ellipse fit of the outline: LS (cv::fitEllipse), AMS or Direct; the overlap degree D of
//   eq. (7) = pixels common to the outline and the drawn ellipse / outline pixels; the common
//   pixels are the feature points (Fig. 3).
// - The black side (beyond the paper, best effort): with a hint and no red in its window nor
//   in the full frame, the dark foreground blob takes the red one's place (detection.dark).
// - Beyond the paper: sub-pixel edge points. Along the fitted ellipse's normal through each
//   outline point, the profile of the redness r = R - (G + B) / 2 (linear in the mix of rubber
//   and background, so its 50 % level is the 50 % coverage) is searched for the crossing of the
//   level halfway between the rubber's and the outside's. Under motion blur that crossing is the
//   outline at mid-exposure (a uniformly moving edge covers a pixel half the exposure there).
//
// The rubber's colour (issue 26): red, or since 2021 pink, blue, green or violet. Each camera's
// detector holds a learnt colour (the configured one to begin with) and its learnt hue. A window
// is turned about the grey axis by the learnt hue first, so that the rubber is red to the steps
// above. When the learnt colour is nowhere in the frame, the coarse pass also tries the other
// allowed colours (learn_colour); a detection of another colour becomes the learnt one once the
// pose stage confirms it (Confirm: the outline held a pose with another camera's). Confirmed
// detections also move the learnt hue towards their measured one (white balance, rubber
// shade), at most colour_learn_max_deg from the colour's nominal hue.
//
// Images are 8-bit BGR or BayerRG8 (demosaiced per window); mono8 cannot show red and is
// refused. Pixels follow OpenCV (0, 0 = centre of the top-left pixel), distorted (raw image).
#pragma once

#include <Eigen/Core>
#include <array>
#include <cstdint>
#include <memory>
#include <optional>
#include <string_view>
#include <vector>

#include "core/rig.h"
#include "core/status.h"

namespace cv {
class Mat;
}

namespace ttv::racket {

// kLs: cv::fitEllipse, kAms: cv::fitEllipseAMS, kDirect: cv::fitEllipseDirect.
enum class EllipseFit { kLs = 0, kAms = 1, kDirect = 2 };
bool ParseEllipseFit(std::string_view text, EllipseFit* fit);  // ls | ams | direct
// "red" | "pink" | "blue" | "green" | "violet" -> the rubber's hue, degrees.
bool ParseRubberColour(std::string_view text, double* hue_deg);
// The allowed rubber colours, in this order (index: RacketImageDetection::colour).
inline constexpr int kRubberColours = 5;
std::string_view RubberColourName(int colour);  // "red" .. "violet"
double RubberColourHue(int colour);             // nominal hue, degrees
// The allowed colour nearest to `hue_deg`.
int NearestRubberColour(double hue_deg);
std::string_view EllipseFitName(EllipseFit fit);

struct RacketDetectorOptions {
  // The coloured rubber's hue, degrees (red 0; since 2021 also pink about 330, blue 218, green
  // 130, violet 275: racket.detector.rubber_colour names them): the prior the learnt colour
  // starts from (see the header).
  double rubber_hue_deg = 0.0;
  // Learn the colour: search the other allowed colours when the learnt one is not in the frame,
  // and follow the confirmed detections' hue (by this share per frame, at most max from the
  // colour's nominal hue).
  bool learn_colour = true;
  double colour_learn_rate = 0.05;
  double colour_learn_max_deg = 25.0;
  // A window's pixels of the learnt colour need a saturation of at least the learnt one less
  // this (8-bit units), once colour_saturation_after detections were confirmed: a shirt of the
  // rubber's hue is less saturated than the rubber (0: off).
  double colour_saturation_margin = 40.0;
  int colour_saturation_after = 10;
  // Nothing found for this many frames in a row: the learnt colour and saturation start again
  // from the prior (what was learnt must not shut the rubber out for good); 0: never.
  int colour_forget_frames = 150;
  // While the racket is tracked and its learnt colour established (50 confirmations), the other
  // allowed colours are tried only after that colour was not detected for this many frames in
  // a row (a rubber turned away for a moment keeps its colour); otherwise at once.
  int colour_other_after_frames = 10;
  // HSV threshold of the red rubber: hue within this of 0 degrees (wrapping), saturation and
  // value (0..255) at least these.
  double hue_half_width_deg = 20.0;
  int saturation_min = 110;
  int value_min = 50;
  int foreground_diff = 30;    // max |I - B| over the channels, 8-bit units
  int background_slices = 32;  // rows refreshed per frame: every this-many-th
  // The racket's window is kept out of the background, unless the outline has not moved (by
  // more than 2 px) for this many frames without a hint (no racket track holds it): then it is
  // a red thing of the scene, learnt. A tracked racket held still is never learnt.
  int static_learn_frames = 600;
  int coarse_stride = 4;  // px, the full-frame pass
  int morphology_px = 3;  // opening kernel (1: none)

  // Eqs. (1)-(3). Area bounds: face-on rubber area at far_m (times area_min_fraction) and at
  // near_m (times area_max_fraction), or at the hint's distance.
  double aspect_min = 1.0 / 3.0;
  double aspect_max = 3.0;
  double extent_min = 0.3;
  double area_min_fraction = 0.12;
  double area_max_fraction = 1.6;
  double near_m = 1.0;  // the nearest and farthest the racket comes to this camera (the
  double far_m = 9.0;   // pipeline sets them from the rig's geometry)

  // Bucket fill, eqs. (4)-(6): lower and upper HSV differences from the seed colour (H in
  // OpenCV units of 2 degrees).
  bool bucket_fill = true;
  int fill_hue = 8;
  int fill_saturation = 90;
  int fill_value = 90;

  EllipseFit fit = EllipseFit::kDirect;  // the paper's choice (Table 1)
  bool compare_fits = false;             // also D of the other two fits (Table 1)
  double roi_margin = 1.8;               // window half-size, in blade radii, plus the blur
  int max_edge_points = 240;
  int min_edge_points = 8;  // fewer sub-pixel edge points: no detection (the search goes on)
  double edge_profile_px = 3.0;  // profile half-length beyond the blur
  // The black side, best effort: when no red is found in the hint's window, its dark pixels
  // (value <= dark_value_max) that differ from a known background, with the same contour
  // conditions; edge points on the brightness profile.
  bool dark_side = true;
  int dark_value_max = 70;

  // Rubber size (semi-axes, m) for the area bounds; the pose stage has the full model.
  double rubber_semi_along_m = 0.088;
  double rubber_semi_across_m = 0.0733;

  Status Check() const;
};

// Where the tracker expects the racket in this image.
struct RacketHint {
  Eigen::Vector2d centre_px = Eigen::Vector2d::Zero();
  double radius_px = 0.0;                               // blade's semi-major axis
  Eigen::Vector2d motion_px = Eigen::Vector2d::Zero();  // over the exposure
};

struct RacketImageDetection {
  Eigen::Vector2d centre_px = Eigen::Vector2d::Zero();  // fitted ellipse
  double semi_major_px = 0.0, semi_minor_px = 0.0;
  double angle_rad = 0.0;                            // major axis from the image x axis
  double area_px = 0.0;                              // refined outline's area
  double overlap = 0.0;                              // D (eq. 7) of the chosen fit
  std::array<double, 3> overlaps{-1.0, -1.0, -1.0};  // D for LS, AMS, Direct (-1: not computed)
  std::vector<Eigen::Vector2f> contour;              // refined outline, in order, pixels
  std::vector<Eigen::Vector2d> feature_points;       // outline pixels on the ellipse
  std::vector<Eigen::Vector2d> edge_points;          // sub-pixel outline at mid-exposure
  std::array<int, 4> box{};                          // x, y, width, height of the outline
  bool roi = false;                                  // found inside the hint's window
  bool dark = false;  // the black side's silhouette (no red in the window)
  int colour = 0;     // the allowed colour it was found as (RubberColourName)
  double hue_deg = 0.0;  // the outline's pixels' mean hue, degrees (turning R -> G -> B)
  double saturation = 0.0;  // their median HSV saturation, 0..255
};

// What a detector has learnt of the rubber's colour.
struct LearntRubberColour {
  int colour = 0;           // RubberColourName
  double hue_deg = 0.0;     // learnt hue
  int64_t confirmed = 0;    // detections confirmed so far
  // The rubber's learnt HSV saturation (0..255; brightness does not change it), once
  // colour_saturation_after detections of this colour were confirmed; 0 before.
  double saturation = 0.0;
  int64_t confirmed_colour = 0;  // of the learnt colour, since it was learnt
};

class RacketDetector {
 public:
  virtual ~RacketDetector() = default;
  // `focal_px`: the camera's focal length, for the area bounds. Fails on mono8 and bad options.
  static Result<std::unique_ptr<RacketDetector>> Create(const RacketDetectorOptions& options,
                                                        PixelFormat format,
                                                        int width,
                                                        int height,
                                                        double focal_px);
  // The image must match the format and size given to Create. Updates the background.
  virtual std::optional<RacketImageDetection> Detect(const cv::Mat& image,
                                                     const std::optional<RacketHint>& hint) = 0;
  // Whether pixel (x, y) of `image` (the last one given to Detect) differs from the background
  // (true where the background is not known yet).
  virtual bool Foreground(const cv::Mat& image, int x, int y) const = 0;
  // New thresholds from the next Detect on (a live change); the background is kept. Checked
  // first.
  virtual Status SetOptions(const RacketDetectorOptions& options) = 0;
  // The pose stage confirms `detection` (from this detector's last Detect): its colour becomes
  // the learnt one and its hue refines the learnt hue. The black side's silhouette is ignored.
  virtual void Confirm(const RacketImageDetection& detection) = 0;
  virtual LearntRubberColour learnt_colour() const = 0;
};

// D of eq. (7) for an outline (closed, pixel coordinates) and an ellipse (centre, semi-axes,
// angle of the first axis); `common`, if given, receives the shared pixels.
double OverlapDegree(const std::vector<Eigen::Vector2f>& contour,
                     const Eigen::Vector2d& centre,
                     double semi_a,
                     double semi_b,
                     double angle_rad,
                     std::vector<Eigen::Vector2d>* common = nullptr);

// B, G, R of an image pixel (bgr8) or of the 2x2 Bayer cell holding it (bayer_rg8), for
// colour tests at a few points.
std::array<int, 3> SampleBgr(const cv::Mat& image, PixelFormat format, int x, int y);

}  // namespace ttv::racket
