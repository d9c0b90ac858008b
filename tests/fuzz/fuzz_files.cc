// Files a user hands to a command: the observation CSV of `predict`, the pose CSV of `classify`,
// stroke model files, and MCAP recordings (a recording cut short included: the reader recovers
// it by scanning).
#include <filesystem>

#include "app/commands.h"
#include "app/pose_csv.h"
#include "record/mcap_reader.h"
#include "record/recorder.h"
#include "stroke/mlp.h"
#include "fuzz_target.h"
#include "ttvision/v1/envelope.pb.h"

using namespace ttv;

TTV_FUZZ_TARGET(predict_csv) {
  // The first byte picks --strict; the rest is the CSV, run through `ttvision predict` in-process
  // (parser, tracker, forecast, JSONL writer).
  if (size == 0) return 0;
  const bool strict = (data[0] & 1) != 0;
  const std::string csv = fuzz::WriteScratch("observations.csv", fuzz::AsText(data + 1, size - 1));
  const std::string out = fuzz::ScratchDir() + "/predictions.jsonl";
  std::vector<std::string> args = {"--observations", csv, "--out", out};
  if (strict) args.push_back("--strict");
  int code = 0;
  {
    const fuzz::Quiet quiet;
    code = RunPredict(args);
  }
  TTV_FUZZ_CHECK(code == 0 || code == 2);  // done, or bad input (never a failure)
  if (code == 0) TTV_FUZZ_CHECK(std::filesystem::exists(out));
  return 0;
}

TTV_FUZZ_TARGET(pose_csv) {
  const Result<std::vector<stroke::PoseSample>> poses =
      ParsePoseCsv(fuzz::AsText(data, size), "poses.csv");
  TTV_FUZZ_CHECK(poses.ok() || !poses.status().message().empty());
  if (poses.ok()) {
    for (size_t i = 1; i < poses->size(); ++i) TTV_FUZZ_CHECK((*poses)[i].timestamp_ns > (*poses)[i - 1].timestamp_ns);
    // What it parsed prints and parses back to as many poses.
    const Result<std::vector<stroke::PoseSample>> again = ParsePoseCsv(FormatPoseCsv(*poses), "again.csv");
    TTV_FUZZ_CHECK(again.ok() && again->size() == poses->size());
  }
  return 0;
}

TTV_FUZZ_TARGET(stroke_model) {
  const std::string path = fuzz::WriteScratch("model.bin", fuzz::AsText(data, size));
  const Result<stroke::Mlp> model = stroke::Mlp::Load(path);
  TTV_FUZZ_CHECK(model.ok() || !model.status().message().empty());
  if (model.ok()) {
    // A model that loads classifies: one forward pass on zeros gives finite probabilities.
    const Eigen::VectorXf input = Eigen::VectorXf::Zero(model->shape().inputs);
    const Eigen::VectorXf p = model->Predict(input);
    TTV_FUZZ_CHECK(p.size() == model->shape().classes && p.allFinite());
  }
  return 0;
}

TTV_FUZZ_TARGET(mcap) {
  const std::string path = fuzz::WriteScratch("recording.mcap", fuzz::AsText(data, size));
  const Result<std::unique_ptr<McapReader>> reader = McapReader::Open(path);
  TTV_FUZZ_CHECK(reader.ok() || !reader.status().message().empty());
  const Result<RecorderStats> stats = ReadRecordingStats(path);
  TTV_FUZZ_CHECK(stats.ok() || !stats.status().message().empty());
  if (!reader.ok()) return 0;
  const McapReader& r = **reader;
  const Status verified = r.Verify();
  TTV_FUZZ_CHECK(verified.ok() || !verified.message().empty());
  for (const McapReadOrder order : {McapReadOrder::kFile, McapReadOrder::kLogTime}) {
    const std::unique_ptr<McapMessageCursor> cursor = r.Messages(order);
    McapMessageView view;
    int messages = 0;
    while (cursor->Next(&view) && ++messages < 10000) {
      TTV_FUZZ_CHECK(view.channel != nullptr);
      if (view.schema_name() == "ttvision.v1.Envelope") {
        ttvision::v1::Envelope envelope;
        (void)envelope.ParseFromArray(view.data.data(), static_cast<int>(view.data.size()));
      }
    }
    TTV_FUZZ_CHECK(cursor->status().ok() || !cursor->status().message().empty());
  }
  for (const McapAttachmentInfo& attachment : r.attachments()) {
    const Result<std::string> bytes = r.ReadAttachment(attachment);
    TTV_FUZZ_CHECK(bytes.ok() || !bytes.status().message().empty());
  }
  return 0;
}
