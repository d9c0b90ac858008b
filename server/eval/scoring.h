// Scores pipeline results against ground truth (`ttvision eval`): ball and racket recall, false
// positives and 3D error, stroke detection and classification. Every result is compared with the
// truth at the instant it refers to (its timestamp_ns), interpolated between truth frames
// (eval/truth.h), not with the truth of a frame index.
#pragma once

#include <array>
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
  double stroke_window_frames = 5.0;

  Status Check() const;
};

// count 0: the others are absent. median and p95 interpolate linearly between order statistics.
struct ErrorStats {
  size_t count = 0;
  std::optional<double> mean, median, p95, max;
};
ErrorStats ComputeStats(std::vector<double> samples);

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

struct RacketScore : DetectionScore {
  std::vector<double> normal_errors_deg;  // per true positive with a non-zero normal
  ErrorStats normal_error_deg;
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
  std::optional<double> accuracy;  // matches with the right type / truth; absent if no truth
  // confusion[truth type - 1][detected type - 1], matched pairs only (a detection of type
  // UNSPECIFIED is matched, counts as wrong and appears in no cell).
  std::array<std::array<size_t, kTypes>, kTypes> confusion{};
  std::vector<double> time_errors_ms;  // |detection - truth hit| per matched pair
  ErrorStats time_error_ms;
};

struct EvalReport {
  std::string dataset;  // set by the caller; shown as given
  std::string results;
  size_t frames = 0;
  double frame_rate = 0.0;
  DetectionScore ball;
  RacketScore racket;
  StrokeScore strokes;
};

// Pure: no files. Fails on invalid options or a truth without a positive frame rate.
Result<EvalReport> Evaluate(const EvalOptions& options,
                            const Truth& truth,
                            const std::vector<ResultRecord>& results);

// "STROKE_TYPE_COUNTER_HIT" ... for StrokeType values 1..5.
std::string StrokeTypeLabel(int type);

// The report as one pretty-printed JSON object (2-space indent, trailing newline):
// {"dataset", "results", "frames", "frame_rate", "ball": {...}, "racket": {...},
//  "strokes": {...}}; absent values (empty stats, recall without truth) are null.
std::string FormatReportJson(const EvalReport& report);

}  // namespace ttv
