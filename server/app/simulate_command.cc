// ttvision simulate --scenario NAME|FILE --out DIR
#include <unistd.h>

#include <cstdio>
#include <iostream>

#include "app/cli.h"
#include "app/commands.h"
#include "app/scenario_args.h"
#include "core/time.h"
#include "sim/simulator.h"
#include "sim/stroke.h"

namespace ttv {

void AddScenarioOverrides(ArgParser* parser) {
  parser->Option("duration", "SECONDS", "override the scenario's duration");
  parser->Option("size", "WxH", "override the image size (the preset's aspect: 5:4, e.g. 320x256; broadcast1 16:9, e.g. 320x180)");
  parser->Option("seed", "N", "override the scenario's seed");
  parser->Option("fps", "HZ", "override the rig's frame rate (an exposure longer than the frame becomes half a frame)");
}

std::optional<int> ApplyScenarioOverrides(const ArgParser& parser, sim::SimulatorOptions* options) {
  if (parser.Has("duration")) {
    char* end = nullptr;
    options->scene.duration_s = std::strtod(parser.Get("duration").c_str(), &end);
    if (*end != '\0' || !(options->scene.duration_s > 0.0)) {
      return parser.BadInput("--duration: expected a positive number of seconds");
    }
  }
  if (parser.Has("size")) {
    int w = 0, h = 0;
    char x = 0, rest = 0;
    if (std::sscanf(parser.Get("size").c_str(), "%d%c%d%c", &w, &x, &h, &rest) != 3 || x != 'x') {
      return parser.BadInput("--size: expected WxH, e.g. 320x256");
    }
    options->rig.image_width = w;
    options->rig.image_height = h;
  }
  if (parser.Has("seed")) {
    char* end = nullptr;
    const long long seed = std::strtoll(parser.Get("seed").c_str(), &end, 10);
    if (*end != '\0' || seed < 0) return parser.BadInput("--seed: expected an integer >= 0");
    options->scene.seed = static_cast<uint64_t>(seed);
  }
  if (parser.Has("fps")) {
    char* end = nullptr;
    options->rig.frame_rate = std::strtod(parser.Get("fps").c_str(), &end);
    if (*end != '\0' || !(options->rig.frame_rate > 0.0)) return parser.BadInput("--fps: expected a positive frame rate");
    if (options->rig.exposure_s >= 1.0 / options->rig.frame_rate) options->rig.exposure_s = 0.5 / options->rig.frame_rate;
  }
  return std::nullopt;
}

void AddPlayerOverride(ArgParser* parser) {
  parser->Option("player", "STYLE", "override the stroke scenario's player style (club, pro, junior, tall, penhold, "
                                    "lefty, looper, compact, veteran)");
}

std::optional<int> ApplyPlayerOverride(const ArgParser& parser, sim::SimulatorOptions* options) {
  if (!parser.Has("player")) return std::nullopt;
  const Result<sim::PlayerProfile> profile = sim::MakePlayerProfile(parser.Get("player"));
  if (!profile.ok()) return parser.BadInput("--player: " + profile.status().message());
  options->scene.player = parser.Get("player");
  return std::nullopt;
}

int RunSimulate(const std::vector<std::string>& args) {
  ArgParser parser("simulate",
                   "Render a scenario of the simulated rig into a dataset folder: rig.yaml, one "
                   "image folder per camera, frames.csv and truth.jsonl (see the README).");
  parser.Option("scenario", "NAME|FILE",
                "a scenario of config/scenarios (rally, strokes, ball_flights, racket_poses, "
                "calibration_board) or a scenario YAML file",
                "rally");
  parser.Option("out", "DIR", "dataset folder to write (must not exist or be empty)");
  AddScenarioOverrides(&parser);
  AddPlayerOverride(&parser);
  parser.Flag("truth-only",
              "write rig.yaml, frames.csv and truth.jsonl only, no images (to score `ttvision process --scenario`)");
  if (auto exit = parser.Parse(args)) return *exit;
  if (!parser.Has("out")) return parser.BadInput("--out DIR is required");
  Result<sim::SimulatorOptions> options = sim::LoadScenario(parser.Get("scenario"));
  if (!options.ok()) return parser.BadInput(options.status().message());
  if (auto exit = ApplyScenarioOverrides(parser, &*options)) return *exit;
  if (auto exit = ApplyPlayerOverride(parser, &*options)) return *exit;
  Result<std::unique_ptr<sim::Simulator>> simulator = sim::Simulator::Create(*options);
  if (!simulator.ok()) return parser.BadInput(simulator.status().ToString());
  const bool tty = ::isatty(STDERR_FILENO) != 0;
  const int64_t start = NowMonotonicNs();
  const Status written = sim::WriteDataset(
      **simulator, parser.Get("out"), [&](uint64_t done, uint64_t total) {
        if (!tty || (done % 10 != 0 && done != total)) return;
        const double elapsed = NanosToSeconds(NowMonotonicNs() - start);
        std::fprintf(stderr, "\rsimulate %s: frame %llu/%llu (%3.0f %%), %.1f s left   ",
                     options->name.c_str(), static_cast<unsigned long long>(done),
                     static_cast<unsigned long long>(total), 100.0 * done / total,
                     elapsed / done * (total - done));
        if (done == total) std::fprintf(stderr, "\n");
      },
      !parser.IsSet("truth-only"));
  if (!written.ok()) {
    return written.code() == StatusCode::kInvalidArgument ? parser.BadInput(written.message())
                                                          : parser.Failure(written.message());
  }
  std::cout << "wrote " << parser.Get("out") << ": " << (*simulator)->num_frames() << " frames x "
            << (*simulator)->rig().cameras.size() << " cameras\n";
  return kExitOk;
}

}  // namespace ttv
