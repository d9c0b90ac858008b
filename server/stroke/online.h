// Online stroke detection and classification (issue 6; racket seed paper section 3.4): from the
// racket's pose frame by frame, and the ball's state when one is tracked, one StrokeEvent per
// stroke with the five types' probabilities.
//
// - Swings (SwingSegmenter): the racket's speed at each pose is the central difference over
//   +-speed_span samples. A swing's peak is the largest speed since the speed last rose above
//   rest_speed_mps (or since the previous peak's speed fell below rearm_fraction of it). It is
//   confirmed once the speed has stayed below (1 - confirm_drop_fraction) of it for
//   confirm_samples samples and at least confirm_after_s has passed, and when it lies at least
//   1 / rearm_fraction above the slowest speed since the search began; its instant is then
//   refined by fitting a continuous two-piece linear speed (constant acceleration into the peak,
//   constant deceleration out of it) to the speeds between consecutive poses (at their
//   midpoints, exact for a constant acceleration; the smoothed speed would move the knot towards
//   the gentler slope) around the peak that stay above fit_above_fraction of its speed, the knot
//   on a 0.5 ms grid within knot_range_s of the fastest sample. Fitting most of the swing rather
//   than the top alone matters on a slow swing, whose hand tremor (a few mm at ~10 Hz) moves the
//   fastest instant by tens of ms. Peaks below min_peak_speed_mps are ignored.
// - Not every swing is a stroke: the back-swing and the return to the ready pose are swings too,
//   and in our simulator (as in play) they can be as fast as a slow stroke. Without a ball, a
//   confirmed peak goes to the gate, a second MLP (180-32-2, trained by `ttvision strokes train
//   --gate` on windows at the peaks the segmenter finds, labelled by whether the truth has a
//   contact there); when it says "stroke" with p >= gate_threshold the classifier's window ends
//   at the peak: trigger PEAK_SPEED.
// - With a ball: when a ball state moving towards the robot (velocity x >= ball_min_vx_mps)
//   under a track id not seen before lies within ball_contact_distance_m of the racket's newest
//   pose (at most swing.max_gap_s apart in time) while a swing is under way (its peak so far above min_peak_speed_mps), the ball has
//   left the racket: the stroke is classified at once, its window ending at the swing's peak so
//   far, with no gate: trigger BALL_CONTACT. That swing's peak gives no second event.
// - Never two events for one swing: a peak within min_interval_s of the previous event's is
//   dropped.
//
// - Tracking lost (a gap over max_gap_s) ends the swing under way: its peak so far is taken as
//   confirmed.
//
// Deterministic; not thread-safe (one per racket stream). Poses must come in time order.
#pragma once

#include <array>
#include <cstdint>
#include <deque>
#include <memory>
#include <optional>
#include <span>
#include <string>

#include "core/status.h"
#include "stroke/contact.h"
#include "stroke/mlp.h"
#include "stroke/window.h"

namespace ttv::stroke {

struct SwingOptions {
  int speed_span = 2;                 // samples each side of the central difference
  double max_gap_s = 0.05;            // poses farther apart: tracking was lost (no speed across)
  double rest_speed_mps = 0.5;        // below this the racket is at rest: a new swing may start
  double min_peak_speed_mps = 1.0;    // slower peaks are no swing
  double confirm_drop_fraction = 0.25;
  int confirm_samples = 2;
  double confirm_after_s = 0.02;
  double rearm_fraction = 0.75;       // a peak after a dip below this share of the previous one
  // The fit's samples: those around the peak whose speed is at least fit_above_fraction of the
  // peak's, at most max_fit_half_width_s from it.
  double fit_above_fraction = 0.3;
  double max_fit_half_width_s = 0.3;
  double knot_range_s = 0.04;         // the knot's search range around the fastest sample

  Status Check() const;
};

// A swing's peak speed and its instant.
struct SwingPeak {
  int64_t timestamp_ns = 0;  // refined instant of the peak
  double speed_mps = 0.0;    // the fastest sample's speed
  int64_t confirmed_ns = 0;  // timestamp of the pose that confirmed it
};

class SwingSegmenter {
 public:
  explicit SwingSegmenter(const SwingOptions& options) : options_(options) {}
  // Adds a pose (timestamps strictly increasing; others are ignored). Returns the swing peak
  // this pose confirms, if any.
  std::optional<SwingPeak> Add(const PoseSample& pose);
  // The peak of the swing under way so far (refined over the speeds known now), if its speed
  // is at least min_peak_speed_mps and it was not yet confirmed or taken.
  std::optional<SwingPeak> CurrentPeak() const;
  // Marks the swing under way as classified: its peak will not be confirmed again.
  void TakeCurrent();
  // Tracking was lost: the swing under way ends. Returns its peak (refined over the speeds
  // known), if one above min_peak_speed_mps was pending. Add does this itself on a gap.
  std::optional<SwingPeak> Flush();
  // The poses kept (about the last second), oldest first.
  const std::deque<PoseSample>& poses() const { return poses_; }

 private:
  struct Speed {
    int64_t timestamp_ns;
    double mps;
  };
  std::optional<SwingPeak> Refine(size_t peak_index, int64_t now_ns) const;
  std::optional<SwingPeak> AddPose(const PoseSample& pose);
  void Rearm(double valley_mps);  // look for a new peak, from a valley at this speed

  SwingOptions options_;
  std::deque<PoseSample> poses_;
  std::deque<Speed> speeds_;      // per pose with a speed, oldest first
  std::deque<Speed> fine_;        // between consecutive poses, at the midpoint (for Refine)
  double valley_mps_ = 0.0;       // the slowest speed since the search was armed
  bool armed_ = true;             // looking for a peak
  bool taken_ = false;            // the current swing was classified
  std::optional<size_t> peak_;    // index into speeds_ of the fastest sample since armed
  int below_ = 0;                 // consecutive samples under the confirmation level
  double last_peak_mps_ = 0.0;
};

// The five stroke types as ttvision.v1.StrokeType values 1..5.
constexpr int kNumStrokeTypes = 5;
const char* StrokeTypeLabel(int type);  // "STROKE_TYPE_TOP_SPIN"; "STROKE_TYPE_UNSPECIFIED" else

enum class StrokeTrigger { kBallContact = 1, kPeakSpeed = 2 };  // as ttvision.v1.StrokeTrigger

struct StrokeEvent {
  uint64_t frame = 0;        // frame at which it was classified
  int64_t timestamp_ns = 0;  // the contact: the swing's peak speed
  int64_t decided_ns = 0;    // the `now_ns` of the Update that classified it
  int type = 0;              // 1..5
  std::array<float, kNumStrokeTypes> probabilities{};  // [i] belongs to type i + 1
  StrokeTrigger trigger = StrokeTrigger::kPeakSpeed;
  uint32_t stroke_id = 0;      // 1, 2, ... per classifier
  double racket_speed_mps = 0.0;
  double gate_probability = 1.0;  // the gate's p(stroke); 1 for a ball contact
  std::optional<ContactQuantities> contact;  // the racket's motion at the contact (stroke/contact.h)
};

// The ball as the classifier needs it (from ball/tracker.h's BallTrackState).
struct BallSample {
  int64_t timestamp_ns = 0;
  Eigen::Vector3d position = Eigen::Vector3d::Zero();  // m, table frame
  Eigen::Vector3d velocity = Eigen::Vector3d::Zero();  // m/s
  uint32_t track_id = 0;
  bool measured = false;
};

struct StrokeClassifierOptions {
  // The samples and period the models were trained on; each model's features (pose,
  // pose+contact or contact) follow from its number of inputs.
  WindowOptions window;
  SwingOptions swing;
  double gate_threshold = 0.5;
  double min_interval_s = 0.5;  // players need longer between two strokes; a return swing comes sooner
  double ball_min_vx_mps = 1.0;
  double ball_contact_distance_m = 0.5;
  // Below this top probability the event's type is 0 (STROKE_TYPE_UNSPECIFIED): the classifier
  // abstains, and the probabilities are kept.
  double abstain_below = 0.6;

  Status Check() const;
};

class StrokeClassifier {
 public:
  // `model`: inputs-any-5 (five types), `gate`: inputs-any-2, each with the inputs of one of the
  // window's features over its samples (180 pose, 190 pose+contact, 10 contact).
  static Result<std::unique_ptr<StrokeClassifier>> Create(const StrokeClassifierOptions& options,
                                                          Mlp model,
                                                          Mlp gate);
  // Loads both model files (errors name the file and the problem).
  static Result<std::unique_ptr<StrokeClassifier>> Load(const StrokeClassifierOptions& options,
                                                        const std::string& model_path,
                                                        const std::string& gate_path);

  // One frame at `now_ns` (its newest timestamp): the racket's pose (nullptr if none this
  // frame) and the ball's state (nullptr if none). Returns the stroke classified at this frame,
  // if any. Without a pose for swing.max_gap_s, the swing under way ends (SwingSegmenter::Flush)
  // and its peak goes to the gate: a racket lost from view right after a fast contact.
  std::optional<StrokeEvent> Update(uint64_t frame, int64_t now_ns, const PoseSample* racket, const BallSample* ball);
  // New thresholds (gate, minimum interval, ball contact distance) from the next frame on; the
  // pose history and the swing under way are kept. The window and swing options stay.
  Status SetThresholds(double gate_threshold, double min_interval_s, double ball_contact_distance_m);
  // Forgets the pose history, the swing under way and the last event (time went back).
  void Restart();

 private:
  StrokeClassifier(const StrokeClassifierOptions& options, Mlp model, Mlp gate);
  StrokeEvent Classify(uint64_t frame,
                       int64_t now_ns,
                       const SwingPeak& peak,
                       std::span<const PoseSample> poses,  // the poses kept, oldest first
                       const Eigen::VectorXf& window,
                       StrokeTrigger trigger,
                       double gate_probability);

  StrokeClassifierOptions options_;
  WindowOptions model_window_, gate_window_;  // options_.window with each model's features
  Mlp model_;
  Mlp gate_;
  SwingSegmenter swings_;
  std::optional<int64_t> last_event_ns_;
  std::optional<uint32_t> last_ball_track_;
  uint32_t next_id_ = 1;
};

}  // namespace ttv::stroke
