// The frame clock behind a stream of timestamps. Cameras expose on a regular clock, but the
// timestamps a recording or a host stamps on the frames jitter: the real ball flights of
// shared/data/real-flights are stamped to 1 ms and scatter by up to 2 ms around a 6.9 ms frame
// period while the ball positions follow the regular clock (residuals along the flight 2.2 mm
// median before, 1.1 mm after regularisation; across it 0.35 mm). A 1 ms stamp error on a ball
// at 7 m/s is a 7 mm error along its path, the largest error in those data.
//
// FrameClock assigns each timestamp a frame index (the previous one plus the rounded number of
// periods elapsed, so dropped frames are skipped over) and fits t = offset + period * index by
// least squares over the last `window` stamps (from 4 on). Regular(index) is the fitted
// instant; jitter_s() the RMS of the stamps about it (0 before 4 stamps). A stream that does not look like a regular clock (fewer than
// min_samples stamps, or a jitter above max_jitter_fraction of the period) is passed through:
// Regular() then returns the raw stamp. Deterministic; not thread-safe.
#pragma once

#include <cstdint>
#include <deque>

#include "core/status.h"

namespace ttv::ball {

struct FrameClockOptions {
  bool enabled = true;
  int window = 120;                   // stamps in the fit
  int min_samples = 8;                // fewer: raw stamps
  double max_jitter_fraction = 0.25;  // jitter RMS above this fraction of the period: raw
  double max_gap_s = 0.2;             // a larger gap starts the clock again

  Status Check() const;
};

class FrameClock {
 public:
  explicit FrameClock(const FrameClockOptions& options = {}) : options_(options) {}

  // Adds a stamp (ns, non-decreasing); returns its frame index.
  int64_t Add(int64_t timestamp_ns);
  // The regularised instant of frame `index` (ns), or `raw_ns` when the clock is not regular.
  int64_t Regular(int64_t index, int64_t raw_ns) const;
  bool regular() const { return regular_; }
  double period_s() const { return period_s_; }
  double jitter_s() const { return jitter_s_; }
  int samples() const { return static_cast<int>(stamps_.size()); }

 private:
  void Fit();

  FrameClockOptions options_;
  struct Stamp {
    int64_t index = 0;
    int64_t ns = 0;
  };
  std::deque<Stamp> stamps_;
  int64_t origin_ns_ = 0;  // the stamps relative to this (precision)
  double period_s_ = 0.0;
  double offset_s_ = 0.0;  // at index 0, relative to origin_ns_
  double jitter_s_ = 0.0;
  bool regular_ = false;
};

}  // namespace ttv::ball
