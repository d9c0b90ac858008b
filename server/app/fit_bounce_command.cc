// ttvision fit-bounce RESULTS.jsonl|DATASET [--out FILE.yaml]
// ttvision fit-bounce --flights DIR [--folds N] [--out FILE.yaml]: the bounce models compared
// by cross-validation on recorded flights (ball/bounce_fit.h CompareBounceModels).
#include <filesystem>
#include <iostream>

#include "app/cli.h"
#include "app/commands.h"
#include "ball/bounce_fit.h"
#include "ball/flight_set.h"
#include "ball/frame_clock.h"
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

// The bounces of recorded flights: each flight's stamps put on its frame clock (the real
// recordings' stamps jitter by a millisecond or two), its recorded contacts as known bounces.
// `flight_of` gets each pair's flight index.
std::vector<ball::BouncePair> FlightBounces(const std::vector<ball::RecordedFlight>& flights,
                                            const ball::BounceFindOptions& options,
                                            std::vector<int>* flight_of) {
  std::vector<ball::BouncePair> pairs;
  for (size_t f = 0; f < flights.size(); ++f) {
    const ball::RecordedFlight& flight = flights[f];
    if (flight.bounces.empty() || flight.t.empty()) continue;
    ball::FrameClockOptions clock_options;
    clock_options.window = static_cast<int>(flight.t.size());
    ball::FrameClock clock(clock_options);
    const auto ns = [&](double t) { return static_cast<int64_t>(std::llround((t - flight.t[0]) * 1e9)); };
    std::vector<int64_t> index;
    for (double t : flight.t) index.push_back(clock.Add(ns(t)));
    std::vector<ball::TrajectoryPoint> points;
    for (size_t i = 0; i < flight.t.size(); ++i) {
      const double t = static_cast<double>(clock.Regular(index[i], ns(flight.t[i]))) * 1e-9;
      points.push_back({t, flight.position[i], 1});
    }
    std::vector<double> contacts;
    for (const ball::RecordedBounce& bounce : flight.bounces) contacts.push_back(bounce.t - flight.t[0]);
    for (const ball::BouncePair& pair : ball::FindBounces(ball::FlightModel{}, options, points, &contacts)) {
      pairs.push_back(pair);
      flight_of->push_back(static_cast<int>(f));
    }
  }
  return pairs;
}

int FitBounceToFlights(const ArgParser& parser, ball::BounceFindOptions options, int folds) {
  const std::string& dir = parser.Get("flights");
  const Result<std::vector<ball::RecordedFlight>> flights = ball::ReadFlightSet(dir);
  if (!flights.ok()) return parser.BadInput(flights.status().ToString());
  options.contact_guard_s = 0.004;
  std::vector<int> flight_of;
  const std::vector<ball::BouncePair> pairs = FlightBounces(*flights, options, &flight_of);
  std::vector<int> fold_of;
  for (int f : flight_of) fold_of.push_back(f % folds);
  const Result<ball::BounceModelComparison> comparison =
      ball::CompareBounceModels(ball::FlightModel{}, pairs, fold_of, folds);
  if (!comparison.ok()) {
    return parser.BadInput(StrCat(dir, ": ", flights->size(), " flights, ", pairs.size(),
                                  " usable bounces: ", comparison.status().message()));
  }
  std::cout << flights->size() << " flights\n" << ball::FormatBounceComparison(*comparison) << std::flush;
  if (parser.Has("out")) {
    const Status written =
        WriteFileAtomically(parser.Get("out"), ball::FormatBounceModelYaml(*comparison, dir));
    if (!written.ok()) return parser.Failure(written.message());
  }
  return kExitOk;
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
      "each bounce come from flight-model fits to the positions on each side. With --flights DIR (recorded flights, as `predict --flights`), "
      "compares instead the configured physical model, the physical model with restitution and "
      "friction fitted, the linear model of Table 2 and the least-squares linear model by k-fold "
      "cross-validation on the recorded bounces, and writes the best as tracker options.");
  parser.Positional("INPUT", "RESULTS.jsonl or DATASET folder", /*optional=*/true);
  parser.Option("flights", "DIR", "recorded flights: DIR/index.json and DIR/NAME.csv");
  parser.Option("folds", "N", "cross-validation folds with --flights", "5");
  parser.Option("out", "FILE.yaml",
                "write the coefficients (what predict --bounce-coefficients reads; with "
                "--flights, tracker options that predict --config reads), atomically");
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
  if (parser.Has("flights")) {
    if (parser.Has("INPUT")) return parser.BadInput("give INPUT or --flights DIR, not both");
    double folds = 0.0;
    if (!ParsePositive(parser.Get("folds"), &folds) || folds != std::floor(folds) || folds < 2) {
      return parser.BadInput("--folds: expected a whole number of at least 2");
    }
    return FitBounceToFlights(parser, options, static_cast<int>(folds));
  }
  if (!parser.Has("INPUT")) return parser.BadInput("INPUT or --flights DIR is required");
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
