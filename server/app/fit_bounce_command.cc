// ttvision fit-bounce RESULTS.jsonl|DATASET [--out FILE.yaml]
#include <filesystem>
#include <iostream>

#include "app/cli.h"
#include "app/commands.h"
#include "ball/bounce_fit.h"
#include "core/file_util.h"
#include "eval/results.h"
#include "eval/truth.h"

namespace ttv {
namespace {

bool ParsePositive(const std::string& text, double* value) {
  char* end = nullptr;
  *value = std::strtod(text.c_str(), &end);
  return !text.empty() && end != text.c_str() && *end == '\0' && *value > 0.0 &&
         std::isfinite(*value);
}

}  // namespace

int RunFitBounce(const std::vector<std::string>& args) {
  const ball::BounceFindOptions defaults;
  ArgParser parser(
      "fit-bounce",
      "Fit the linear bounce model vx' = Kx vx + Bx sign(vx), vy' = Ky vy, vz' = -Kz vz + Bz "
      "(ball seed paper section 4.4) to observed bounces and print a table like its Table 2 "
      "(coefficients, standard errors, bounces, residual RMS). INPUT is a results JSONL file "
      "(the measured `ball` states of `process` or `predict`; bounces are found as minima of "
      "the height near the table within each track) or a dataset folder (its truth.jsonl ball "
      "positions and the exact times of its bounce events). The velocities before and after "
      "each bounce come from flight-model fits to the positions on each side.");
  parser.Positional("INPUT", "RESULTS.jsonl or DATASET folder");
  parser.Option("out", "FILE.yaml",
                "write the coefficients (what predict --bounce-coefficients reads), atomically");
  parser.Option("window-s", "SECONDS", "positions on each side of a bounce used by the fits",
                StrCat(defaults.window_s));
  parser.Option("position-sigma-m", "METRES", "position noise assumed by the fits",
                StrCat(defaults.position_sigma_m));
  if (auto exit = parser.Parse(args)) return *exit;
  ball::BounceFindOptions options;
  if (!ParsePositive(parser.Get("window-s"), &options.window_s)) {
    return parser.BadInput("--window-s: expected a positive number of seconds");
  }
  if (!ParsePositive(parser.Get("position-sigma-m"), &options.position_sigma_m)) {
    return parser.BadInput("--position-sigma-m: expected a positive number of metres");
  }
  const std::string& input = parser.Get("INPUT");
  std::error_code error;
  if (!std::filesystem::exists(input, error)) return parser.BadInput(input + ": not found");

  std::vector<ball::TrajectoryPoint> points;
  std::vector<double> bounce_times, boundaries;
  bool known = false;
  std::optional<int64_t> origin_ns;
  const auto seconds = [&](int64_t timestamp_ns) {
    if (!origin_ns) origin_ns = timestamp_ns;
    return static_cast<double>(timestamp_ns - *origin_ns) * 1e-9;
  };
  if (std::filesystem::is_directory(input, error)) {
    const Result<Truth> truth = ReadTruth(input);
    if (!truth.ok()) return parser.BadInput(truth.status().ToString());
    known = true;
    uint32_t track = 1;
    bool previous = false;
    for (const TruthFrame& frame : truth->frames) {
      for (const TruthEvent& event : frame.events) {
        (event.type == TruthEventType::kBounce ? bounce_times : boundaries)
            .push_back(seconds(event.timestamp_ns));
        if (event.type == TruthEventType::kHit) ++track;
      }
      if (!frame.ball) {
        if (previous) ++track;
        previous = false;
        continue;
      }
      previous = true;
      points.push_back({seconds(frame.timestamp_ns), frame.ball->position, track});
    }
  } else {
    const Result<std::vector<ResultRecord>> results = ReadResults(input);
    if (!results.ok()) return parser.BadInput(results.status().ToString());
    for (const ResultRecord& result : *results) {
      if (result.kind != ResultKind::kBall || !result.measured) continue;
      points.push_back({seconds(result.timestamp_ns), result.position, result.track_id});
    }
    if (points.empty()) return parser.BadInput(input + ": no measured ball states");
  }
  const std::vector<ball::BouncePair> pairs = ball::FindBounces(
      ball::FlightModel{}, options, points, known ? &bounce_times : nullptr, boundaries);
  const Result<ball::LinearBounceFit> fit = ball::FitLinearBounce(pairs);
  if (!fit.ok()) {
    return parser.BadInput(
        StrCat(input, ": ", fit.status().message(),
               known ? StrCat(" (", bounce_times.size(), " bounce events)") : std::string()));
  }
  std::cout << ball::FormatBounceTable(*fit) << std::flush;
  if (parser.Has("out")) {
    const Status written =
        WriteFileAtomically(parser.Get("out"), ball::FormatBounceYaml(*fit, input));
    if (!written.ok()) return parser.Failure(written.message());
  }
  return kExitOk;
}

}  // namespace ttv
