// Scores pipeline results against ground truth (`ttvision eval`): ball and racket recall, false
// positives and 3D error, stroke detection and classification. Every result is compared with the
// truth at the instant it refers to (its timestamp_ns), interpolated between truth frames
// (eval/truth.h), not with the truth of a frame index.
#pragma once

#include <array>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "core/status.h"
#include "eval/results.h"
#include "eval/truth.h"

namespace ttv {

struct EvalOptions {
  // A measured ball or racket farther than this from the truth at its instant is a false
  // positive, metres.
  double ball_gate_m = 0.10;
  double racket_gate_m = 0.10;
  // A detected stroke matches a truth hit at most this many frame periods away.
  double stroke_window_frames = 3.0;
  // Predictions are scored as issued this long before each truth table bounce (the nearest
  // prediction, at most one frame period off), and their path this long after the bounce, s.
  double prediction_lead_s = 0.2;
  double prediction_path_after_s = 0.3;

  Status Check() const;
};

// count 0: the others are absent. median and p95 interpolate linearly between order statistics.
struct ErrorStats {
  size_t count = 0;
  std::optional<double> mean, median, p95, max;
};
ErrorStats ComputeStats(std::vector<double> samples);
// Linear interpolation between order statistics (numpy's default) of sorted, non-empty samples.
double Quantile(const std::vector<double>& sorted, double q);

// Ball or racket. A measured result is matched in time to its nearest truth frame (at most one
// frame period away, else it is `unmatched` and counts nowhere else). It is a true positive when
// that frame's ball (racket) is visible and the result lies within the gate of the truth at its
// instant, else a false positive. Predicted-only results (measured false) are not scored.
struct DetectionScore {
  double gate_m = 0.0;
  size_t results = 0;            // measured results
  size_t unmatched = 0;          // more than one frame period from every truth frame
  size_t frames_visible = 0;     // truth frames where >= 2 cameras able to see it see it
  size_t frames_measured = 0;    // visible frames with at least one true positive matched to them
  std::optional<double> recall;  // frames_measured / frames_visible; absent when none visible
  size_t false_positives = 0;
  std::vector<double> position_errors_m;  // one per true positive
  ErrorStats position_error_m;
};

// The racket's errors split by its true speed (truth `speed` of the nearest frame).
struct RacketSpeedBin {
  double min_mps = 0.0, max_mps = 0.0;  // [min, max); max is +inf for the last
  size_t frames_visible = 0, frames_measured = 0;
  std::optional<double> recall;
  std::vector<double> position_errors_m, normal_errors_deg;
  ErrorStats position_error_m, normal_error_deg;
};

struct RacketScore : DetectionScore {
  std::vector<double> normal_errors_deg;  // per true positive with a non-zero normal
  ErrorStats normal_error_deg;
  // In-plane orientation: results with orientation_valid against truth with an orientation.
  size_t orientation_results = 0;  // true positives with orientation_valid
  std::vector<double> tip_errors_deg;
  ErrorStats tip_error_deg;        // angle between the reported and the true handle -> tip
  // By speed (frames whose truth has a speed): 0-1, 1-3, 3-5, 5-7, >= 7 m/s, and < 3 m/s.
  std::vector<RacketSpeedBin> by_speed;
  RacketSpeedBin below_3_mps;
  // By the simulator's racket look (truth racket.look; its min/max speeds unused).
  std::map<std::string, RacketSpeedBin> by_look;
};

// Truth strokes are the frames with stroke.hit; detections are the stroke results. Pairs at most
// `window_frames` frame periods apart are matched one-to-one, closest in time first.
struct StrokeScore {
  static constexpr int kTypes = 5;  // StrokeType values 1..5
  double window_frames = 0.0;
  size_t truth = 0;
  size_t detected = 0;
  size_t matched = 0;
  size_t missed = 0;               // truth hits with no detection
  size_t extra = 0;                // detections with no truth hit
  // Of the extra ones, those during a stroke (a run of truth frames with that stroke under way)
  // that already has a matched detection: a second event for one swing.
  size_t duplicates = 0;
  // Matched detections of type UNSPECIFIED: the classifier abstained (stroke.abstain_below).
  size_t abstained = 0;
  std::optional<double> accuracy;  // matches with the right type / truth; absent if no truth
  // confusion[truth type - 1][detected type - 1], matched pairs only (a detection of type
  // UNSPECIFIED is matched, counts as wrong and appears in no cell).
  std::array<std::array<size_t, kTypes>, kTypes> confusion{};
  std::vector<double> time_errors_ms;  // |detection - truth hit| per matched pair
  ErrorStats time_error_ms;
  // Per matched pair with a publish time: when the detection was published (classified) minus
  // the truth hit's time, in ms (the decision's delay after the contact).
  std::vector<double> delays_ms;
  ErrorStats delay_ms;
};

// Ball prediction, per truth table bounce (`bounce` events): the prediction whose timestamp is
// nearest to lead_s before the bounce, within one frame period; when ball results exist, one of
// the track that the ball result nearest the bounce belongs to. Landing error: next_bounce vs
// the event position in x, y; bounce-time error: |next_bounce time - event time|; path error:
// the path (linearly interpolated between its points) at bounce + path_after_s vs the truth
// ball there (eval/truth.h BallPositionAt), 3D.
struct PredictionScore {
  double lead_s = 0.0;
  double path_after_s = 0.0;
  size_t predictions = 0;    // prediction results
  size_t bounces = 0;        // truth table bounces
  size_t scored = 0;         // bounces with a prediction at lead_s
  size_t no_next_bounce = 0; // ... whose next_bounce was absent
  size_t path_too_short = 0; // ... whose path ends before bounce + path_after_s
  std::vector<double> landing_errors_m, bounce_time_errors_ms, path_errors_m;
  ErrorStats landing_error_m, bounce_time_error_ms, path_error_m;
};

// Measured bounces (`bounce` results, e.g. one camera's monocular estimates) per truth table
// bounce in play (its horizontal speed before the contact at least 1.5 m/s: not a dead ball's
// dribble): the bounce result nearest in time within `gate_s` matches it. Position error: x, y
// against the event's; speed errors: |speed - truth| / truth for the horizontal speed before and
// after the contact (truth: the event's velocity_in, velocity_out); a result matching no truth
// bounce is a false bounce. `within_1_sigma`: the fraction of matches whose position error is
// within the result's own 1-sigma ellipse's larger axis (calibration of the uncertainty).
struct BounceScore {
  double gate_s = 0.05;
  size_t results = 0;        // bounce results
  size_t bounces = 0;        // truth table bounces in play
  size_t matched = 0;
  size_t false_bounces = 0;
  std::optional<double> recall;
  std::vector<double> position_errors_m, speed_in_errors, speed_out_errors;
  ErrorStats position_error_m, speed_in_error, speed_out_error;  // speed errors: fractions
  std::optional<double> within_1_sigma, within_2_sigma;
};

struct EvalReport {
  std::string dataset;  // set by the caller; shown as given
  std::string results;
  size_t frames = 0;
  double frame_rate = 0.0;
  DetectionScore ball;
  RacketScore racket;
  StrokeScore strokes;
  PredictionScore prediction;
  BounceScore bounces;
};

// Pure: no files. Fails on invalid options or a truth without a positive frame rate.
Result<EvalReport> Evaluate(const EvalOptions& options,
                            const Truth& truth,
                            const std::vector<ResultRecord>& results,
                            const std::vector<PredictionRecord>& predictions = {},
                            const std::vector<BounceRecord>& bounces = {});

// "STROKE_TYPE_COUNTER_HIT" ... for StrokeType values 1..5.
std::string StrokeTypeLabel(int type);

// The report as one pretty-printed JSON object (2-space indent, trailing newline):
// {"dataset", "results", "frames", "frame_rate", "ball": {...}, "racket": {...},
//  "strokes": {...}, "prediction": {...}, "bounces": {...}}, "prediction" only when there were
// prediction results, "bounces" only when there were bounce results;
// absent values (empty stats, recall without truth) are null.
std::string FormatReportJson(const EvalReport& report);

}  // namespace ttv
