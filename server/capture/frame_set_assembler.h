// Frame sets from cameras that are not synchronised: each camera's frames arrive on their own
// (from that camera's thread), stamped with their end of exposure on the host clock; the
// assembler groups them into sets, one frame per camera at most.
//
// The set's reference instant is the earliest pending frame; every camera's oldest pending frame
// within `match_window_periods` frame periods after it belongs to the set. A set is emitted as
// soon as every live camera has a frame in it, or has shown (with a newer frame) that it has
// none, or when the set has waited `max_wait_periods` periods since its first frame arrived
// (waiting longer would add latency; the missing cameras' slots stay empty). A camera is live
// while its last frame arrived within `live_periods` periods: a lost or stalled camera is not
// waited for. A frame is never emitted twice; a frame that comes too late for its set (older than
// the last emitted set's window) or out of order is dropped and counted as stale.
//
// Pure and not thread-safe: the caller serialises Add and Poll and supplies the host time.
#pragma once

#include <cstdint>
#include <deque>
#include <opencv2/core/mat.hpp>
#include <optional>
#include <vector>

#include "core/status.h"

namespace ttv {

struct FrameSetAssemblerOptions {
  int num_cameras = 0;
  int64_t period_ns = 0;              // the rig's nominal frame period
  double match_window_periods = 0.5;  // a set spans this much after its reference instant
  double max_wait_periods = 1.5;      // a set waits this long after its first frame arrived
  double live_periods = 3.0;          // a camera without a frame for longer is not waited for
  size_t max_pending_per_camera = 8;  // older pending frames are dropped beyond this (counted)

  Status Check() const;
};

struct AssemblerFrame {
  int64_t timestamp_ns = 0;  // end of exposure, host realtime
  int64_t arrival_ns = 0;    // host time it was handed to the assembler (the clock Poll uses)
  cv::Mat image;
};

struct AssembledSet {
  int64_t reference_ns = 0;            // the earliest timestamp in the set
  std::vector<cv::Mat> images;         // per camera; empty where it had none
  std::vector<int64_t> timestamps_ns;  // per camera; -1 where it had none
};

class FrameSetAssembler {
 public:
  explicit FrameSetAssembler(const FrameSetAssemblerOptions& options);

  // Hands a camera's frame over. False when it is stale (too late or out of order): dropped.
  bool Add(int camera, AssemblerFrame frame);
  // Appends every set decided at host time `now_ns` to `out`, oldest first; returns how many.
  size_t Poll(int64_t now_ns, std::vector<AssembledSet>* out);
  // The host time at which the pending set stops waiting (nullopt: nothing pending).
  std::optional<int64_t> Deadline() const;
  // Forgets a camera's pending frames and liveness (a camera that was lost).
  void Forget(int camera);

  // Per camera: frames dropped as stale or for overflowing the pending queue.
  uint64_t dropped(int camera) const { return dropped_[camera]; }
  const FrameSetAssemblerOptions& options() const { return options_; }

 private:
  bool Live(int camera, int64_t now_ns) const;

  FrameSetAssemblerOptions options_;
  int64_t window_ns_ = 0;
  int64_t max_wait_ns_ = 0;
  int64_t live_ns_ = 0;
  std::vector<std::deque<AssemblerFrame>> pending_;
  std::vector<int64_t> last_timestamp_ns_;  // per camera, the newest frame added
  std::vector<int64_t> last_arrival_ns_;    // per camera; INT64_MIN when never seen
  std::vector<uint64_t> dropped_;
  std::optional<int64_t> emitted_until_ns_;  // frames at or before this are stale
  std::optional<int64_t> deadline_ns_;
};

}  // namespace ttv
