#include "capture/frame_source.h"

#include <algorithm>
#include <chrono>
#include <filesystem>
#include <map>
#include <mutex>
#include <thread>

#include "capture/aravis_source.h"
#include "capture/dataset.h"
#ifdef TTV_HAVE_REPLAY_SOURCE
#include "capture/replay_source.h"
#endif
#include "core/file_util.h"
#include "core/time.h"
#include "sim/live_simulator.h"

namespace ttv {

std::string_view SourceTypeName(SourceType type) { return kSourceTypes.Name(type, "sim"); }

std::string_view CameraStateName(CameraState state) {
  static constexpr auto kStates = MakeEnumNames<CameraState>(
      {{CameraState::kStarting, "starting"}, {CameraState::kStreaming, "streaming"}, {CameraState::kStalled, "stalled"},
       {CameraState::kDisconnected, "disconnected"}, {CameraState::kError, "error"}});
  return kStates.Name(state, "starting");
}

Status SourceOptions::Check() const {
  if (type == SourceType::kSim) {
    if (scenario.empty()) return Status::BadField("scenario", "must not be empty for type sim");
    if (rig.empty()) return Status::BadField("rig", "must not be empty for type sim");
    if (rig.ends_with(".yaml")) {
      return Status::BadField("rig", "the simulated rig takes a preset name (corners4 | parallel2)");
    }
  } else if (type == SourceType::kAravis) {
    if (!rig.ends_with(".yaml")) {
      return Status::BadField("rig", "type aravis needs the rig's calibration: a rig.yaml path");
    }
    if (cameras.empty()) return Status::BadField("cameras", "type aravis needs at least one camera");
    for (size_t i = 0; i < cameras.size(); ++i) {
      const Status status = cameras[i].Check();
      if (!status.ok()) {
        return Status::BadField(StrCat("cameras[", i, "].", status.field()), status.message());
      }
      for (size_t j = 0; j < i; ++j) {
        if (cameras[j].name == cameras[i].name) {
          return Status::BadField(StrCat("cameras[", i, "].name"),
                                  StrCat("camera ", cameras[i].name, " is listed twice"));
        }
      }
    }
  } else if (path.empty()) {
    return Status::BadField("path", StrCat("is required for type ", SourceTypeName(type)));
  }
  TTV_OPTION_GE(seed, 0);
  TTV_OPTION_GE(image_width, 64);
  TTV_OPTION_GE(image_height, 48);
  if (image_width * 4 != image_height * 5) {
    return Status::BadField("image_width", StrCat("the simulated rig is 5:4, got ", image_width,
                                                  "x", image_height));
  }
  TTV_OPTION_GE(frame_rate, 0.0);
  TTV_OPTION_LE(frame_rate, 1000.0);
  return Status::Ok();
}

Status FrameSource::SetControl(const std::string& camera, const CameraControl&) {
  return Status(StatusCode::kFailedPrecondition,
                StrCat("camera ", camera, ": the ", SourceTypeName(type()),
                       " source has no live exposure or gain (only aravis cameras do)"));
}

Status FrameSource::ShowCalibrationScene(const CalibrationSceneRequest&) {
  return Status(StatusCode::kFailedPrecondition,
                StrCat("the ", SourceTypeName(type()), " source has no calibration scenes (only the simulated rig)"));
}

Status FrameSource::SimulateOutage(const std::string&, double) {
  return Status(StatusCode::kFailedPrecondition,
                StrCat("outage drills exist only for the simulated rig; the source is ",
                       SourceTypeName(type())));
}

Status FrameSource::SwitchScenario(const std::string&, int64_t) {
  return Status(StatusCode::kFailedPrecondition,
                StrCat("scenarios exist only for the simulated rig; the source is ",
                       SourceTypeName(type())));
}

namespace {

// Per-camera counters shared by the file and simulator sources.
class HealthBook {
 public:
  explicit HealthBook(const Rig& rig) { Reset(rig); }

  void Reset(const Rig& rig) {
    std::lock_guard<std::mutex> lock(mutex_);
    health_.clear();
    recent_.clear();
    for (const RigCamera& c : rig.cameras) {
      CameraHealth h;
      h.name = c.model.name;
      h.exposure_s = c.exposure_s;
      health_.push_back(h);
    }
    recent_.resize(health_.size());
  }

  // `dark`: per camera, in a simulated outage (no frame, none dropped: the camera is away).
  void Count(const std::vector<int64_t>& timestamps_ns, uint64_t skipped,
             const std::vector<std::string>& dark = {}) {
    const int64_t now = NowMonotonicNs();
    std::lock_guard<std::mutex> lock(mutex_);
    for (size_t i = 0; i < health_.size() && i < timestamps_ns.size(); ++i) {
      CameraHealth& h = health_[i];
      if (i < dark.size() && !dark[i].empty()) {
        h.state = CameraState::kDisconnected;
        h.message = dark[i];
        continue;
      }
      h.frames_dropped += skipped;
      if (timestamps_ns[i] < 0) {
        ++h.frames_dropped;
        continue;
      }
      ++h.frames;
      h.state = CameraState::kStreaming;
      h.message.clear();
      h.last_timestamp_ns = timestamps_ns[i];
      std::vector<int64_t>& r = recent_[i];
      r.push_back(now);
      r.erase(r.begin(), std::lower_bound(r.begin(), r.end(), now - kNanosPerSecond));
    }
  }

  std::vector<CameraHealth> Get() const {
    const int64_t now = NowMonotonicNs();
    std::lock_guard<std::mutex> lock(mutex_);
    std::vector<CameraHealth> out = health_;
    for (size_t i = 0; i < out.size(); ++i) {
      const std::vector<int64_t>& r = recent_[i];
      const auto first = std::lower_bound(r.begin(), r.end(), now - kNanosPerSecond);
      out[i].fps = static_cast<double>(r.end() - first);
    }
    return out;
  }

 private:
  mutable std::mutex mutex_;
  std::vector<CameraHealth> health_;
  std::vector<std::vector<int64_t>> recent_;  // monotonic receipt instants, last second
};

// The simulated rig, rendered on demand and released at the end of each frame's exposure on
// the host clock, as a camera would deliver it.
class SimSource final : public FrameSource {
 public:
  static Result<std::unique_ptr<FrameSource>> Create(const SourceOptions& options) {
    Result<sim::SimulatorOptions> sim_options = MakeOptions(options, options.scenario, options.seed);
    if (!sim_options.ok()) return sim_options.status();
    Result<std::unique_ptr<sim::LiveSimulator>> live = sim::LiveSimulator::Create(*sim_options);
    if (!live.ok()) return live.status();
    return std::unique_ptr<FrameSource>(new SimSource(options, std::move(live).value()));
  }

  SourceType type() const override { return SourceType::kSim; }
  Rig rig() const override { return live_->rig(); }
  bool live() const override { return true; }
  std::vector<CameraHealth> Health() const override {
    std::vector<CameraHealth> health = health_.Get();
    // An outage that has ended is over now, even before the next frame set says so (a scene
    // being built for a calibration step delivers none for a while).
    const int64_t now = NowMonotonicNs();
    std::lock_guard<std::mutex> lock(outage_mutex_);
    for (CameraHealth& h : health) {
      if (h.state != CameraState::kDisconnected) continue;
      const auto it = outages_.find(h.name);
      if (it == outages_.end() || now >= it->second) {
        h.state = CameraState::kStreaming;
        h.message.clear();
      }
    }
    return health;
  }

  Next Read(int64_t timeout_ns, SourceFrameSet* out) override {
    if (stopped_) return Next::kEnd;
    // The schedule runs on the monotonic clock (core/time.h); the set's times become
    // timestamps when it is handed over.
    const int64_t deadline_ns = NowMonotonicNs() + timeout_ns;
    // Rendered just in time, as late as the recent renders allow: a real camera's exposure and
    // readout cost the host nothing, so rendering must not share the cores with the pipeline's
    // processing of the set just handed over (its messages waited up to a render's duration).
    const int64_t lead_ns = render_ns_ + render_ns_ / 2 + kRenderSlackNs;
    SleepUntilMonotonicNs(std::min(live_->NextReadyNs() - lead_ns, deadline_ns));
    const uint64_t skipped = live_->CatchUp(NowMonotonicNs());
    const int64_t render_start_ns = NowMonotonicNs();
    sim::FrameSet set = live_->Next();
    const int64_t took_ns = NowMonotonicNs() - render_start_ns;
    render_ns_ = std::max(took_ns, render_ns_ - render_ns_ / 32);  // a maximum that decays
    const int64_t ready_ns = *std::max_element(set.timestamps_ns.begin(), set.timestamps_ns.end());
    SleepUntilMonotonicNs(std::min(ready_ns, deadline_ns));
    const int64_t offset_ns = HostOffsetNs();
    ShiftTimestamps(&set.timestamps_ns, offset_ns);
    const Rig now_rig = live_->rig();
    if (now_rig.cameras.size() != rig_cameras_) {
      rig_cameras_ = now_rig.cameras.size();
      health_.Reset(now_rig);
    }
    const std::vector<std::string> dark = TakeOutages(now_rig, &set);
    health_.Count(set.timestamps_ns, skipped, dark);
    out->frame = frame_++;
    out->images = std::move(set.images);
    out->timestamps_ns = std::move(set.timestamps_ns);
    out->received_ns = NowRealtimeNs();
    return Next::kFrameSet;
  }

  Status SwitchScenario(const std::string& scenario, int64_t seed) override {
    Result<sim::SimulatorOptions> sim_options = MakeOptions(options_, scenario, seed);
    if (!sim_options.ok()) return sim_options.status();
    return live_->SwitchScenario(*sim_options);
  }

  Status ShowCalibrationScene(const CalibrationSceneRequest& request) override {
    sim::SimulatorOptions o;
    o.name = "calibration_" + request.step;
    sim::SceneOptions& scene = o.scene;
    scene.type = sim::ScenarioType::kCalibrationBoard;
    scene.duration_s = 0.0;  // as long as the plan
    scene.board = request.charuco ? sim::BoardType::kCharuco : sim::BoardType::kCheckerboard;
    scene.board_columns = request.board_columns;
    scene.board_rows = request.board_rows;
    scene.board_square_m = request.board_square_m;
    if (request.step == "intrinsics") {
      scene.calibration_mode = sim::CalibrationMode::kIntrinsics;
    } else if (request.step == "extrinsics") {
      scene.calibration_mode = sim::CalibrationMode::kExtrinsics;
    } else if (request.step == "table") {
      scene.calibration_mode = sim::CalibrationMode::kTable;
    } else {
      return Status::BadField("step", StrCat("unknown calibration step \"", request.step, "\""));
    }
    scene.board_cameras = request.cameras;
    scene.intrinsics_views = request.intrinsics_views;
    scene.extrinsics_views = request.extrinsics_views;
    scene.board_hold_s = request.hold_s;
    scene.table_placements.clear();
    for (const CalibrationSceneRequest::Placement& p : request.placements) {
      scene.table_placements.push_back({p.x_m, p.y_m, p.yaw_deg});
    }
    scene.board_thickness_m = request.board_thickness_m;
    scene.seed = static_cast<uint64_t>(request.seed);
    o.rig.name = options_.rig;
    o.rig.image_width = options_.image_width;
    o.rig.image_height = options_.image_height;
    if (options_.frame_rate > 0.0) o.rig.frame_rate = options_.frame_rate;
    TTV_RETURN_IF_ERROR(o.Check());
    return live_->SwitchScenario(o);
  }

  Status SimulateOutage(const std::string& camera, double seconds) override {
    const Rig rig = live_->rig();
    if (std::none_of(rig.cameras.begin(), rig.cameras.end(),
                     [&](const RigCamera& c) { return c.model.name == camera; })) {
      return Status::NotFound(StrCat("the simulated rig has no camera ", camera));
    }
    if (!(seconds > 0.0 && seconds <= kMaxOutageS)) {
      return Status::BadField("seconds", StrCat("must be > 0 and <= ", kMaxOutageS, ", got ", seconds));
    }
    std::lock_guard<std::mutex> lock(outage_mutex_);
    outages_[camera] = NowMonotonicNs() + SecondsToNanos(seconds);
    return Status::Ok();
  }

  void Stop() override { stopped_ = true; }

 private:
  static constexpr double kMaxOutageS = 600.0;
  // Removes the images of cameras in an outage from `set`; per rig camera, why (empty: none).
  std::vector<std::string> TakeOutages(const Rig& rig, sim::FrameSet* set) {
    std::vector<std::string> dark;
    std::lock_guard<std::mutex> lock(outage_mutex_);
    if (outages_.empty()) return dark;
    const int64_t now = NowMonotonicNs();
    dark.resize(rig.cameras.size());
    for (size_t i = 0; i < rig.cameras.size() && i < set->timestamps_ns.size(); ++i) {
      const auto it = outages_.find(rig.cameras[i].model.name);
      if (it == outages_.end()) continue;
      if (now >= it->second) {
        outages_.erase(it);
        continue;
      }
      set->timestamps_ns[i] = -1;
      if (i < set->images.size()) set->images[i] = cv::Mat();
      dark[i] = StrCat("simulated outage (POST /api/sim/outage): no frames for another ",
                       (it->second - now) / 1'000'000, " ms");
    }
    return dark;
  }

  SimSource(const SourceOptions& options, std::unique_ptr<sim::LiveSimulator> live)
      : options_(options), live_(std::move(live)), health_(live_->rig()) {
    rig_cameras_ = live_->rig().cameras.size();
  }

  static Result<sim::SimulatorOptions> MakeOptions(const SourceOptions& options,
                                                   const std::string& scenario, int64_t seed) {
    Result<sim::SimulatorOptions> sim_options =
        sim::LoadScenario(scenario, ResolveConfigPath("config/scenarios"));
    if (!sim_options.ok()) return sim_options.status();
    sim_options->rig.name = options.rig;
    sim_options->rig.image_width = options.image_width;
    sim_options->rig.image_height = options.image_height;
    if (options.frame_rate > 0.0) sim_options->rig.frame_rate = options.frame_rate;
    sim_options->scene.seed = static_cast<uint64_t>(seed);
    TTV_RETURN_IF_ERROR(sim_options->Check());
    return sim_options;
  }

  SourceOptions options_;
  std::unique_ptr<sim::LiveSimulator> live_;
  HealthBook health_;
  size_t rig_cameras_ = 0;
  uint64_t frame_ = 0;
  // The recent renders' longest duration (decaying), and the margin kept beyond one and a half of it.
  static constexpr int64_t kRenderSlackNs = 1'000'000;
  int64_t render_ns_ = 0;
  std::atomic<bool> stopped_{false};
  mutable std::mutex outage_mutex_;
  std::map<std::string, int64_t> outages_;  // camera -> end of its outage, monotonic
};

// A dataset folder (datasets, videos and image folders alike: frames.csv is optional for the
// latter two), paced at its recorded intervals and stamped on the host clock when realtime,
// else handed out as fast as taken with its own timestamps (shifted by a whole dataset's length
// on each loop so that time never goes back).
class DatasetSource final : public FrameSource {
 public:
  static Result<std::unique_ptr<FrameSource>> Create(const SourceOptions& options) {
    Result<Dataset> dataset = Dataset::Open(options.path, options.type == SourceType::kDataset);
    if (!dataset.ok()) return dataset.status();
    if (dataset->frames().empty()) return Status::Invalid(options.path + ": the dataset has no frames");
    return std::unique_ptr<FrameSource>(new DatasetSource(options, std::move(dataset).value()));
  }

  SourceType type() const override { return options_.type; }
  Rig rig() const override { return dataset_.rig(); }
  bool live() const override { return options_.realtime; }
  std::vector<CameraHealth> Health() const override { return health_.Get(); }

  Next Read(int64_t timeout_ns, SourceFrameSet* out) override {
    if (stopped_) return Next::kEnd;
    if (index_ >= dataset_.frames().size()) {
      if (!options_.loop) return Next::kEnd;
      index_ = 0;
      loop_shift_ns_ += span_ns_;
    }
    const DatasetFrame& f = dataset_.frames()[index_];
    const Status loaded = dataset_.Load(index_, &out->images);
    if (!loaded.ok()) {
      TTV_LOG(ERROR) << "source " << options_.path << ": " << loaded.ToString();
      stopped_ = true;
      return Next::kEnd;
    }
    const int64_t shift = loop_shift_ns_ + (options_.realtime ? host_shift_ns_ : 0);
    out->timestamps_ns = f.timestamps_ns;
    ShiftTimestamps(&out->timestamps_ns, shift);
    if (options_.realtime) {
      // Paced on the monotonic clock (the shift maps the recording onto it), stamped on the
      // host clock when handed over (core/time.h).
      const int64_t ready_ns = *std::max_element(out->timestamps_ns.begin(), out->timestamps_ns.end());
      SleepUntilMonotonicNs(std::min(ready_ns, NowMonotonicNs() + timeout_ns));
      const int64_t offset_ns = HostOffsetNs();
      ShiftTimestamps(&out->timestamps_ns, offset_ns);
    }
    health_.Count(out->timestamps_ns, 0);
    out->frame = frame_++;
    out->received_ns = NowRealtimeNs();
    ++index_;
    return Next::kFrameSet;
  }

  void Stop() override { stopped_ = true; }

 private:
  DatasetSource(const SourceOptions& options, Dataset dataset)
      : options_(options), dataset_(std::move(dataset)), health_(dataset_.rig()) {
    int64_t first = -1, last = -1;
    for (const DatasetFrame& f : dataset_.frames()) {
      for (int64_t t : f.timestamps_ns) {
        if (t < 0) continue;
        if (first < 0 || t < first) first = t;
        last = std::max(last, t);
      }
    }
    const double fps = dataset_.rig().frame_rate > 0 ? dataset_.rig().frame_rate : 150.0;
    span_ns_ = std::max<int64_t>(last - first, 0) + SecondsToNanos(1.0 / fps);
    host_shift_ns_ = NowMonotonicNs() + SecondsToNanos(0.05) - first;  // onto the monotonic clock
  }

  SourceOptions options_;
  Dataset dataset_;
  HealthBook health_;
  size_t index_ = 0;
  uint64_t frame_ = 0;
  int64_t span_ns_ = 0;
  int64_t host_shift_ns_ = 0;
  int64_t loop_shift_ns_ = 0;
  std::atomic<bool> stopped_{false};
};

}  // namespace

Result<std::unique_ptr<FrameSource>> FrameSource::Create(const SourceOptions& options) {
  TTV_RETURN_IF_ERROR(options.Check());
  switch (options.type) {
    case SourceType::kSim: return SimSource::Create(options);
    case SourceType::kDataset:
    case SourceType::kVideo:
    case SourceType::kImages: return DatasetSource::Create(options);
#ifdef TTV_HAVE_REPLAY_SOURCE
    case SourceType::kReplay: return CreateReplaySource(options);
#else
    case SourceType::kReplay: return Status::Invalid("replay is not built yet");
#endif
    case SourceType::kAravis: return CreateAravisSource(options);
  }
  return Status::Invalid("unknown source type");
}

}  // namespace ttv
