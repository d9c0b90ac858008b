// The scenario options shared by `simulate` and `process --scenario`: --duration, --size,
// --seed, --fps.
#pragma once

#include <optional>

#include "app/cli.h"
#include "sim/simulator.h"

namespace ttv {

// Declares --duration, --size, --seed and --fps on `parser`.
void AddScenarioOverrides(ArgParser* parser);
// Applies the ones given; returns the exit code on a bad value.
std::optional<int> ApplyScenarioOverrides(const ArgParser& parser, sim::SimulatorOptions* options);
// --player STYLE (sim/stroke.h, PlayerStyleNames), for `simulate` and `process --scenario`.
void AddPlayerOverride(ArgParser* parser);
std::optional<int> ApplyPlayerOverride(const ArgParser& parser, sim::SimulatorOptions* options);

}  // namespace ttv
