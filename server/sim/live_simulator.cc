#include "sim/live_simulator.h"

#include "core/time.h"

namespace ttv::sim {

Result<std::unique_ptr<LiveSimulator>> LiveSimulator::Create(const SimulatorOptions& options) {
  Result<std::unique_ptr<Simulator>> simulator = Simulator::Create(options);
  if (!simulator.ok()) return simulator.status();
  if ((*simulator)->num_frames() == 0) {
    return Status::BadField("duration_s", "the scenario is too short for one frame");
  }
  std::unique_ptr<LiveSimulator> live(new LiveSimulator());
  live->current_ = std::move(simulator).value();
  live->epoch_ns_ = NowRealtimeNs();
  return live;
}

LiveSimulator::~LiveSimulator() {
  std::lock_guard<std::mutex> switching(switch_mutex_);
  if (builder_.joinable()) builder_.join();
}

FrameSet LiveSimulator::Next() {
  std::shared_ptr<const Simulator> simulator;
  uint64_t frame = 0;
  int64_t epoch_ns = 0;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    if (pending_) {
      current_ = std::move(pending_);
      frame_ = 0;
      epoch_ns_ = NowRealtimeNs();
    }
    if (frame_ >= current_->num_frames()) {  // loop the scenario
      frame_ = 0;
      epoch_ns_ += SecondsToNanos(current_->num_frames() / current_->rig().frame_rate);
    }
    simulator = current_;
    frame = frame_++;
    epoch_ns = epoch_ns_;
    ++published_;
  }
  FrameSet set = simulator->Render(frame);
  const int64_t shift = epoch_ns - simulator->options().start_time_ns;
  for (int64_t& t : set.timestamps_ns) {
    if (t >= 0) t += shift;
  }
  return set;
}

uint64_t LiveSimulator::CatchUp(int64_t now_ns) {
  std::lock_guard<std::mutex> lock(mutex_);
  const double fps = current_->rig().frame_rate;
  const int64_t period_ns = SecondsToNanos(1.0 / fps);
  const int64_t next_ns = epoch_ns_ + SecondsToNanos(static_cast<double>(frame_ + 1) / fps);
  if (now_ns - next_ns <= period_ns) return 0;
  const uint64_t skip = static_cast<uint64_t>((now_ns - next_ns) / period_ns);
  uint64_t skipped = 0;
  for (uint64_t k = 0; k < skip; ++k) {
    if (++frame_ >= current_->num_frames()) {
      frame_ = 0;
      epoch_ns_ += SecondsToNanos(current_->num_frames() / fps);
    }
    ++skipped;
  }
  return skipped;
}

Status LiveSimulator::SwitchScenario(const SimulatorOptions& options) {
  TTV_RETURN_IF_ERROR(options.Check());
  // Switches run one after the other (the last asked for wins): a switch still building is
  // waited for, not refused.
  std::lock_guard<std::mutex> switching(switch_mutex_);
  if (builder_.joinable()) builder_.join();
  building_.store(true);
  builder_ = std::thread([this, options] {
    Result<std::unique_ptr<Simulator>> simulator = Simulator::Create(options);
    if (simulator.ok() && (*simulator)->num_frames() > 0) {
      std::lock_guard<std::mutex> lock(mutex_);
      pending_ = std::move(simulator).value();
    } else {
      TTV_LOG(ERROR) << "scenario " << options.name << ": "
                     << (simulator.ok() ? "too short" : simulator.status().ToString());
    }
    building_.store(false);
  });
  return Status::Ok();
}

Rig LiveSimulator::rig() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return current_->rig();
}

std::string LiveSimulator::scenario() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return current_->options().name;
}

}  // namespace ttv::sim
