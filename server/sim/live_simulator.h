// The simulated rig as a live source: frame sets on demand, in order, looping the scenario, at
// the host's monotonic clock; the scenario can be switched while it runs (the new one is built
// off the caller's path and takes over at the next frame set).
#pragma once

#include <atomic>
#include <condition_variable>
#include <optional>
#include <memory>
#include <mutex>
#include <thread>

#include "sim/simulator.h"

namespace ttv::sim {

class LiveSimulator {
 public:
  static Result<std::unique_ptr<LiveSimulator>> Create(const SimulatorOptions& options);
  ~LiveSimulator();

  // The next frame set; its times are instants of the host's monotonic clock (scene time mapped
  // onto the instant the live source started, plus the loops played so far): the source turns
  // them into timestamps when it hands the set over (core/time.h), so a step of the realtime
  // clock never stalls or skips the schedule.
  FrameSet Next();
  // The newest end of exposure (host monotonic) of the set Next() would render now; now when a
  // switched scenario is waiting to play.
  int64_t NextReadyNs() const;
  // Skips the frame sets whose end of exposure is already more than one period before now_ns
  // (a renderer that fell behind real time catches up instead of lagging more and more).
  // Returns how many were skipped.
  uint64_t CatchUp(int64_t now_ns);
  // Validates `options` now (error returned) and returns at once: one long-lived builder thread
  // builds the newest request and it plays from the next frame set after it is ready. The rig
  // may change with it. Requests made while one builds replace each other (the last asked for
  // plays; the ones in between are never built).
  Status SwitchScenario(const SimulatorOptions& options);
  // True while a requested switch is still being built.
  bool switching() const;
  // The rig of the scenario now playing.
  Rig rig() const;
  std::string scenario() const;

 private:
  LiveSimulator() = default;
  void BuildLoop();

  mutable std::mutex mutex_;
  std::shared_ptr<const Simulator> current_;
  std::shared_ptr<const Simulator> pending_;

  // The builder: the latest request waits in its slot.
  mutable std::mutex build_mutex_;
  std::condition_variable build_wake_;
  std::optional<SimulatorOptions> request_;
  uint64_t request_generation_ = 0;  // of the newest request
  uint64_t building_generation_ = 0; // being built now (0: none)
  bool stopping_ = false;
  std::thread builder_;
  uint64_t frame_ = 0;        // within the current scenario
  uint64_t published_ = 0;    // frame sets handed out since start
  int64_t epoch_ns_ = 0;      // monotonic instant of scene time 0 of the current loop
};

}  // namespace ttv::sim
