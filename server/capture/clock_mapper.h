// Maps a live camera's own timestamps onto a host clock and moves them to the end of exposure
// (CONTRACTS.md "Time"). The Aravis source maps onto the host's monotonic clock, so that a step
// of the realtime clock does not restart the estimate; its sets become timestamps on the
// realtime clock when they are handed over (core/time.h).
//
// A camera stamps each frame on its own clock (GenICam: usually the start of exposure); the host
// notes when the frame arrived (Aravis' system timestamp, when the frame's first packet came in,
// moved onto the monotonic clock). Arrival is always later than the end of exposure, by the
// readout and the transfer plus a positive jitter, so
//     offset = min over recent frames of (arrival - (camera_stamp + exposure))
// tracks the clocks' offset plus the shortest latency, and a frame's end of exposure on the host
// clock is camera_stamp + exposure + offset. The result is late by that shortest latency (for
// GigE Vision, the time from the end of exposure to the first packet: well under a millisecond
// for cameras that stream while they read out).
//
// The minimum is taken per bucket (0.25 s) over a short sliding window (2 s), which follows the
// offset closely. The clocks drift apart by tens of ppm, which a plain minimum would lag by drift
// x window; so the drift is the least-squares slope of per-second minima over a long window
// (30 s, once 5 s are in), and the estimate is the lowest line of that slope under the short
// window's minima. A jump of either clock (a camera that rebooted)
// restarts the estimate.
//
// Pure and single-threaded: one mapper per camera, called from that camera's thread.
#pragma once

#include <cstdint>
#include <deque>

#include "core/status.h"

namespace ttv {

struct ClockMapperOptions {
  int64_t window_ns = 2'000'000'000;         // the offset: minima over this much host time
  int64_t bucket_ns = 250'000'000;           //   per bucket of this much
  bool fit_drift = true;                     // follow the drift of the camera's clock
  int64_t drift_window_ns = 30'000'000'000;  // the drift: minima over this much host time
  int64_t drift_bucket_ns = 1'000'000'000;   //   per bucket of this much
  int min_drift_buckets = 5;                 // complete drift buckets before a drift is fitted
  double max_drift_ppm = 300.0;              // a fitted drift beyond this is ignored (0 used)
  // A sample this far below the estimate (impossible by jitter: arrival before exposure), or
  // `jump_count` samples in a row this far above it, restart the estimate.
  int64_t jump_ns = 200'000'000;
  int jump_count = 5;

  Status Check() const;
};

class ClockMapper {
 public:
  explicit ClockMapper(const ClockMapperOptions& options = {});

  // `camera_ns`: the frame's stamp on the camera's clock (start of exposure); `arrival_ns`: host
  // realtime when the frame (its first packet) arrived; `exposure_ns`: the exposure time.
  // Returns the end of exposure on the host's realtime clock, strictly increasing from one call
  // to the next (a later frame is never stamped before an earlier one). A camera without its own
  // clock may pass arrival_ns as camera_ns: the result is then the arrival.
  int64_t Map(int64_t camera_ns, int64_t arrival_ns, int64_t exposure_ns);

  // Forgets every sample and the last output (a reconnected camera restarts its clock).
  void Reset();

  // The offset host - camera at camera end-of-exposure instant `camera_end_ns`; 0 before any
  // sample.
  int64_t OffsetAt(int64_t camera_end_ns) const;
  // The fitted drift of the host clock against the camera's, parts per million (0 until
  // fitted).
  double drift_ppm() const { return slope_ * 1e6; }
  size_t samples() const { return samples_; }
  // Restarts caused by clock jumps since construction.
  uint64_t resets() const { return resets_; }

 private:
  struct Bucket {
    int64_t index = 0;       // arrival_ns / bucket length
    int64_t min_offset = 0;  // the smallest arrival - camera end of exposure
    int64_t camera_ns = 0;   // the camera end of exposure of that sample
  };
  // Adds a sample to `buckets` (of `bucket_ns`, over `window_ns`).
  static void AddTo(std::deque<Bucket>* buckets,
                    int64_t bucket_ns,
                    int64_t window_ns,
                    int64_t camera_end_ns,
                    int64_t arrival_ns);
  void AddSample(int64_t camera_end_ns, int64_t arrival_ns);
  void Fit();

  ClockMapperOptions options_;
  std::deque<Bucket> buckets_;        // the short window
  std::deque<Bucket> drift_buckets_;  // the long window
  double slope_ = 0.0;                // d(offset)/d(camera time)
  int64_t intercept_ = 0;             // offset at reference_ns_
  int64_t reference_ns_ = 0;          // camera time of the newest bucket's minimum
  int above_ = 0;                     // samples in a row far above the estimate
  size_t samples_ = 0;
  uint64_t resets_ = 0;
  int64_t last_output_ns_ = 0;
  bool have_output_ = false;
};

}  // namespace ttv
