// ttvision recording info|export REC.mcap: what a recording holds, and its stream messages as
// Envelope JSONL (the format of `ttvision process`), so that a recording and its replay compare
// line by line.
#include <map>
#include <set>

#include "app/cli.h"
#include "app/commands.h"
#include "core/file_util.h"
#include "msg/json.h"
#include "record/mcap_reader.h"
#include "ttvision/v1/envelope.pb.h"

namespace ttv {
namespace {

// Parses a recorded payload into the Envelope field of its topic; false for topics that are
// not Envelope payloads (/frame_sets).
bool ToEnvelope(const std::string& topic, std::string_view data, ttvision::v1::Envelope* e) {
  const auto parse = [&](google::protobuf::Message* m) { return m->ParseFromArray(data.data(), static_cast<int>(data.size())); };
  if (topic == "/ball") return parse(e->mutable_ball());
  if (topic == "/prediction") return parse(e->mutable_prediction());
  if (topic == "/racket") return parse(e->mutable_racket());
  if (topic == "/stroke") return parse(e->mutable_stroke());
  if (topic == "/status") return parse(e->mutable_status());
  if (topic == "/recording") return parse(e->mutable_recording());
  if (topic == "/calibration") return parse(e->mutable_calibration());
  if (topic.ends_with("/observations")) return parse(e->mutable_observations());
  if (topic.ends_with("/image")) return parse(e->mutable_image());
  return false;
}

}  // namespace

int RunRecording(const std::vector<std::string>& args) {
  ArgParser parser("recording",
                   "Look into an MCAP recording of `ttvision serve`: `info` prints what it holds "
                   "(and whether it was finalised or recovered after a crash); `export` writes its "
                   "stream messages as Envelope JSONL, the format of `ttvision process`.");
  parser.Positional("ACTION", "info | export");
  parser.Positional("RECORDING", "the .mcap file");
  parser.Option("out", "FILE.jsonl", "export: where to write");
  parser.Option("topics", "LIST", "export: topics to keep, e.g. /ball,/racket (default: all but images)");
  if (auto exit = parser.Parse(args)) return *exit;
  const std::string& action = parser.Get("ACTION");
  if (action != "info" && action != "export") return parser.BadInput("unknown action \"" + action + "\" (info | export)");
  Result<std::unique_ptr<McapReader>> reader = McapReader::Open(parser.Get("RECORDING"));
  if (!reader.ok()) return parser.BadInput(reader.status().ToString());
  const McapReader& r = **reader;
  if (action == "info") {
    const McapStatistics& s = r.statistics();
    std::printf("%s: %llu bytes, %s, library \"%s\"\n", r.path().c_str(),
                static_cast<unsigned long long>(r.file_size()),
                r.summary_used() ? "complete (summary and index)"
                                 : (r.recovered() ? "recovered up to its last complete chunk" : "no summary"),
                r.library().c_str());
    std::printf("%llu messages over %.3f s, %u chunks\n", static_cast<unsigned long long>(s.message_count),
                s.message_count ? (s.message_end_time - s.message_start_time) * 1e-9 : 0.0, s.chunk_count);
    for (const McapChannel& c : r.channels()) {
      const McapSchema* schema = r.FindSchema(c.schema_id);
      std::printf("  %-22s %-28s %llu\n", c.topic.c_str(), schema ? schema->name.c_str() : "-",
                  static_cast<unsigned long long>(r.MessageCount(c.topic)));
    }
    for (const McapAttachmentInfo& a : r.attachments()) {
      std::printf("  attachment %s (%s, %llu bytes)\n", a.name.c_str(), a.media_type.c_str(),
                  static_cast<unsigned long long>(a.data_size));
    }
    if (!r.note().empty()) std::printf("note: %s\n", r.note().c_str());
    return kExitOk;
  }
  if (!parser.Has("out")) return parser.BadInput("--out FILE.jsonl is required for export");
  std::set<std::string> keep;
  if (parser.Has("topics")) {
    for (const std::string& t : SplitCsvLine(parser.Get("topics"))) {
      if (r.FindChannel(t) == nullptr) return parser.BadInput("--topics: the recording has no topic " + t);
      keep.insert(t);
    }
  }
  std::string out;
  uint64_t seq = 0;
  const Status status = r.ForEachMessage([&](const McapMessageView& m) {
    const std::string& topic = m.topic();
    if (keep.empty() ? topic.ends_with("/image") : !keep.count(topic)) return true;
    ttvision::v1::Envelope e;
    if (!ToEnvelope(topic, m.data, &e)) return true;
    e.set_seq(seq++);
    e.set_publish_time_ns(m.publish_time);
    out += EnvelopeToJson(e);
    out += '\n';
    return true;
  }, McapReadOrder::kFile);
  if (!status.ok()) return parser.Failure(status.ToString());
  const Status written = WriteFileAtomically(parser.Get("out"), out);
  if (!written.ok()) return parser.Failure(written.ToString());
  std::printf("exported %llu messages to %s\n", static_cast<unsigned long long>(seq), parser.Get("out").c_str());
  return kExitOk;
}

}  // namespace ttv
