// ttvision eval DATASET --results FILE.jsonl [--out FILE] [--plots DIR]
#include <cstdlib>
#include <iostream>
#include <sstream>

#include "app/cli.h"
#include "app/commands.h"
#include "core/file_util.h"
#include "eval/plots.h"
#include "eval/results.h"
#include "eval/scoring.h"
#include "eval/scoring_2d.h"
#include "eval/truth.h"

namespace ttv {
namespace {

std::string ShortNumber(double value) {
  std::ostringstream out;
  out << value;
  return out.str();
}

bool ParseNumber(const std::string& text, double* value) {
  char* end = nullptr;
  *value = std::strtod(text.c_str(), &end);
  return !text.empty() && end != text.c_str() && *end == '\0';
}

int Eval2d(ArgParser& parser) {
  double gate = 0.0;
  if (!ParseNumber(parser.Get("fp-gate-px"), &gate) || gate <= 0.0) {
    return parser.BadInput("--fp-gate-px: expected a positive number, got \"" + parser.Get("fp-gate-px") + "\"");
  }
  const Result<std::vector<Label2d>> labels = ReadLabels2d(parser.Get("labels"), parser.Get("DATASET"));
  if (!labels.ok()) return parser.BadInput(labels.status().ToString());
  const bool causal = parser.IsSet("causal");
  const auto marks = ReadMarks2d(parser.Get("results"), causal);
  if (!marks.ok()) return parser.BadInput(marks.status().ToString());
  const std::string json = FormatReport2dJson(Score2dMarks(*labels, *marks, gate, causal));
  std::cout << json << std::flush;
  for (const auto& [flag, contents] : {std::pair<std::string, std::string>{"out", json},
                                       {"detections-csv", FormatDetectionsCsv(*labels, *marks)}}) {
    if (!parser.Has(flag)) continue;
    const Status written = WriteFileAtomically(parser.Get(flag), contents);
    if (!written.ok()) return parser.Failure(written.message());
  }
  if (parser.Has("plots")) {
    const Result<std::vector<std::string>> sheets =
        WriteMarkSheets(*labels, *marks, parser.Get("DATASET"), gate, parser.Get("plots"));
    if (!sheets.ok()) return parser.Failure(sheets.status().message());
    for (const std::string& path : *sheets) TTV_LOG(INFO) << "wrote " << path;
  }
  return kExitOk;
}

}  // namespace

int RunEval(const std::vector<std::string>& args) {
  const EvalOptions defaults;
  ArgParser parser("eval",
                   "Score pipeline results (one ttvision.v1.Envelope per line, as `process` "
                   "writes) against a dataset's truth.jsonl: ball and racket recall, false "
                   "positives and 3D error, stroke detection and confusion, and ball predictions "
                   "(landing point, bounce time and path error of the prediction issued "
                   "--prediction-lead-s before each truth bounce). Each result is compared with "
                   "the truth at its own timestamp. Prints one JSON object.");
  parser.Positional("DATASET", "dataset folder with rig.yaml and truth.jsonl");
  parser.Option("results", "FILE.jsonl", "pipeline results, one Envelope per line");
  parser.Option("ball-gate-m", "METRES",
                "a measured ball farther than this from the truth is a false positive",
                ShortNumber(defaults.ball_gate_m));
  parser.Option("racket-gate-m", "METRES",
                "a measured racket farther than this from the truth is a false positive",
                ShortNumber(defaults.racket_gate_m));
  parser.Option("stroke-window-frames", "FRAMES",
                "a detected stroke matches a truth hit at most this many frames away",
                ShortNumber(defaults.stroke_window_frames));
  parser.Option("prediction-lead-s", "SECONDS",
                "score the prediction issued this long before each truth bounce",
                ShortNumber(defaults.prediction_lead_s));
  parser.Option("prediction-path-after-s", "SECONDS",
                "score the predicted path this long after each truth bounce",
                ShortNumber(defaults.prediction_path_after_s));
  parser.Option("labels", "FILE.csv",
                "2D scoring instead: hand labels of the ball in images (clip,frame_file,visible,u,v,radius_px; "
                "frame_file relative to FILE), DATASET the folder `process` read (a one-camera image folder or a "
                "dataset); reports recall within 3 and 6 px, the error of matched marks and false positives per "
                "frame, per clip and per camera");
  parser.Option("fp-gate-px", "PIXELS", "2D: a mark farther than this from the label is a false positive", "10");
  parser.Flag("causal", "2D: score the marks as published live, without the later frames' revisions");
  parser.Option("detections-csv", "FILE", "2D: also write the scored marks as clip,frame_file,u,v,score");
  parser.Option("out", "FILE", "also write the JSON to FILE");
  parser.Option("plots", "DIR",
                "write PNG plots (stroke confusion matrix, error histograms; with --labels, contact sheets of the "
                "marks on the labelled images) into DIR");
  if (auto exit = parser.Parse(args)) return *exit;
  if (!parser.Has("results")) return parser.BadInput("--results FILE.jsonl is required");
  if (parser.Has("labels")) return Eval2d(parser);

  EvalOptions options;
  const std::pair<const char*, double*> numbers[] = {
      {"ball-gate-m", &options.ball_gate_m},
      {"racket-gate-m", &options.racket_gate_m},
      {"stroke-window-frames", &options.stroke_window_frames},
      {"prediction-lead-s", &options.prediction_lead_s},
      {"prediction-path-after-s", &options.prediction_path_after_s},
  };
  for (const auto& [name, value] : numbers) {
    if (!ParseNumber(parser.Get(name), value)) {
      return parser.BadInput(
          StrCat("--", name, ": expected a number, got \"", parser.Get(name), "\""));
    }
  }
  if (const Status checked = options.Check(); !checked.ok()) {
    std::string flag = checked.field();
    for (char& c : flag) c = c == '_' ? '-' : c;
    return parser.BadInput(StrCat("--", flag, ": ", checked.message()));
  }

  const Result<Truth> truth = ReadTruth(parser.Get("DATASET"));
  if (!truth.ok()) return parser.BadInput(truth.status().ToString());
  std::vector<PredictionRecord> predictions;
  std::vector<BounceRecord> bounces;
  const Result<std::vector<ResultRecord>> results =
      ReadResults(parser.Get("results"), &predictions, &bounces);
  if (!results.ok()) return parser.BadInput(results.status().ToString());
  Result<EvalReport> report = Evaluate(options, *truth, *results, predictions, bounces);
  if (!report.ok()) return parser.BadInput(report.status().ToString());
  report->dataset = parser.Get("DATASET");
  report->results = parser.Get("results");
  TTV_LOG(DEBUG) << "scored " << results->size() << " results against " << truth->frames.size()
                 << " truth frames";

  const std::string json = FormatReportJson(*report);
  std::cout << json << std::flush;
  if (parser.Has("out")) {
    const Status written = WriteFileAtomically(parser.Get("out"), json);
    if (!written.ok()) return parser.Failure(written.message());
  }
  if (parser.Has("plots")) {
    const Result<std::vector<std::string>> plots = WritePlots(*report, parser.Get("plots"));
    if (!plots.ok()) return parser.Failure(plots.status().message());
    for (const std::string& path : *plots) TTV_LOG(INFO) << "wrote " << path;
  }
  return kExitOk;
}

}  // namespace ttv
