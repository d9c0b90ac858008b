#include "record/recorder.h"

#include <google/protobuf/descriptor.h>

#include <algorithm>
#include <atomic>
#include <condition_variable>
#include <deque>
#include <filesystem>
#include <map>
#include <mutex>
#include <thread>

#include "core/file_util.h"
#include "core/logging.h"
#include "core/time.h"
#include "msg/json.h"
#include "record/mcap_reader.h"
#include "foxglove/foxglove.h"
#include "msg/proto_schema.h"
#include "ttvision/v1/camera.pb.h"
#include "ttvision/v1/envelope.pb.h"

#ifndef TTV_VERSION
#define TTV_VERSION "unknown"
#endif

namespace ttv {

namespace {

using google::protobuf::Descriptor;
using google::protobuf::Message;

constexpr int64_t kRateWindowNs = kNanosPerSecond;
constexpr int64_t kRateSampleNs = 100'000'000;

void AppendVarint(std::string* out, uint64_t value) {
  while (value >= 0x80) {
    out->push_back(static_cast<char>((value & 0x7F) | 0x80));
    value >>= 7;
  }
  out->push_back(static_cast<char>(value));
}

std::string JoinNames(const std::vector<std::string>& names) {
  std::string out;
  for (const std::string& name : names) out += (out.empty() ? "" : ",") + name;
  return out;
}

// Rate limiter on a stream of timestamps: lets one through per period (0: all), on a grid that
// does not drift, with half a frame of slack; a timestamp far back (a replay that looped) restarts.
class RateGate {
 public:
  RateGate() = default;
  RateGate(int64_t period_ns, int64_t slack_ns) : period_ns_(period_ns), slack_ns_(slack_ns) {}

  bool Pass(int64_t t) {
    if (period_ns_ <= 0) return true;
    if (!started_ || t < next_due_ - 4 * period_ns_) {
      started_ = true;
      next_due_ = t + period_ns_;
      return true;
    }
    if (t + slack_ns_ < next_due_) return false;
    next_due_ += period_ns_;
    if (next_due_ <= t) next_due_ = t + period_ns_;
    return true;
  }

 private:
  int64_t period_ns_ = 0;
  int64_t slack_ns_ = 0;
  bool started_ = false;
  int64_t next_due_ = 0;
};

struct Item {
  enum class Kind { kEnvelope, kImage, kFrameSet };
  Kind kind = Kind::kEnvelope;
  uint64_t log_time = 0;
  size_t bytes = 0;  // counted against the queue bound
  std::shared_ptr<const ttvision::v1::Envelope> envelope;
  // kImage
  cv::Mat image;
  size_t camera = 0;
  // kImage and kFrameSet
  uint64_t frame = 0;
  int64_t timestamp_ns = -1;
  // kFrameSet
  std::vector<int64_t> timestamps_ns;
  int64_t received_ns = 0;
};

}  // namespace

struct Recorder::Impl {
  // Fixed at start.
  std::string id;
  std::string path;
  RecordingRequest request;
  Rig rig;
  std::vector<bool> image_camera;          // per rig camera
  std::vector<std::string> image_cameras;  // their names
  size_t max_queue_bytes = 0;
  int64_t start_ns = 0;

  // The pipeline thread's own.
  RateGate lossless_gate;
  std::map<std::string, RateGate> preview_gates;
  int64_t image_period_ns = 0;
  int64_t slack_ns = 0;

  // The queue.
  std::mutex mutex;
  std::condition_variable wake;
  std::deque<Item> queue;
  bool stopping = false;
  std::atomic<size_t> queued_bytes{0};
  std::atomic<RecorderState> state{RecorderState::kRecording};

  // The writer thread's own.
  std::unique_ptr<McapWriter> writer;
  std::thread thread;
  std::map<std::string, uint16_t> channel_by_topic;
  std::map<std::string, uint16_t> schema_by_name;
  std::map<uint16_t, uint32_t> sequences;
  std::string buffer;
  uint64_t frame_sets = 0;
  std::unique_ptr<foxglove::SceneConverter> scene;  // Foxglove's channels; null when not asked for
  std::vector<foxglove::ChannelSpec> foxglove_channels;
  uint64_t rig_written_ns = 0;

  // Stats.
  std::atomic<uint64_t> bytes{0};
  std::atomic<uint64_t> messages{0};
  std::atomic<uint64_t> images{0};
  std::atomic<uint64_t> images_dropped{0};
  std::atomic<int64_t> stop_ns{0};
  mutable std::mutex stats_mutex;
  std::string message;
  std::deque<std::pair<int64_t, uint64_t>> rate_samples;  // (monotonic ns, bytes)

  std::mutex stop_mutex;
  bool stopped = false;
  Status final_status;

  void Fail(const std::string& why) {
    RecorderState expected = RecorderState::kRecording;
    if (!state.compare_exchange_strong(expected, RecorderState::kFailed)) return;
    {
      std::lock_guard lock(stats_mutex);
      message = why;
    }
    TTV_LOG(ERROR) << "recording " << id << " failed: " << why;
  }

  void NoteDropped() {
    const uint64_t dropped = ++images_dropped;
    std::lock_guard lock(stats_mutex);
    message = StrCat("recording cannot keep up: ", dropped, " images dropped (queue of ",
                     max_queue_bytes >> 20, " MiB full)");
  }

  // Stream messages never drop; past twice the bound the recording fails rather than grow.
  bool Admit(size_t item_bytes, bool droppable) {
    const size_t queued = queued_bytes.load();
    if (droppable) {
      if (queued + item_bytes > max_queue_bytes) {
        NoteDropped();
        return false;
      }
    } else if (queued + item_bytes > 2 * max_queue_bytes) {
      Fail(StrCat("recording cannot keep up: ", queued >> 20,
                  " MiB of messages queued for the disk"));
      return false;
    }
    queued_bytes += item_bytes;
    return true;
  }

  uint16_t Channel(const std::string& topic, const Descriptor* descriptor) {
    const auto it = channel_by_topic.find(topic);
    if (it != channel_by_topic.end()) return it->second;
    return Channel(topic, std::string(descriptor->full_name()), ProtobufSchemaData(descriptor));
  }

  uint16_t Channel(const std::string& topic, const std::string& schema_name, const std::string& schema_data) {
    const auto it = channel_by_topic.find(topic);
    if (it != channel_by_topic.end()) return it->second;
    auto schema = schema_by_name.find(schema_name);
    if (schema == schema_by_name.end()) {
      schema = schema_by_name.emplace(schema_name, writer->AddSchema(schema_name, "protobuf", schema_data)).first;
    }
    const uint16_t channel = writer->AddChannel(topic, schema->second, "protobuf");
    channel_by_topic.emplace(topic, channel);
    return channel;
  }

  // Foxglove's messages on their channels; log_time: when ours was received.
  Status WriteFoxglove(const std::vector<foxglove::Message>& out, uint64_t log_time) {
    for (const foxglove::Message& m : out) {
      uint16_t channel = 0;
      if (const auto it = channel_by_topic.find(m.topic); it != channel_by_topic.end()) {
        channel = it->second;
      } else if (const foxglove::ChannelSpec* spec = foxglove::ChannelOf(foxglove_channels, m.topic)) {
        channel = Channel(m.topic, spec->schema_name, spec->schema_data);
      } else {
        continue;  // a camera not in the rig
      }
      TTV_RETURN_IF_ERROR(writer->Write(channel, sequences[channel]++, log_time, m.time_ns != 0 ? m.time_ns : log_time, *m.data));
      ++messages;  // as the file's statistics count them
    }
    return Status::Ok();
  }

  // The rig's Foxglove messages (table, /tf, calibrations), at most once a second by log time.
  Status WriteRig(uint64_t log_time) {
    if (scene == nullptr || (rig_written_ns != 0 && log_time < rig_written_ns + 1'000'000'000)) return Status::Ok();
    rig_written_ns = log_time;
    return WriteFoxglove(scene->RigMessages(log_time), log_time);
  }

  Status WriteEnvelope(const Item& item) {
    const ttvision::v1::Envelope& envelope = *item.envelope;
    const std::string topic = TopicOf(envelope);
    if (topic.empty()) return Status::Ok();
    uint64_t publish_time = 0;
    const Message* found = PayloadOf(envelope, &publish_time);
    if (found == nullptr) return Status::Ok();
    const Message& payload = *found;
    const Descriptor* descriptor = payload.GetDescriptor();
    if (publish_time == 0) publish_time = envelope.publish_time_ns();
    if (publish_time == 0) publish_time = item.log_time;
    buffer.clear();
    if (!payload.SerializeToString(&buffer)) {
      TTV_LOG(WARNING) << "recording " << id << ": cannot serialise a " << descriptor->full_name();
      return Status::Ok();
    }
    const uint16_t channel = Channel(topic, descriptor);
    if (envelope.has_image()) ++images;
    TTV_RETURN_IF_ERROR(writer->Write(channel, sequences[channel]++, item.log_time, publish_time, buffer));
    if (scene == nullptr) return Status::Ok();
    TTV_RETURN_IF_ERROR(WriteRig(item.log_time));
    return WriteFoxglove(scene->Convert(envelope), item.log_time);
  }

  // A RAW CameraImage: the message's other fields serialised, then field 5 (data) appended by
  // hand so that the pixels are copied once, into the chunk.
  Status WriteImage(const Item& item) {
    const RigCamera& camera = rig.cameras[item.camera];
    const cv::Mat& image = item.image;
    ttvision::v1::CameraImage header;
    header.set_camera(camera.model.name);
    header.set_frame(item.frame);
    header.set_timestamp_ns(static_cast<uint64_t>(std::max<int64_t>(item.timestamp_ns, 0)));
    header.set_encoding(ttvision::v1::IMAGE_ENCODING_RAW);
    header.set_width(static_cast<uint32_t>(image.cols));
    header.set_height(static_cast<uint32_t>(image.rows));
    header.set_scale(1.0);
    if (image.channels() == 3) {
      header.set_pixel_format("bgr8");
    } else {
      header.set_pixel_format(camera.pixel_format == PixelFormat::kBgr8
                                  ? "mono8"
                                  : std::string(PixelFormatName(camera.pixel_format)));
    }
    buffer.clear();
    header.AppendToString(&buffer);
    const size_t row_bytes = static_cast<size_t>(image.cols) * image.elemSize();
    const uint64_t data_bytes = row_bytes * static_cast<size_t>(image.rows);
    buffer.push_back(static_cast<char>((5 << 3) | 2));  // field 5, length-delimited
    AppendVarint(&buffer, data_bytes);
    std::vector<std::string_view> parts;
    parts.reserve(1 + (image.isContinuous() ? 1 : image.rows));
    parts.emplace_back(buffer);
    if (image.isContinuous()) {
      parts.emplace_back(reinterpret_cast<const char*>(image.data), data_bytes);
    } else {
      for (int y = 0; y < image.rows; ++y) {
        parts.emplace_back(reinterpret_cast<const char*>(image.ptr(y)), row_bytes);
      }
    }
    const uint16_t channel =
        Channel("/" + camera.model.name + "/image", ttvision::v1::CameraImage::descriptor());
    TTV_RETURN_IF_ERROR(
        writer->Write(channel, sequences[channel]++, item.log_time,
                      header.timestamp_ns() != 0 ? header.timestamp_ns() : item.log_time, parts));
    ++images;
    return Status::Ok();
  }

  Status WriteFrameSetRecord(const Item& item) {
    ttvision::v1::FrameSetRecord record;
    record.set_frame(item.frame);
    for (const RigCamera& camera : rig.cameras) record.add_cameras(camera.model.name);
    for (size_t i = 0; i < rig.cameras.size(); ++i) {
      record.add_timestamps_ns(i < item.timestamps_ns.size() ? item.timestamps_ns[i] : -1);
    }
    record.set_received_ns(static_cast<uint64_t>(std::max<int64_t>(item.received_ns, 0)));
    buffer.clear();
    record.AppendToString(&buffer);
    const uint16_t channel = Channel("/frame_sets", ttvision::v1::FrameSetRecord::descriptor());
    ++frame_sets;
    return writer->Write(channel, sequences[channel]++, item.log_time,
                         record.received_ns() != 0 ? record.received_ns() : item.log_time, buffer);
  }

  void SampleRate(bool force) {
    const int64_t now = NowMonotonicNs();
    std::lock_guard lock(stats_mutex);
    if (!force && !rate_samples.empty() && now - rate_samples.back().first < kRateSampleNs) return;
    rate_samples.emplace_back(now, bytes.load());
    while (rate_samples.size() > 2 && now - rate_samples[1].first > 2 * kRateWindowNs) {
      rate_samples.pop_front();
    }
  }

  static constexpr int64_t kFlushIntervalNs = 1'000'000'000;
  int64_t last_flush_ns = NowMonotonicNs();

  void Run() {
    std::deque<Item> batch;
    for (;;) {
      bool stop = false;
      {
        std::unique_lock lock(mutex);
        wake.wait_for(lock, std::chrono::nanoseconds(kRateSampleNs),
                      [&] { return !queue.empty() || stopping; });
        batch.swap(queue);
        stop = stopping && batch.empty();
      }
      for (Item& item : batch) {
        if (state.load() == RecorderState::kRecording) {
          Status status;
          switch (item.kind) {
            case Item::Kind::kEnvelope:
              status = WriteEnvelope(item);
              break;
            case Item::Kind::kImage:
              status = WriteImage(item);
              break;
            case Item::Kind::kFrameSet:
              status = WriteFrameSetRecord(item);
              break;
          }
          if (status.ok()) {
            ++messages;
          } else {
            Fail(status.message());
          }
          bytes = writer->bytes_written();
        }
        queued_bytes -= item.bytes;
        item = Item();  // release the image now
      }
      batch.clear();
      // A chunk at least every second: a killed server loses at most the last second.
      if (NowMonotonicNs() - last_flush_ns > kFlushIntervalNs &&
          state.load() == RecorderState::kRecording) {
        const Status flushed = writer->Flush();
        if (!flushed.ok()) Fail(flushed.message());
        bytes = writer->bytes_written();
        last_flush_ns = NowMonotonicNs();
      }
      SampleRate(false);
      if (stop) break;
    }
    Status status = writer->status();
    if (status.ok()) {
      status = writer->AddMetadata("recording_end",
                                   {{"stop_time_ns", std::to_string(NowRealtimeNs())},
                                    {"messages", std::to_string(messages.load())},
                                    {"frame_sets", std::to_string(frame_sets)},
                                    {"images", std::to_string(images.load())},
                                    {"images_dropped", std::to_string(images_dropped.load())}});
    }
    const Status closed = writer->Close();
    if (status.ok()) status = closed;
    bytes = writer->bytes_written();
    if (!status.ok()) Fail(status.message());
    stop_ns = NowRealtimeNs();
    RecorderState expected = RecorderState::kRecording;
    state.compare_exchange_strong(expected, RecorderState::kStopped);
    SampleRate(true);
  }
};

Recorder::Recorder(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}

Recorder::~Recorder() {
  const Status status = Stop();
  (void)status;  // logged by the writer thread when it failed
}

Result<std::unique_ptr<Recorder>> Recorder::Start(const std::string& dir,
                                                  const std::string& id,
                                                  const RecordingRequest& request,
                                                  const Rig& rig,
                                                  const McapWriterOptions& options,
                                                  size_t max_queue_bytes) {
  TTV_RETURN_IF_ERROR(request.Check());
  TTV_RETURN_IF_ERROR(options.Check());
  if (!IsPlainName(id)) {
    return Status::BadField("id", "recording id must be 1-64 letters, digits, '-' or '_', got '" + id + "'");
  }
  if (rig.cameras.empty()) return Status::Invalid("the rig has no cameras");
  auto impl = std::make_unique<Impl>();
  Impl& r = *impl;
  r.id = id;
  r.request = request;
  r.rig = rig;
  r.max_queue_bytes = max_queue_bytes;
  r.image_camera.assign(rig.cameras.size(), false);
  for (const std::string& name : request.cameras) {
    if (rig.Find(name) == nullptr) {
      return Status::BadField("cameras", "no camera named " + name + " in the rig");
    }
  }
  if (request.images != RecordImages::kNone) {
    for (size_t i = 0; i < rig.cameras.size(); ++i) {
      const std::string& name = rig.cameras[i].model.name;
      const bool chosen =
          request.cameras.empty() ||
          std::find(request.cameras.begin(), request.cameras.end(), name) != request.cameras.end();
      r.image_camera[i] = chosen;
      if (chosen) r.image_cameras.push_back(name);
    }
  }
  double rate = request.image_rate_hz;
  if (request.images == RecordImages::kPreview && rate == 0.0) rate = 5.0;
  r.image_period_ns = rate > 0.0 ? SecondsToNanos(1.0 / rate) : 0;
  r.slack_ns = rig.frame_rate > 0.0 ? SecondsToNanos(0.5 / rig.frame_rate) : 0;
  r.lossless_gate = RateGate(r.image_period_ns, r.slack_ns);

  std::error_code error;
  std::filesystem::create_directories(dir.empty() ? "." : dir, error);
  if (error) {
    return Status(StatusCode::kUnavailable,
                  StrCat(dir, ": cannot create the recordings folder: ", error.message()));
  }
  r.path = (std::filesystem::path(dir.empty() ? "." : dir) / (id + ".mcap")).string();
  if (std::filesystem::exists(r.path, error)) {
    return Status(StatusCode::kFailedPrecondition, r.path + ": a recording with this id exists");
  }
  Result<std::unique_ptr<McapWriter>> writer = McapWriter::Create(r.path, options);
  TTV_RETURN_IF_ERROR(writer.status());
  r.writer = std::move(writer).value();
  r.start_ns = NowRealtimeNs();

  std::vector<std::string> names, roles, formats, sizes;
  for (const RigCamera& camera : rig.cameras) {
    names.push_back(camera.model.name);
    roles.emplace_back(CameraRoleName(camera.role));
    formats.emplace_back(PixelFormatName(camera.pixel_format));
    sizes.push_back(StrCat(camera.model.image_width, "x", camera.model.image_height));
  }
  const std::map<std::string, std::string> metadata = {
      {"id", id},
      {"server_version", TTV_VERSION},
      {"schema", "ttvision.v1"},
      {"start_time_ns", std::to_string(r.start_ns)},
      {"frame_rate", StrCat(rig.frame_rate)},
      {"cameras", JoinNames(names)},
      {"roles", JoinNames(roles)},
      {"pixel_formats", JoinNames(formats)},
      {"image_sizes", JoinNames(sizes)},
      {"images_mode", std::string(RecordImagesName(request.images))},
      {"image_cameras", JoinNames(r.image_cameras)},
      {"image_rate_hz", StrCat(rate)},
      {"foxglove", request.foxglove ? "true" : "false"},
  };
  Status status = r.writer->AddAttachment("rig.yaml", "application/yaml",
                                          static_cast<uint64_t>(r.start_ns), FormatRig(rig));
  if (status.ok()) status = r.writer->AddMetadata("recording", metadata);
  if (status.ok() && request.foxglove) {
    r.scene = std::make_unique<foxglove::SceneConverter>(rig);
    r.foxglove_channels = foxglove::FoxgloveChannels(rig);
    status = r.WriteRig(static_cast<uint64_t>(r.start_ns));
  }
  if (status.ok()) status = r.writer->Flush();
  if (!status.ok()) {
    (void)r.writer->Close();
    std::filesystem::remove(r.path, error);
    return status;
  }
  r.bytes = r.writer->bytes_written();
  r.SampleRate(true);
  r.thread = std::thread([&r] { r.Run(); });
  return std::unique_ptr<Recorder>(new Recorder(std::move(impl)));
}

void Recorder::Write(std::shared_ptr<const ttvision::v1::Envelope> envelope) {
  Impl& r = *impl_;
  if (envelope == nullptr || r.state.load() != RecorderState::kRecording ||
      envelope->payload_case() == ttvision::v1::Envelope::PAYLOAD_NOT_SET) {
    return;
  }
  Item item;
  item.kind = Item::Kind::kEnvelope;
  item.log_time = static_cast<uint64_t>(NowRealtimeNs());
  if (envelope->has_image()) {
    if (r.request.images != RecordImages::kPreview) return;
    const ttvision::v1::CameraImage& image = envelope->image();
    if (std::find(r.image_cameras.begin(), r.image_cameras.end(), image.camera()) ==
        r.image_cameras.end()) {
      return;
    }
    auto gate = r.preview_gates.try_emplace(image.camera(), r.image_period_ns, r.slack_ns).first;
    const int64_t stamp = image.timestamp_ns() != 0 ? static_cast<int64_t>(image.timestamp_ns())
                                                    : static_cast<int64_t>(item.log_time);
    if (!gate->second.Pass(stamp)) return;
    item.bytes = image.data().size() + 128;
    if (!r.Admit(item.bytes, /*droppable=*/true)) return;
  } else {
    item.bytes = envelope->ByteSizeLong() + 64;
    if (!r.Admit(item.bytes, /*droppable=*/false)) return;
  }
  item.envelope = std::move(envelope);
  {
    std::lock_guard lock(r.mutex);
    r.queue.push_back(std::move(item));
  }
  r.wake.notify_one();
}

void Recorder::WriteFrameSet(uint64_t frame,
                             const std::vector<cv::Mat>& images,
                             const std::vector<int64_t>& timestamps_ns,
                             int64_t received_ns) {
  Impl& r = *impl_;
  if (r.state.load() != RecorderState::kRecording) return;
  const uint64_t log_time = static_cast<uint64_t>(NowRealtimeNs());
  std::vector<Item> items;
  if (r.request.images == RecordImages::kLossless && r.lossless_gate.Pass(received_ns)) {
    for (size_t i = 0; i < r.rig.cameras.size() && i < images.size(); ++i) {
      const cv::Mat& image = images[i];
      if (!r.image_camera[i] || image.empty()) continue;
      if (image.depth() != CV_8U || (image.channels() != 1 && image.channels() != 3)) {
        TTV_LOG(WARNING) << "recording " << r.id << ": camera " << r.rig.cameras[i].model.name
                         << " gives images of type " << image.type() << ", not 8-bit";
        ++r.images_dropped;
        continue;
      }
      Item item;
      item.kind = Item::Kind::kImage;
      item.log_time = log_time;
      item.image = image;  // shares the pixels
      item.camera = i;
      item.frame = frame;
      item.timestamp_ns = i < timestamps_ns.size() ? timestamps_ns[i] : -1;
      item.bytes = image.total() * image.elemSize() + 256;
      if (!r.Admit(item.bytes, /*droppable=*/true)) continue;
      items.push_back(std::move(item));
    }
  }
  Item set;
  set.kind = Item::Kind::kFrameSet;
  set.log_time = log_time;
  set.frame = frame;
  set.timestamps_ns = timestamps_ns;
  set.received_ns = received_ns;
  set.bytes = 64 + 16 * timestamps_ns.size();
  if (!r.Admit(set.bytes, /*droppable=*/false)) {
    for (const Item& item : items) r.queued_bytes -= item.bytes;
    return;
  }
  items.push_back(std::move(set));
  {
    std::lock_guard lock(r.mutex);
    for (Item& item : items) r.queue.push_back(std::move(item));
  }
  r.wake.notify_one();
}

Status Recorder::Stop() {
  Impl& r = *impl_;
  std::lock_guard stop_lock(r.stop_mutex);
  if (r.stopped) return r.final_status;
  {
    std::lock_guard lock(r.mutex);
    r.stopping = true;
  }
  r.wake.notify_one();
  if (r.thread.joinable()) r.thread.join();
  r.stopped = true;
  if (r.state.load() == RecorderState::kFailed) {
    std::lock_guard lock(r.stats_mutex);
    r.final_status = Status(StatusCode::kUnavailable, r.message);
  }
  return r.final_status;
}

RecorderStats Recorder::stats() const {
  const Impl& r = *impl_;
  RecorderStats s;
  s.id = r.id;
  s.path = r.path;
  s.state = r.state.load();
  s.start_ns = r.start_ns;
  s.stop_ns = r.stop_ns.load();
  s.bytes = r.bytes.load();
  s.messages = r.messages.load();
  s.images = r.images.load();
  s.images_dropped = r.images_dropped.load();
  s.images_mode = r.request.images;
  s.cameras = r.image_cameras;
  std::lock_guard lock(r.stats_mutex);
  s.message = r.message;
  if (s.state == RecorderState::kRecording && !r.rate_samples.empty()) {
    const int64_t now = NowMonotonicNs();
    // The newest sample at least a second old, else the oldest.
    auto base = r.rate_samples.front();
    for (const auto& sample : r.rate_samples) {
      if (now - sample.first >= kRateWindowNs) base = sample;
    }
    const int64_t span = now - base.first;
    if (span > 0 && s.bytes >= base.second) {
      s.write_rate_bps = static_cast<double>(s.bytes - base.second) / NanosToSeconds(span);
    }
  }
  return s;
}

const std::string& Recorder::id() const { return impl_->id; }
const std::string& Recorder::path() const { return impl_->path; }
const RecordingRequest& Recorder::request() const { return impl_->request; }

}  // namespace ttv
