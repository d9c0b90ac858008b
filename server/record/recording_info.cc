// The recorder's names and request checks, its status in the stream, and a recording's
// figures read back from its file (the listing after a restart).
#include <algorithm>
#include <filesystem>
#include <map>
#include <set>

#include "core/enum_names.h"
#include "record/mcap_reader.h"
#include "record/recorder.h"
#include "ttvision/v1/status.pb.h"

namespace ttv {

namespace {
constexpr auto kImages = MakeEnumNames<RecordImages>(
    {{RecordImages::kNone, "none"}, {RecordImages::kPreview, "preview"}, {RecordImages::kLossless, "lossless"}});
constexpr auto kRecorderStates = MakeEnumNames<RecorderState>(
    {{RecorderState::kRecording, "recording"}, {RecorderState::kStopped, "stopped"}, {RecorderState::kFailed, "failed"},
     {RecorderState::kStopping, "stopping"}, {RecorderState::kRecovered, "recovered"}});
}  // namespace

std::string_view RecordImagesName(RecordImages images) { return kImages.Name(images, "none"); }

bool ParseRecordImages(std::string_view text, RecordImages* images) { return kImages.Parse(text, images); }

std::string_view RecorderStateName(RecorderState state) { return kRecorderStates.Name(state, "failed"); }

Status RecordingRequest::Check() const {
  TTV_OPTION_GE(image_rate_hz, 0.0);
  TTV_OPTION_LE(image_rate_hz, 10000.0);
  std::set<std::string> seen;
  for (const std::string& camera : cameras) {
    if (camera.empty()) return Status::BadField("cameras", "empty camera name");
    if (!seen.insert(camera).second) {
      return Status::BadField("cameras", "camera " + camera + " listed twice");
    }
  }
  return Status::Ok();
}

void FillRecordingStatus(const RecorderStats& stats, ttvision::v1::RecordingStatus* status) {
  status->Clear();
  status->set_id(stats.id);
  switch (stats.state) {
    case RecorderState::kRecording:
      status->set_state(ttvision::v1::RECORDING_STATE_RECORDING);
      break;
    case RecorderState::kStopped:
      status->set_state(ttvision::v1::RECORDING_STATE_STOPPED);
      break;
    case RecorderState::kFailed:
      status->set_state(ttvision::v1::RECORDING_STATE_FAILED);
      break;
    case RecorderState::kStopping:
      status->set_state(ttvision::v1::RECORDING_STATE_STOPPING);
      break;
    case RecorderState::kRecovered:
      status->set_state(ttvision::v1::RECORDING_STATE_RECOVERED);
      break;
  }
  status->set_start_time_ns(static_cast<uint64_t>(std::max<int64_t>(stats.start_ns, 0)));
  status->set_stop_time_ns(static_cast<uint64_t>(std::max<int64_t>(stats.stop_ns, 0)));
  status->set_bytes(stats.bytes);
  status->set_messages(stats.messages);
  status->set_message(stats.message);
  status->set_write_rate_bps(stats.write_rate_bps);
  status->set_images(stats.images);
  status->set_images_dropped(stats.images_dropped);
  status->set_images_mode(std::string(RecordImagesName(stats.images_mode)));
  for (const std::string& camera : stats.cameras) status->add_cameras(camera);
}

Result<RecorderStats> ReadRecordingStats(const std::string& path) {
  Result<std::unique_ptr<McapReader>> reader = McapReader::Open(path);
  if (!reader.ok()) return reader.status();
  const McapReader& r = **reader;
  RecorderStats stats;
  stats.path = path;
  stats.id = std::filesystem::path(path).stem().string();
  stats.state = r.recovered() ? RecorderState::kRecovered : RecorderState::kStopped;
  stats.message = r.recovered() ? "not closed: " + r.note() : "";
  stats.bytes = r.file_size();
  stats.messages = r.statistics().message_count;
  auto number = [](const std::map<std::string, std::string>& map, const char* key) -> int64_t {
    const auto it = map.find(key);
    if (it == map.end()) return 0;
    try {
      return std::stoll(it->second);
    } catch (...) {
      return 0;
    }
  };
  if (const McapMetadata* start = r.FindMetadata("recording")) {
    const auto& m = start->metadata;
    if (m.count("id")) stats.id = m.at("id");
    stats.start_ns = number(m, "start_time_ns");
    if (m.count("images_mode")) (void)ParseRecordImages(m.at("images_mode"), &stats.images_mode);
    if (m.count("image_cameras")) {
      std::string list = m.at("image_cameras");
      for (size_t at = 0; at < list.size();) {
        const size_t comma = std::min(list.find(',', at), list.size());
        if (comma > at) stats.cameras.push_back(list.substr(at, comma - at));
        at = comma + 1;
      }
    }
  }
  if (const McapMetadata* end = r.FindMetadata("recording_end")) {
    stats.stop_ns = number(end->metadata, "stop_time_ns");
    stats.images_dropped = static_cast<uint64_t>(number(end->metadata, "images_dropped"));
  } else {
    stats.stop_ns = static_cast<int64_t>(r.statistics().message_end_time);
  }
  for (const McapChannel& channel : r.channels()) {
    const std::string suffix = "/image";
    if (channel.topic.size() > suffix.size() &&
        channel.topic.compare(channel.topic.size() - suffix.size(), suffix.size(), suffix) == 0) {
      stats.images += r.MessageCount(channel.topic);
    }
  }
  return stats;
}

}  // namespace ttv
