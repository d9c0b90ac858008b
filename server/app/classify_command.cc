// ttvision classify --poses FILE.csv --out FILE.jsonl: the online stroke classifier
// (stroke/online.h) over a racket pose sequence, one `stroke` Envelope per stroke found.
#include <cstdio>
#include <iostream>

#include "app/app_config.h"
#include "app/cli.h"
#include "app/commands.h"
#include "app/pose_csv.h"
#include "core/file_util.h"
#include "msg/json.h"
#include "pipeline/messages.h"
#include "pipeline/pipeline.h"
#include "stroke/online.h"
#include "ttvision/v1/envelope.pb.h"

namespace ttv {

int RunClassify(const std::vector<std::string>& args) {
  ArgParser parser("classify",
                   "Stroke classification from a racket pose sequence, as the server does it online without a "
                   "ball: CSV header t,x,y,z,nx,ny,nz (seconds, metres and the red face's unit normal, table frame; "
                   "rows in time order). Writes one ttvision.v1.Envelope per stroke found as JSON lines: "
                   "frame = the row (from 0) at which it was classified, timestamp_ns = the contact (the swing's "
                   "peak speed), publish_time_ns = that row's time.");
  parser.Option("poses", "FILE.csv", "racket poses, header t,x,y,z,nx,ny,nz");
  parser.Option("out", "FILE.jsonl", "strokes to write (replaced atomically)");
  parser.Option("config", "FILE", "server config whose `stroke` section sets the models and thresholds");
  parser.Option("model", "FILE", "the classifier (default: stroke.model_path)");
  parser.Option("gate", "FILE", "the gate (default: stroke.gate_path)");
  if (auto exit = parser.Parse(args)) return *exit;
  if (!parser.Has("poses") || !parser.Has("out")) return parser.BadInput("--poses FILE.csv and --out FILE.jsonl are required");
  StrokeStageOptions options;
  if (parser.Has("config")) {
    Result<AppConfig> config = LoadAppConfig(parser.Get("config"));
    if (!config.ok()) return parser.BadInput(config.status().ToString());
    options = config->pipeline.stroke;
  }
  if (parser.Has("model")) options.model_path = parser.Get("model");
  if (parser.Has("gate")) options.gate_path = parser.Get("gate");
  Result<std::unique_ptr<stroke::StrokeClassifier>> classifier = stroke::StrokeClassifier::Load(
      options.classifier, ResolveConfigPath(options.model_path), ResolveConfigPath(options.gate_path));
  if (!classifier.ok()) return parser.BadInput(classifier.status().ToString());
  Result<std::vector<stroke::PoseSample>> poses = ReadPoseCsv(parser.Get("poses"));
  if (!poses.ok()) return parser.BadInput(poses.status().ToString());

  std::string out;
  uint64_t seq = 0;
  int per_type[stroke::kNumStrokeTypes + 1] = {};
  const auto write = [&](const stroke::StrokeEvent& event, int64_t published_ns) {
    ttvision::v1::Envelope envelope;
    ToMessage(event, envelope.mutable_stroke());
    envelope.set_seq(seq++);
    envelope.set_publish_time_ns(static_cast<uint64_t>(published_ns));
    out += EnvelopeToJson(envelope);
    out += '\n';
    ++per_type[event.type];
  };
  for (size_t row = 0; row < poses->size(); ++row) {
    const stroke::PoseSample& pose = (*poses)[row];
    if (const std::optional<stroke::StrokeEvent> event = (*classifier)->Update(row, pose.timestamp_ns, &pose, nullptr)) {
      write(*event, pose.timestamp_ns);
    }
  }
  if (!poses->empty()) {
    // A step without a pose after the last row ends a swing still under way.
    const int64_t last_ns = poses->back().timestamp_ns;
    if (const std::optional<stroke::StrokeEvent> event =
            (*classifier)->Update(poses->size(), last_ns + 1'000'000'000, nullptr, nullptr)) {
      write(*event, last_ns);
    }
  }
  const Status written = WriteFileAtomically(parser.Get("out"), out);
  if (!written.ok()) return parser.Failure(written.ToString());
  std::printf("wrote %s: %llu strokes from %zu poses:", parser.Get("out").c_str(), static_cast<unsigned long long>(seq),
              poses->size());
  for (int t = 1; t <= stroke::kNumStrokeTypes; ++t) std::printf(" %s %d", stroke::StrokeTypeLabel(t) + 12, per_type[t]);
  std::printf("\n");
  return kExitOk;
}

}  // namespace ttv
