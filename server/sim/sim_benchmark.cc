// Renderer speed: one frame set of a rig (static scene cached, noise precomputed), mid-rally and
// over a calibration session. Run: build-bench/server/sim/sim_benchmark (README, "Speed").
#include <benchmark/benchmark.h>

#include <cmath>
#include <opencv2/core/utility.hpp>

#include "sim/simulator.h"

namespace ttv::sim {
namespace {

std::unique_ptr<Simulator> MakeSimulator(int width, int height) {
  SimulatorOptions options;
  options.scene.type = ScenarioType::kRally;
  options.scene.duration_s = 6.0;
  options.rig.image_width = width;
  options.rig.image_height = height;
  options.render.distractors = true;
  return std::move(Simulator::Create(options)).value();
}

void BM_RenderFrameSet(benchmark::State& state) {
  const auto simulator = MakeSimulator(static_cast<int>(state.range(0)),
                                       static_cast<int>(state.range(0) * 4 / 5));
  // Consecutive frames from one second in (a live source renders them in order).
  uint64_t frame = 150;
  FrameSet set;  // recycled, as a live source does
  for (auto _ : state) {
    simulator->Render(frame, &set);
    benchmark::DoNotOptimize(set);
    frame = frame + 1 < 750 ? frame + 1 : 150;
  }
  state.counters["cameras"] = static_cast<double>(simulator->rig().cameras.size());
}
BENCHMARK(BM_RenderFrameSet)->Arg(1280)->Arg(640)->Arg(480)->Arg(320)->Unit(benchmark::kMillisecond)->UseRealTime();

// A calibration session's frame sets at 1280x1024: range(0) picks the step (0 intrinsics: the
// board close to one camera, 35-70 % of its image width; 1 extrinsics; 2 table), one still
// frame set per pose in turn.
void BM_RenderCalibrationFrameSet(benchmark::State& state) {
  SimulatorOptions options;
  options.scene.type = ScenarioType::kCalibrationBoard;
  options.scene.duration_s = 0.0;
  options.rig.frame_rate = 5.0;
  const auto simulator = std::move(Simulator::Create(options)).value();
  std::vector<uint64_t> frames;
  for (const CalibrationPlanRow& row : simulator->scene().calibration_plan()) {
    if (static_cast<int>(row.step) != state.range(0)) continue;
    frames.push_back(
        static_cast<uint64_t>(std::ceil((row.start_s + 0.005) * options.rig.frame_rate)));
  }
  size_t i = 0;
  FrameSet set;
  for (auto _ : state) {
    simulator->Render(frames[i], &set);
    benchmark::DoNotOptimize(set);
    i = (i + 1) % frames.size();
  }
}
BENCHMARK(BM_RenderCalibrationFrameSet)
    ->Arg(0)
    ->Arg(1)
    ->Arg(2)
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();

}  // namespace
}  // namespace ttv::sim
