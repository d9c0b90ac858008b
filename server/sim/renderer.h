// Renders what one camera of the rig sees of a Scene: a cached static background (dark
// enclosure, floor, table with lines, net with mesh, optional distractors) with its depth, and
// per frame the moving things (ball, racket with red face, black back and handle, the player's
// body, calibration boards, anti-aliased and printed on one side) integrated over the exposure
// for motion blur (boards: one sample, mid-exposure), then auto-exposure and white-balance
// drift and sensor noise, optionally as a BayerRG8 mosaic.
#pragma once

#include <Eigen/Core>
#include <array>
#include <cstdint>
#include <memory>
#include <mutex>
#include <opencv2/core.hpp>
#include <vector>

#include "core/rig.h"
#include "sim/scene.h"

namespace ttv::sim {

enum class BallColor { kOrange, kWhite };

struct RenderOptions {
  int motion_samples = 8;          // sub-frame samples over the exposure (first at its start,
                                   // last at its end)
  bool noise = true;               // sensor noise
  double noise_sigma = 2.5;        // DN (8-bit)
  double exposure_drift = 0.06;    // auto-exposure gain swing, fraction
  double white_balance_drift = 0.03;
  bool distractors = false;        // an orange ball basket and a red chair off the table
  BallColor ball_color = BallColor::kOrange;
  bool bayer = false;              // output BayerRG8 (1 channel) instead of BGR
  bool mono = false;               // output mono8 (1 channel, BT.601 luma) instead of BGR
  // The player's shirt (sleeves included) and shoes: dark, or white (moving white distractors
  // like those of real footage).
  bool white_clothes = false;
  // Lossy compression of each frame: none, JPEG at jpeg_quality (applied here, every frame), or
  // H.264 (a written dataset's camera becomes one <camera>.mkv, encoded by libx264 through
  // OpenCV; in-memory rendering cannot give it).
  enum class Compression { kNone, kJpeg, kH264 };
  Compression compression = Compression::kNone;
  int jpeg_quality = 75;

  Status Check() const;
};

struct RacketAxes;  // renderer.cc

class CameraRenderer {
 public:
  // Precomputes rays, the static background and its depth (seconds at 1280x1024).
  CameraRenderer(const RigCamera& camera, const RenderOptions& options, uint64_t seed);

  // Renders the frame whose exposure ends at `t_end_s` (scene time). `frame` picks the noise.
  // Output: CV_8UC3 BGR, or CV_8UC1 BayerRG8 (options.bayer) or mono8 (options.mono).
  void Render(const Scene& scene, double t_end_s, uint64_t frame, cv::Mat* image) const;

  // Depth (distance along the pixel's ray, m) of the static scene; +inf where nothing is hit.
  float StaticDepth(int u, int v) const { return depth_.at<float>(v, u); }
  // Whether a point is hidden from this camera by the static scene, or outside its image.
  bool Sees(const Eigen::Vector3d& point_in_table) const;
  const RigCamera& camera() const { return camera_; }
  const cv::Mat& background() const { return background_; }

 private:
  // Colour (B, G, R as floats 0..255) of the nearest of the ball and racket along pixel
  // `index`'s ray at one instant, if nearer than `max_depth` (default: the static scene); x < 0
  // if none. The body and the board are drawn by Render(). `racket` is the sample's racket's
  // axes (computed once per sample), or null.
  Eigen::Vector3f Shade(int index,
                        const SceneSample& sample,
                        const RacketAxes* racket,
                        float max_depth = -1.f) const;
  // Draws one body part into the base layer (`colour`, `depth` cover `roi`).
  void DrawBodyPart(const Capsule& part, const cv::Rect& box, const cv::Rect& roi,
                    cv::Mat* colour, cv::Mat* depth) const;
  // Draws the board over `box` into the base layer: each pixel's footprint on the board (the
  // pixel square through the local Jacobian of its ray's hit) box-filtered with sub-pixel
  // samples where it crosses an edge of the pattern or the board; the print seen from the
  // board's -z side, a plain grey backing from +z.
  void DrawBoard(const BoardPose& board,
                 const cv::Rect& box,
                 const cv::Rect& roi,
                 cv::Mat* colour,
                 cv::Mat* depth) const;
  // The print's grey level at board point (x, y) (white border included), and a region id
  // that is the same wherever the print is uniform around the point (convex regions only).
  float BoardPrint(const BoardPose& board, double x, double y, int* region) const;
  // Exposure/white-balance gain and noise: the whole frame from the background, then `roi`
  // again from `roi_colour` (what the moving things changed).
  void PostProcess(const cv::Mat& roi_colour, const cv::Rect& roi, double t_end_s,
                   uint64_t frame, cv::Mat* out) const;

  RigCamera camera_;
  RenderOptions options_;
  uint64_t seed_;
  Eigen::Vector3f center_;            // optical centre, table frame
  // Unit ray per pixel, table frame: shared with the renderers of other scenes of the same camera.
  std::shared_ptr<const std::vector<Eigen::Vector3f>> rays_owner_;
  const Eigen::Vector3f* rays_ = nullptr;
  cv::Mat background_;                // CV_8UC3
  cv::Mat depth_;                     // CV_32F
  // Gaussian noise as its positive and negative parts, read at a per-frame offset.
  std::vector<uint8_t> noise_up_, noise_down_;
  // The background with the current exposure/white-balance gains (they change slowly).
  mutable std::mutex cache_mutex_;
  mutable std::array<int16_t, 3> cached_scale_{};
  mutable cv::Mat cached_background_;
};

// Geometry shared with truth: the racket blade is an ellipse with semi-axes 0.090 m along its x
// (handle -> tip) and 0.075 m across; the handle runs from -0.085 m to -0.19 m along x.
constexpr double kBladeSemiAlong = 0.090;
constexpr double kBladeSemiAcross = 0.075;

// The distance along a ray (origin o, unit direction d) to the nearest moving thing of `sample`
// (ball, racket, body), or +inf; used for occlusion in truth.
double NearestDynamicHit(const Eigen::Vector3d& o, const Eigen::Vector3d& d,
                         const SceneSample& sample, bool include_ball, bool include_racket);

}  // namespace ttv::sim
