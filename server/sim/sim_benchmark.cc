// Renderer speed: one frame set of a rig (static scene cached, noise precomputed), mid-rally.
// Run: build-bench/server/sim/sim_benchmark (README, "Speed").
#include <benchmark/benchmark.h>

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

}  // namespace
}  // namespace ttv::sim
