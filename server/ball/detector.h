// Per-camera ball detection (ball seed paper, section 3): colour segmentation in YCbCr (or HSV)
// combined with background subtraction, candidate scoring, sub-pixel centres by least-squares
// ellipse fitting (eqs. 1-2) and the trailing-shadow correction (eq. 3).
//
// What this adds to the seed:
// - The colour test is made on the difference from the background (I - g B), not on the pixel:
//   a mixed pixel of ball and background differs from the background by alpha (F - B), whose
//   chroma points the ball's way whatever the background's colour. `g` is a per-channel gain
//   estimated every frame, so auto-exposure and white-balance drift do not light up the frame.
// - Search runs on a coarse grid (every 2nd or 4th pixel of every 2nd or 4th row; a Bayer 2x2
//   cell gives B, G, R directly, so a mosaic needs no demosaic there), strong seeds only; each
//   seed cluster is then
//   refined at full resolution in a small window (demosaiced when the input is Bayer).
// - Besides the seed's fit, OpenCV's fitEllipse, AMS and Direct, and `kMoments`: the centre of
//   the blur streak from the binary region's centroid (a uniformly moving ball's time-averaged
//   coverage is symmetric about its path's midpoint) and the path length L from the weighted
//   second moments (along - across = L^2 / 12 for a disk swept over a segment), so the ball at
//   the end of exposure is the midpoint + L / 2 along the motion. The ellipse fits use eq. (3)
//   instead: centre + (b - a) along the major axis.
// - The motion direction comes from the caller's hint (the tracker's prediction) or, failing
//   that, from the nearest candidate of the previous frame; without either the streak's midpoint
//   is reported and `shadow_corrected` is false.
#pragma once

#include <Eigen/Core>
#include <memory>
#include <optional>
#include <vector>

#include "core/rig.h"
#include "core/status.h"

namespace cv {
class Mat;
}

namespace ttv::ball {

enum class BallColour { kOrange, kWhite };
enum class ColourSpace { kYCbCr, kHsv };
// kSeedLsq: algebraic least squares with A + C = 1 (seed eqs. 1-2, our implementation);
// kFitEllipse, kAms, kDirect: OpenCV's cv::fitEllipse, fitEllipseAMS, fitEllipseDirect.
enum class CentreMethod { kMoments, kSeedLsq, kFitEllipse, kAms, kDirect };
// kBackground: colour gates on the difference from a learnt background (the ball seed paper's
// method; the simulator's rigs). kMotion: bright blobs of the three-frame difference, picked by
// a per-camera 2D track (ball/motion_detector.h; real footage, compressed video, mono cameras).
enum class DetectionMethod { kBackground, kMotion };

bool ParseCentreMethod(std::string_view text, CentreMethod* method);
std::string_view CentreMethodName(CentreMethod method);  // moments | seed_lsq | fit_ellipse | ams | direct

struct BallDetectorOptions {
  DetectionMethod method = DetectionMethod::kBackground;
  BallColour colour = BallColour::kOrange;
  ColourSpace colour_space = ColourSpace::kYCbCr;
  CentreMethod centre_method = CentreMethod::kMoments;
  bool shadow_correction = true;  // eq. (3) / the streak's leading end

  // Colour gates on the background difference D = I - g B (8-bit units). YCbCr, orange: Cr(D)
  // >= cr_min, -Cb(D) >= chroma_ratio * Cr(D) (orange, not red) and Cr(D) >= min_saturation *
  // Y(D) (not skin or wood); white: Y(D) >= y_min and |Cb|, |Cr| <= white_chroma_max * Y(D).
  // HSV, orange: hue of D within hue_min..hue_max degrees, saturation >= hsv_saturation_min,
  // value >= value_min. All of these ratios are those of the ball's colour against any
  // background, since D = alpha (F - B). Seeds (the coarse search) need `seed_factor` times the
  // threshold.
  double cr_min = 9.0;
  double chroma_ratio = 0.6;
  double min_saturation = 0.35;
  double hsv_saturation_min = 0.6;
  double y_min = 20.0;
  double white_chroma_max = 0.25;
  double hue_min_deg = 8.0;
  double hue_max_deg = 40.0;
  double value_min = 25.0;
  double seed_factor = 2.5;

  // Candidates.
  double min_radius_px = 2.0;
  double max_radius_px = 40.0;
  int min_seed_cells = 2;     // coarse cells a candidate needs
  int coarse_stride = 0;      // coarse search step, pixels, even; 0: 4 from 960 px wide, else 2
  int max_candidates = 8;     // kept per image, best first
  double min_score = 0.12;    // candidates scoring less (faint, thin, off-colour) are dropped
  double roi_margin_px = 32;  // around the hint's predicted streak

  // Background: running average over a slice of rows per frame.
  int background_rate_shift = 3;  // an update moves the background 1/2^shift of the way
  int background_slices = 64;     // rows updated per frame: every background_slices-th
  double foreground_diff = 20.0;   // |D| above this (max over channels) is not learnt

  // Motion method: a pixel is moving when it is at least this much brighter than in both
  // previous frames (8-bit units); the threshold rises to a quarter of the learnt ball's
  // contrast.
  double motion_min_contrast = 15.0;

  Status Check() const;
};

// The caller's prior for one image: where the ball should be at the end of exposure and how it
// moves over the exposure, pixels.
struct DetectionHint {
  Eigen::Vector2d position_px = Eigen::Vector2d::Zero();
  Eigen::Vector2d streak_px = Eigen::Vector2d::Zero();  // end - start of exposure
  double radius_px = 0.0;                                // 0: unknown
};

struct BallCandidate {
  Eigen::Vector2d centre_px = Eigen::Vector2d::Zero();    // end of exposure (corrected), pixels
  Eigen::Vector2d midpoint_px = Eigen::Vector2d::Zero();  // the method's uncorrected centre
  Eigen::Vector2d direction = Eigen::Vector2d::UnitX();   // unit, along the motion when known
  double half_length_px = 0.0;  // the correction applied: centre = midpoint + this * direction
  double radius_px = 0.0;
  double semi_major_px = 0.0;  // ellipse fits: the fitted semi-axes; moments: 2-sigma extents
  double semi_minor_px = 0.0;
  int area_px = 0;
  double colour = 0.0;  // mean colour strength of the region (Cr(D) or Y(D))
  double score = 0.0;   // 0..1
  bool shadow_corrected = false;
  // centre_px is the ball this long before the end of exposure (set by the caller: a streak's
  // midpoint is the ball at mid-exposure), nanoseconds.
  int64_t before_end_ns = 0;
  // Motion method: the per-camera 2D track (ball/image_tracker.h).
  uint32_t track_id = 0;                                           // 0: on no track
  Eigen::Vector2d velocity_px_per_frame = Eigen::Vector2d::Zero();  // along the 2D track
  bool is_ball = false;  // the one candidate of this image that the 2D track marks the ball
};

// What a detector has learnt of the ball's look in its camera (the motion method; the
// background method learns nothing and reports samples = 0).
// Image pixels and 8-bit units.
struct LearntAppearance {
  int samples = 0;  // marked blobs of long tracks learnt from
  double width_px = 0.0;
  double contrast = 0.0;  // peak brightness over the previous frames
  double energy = 0.0;    // contrast x length / width: the blur-free contrast, roughly
  double luma = 0.0;
  double cb = 0.0, cr = 0.0;
  double exposure_fraction = 0.0;  // (length - width) / step: exposure / frame period; 0: unknown
  double step_px = 0.0;            // the ball's mean step between frames
};

// Stateful (background model, previous candidates): one per camera, frames in time order.
class BallDetector {
 public:
  virtual ~BallDetector() = default;
  // `format`: bgr8 or bayer_rg8; mono8 too with the motion method (brightness and motion only).
  // `frame_rate_hz`: the camera's (0: unknown, taken as 25 Hz); the motion method scales its
  // frame-to-frame gates with it.
  static Result<std::unique_ptr<BallDetector>> Create(const BallDetectorOptions& options,
                                                      PixelFormat format, int width, int height,
                                                      double frame_rate_hz = 0.0);

  // Candidates, best first (empty when none). With a hint, searches around it first and falls
  // back to the full frame when nothing is found there. The image must have the size and format
  // given to Create (CV_8UC3 BGR or CV_8UC1 mosaic).
  virtual std::vector<BallCandidate> Detect(const cv::Mat& image,
                                            const std::optional<DetectionHint>& hint) = 0;
  // Whether the last Detect searched only a window (for statistics and benchmarks).
  virtual bool last_used_roi() const = 0;
  // New thresholds from the next Detect on (a live change); the background model and the
  // previous candidates are kept. Checked first. The coarse stride stays as created.
  virtual Status SetOptions(const BallDetectorOptions& options) = 0;
  virtual LearntAppearance learnt() const { return {}; }
  // Motion method: the marks of earlier images that the last Detect changed (a new 2D track is
  // marked the ball a few frames after it began), as (images back, that image's ball), oldest
  // first. Empty for the background method.
  virtual std::vector<std::pair<int, BallCandidate>> revisions() const { return {}; }
};

// Conic fit with A + C = 1 (seed eqs. 1-2) to points: centre, semi-axes (major first) and the
// major axis' angle (radians from the image x axis). Empty with fewer than 5 points or a
// conic that is not an ellipse.
struct Ellipse {
  Eigen::Vector2d centre = Eigen::Vector2d::Zero();
  double semi_major = 0.0, semi_minor = 0.0, angle_rad = 0.0;
};
std::optional<Ellipse> FitEllipseSeed(const std::vector<Eigen::Vector2d>& points);

}  // namespace ttv::ball
