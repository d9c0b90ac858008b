#include "capture/frame_set_assembler.h"

#include <cmath>
#include <limits>

namespace ttv {
namespace {

constexpr int64_t kNever = std::numeric_limits<int64_t>::min();

int64_t Periods(int64_t period_ns, double periods) {
  return static_cast<int64_t>(std::llround(static_cast<double>(period_ns) * periods));
}

}  // namespace

Status FrameSetAssemblerOptions::Check() const {
  TTV_OPTION_GE(num_cameras, 1);
  TTV_OPTION_GT(period_ns, 0);
  TTV_OPTION_GT(match_window_periods, 0.0);
  TTV_OPTION_LT(match_window_periods, 1.0);
  TTV_OPTION_GE(max_wait_periods, 0.0);
  TTV_OPTION_GT(live_periods, 0.0);
  TTV_OPTION_GE(max_pending_per_camera, size_t{1});
  return Status::Ok();
}

FrameSetAssembler::FrameSetAssembler(const FrameSetAssemblerOptions& options) : options_(options) {
  const Status status = options_.Check();
  TTV_CHECK(status.ok()) << "FrameSetAssemblerOptions: " << status.ToString();
  window_ns_ = Periods(options_.period_ns, options_.match_window_periods);
  max_wait_ns_ = Periods(options_.period_ns, options_.max_wait_periods);
  live_ns_ = Periods(options_.period_ns, options_.live_periods);
  const size_t n = static_cast<size_t>(options_.num_cameras);
  pending_.resize(n);
  last_timestamp_ns_.assign(n, kNever);
  last_arrival_ns_.assign(n, kNever);
  dropped_.assign(n, 0);
}

bool FrameSetAssembler::Add(int camera, AssemblerFrame frame) {
  TTV_CHECK(camera >= 0 && camera < options_.num_cameras) << "camera " << camera;
  const size_t c = static_cast<size_t>(camera);
  last_arrival_ns_[c] = frame.arrival_ns;
  if (frame.timestamp_ns <= last_timestamp_ns_[c] ||
      (emitted_until_ns_ && frame.timestamp_ns <= *emitted_until_ns_)) {
    ++dropped_[c];
    return false;
  }
  last_timestamp_ns_[c] = frame.timestamp_ns;
  pending_[c].push_back(std::move(frame));
  while (pending_[c].size() > options_.max_pending_per_camera) {
    pending_[c].pop_front();
    ++dropped_[c];
  }
  return true;
}

void FrameSetAssembler::Forget(int camera) {
  const size_t c = static_cast<size_t>(camera);
  pending_[c].clear();
  last_arrival_ns_[c] = kNever;
}

bool FrameSetAssembler::Live(int camera, int64_t now_ns) const {
  const int64_t last = last_arrival_ns_[static_cast<size_t>(camera)];
  return last != kNever && now_ns - last <= live_ns_;
}

std::optional<int64_t> FrameSetAssembler::Deadline() const { return deadline_ns_; }

size_t FrameSetAssembler::Poll(int64_t now_ns, std::vector<AssembledSet>* out) {
  size_t emitted = 0;
  deadline_ns_.reset();
  const size_t n = pending_.size();
  for (;;) {
    int64_t reference = std::numeric_limits<int64_t>::max();
    for (const auto& queue : pending_) {
      if (!queue.empty()) reference = std::min(reference, queue.front().timestamp_ns);
    }
    if (reference == std::numeric_limits<int64_t>::max()) break;  // nothing pending
    const int64_t window_end = reference + window_ns_;
    bool waiting = false;
    int64_t first_arrival = std::numeric_limits<int64_t>::max();
    for (size_t c = 0; c < n; ++c) {
      const auto& queue = pending_[c];
      if (!queue.empty() && queue.front().timestamp_ns <= window_end) {
        first_arrival = std::min(first_arrival, queue.front().arrival_ns);
      } else if (queue.empty() && Live(static_cast<int>(c), now_ns)) {
        waiting = true;  // a live camera may still deliver its frame of this set
      }
    }
    if (waiting && now_ns < first_arrival + max_wait_ns_) {
      deadline_ns_ = first_arrival + max_wait_ns_;
      break;
    }
    AssembledSet set;
    set.reference_ns = reference;
    set.images.resize(n);
    set.timestamps_ns.assign(n, -1);
    for (size_t c = 0; c < n; ++c) {
      auto& queue = pending_[c];
      if (!queue.empty() && queue.front().timestamp_ns <= window_end) {
        set.images[c] = std::move(queue.front().image);
        set.timestamps_ns[c] = queue.front().timestamp_ns;
        queue.pop_front();
      }
    }
    emitted_until_ns_ = window_end;
    out->push_back(std::move(set));
    ++emitted;
  }
  return emitted;
}

}  // namespace ttv
