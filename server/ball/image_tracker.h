// Per-camera 2D ball track over the last frames (track before detect): which of a frame's
// moving blobs is the ball, decided by the motion of the blobs over frames, not by their look
// alone.
//
// A blob is what the motion detector (ball/motion_detector.h) finds: a bright region of the
// three-frame difference with its streak axis, length and width. A real ball's blobs form a
// track whose frame-to-frame step is smooth, at least about a ball's width per frame, and along
// each blob's streak axis, with a streak no longer than the step (the exposure is shorter than
// the frame period) and, at a fixed exposure, proportional to it. Shoes, sleeves, a racket's
// edge, logos and table lines fail one of these: they are still, slow, wide, or their blobs do
// not line up with their motion.
//
// A track is tentative until three of its blobs agree (two, when it starts where a confirmed
// track was lost: a bounce or a hit turns the ball but does not move it away). At most one
// blob per frame, that of the best confirmed track seen in this frame, is marked the ball.
//
// The ball's appearance (width, brightness over the background, chroma and the streak length
// per step, i.e. the exposure over the frame period) is learnt from the marked blobs of long
// tracks, starting from the configured colour's prior; a blob far from what was learnt scores
// lower.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <optional>
#include <vector>

#include "ball/detector.h"
#include "core/status.h"

namespace ttv::ball {

// One moving blob of a frame, pixels.
struct MotionBlob {
  Eigen::Vector2d centre = Eigen::Vector2d::Zero();  // weighted centre: the streak's middle
  Eigen::Vector2d axis = Eigen::Vector2d::UnitX();   // unit, the streak's long axis
  double length_px = 0.0;    // along the axis: swept length plus the ball's width
  double width_px = 0.0;     // across the axis: the ball's diameter
  double contrast = 0.0;     // peak brightness over the previous frames, 8-bit units
  double luma = 0.0;         // mean brightness of the blob, 8-bit units
  double cb = 0.0, cr = 0.0;  // mean chroma of the blob (0 for mono), 8-bit units around 0
  // The previous frame's mean chroma at the blob's pixels: what the ball is blended with (a
  // streak mixes the ball's colour with the background's; 0 for mono).
  double background_cb = 0.0, background_cr = 0.0;
  int area_px = 0;
  double fill = 0.0;  // area / (length x width): a ball's streak is a filled capsule
};

struct ImageTrackerOptions {
  enum class Colour { kAny, kWhite, kOrange };
  Colour colour = Colour::kAny;  // the prior on the blob's chroma (kAny: mono cameras)
  double min_width_px = 2.5;     // the ball's diameter range
  double max_width_px = 48.0;
  double max_streak_px = 100.0;  // longest blob (streak plus diameter)
  double min_fill = 0.35;
  // The camera's frame rate: the smallest steps below are per frame at 25 Hz and scale with
  // 25 / frame_rate_hz (a ball in play moves at least about 2 m/s, i.e. 2 of its widths per
  // frame at 25 Hz, half a width at 100 Hz).
  double frame_rate_hz = 25.0;
  // Largest step of the ball between frames, as a fraction of the image's width (the ball
  // crosses a broadcast view in about 10 frames at 25 fps).
  double max_step_fraction = 0.12;
  double min_step_widths = 1.0;     // a ball moves at least this many of its widths per frame
  double min_alignment = 0.85;      // |cos| between the streak's axis and the step
  int max_misses = 2;               // frames a confirmed track may coast
  int learn_after_hits = 4;         // a track this long teaches the appearance
  int revision_frames = 3;          // how far back a new ball track may revise the marks
  double min_confidence = 0.3;      // marked balls below this are not marked

  Status Check() const;
};

// A blob with the tracker's verdict.
struct TrackedBlob {
  MotionBlob blob;
  uint32_t track_id = 0;                                    // 0: on no track
  Eigen::Vector2d velocity_px = Eigen::Vector2d::Zero();  // pixels per frame, along the track
  double confidence = 0.0;                                  // 0..1
  bool is_ball = false;                                     // the one marked ball of the frame
};

// A decision about an earlier frame, taken now: the ball of frame `frame` was this blob (the
// track that is now the ball had it; a new track needs a few frames before it is marked).
struct BallRevision {
  uint64_t frame = 0;
  TrackedBlob ball;  // is_ball true
};

class ImageTracker {
 public:
  explicit ImageTracker(const ImageTrackerOptions& options, int image_width);
  // Blobs of frame `frame` (frames in increasing order; gaps are frames without blobs).
  // Returns every blob, the marked ball (if any) first, then the others by confidence.
  std::vector<TrackedBlob> Update(uint64_t frame, const std::vector<MotionBlob>& blobs);
  void SetOptions(const ImageTrackerOptions& options) { options_ = options; }
  const LearntAppearance& learnt() const { return learnt_; }
  // Marks of earlier frames (up to `revision_frames` back) changed by the last Update, oldest
  // first; each frame's newest revision is the one that holds.
  const std::vector<BallRevision>& revisions() const { return revisions_; }

 private:
  struct Track {
    uint32_t id = 0;
    std::vector<uint64_t> frames;
    std::vector<MotionBlob> blobs;
    Eigen::Vector2d velocity = Eigen::Vector2d::Zero();  // px per frame
    double evidence = 0.0;       // sum of the links' agreement, each 0..1
    std::vector<double> recent;  // the last links' agreement
    bool linked_now = false;     // the last link came with no frame missed
    int since_turn = 1 << 20;    // links since the track last turned (a bounce or a hit)
    bool confirmed = false;
    bool heir = false;  // started where a confirmed track was lost
    int misses = 0;
  };
  double Appearance(const MotionBlob& b) const;
  double MaxStep() const;  // pixels per frame
  double PairAgreement(const MotionBlob& a, const MotionBlob& b, const Eigen::Vector2d& step,
                       double frames) const;
  void Learn(const Track& t);

  ImageTrackerOptions options_;
  int image_width_;
  std::vector<Track> tracks_;
  std::vector<Track> lost_;  // confirmed tracks that ended in the last frames
  LearntAppearance learnt_;
  struct Mark {
    uint64_t frame = 0;
    uint32_t track = 0;
    double confidence = 0.0;
  };
  std::vector<Mark> marked_;  // the recent frames' marked balls
  std::vector<BallRevision> revisions_;
  uint32_t next_id_ = 1;
  uint32_t ball_track_ = 0;
};

}  // namespace ttv::ball
