#include "sim/live_simulator.h"

#include <algorithm>

#include "core/time.h"

namespace ttv::sim {

Result<std::unique_ptr<LiveSimulator>> LiveSimulator::Create(const SimulatorOptions& options) {
  TTV_RETURN_IF_ERROR(CheckRenderableInMemory(options));
  Result<std::unique_ptr<Simulator>> simulator = Simulator::Create(options);
  if (!simulator.ok()) return simulator.status();
  if ((*simulator)->num_frames() == 0) {
    return Status::BadField("duration_s", "the scenario is too short for one frame");
  }
  std::unique_ptr<LiveSimulator> live(new LiveSimulator());
  live->current_ = std::move(simulator).value();
  live->epoch_ns_ = NowMonotonicNs();
  LiveSimulator* p = live.get();
  live->builder_ = std::thread([p] { p->BuildLoop(); });
  return live;
}

LiveSimulator::~LiveSimulator() {
  {
    std::lock_guard<std::mutex> lock(build_mutex_);
    stopping_ = true;
    build_wake_.notify_all();
  }
  if (builder_.joinable()) builder_.join();
}

void LiveSimulator::BuildLoop() {
  while (true) {
    SimulatorOptions options;
    uint64_t generation = 0;
    {
      std::unique_lock<std::mutex> lock(build_mutex_);
      build_wake_.wait(lock, [&] { return stopping_ || request_.has_value(); });
      if (stopping_) return;
      options = std::move(*request_);
      request_.reset();
      generation = request_generation_;
      building_generation_ = generation;
    }
    const Status in_memory = CheckRenderableInMemory(options);
    Result<std::unique_ptr<Simulator>> simulator =
        in_memory.ok() ? Simulator::Create(options) : Result<std::unique_ptr<Simulator>>(in_memory);
    if (simulator.ok() && (*simulator)->num_frames() > 0) {
      std::lock_guard<std::mutex> lock(mutex_);
      pending_ = std::move(simulator).value();
    } else {
      TTV_LOG(ERROR) << "scenario " << options.name << ": "
                     << (simulator.ok() ? "too short" : simulator.status().ToString());
    }
    std::lock_guard<std::mutex> lock(build_mutex_);
    building_generation_ = 0;
  }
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
      epoch_ns_ = NowMonotonicNs();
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

int64_t LiveSimulator::NextReadyNs() const {
  std::lock_guard<std::mutex> lock(mutex_);
  if (pending_) return NowMonotonicNs();
  uint64_t frame = frame_;
  int64_t epoch_ns = epoch_ns_;
  if (frame >= current_->num_frames()) {
    frame = 0;
    epoch_ns += SecondsToNanos(current_->num_frames() / current_->rig().frame_rate);
  }
  int64_t newest = -1;
  for (size_t c = 0; c < current_->rig().cameras.size(); ++c) {
    if (const std::optional<double> t = current_->ExposureEnd(c, frame)) {
      newest = std::max(newest, epoch_ns + SecondsToNanos(*t));
    }
  }
  return newest >= 0 ? newest : NowMonotonicNs();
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
  std::lock_guard<std::mutex> lock(build_mutex_);
  request_ = options;
  ++request_generation_;
  build_wake_.notify_one();
  return Status::Ok();
}

bool LiveSimulator::switching() const {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    if (pending_) return true;  // built, taken over at the next frame set
  }
  std::lock_guard<std::mutex> lock(build_mutex_);
  return request_.has_value() || building_generation_ != 0;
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
