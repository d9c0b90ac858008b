// The simulated rig as a live source: frame sets on demand, in order, looping the scenario, at
// the host's realtime clock; the scenario can be switched while it runs (the new one is built
// off the caller's path and takes over at the next frame set).
#pragma once

#include <atomic>
#include <memory>
#include <mutex>
#include <thread>

#include "sim/simulator.h"

namespace ttv::sim {

class LiveSimulator {
 public:
  static Result<std::unique_ptr<LiveSimulator>> Create(const SimulatorOptions& options);
  ~LiveSimulator();

  // The next frame set; timestamps are on the host's realtime clock (scene time mapped onto
  // the instant the live source started, plus the loops played so far).
  FrameSet Next();
  // Skips the frame sets whose end of exposure is already more than one period before now_ns
  // (a renderer that fell behind real time catches up instead of lagging more and more).
  // Returns how many were skipped.
  uint64_t CatchUp(int64_t now_ns);
  // Validates `options` now (error returned), builds the new scenario in the background and
  // switches to it at the next frame set after it is ready. The rig may change with it. A switch
  // asked for while another builds waits for that one (the last asked for plays).
  Status SwitchScenario(const SimulatorOptions& options);
  // True while a requested switch is still being built.
  bool switching() const { return building_.load(); }
  // The rig of the scenario now playing.
  Rig rig() const;
  std::string scenario() const;

 private:
  LiveSimulator() = default;

  mutable std::mutex mutex_;
  std::shared_ptr<const Simulator> current_;
  std::shared_ptr<const Simulator> pending_;
  std::mutex switch_mutex_;  // one SwitchScenario at a time
  std::thread builder_;
  std::atomic<bool> building_{false};
  uint64_t frame_ = 0;        // within the current scenario
  uint64_t published_ = 0;    // frame sets handed out since start
  int64_t epoch_ns_ = 0;      // realtime instant of scene time 0 of the current loop
};

}  // namespace ttv::sim
