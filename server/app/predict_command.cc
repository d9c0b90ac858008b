// ttvision predict --observations FILE.csv --out FILE.jsonl
// ttvision predict --flights DIR [--report FILE.json] [--plot FILE.svg]
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <iostream>
#include <string>
#include <unistd.h>
#include <vector>

#include "app/cli.h"
#include "app/commands.h"
#include "ball/flight_scoring.h"
#include "ball/flight_set.h"
#include "ball/messages.h"
#include "ball/tracker.h"
#include "ball/tracker_config.h"
#include "core/file_util.h"
#include "msg/json.h"
#include "ttvision/v1/envelope.pb.h"

namespace ttv {
namespace {

constexpr int kMaxWarnings = 20;

struct Row {
  double t = 0.0;
  Eigen::Vector3d position = Eigen::Vector3d::Zero();
};

// One data row, or why it is unusable.
Result<Row> ParseRow(std::string_view line) {
  static const char* kNames[] = {"t", "x", "y", "z"};
  const std::vector<std::string> cells = SplitCsvLine(line);
  if (cells.size() != 4) {
    return Status::Invalid(StrCat("expected 4 values (t,x,y,z), got ", cells.size()));
  }
  double values[4];
  for (size_t i = 0; i < 4; ++i) {
    if (cells[i].empty()) return Status::Invalid(StrCat(kNames[i], ": missing value"));
    char* end = nullptr;
    values[i] = std::strtod(cells[i].c_str(), &end);
    if (end == cells[i].c_str() || *end != '\0') {
      return Status::Invalid(StrCat(kNames[i], ": not a number: \"", cells[i], "\""));
    }
    if (!std::isfinite(values[i])) {
      return Status::Invalid(StrCat(kNames[i], ": not finite: \"", cells[i], "\""));
    }
  }
  if (values[0] < 0.0) return Status::Invalid(StrCat("t: must be >= 0, got ", values[0]));
  if (values[0] > 9.2e9) return Status::Invalid(StrCat("t: out of range, got ", values[0]));
  return Row{values[0], {values[1], values[2], values[3]}};
}

std::string Seconds(double t) {
  char text[32];
  std::snprintf(text, sizeof text, "%.9g", t);
  return text;
}

bool ParseNumber(const std::string& text, double* value) {
  char* end = nullptr;
  *value = std::strtod(text.c_str(), &end);
  return !text.empty() && end != text.c_str() && *end == '\0' && std::isfinite(*value);
}

// --flights DIR: every flight of DIR/index.json scored (ball/flight_scoring.h).
int ScoreFlightFolder(const ArgParser& parser,
                      const ball::BallTrackerOptions& options,
                      double sigma) {
  const Result<std::vector<ball::RecordedFlight>> flights =
      ball::ReadFlightSet(parser.Get("flights"));
  if (!flights.ok()) return parser.BadInput(flights.status().ToString());
  ball::FlightScoringOptions scoring;
  scoring.position_sigma_m = sigma;
  scoring.session = parser.IsSet("session");
  const bool tty = ::isatty(STDERR_FILENO) != 0;
  const size_t total = flights->size();
  std::vector<ball::FlightTrace> traces;
  const Result<ball::FlightScores> scores =
      ball::ScoreFlights(options, scoring, *flights, &traces, [&](int done) {
        if (tty) std::fprintf(stderr, "\rpredict: flight %d/%zu   ", done, total);
      });
  if (tty) std::fprintf(stderr, "\r%40s\r", "");
  if (!scores.ok()) return parser.BadInput(scores.status().ToString());
  std::cout << ball::FlightScoresText(*scores);
  if (parser.Has("report")) {
    const Status written =
        WriteFileAtomically(parser.Get("report"), ball::FlightScoresJson(*scores) + "\n");
    if (!written.ok()) return parser.Failure(written.message());
    std::cout << "wrote " << parser.Get("report") << "\n";
  }
  if (parser.Has("plot")) {
    const Status written =
        WriteFileAtomically(parser.Get("plot"), ball::FlightPlotSvg(*flights, traces, 6));
    if (!written.ok()) return parser.Failure(written.message());
    std::cout << "wrote " << parser.Get("plot") << "\n";
  }
  if (parser.Has("error-plot")) {
    const Status written = WriteFileAtomically(
        parser.Get("error-plot"),
        ball::FlightErrorPlotSvg(*scores, StrCat("Landing errors: ", scores->flights,
                                                 " recorded flights, ", scores->bounces,
                                                 " bounces")));
    if (!written.ok()) return parser.Failure(written.message());
    std::cout << "wrote " << parser.Get("error-plot") << "\n";
  }
  return kExitOk;
}

}  // namespace

int RunPredict(const std::vector<std::string>& args) {
  ArgParser parser(
      "predict",
      "Ball tracking and prediction from 3D observations (CONTRACTS.md): reads a CSV with the "
      "header t,x,y,z (seconds, metres, table frame; one observation per row, in time order) "
      "and writes JSONL: after each row that row's `ball` Envelope, then its `prediction` "
      "Envelope (seq from 0, publish_time_ns = the row's timestamp). Rows before a track is "
      "confirmed write nothing; a row rejected as an outlier writes the predicted state "
      "(measured false). Bad input: a missing or wrong header, or an unreadable file, is an "
      "error (exit 2, nothing written); a row with the wrong number of values, a missing "
      "value, a non-number, NaN or infinity, a negative t, or a t earlier than the previous "
      "row's is skipped with a warning naming its line (an error with --strict). With --flights "
      "DIR instead it scores every flight of DIR/index.json (the format of "
      "shared/data/real-flights): landing and bounce-time errors at 100, 200 and 300 ms "
      "before each recorded bounce, the 95 % ellipses' coverage, the path error 0.1, 0.2 and "
      "0.3 s ahead and the spin error against the measured spin by observed flight time.");
  parser.Option("observations", "FILE.csv", "observations, header t,x,y,z");
  parser.Option("out", "FILE.jsonl", "output, one Envelope per line (written atomically)");
  parser.Option("flights", "DIR", "score the recorded flights of DIR/index.json instead");
  parser.Flag("session",
              "with --flights: one tracker for all flights in order, as a live session (what it "
              "learns carries over); otherwise a fresh tracker per flight");
  parser.Option("report", "FILE.json", "with --flights: the scores as JSON");
  parser.Option("plot", "FILE.svg", "with --flights: a picture of a few flights and predictions");
  parser.Option("error-plot", "FILE.svg",
                "with --flights: the landing errors' distributions per horizon (no positions)");
  parser.Option("config", "FILE",
                "tracker options YAML (keys of ball/tracker_config.h: bounce_model, "
                "bounce_coefficients, drag_kd, process_noise_psd, forecast.*, ...)");
  parser.Option("hitting-plane-x", "METRES", "the robot's hitting plane x = const");
  parser.Option("bounce-model", "MODEL", "physical | linear (overrides the config)");
  parser.Option("bounce-coefficients", "FILE",
                "linear bounce coefficients written by fit-bounce (implies --bounce-model "
                "linear unless given)");
  parser.Option("position-sigma-m", "METRES", "standard deviation of each coordinate", "0.0015");
  parser.Flag("strict", "reject the whole file at the first bad row");
  if (auto exit = parser.Parse(args)) return *exit;
  const bool folder = parser.Has("flights");
  if (folder && parser.Has("observations")) {
    return parser.BadInput("--flights and --observations exclude each other");
  }
  if (!folder && !parser.Has("observations")) {
    return parser.BadInput("--observations FILE.csv (or --flights DIR) is required");
  }
  if (!folder && !parser.Has("out")) return parser.BadInput("--out FILE.jsonl is required");
  if (!folder && (parser.Has("report") || parser.Has("plot") || parser.Has("error-plot") ||
                  parser.IsSet("session"))) {
    return parser.BadInput("--report, --plot, --error-plot and --session go with --flights DIR");
  }

  ball::BallTrackerOptions options;
  if (parser.Has("config")) {
    Result<ball::BallTrackerOptions> loaded = ball::LoadBallTrackerOptions(parser.Get("config"));
    if (!loaded.ok()) return parser.BadInput(loaded.status().ToString());
    options = *loaded;
  }
  if (parser.Has("bounce-coefficients")) {
    const Result<LinearBounceOptions> linear =
        ball::ReadLinearBounceFile(parser.Get("bounce-coefficients"));
    if (!linear.ok()) return parser.BadInput(linear.status().ToString());
    options.model.linear = *linear;
    options.model.bounce_model = BounceModel::kLinear;
  }
  if (parser.Has("bounce-model") &&
      !ball::ParseBounceModel(parser.Get("bounce-model"), &options.model.bounce_model)) {
    return parser.BadInput(StrCat("--bounce-model: expected physical | linear, got \"",
                                  parser.Get("bounce-model"), "\""));
  }
  if (parser.Has("hitting-plane-x") &&
      !ParseNumber(parser.Get("hitting-plane-x"), &options.forecast.hitting_plane_x)) {
    return parser.BadInput(StrCat("--hitting-plane-x: expected a number, got \"",
                                  parser.Get("hitting-plane-x"), "\""));
  }
  double sigma = 0.0;
  if (!ParseNumber(parser.Get("position-sigma-m"), &sigma) || !(sigma > 0.0)) {
    return parser.BadInput(StrCat("--position-sigma-m: expected a positive number, got \"",
                                  parser.Get("position-sigma-m"), "\""));
  }
  Result<std::unique_ptr<ball::BallTracker>> tracker = ball::BallTracker::Create(options);
  if (!tracker.ok()) return parser.BadInput(tracker.status().ToString());
  if (folder) return ScoreFlightFolder(parser, options, sigma);

  const std::string& path = parser.Get("observations");
  const Result<std::string> text = ReadFileToString(path);
  if (!text.ok()) return parser.BadInput(text.status().ToString());

  std::string out;
  uint64_t seq = 0, frame = 0;
  int rows = 0, skipped = 0;
  bool header = false;
  double previous_t = -1.0;
  int previous_line = 0;
  const auto append = [&](ttvision::v1::Envelope* envelope, int64_t timestamp_ns) {
    envelope->set_seq(seq++);
    envelope->set_publish_time_ns(static_cast<uint64_t>(timestamp_ns));
    out += EnvelopeToJson(*envelope);
    out += '\n';
  };
  const Status status = ForEachLine(*text, [&](int line, std::string_view content) -> Status {
    const std::string where = StrCat(path, ":", line, ": ");
    if (!header) {
      const std::vector<std::string> cells = SplitCsvLine(content);
      if (cells != std::vector<std::string>{"t", "x", "y", "z"}) {
        return Status::Invalid(
            StrCat(where, "expected the header t,x,y,z, got \"", TrimSpace(content), "\""));
      }
      header = true;
      return Status::Ok();
    }
    Result<Row> row = ParseRow(content);
    if (row.ok() && row->t < previous_t) {
      row = Status::Invalid(StrCat("t = ", Seconds(row->t), " s is before the previous row's ",
                                   Seconds(previous_t), " s (line ", previous_line, ")"));
    }
    if (!row.ok()) {
      if (parser.IsSet("strict")) return Status::Invalid(where + row.status().message());
      if (++skipped <= kMaxWarnings) {
        std::cerr << "ttvision predict: warning: " << where << row.status().message()
                  << "; row skipped\n";
      }
      return Status::Ok();
    }
    previous_t = row->t;
    previous_line = line;
    ++rows;
    ball::BallObservation observation;
    observation.frame = frame++;
    observation.timestamp_ns = static_cast<int64_t>(std::llround(row->t * 1e9));
    observation.position_in_table = row->position;
    observation.covariance = Eigen::Matrix3d::Identity() * sigma * sigma;
    observation.num_cameras = 0;
    std::optional<ball::BallTrackState> state = (*tracker)->Update(observation);
    if (!state && (*tracker)->has_track()) state = (*tracker)->PredictTo(observation.timestamp_ns);
    if (!state) return Status::Ok();
    ttvision::v1::Envelope ball;
    ball::ToMessage(*state, ball.mutable_ball());
    append(&ball, observation.timestamp_ns);
    if (const std::optional<ball::BallForecast> forecast = (*tracker)->Forecast()) {
      ttvision::v1::Envelope prediction;
      ball::ToMessage(*forecast, prediction.mutable_prediction());
      append(&prediction, observation.timestamp_ns);
    }
    return Status::Ok();
  });
  if (!status.ok()) return parser.BadInput(status.message());
  if (!header) return parser.BadInput(StrCat(path, ": empty: expected the header t,x,y,z"));
  if (skipped > kMaxWarnings) {
    std::cerr << "ttvision predict: warning: " << skipped - kMaxWarnings << " more rows skipped\n";
  }
  const Status written = WriteFileAtomically(parser.Get("out"), out);
  if (!written.ok()) return parser.Failure(written.message());
  std::cout << "wrote " << parser.Get("out") << ": " << seq << " envelopes from " << rows
            << " rows (" << skipped << " skipped)\n";
  const ball::BallAdaptation& adapted = (*tracker)->adaptation();
  const ball::FlightModel& model = (*tracker)->model();
  std::cout << "adapted model: ";
  if (model.bounce_model == BounceModel::kPhysical) {
    std::cout << "restitution " << model.table.restitution << ", friction " << model.table.friction;
  } else {
    std::cout << "linear kx " << model.linear.kx << ", ky " << model.linear.ky << ", kz "
              << model.linear.kz << ", bx " << model.linear.bx << ", bz " << model.linear.bz;
  }
  std::cout << ", drag scale " << adapted.drag_scale << " (" << adapted.bounces << " bounces, "
            << adapted.friction_samples << " sliding, " << adapted.drag_samples
            << " drag segments)\n";
  return kExitOk;
}

}  // namespace ttv
