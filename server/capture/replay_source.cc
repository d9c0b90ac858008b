#include "capture/replay_source.h"

#include <atomic>
#include <chrono>
#include <cstring>
#include <deque>
#include <map>
#include <mutex>
#include <optional>
#include <thread>

#include "core/logging.h"
#include "core/time.h"
#include "record/mcap_reader.h"
#include "ttvision/v1/camera.pb.h"

namespace ttv {
namespace {

// Images waiting for their frame set's record; more than this many frames back means the
// records went missing, and the oldest are dropped.
constexpr size_t kMaxPendingFrames = 8;
// A realtime replay further behind the clock than this starts pacing from now again.
constexpr int64_t kMaxLagNs = 500'000'000;

class ReplaySource final : public FrameSource {
 public:
  static Result<std::unique_ptr<FrameSource>> Create(const SourceOptions& options) {
    Result<std::unique_ptr<McapReader>> reader = McapReader::Open(options.path);
    if (!reader.ok()) return reader.status();
    const McapReader& r = **reader;
    const std::string& path = options.path;
    const McapAttachmentInfo* rig_yaml = r.FindAttachment("rig.yaml");
    if (rig_yaml == nullptr) {
      return Status::Invalid("recording " + path + " has no rig.yaml attachment");
    }
    Result<std::string> text = r.ReadAttachment(*rig_yaml);
    if (!text.ok()) return text.status();
    Result<Rig> rig = ParseRig(*text, path + ": rig.yaml");
    if (!rig.ok()) return rig.status();
    const McapMetadata* metadata = r.FindMetadata("recording");
    uint64_t images = 0;
    for (const RigCamera& camera : rig->cameras) {
      images += r.MessageCount("/" + camera.model.name + "/image");
    }
    const bool lossless = metadata != nullptr && metadata->metadata.count("images_mode") &&
                          metadata->metadata.at("images_mode") == "lossless";
    if (!lossless || images == 0) {
      return Status::Invalid("recording " + path +
                             " has no lossless images: record with images: lossless to replay");
    }
    if (r.MessageCount("/frame_sets") == 0) {
      return Status::Invalid("recording " + path + " has no frame sets");
    }
    if (r.recovered()) {
      TTV_LOG(WARNING) << "recording " << path << " was not closed (" << r.note()
                       << "); replaying what it holds";
    }
    return std::unique_ptr<FrameSource>(
        new ReplaySource(options, std::move(reader).value(), std::move(rig).value()));
  }

  ~ReplaySource() override { Stop(); }

  SourceType type() const override { return SourceType::kReplay; }
  Rig rig() const override { return rig_; }
  bool live() const override { return options_.realtime; }
  void Stop() override { stopped_ = true; }

  std::vector<CameraHealth> Health() const override {
    std::lock_guard lock(health_mutex_);
    std::vector<CameraHealth> health = health_;
    const int64_t now = NowMonotonicNs();
    for (size_t i = 0; i < health.size(); ++i) {
      size_t recent = 0;
      for (const int64_t t : arrivals_[i]) recent += now - t <= kNanosPerSecond;
      health[i].fps = static_cast<double>(recent);
    }
    return health;
  }

  Next Read(int64_t timeout_ns, SourceFrameSet* out) override {
    if (stopped_ || failed_) return Next::kEnd;
    if (!next_ && !Prepare()) return Next::kEnd;
    if (options_.realtime) {
      // Paced on the monotonic clock (the shift maps the recording onto it), stamped on the
      // host clock when handed over (core/time.h).
      const int64_t now = NowMonotonicNs();
      if (handed_ == 0 || now - next_->received_ns > kMaxLagNs) {
        // The first set, or a reader far behind: pace from now on.
        const int64_t delta = now - next_->received_ns;
        Shift(*next_, delta);
        host_shift_ns_ += delta;
      }
      if (next_->received_ns > now + timeout_ns) {
        std::this_thread::sleep_for(std::chrono::nanoseconds(timeout_ns));
        return Next::kTimeout;
      }
      if (next_->received_ns > now) {
        std::this_thread::sleep_for(std::chrono::nanoseconds(next_->received_ns - now));
      }
    }
    *out = std::move(*next_);
    next_.reset();
    if (options_.realtime) Shift(*out, HostOffsetNs());
    ++handed_;
    Count(*out);
    return Next::kFrameSet;
  }

 private:
  ReplaySource(const SourceOptions& options, std::unique_ptr<McapReader> reader, Rig rig)
      : options_(options), reader_(std::move(reader)), rig_(std::move(rig)) {
    cursor_ = reader_->Messages(McapReadOrder::kFile);
    for (size_t i = 0; i < rig_.cameras.size(); ++i) {
      const std::string& name = rig_.cameras[i].model.name;
      camera_by_name_[name] = i;
      camera_by_topic_["/" + name + "/image"] = i;
      CameraHealth health;
      health.name = name;
      health.exposure_s = rig_.cameras[i].exposure_s;
      health_.push_back(health);
    }
    arrivals_.resize(rig_.cameras.size());
    period_ns_ = SecondsToNanos(1.0 / (rig_.frame_rate > 0 ? rig_.frame_rate : 150.0));
  }

  static void Shift(SourceFrameSet& set, int64_t shift) {
    ShiftTimestamps(&set.timestamps_ns, shift);
    set.received_ns += shift;
  }

  void Fail(const std::string& why) {
    TTV_LOG(ERROR) << "replay " << options_.path << ": " << why;
    failed_ = true;
    std::lock_guard lock(health_mutex_);
    for (CameraHealth& health : health_) {
      health.state = CameraState::kError;
      health.message = why;
    }
  }

  void Count(const SourceFrameSet& set) {
    const int64_t now = NowMonotonicNs();
    std::lock_guard lock(health_mutex_);
    for (size_t i = 0; i < health_.size(); ++i) {
      if (set.images[i].empty()) continue;
      health_[i].state = CameraState::kStreaming;
      ++health_[i].frames;
      health_[i].last_timestamp_ns = set.timestamps_ns[i];
      arrivals_[i].push_back(now);
      while (!arrivals_[i].empty() && now - arrivals_[i].front() > kNanosPerSecond) {
        arrivals_[i].pop_front();
      }
    }
  }

  // Reads on to the next FrameSetRecord and builds its frame set in next_. False at the end (or
  // on an error, which marks the cameras failed).
  bool Prepare() {
    McapMessageView view;
    for (;;) {
      if (stopped_) return false;
      if (!cursor_->Next(&view)) {
        if (!cursor_->status().ok()) {
          Fail(cursor_->status().message());
          return false;
        }
        if (!options_.loop || sets_this_pass_ == 0) return false;
        // Start again, one frame period after the last set, so that time never goes back.
        loop_shift_ns_ += last_received_ns_ - first_received_ns_ + period_ns_;
        sets_this_pass_ = 0;
        pending_.clear();
        cursor_ = reader_->Messages(McapReadOrder::kFile);
        continue;
      }
      const std::string& topic = view.topic();
      if (topic == "/frame_sets") {
        ttvision::v1::FrameSetRecord record;
        if (!record.ParseFromArray(view.data.data(), static_cast<int>(view.data.size()))) {
          Fail(StrCat("a /frame_sets message near offset ", view.chunk_offset, " does not parse"));
          return false;
        }
        BuildSet(record);
        return true;
      }
      const auto camera = camera_by_topic_.find(topic);
      if (camera == camera_by_topic_.end()) continue;
      ttvision::v1::CameraImage image;
      if (!image.ParseFromArray(view.data.data(), static_cast<int>(view.data.size()))) {
        Fail(StrCat("a ", topic, " message near offset ", view.chunk_offset, " does not parse"));
        return false;
      }
      if (image.encoding() != ttvision::v1::IMAGE_ENCODING_RAW) continue;
      int type = -1;
      if (image.pixel_format() == "bgr8") {
        type = CV_8UC3;
      } else if (image.pixel_format() == "mono8" || image.pixel_format() == "bayer_rg8") {
        type = CV_8UC1;
      }
      const uint64_t expected =
          uint64_t{image.width()} * image.height() * (type == CV_8UC3 ? 3 : 1);
      if (type < 0 || image.data().size() != expected || image.width() == 0 ||
          image.height() == 0) {
        Fail(StrCat(topic, " frame ", image.frame(), ": ", image.data().size(), " bytes for a ",
                    image.width(), "x", image.height(), " '", image.pixel_format(), "' image"));
        return false;
      }
      cv::Mat mat(static_cast<int>(image.height()), static_cast<int>(image.width()), type);
      std::memcpy(mat.data, image.data().data(), expected);
      std::vector<cv::Mat>& frame = pending_[image.frame()];
      frame.resize(rig_.cameras.size());
      frame[camera->second] = std::move(mat);
      while (pending_.size() > kMaxPendingFrames) pending_.erase(pending_.begin());
    }
  }

  void BuildSet(const ttvision::v1::FrameSetRecord& record) {
    SourceFrameSet set;
    // The recorded frame numbers (so that a replay's results name the same frames), counting
    // on from there when looping.
    set.frame = std::max<uint64_t>(frame_, record.frame());
    frame_ = set.frame + 1;
    set.images.resize(rig_.cameras.size());
    set.timestamps_ns.assign(rig_.cameras.size(), -1);
    const auto images = pending_.find(record.frame());
    for (int j = 0; j < record.cameras_size() && j < record.timestamps_ns_size(); ++j) {
      const auto camera = camera_by_name_.find(record.cameras(j));
      if (camera == camera_by_name_.end() || images == pending_.end()) continue;
      const size_t i = camera->second;
      if (i >= images->second.size() || images->second[i].empty()) continue;
      set.images[i] = std::move(images->second[i]);
      set.timestamps_ns[i] = record.timestamps_ns(j);
    }
    pending_.erase(pending_.begin(), pending_.upper_bound(record.frame()));
    set.received_ns = static_cast<int64_t>(record.received_ns());
    if (sets_total_ == 0) first_received_ns_ = set.received_ns;
    last_received_ns_ = std::max(last_received_ns_, set.received_ns);
    ++sets_this_pass_;
    ++sets_total_;
    Shift(set, loop_shift_ns_ + (options_.realtime ? host_shift_ns_ : 0));
    next_ = std::move(set);
  }

  SourceOptions options_;
  std::unique_ptr<McapReader> reader_;
  std::unique_ptr<McapMessageCursor> cursor_;
  Rig rig_;
  std::map<std::string, size_t> camera_by_name_;
  std::map<std::string, size_t> camera_by_topic_;
  std::map<uint64_t, std::vector<cv::Mat>> pending_;  // by recorded frame
  std::optional<SourceFrameSet> next_;
  uint64_t frame_ = 0;
  uint64_t handed_ = 0;
  uint64_t sets_this_pass_ = 0;
  uint64_t sets_total_ = 0;
  int64_t first_received_ns_ = 0;
  int64_t last_received_ns_ = 0;
  int64_t period_ns_ = 0;
  int64_t loop_shift_ns_ = 0;
  int64_t host_shift_ns_ = 0;
  std::atomic<bool> stopped_{false};
  bool failed_ = false;

  mutable std::mutex health_mutex_;
  std::vector<CameraHealth> health_;
  std::vector<std::deque<int64_t>> arrivals_;
};

}  // namespace

Result<std::unique_ptr<FrameSource>> CreateReplaySource(const SourceOptions& options) {
  if (options.path.empty()) return Status::BadField("path", "replay needs a recording (.mcap)");
  return ReplaySource::Create(options);
}

}  // namespace ttv
