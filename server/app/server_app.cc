#include "app/server_app.h"

#include <condition_variable>
#include <cstdlib>
#include <filesystem>
#include <map>
#include <mutex>
#include <set>
#include <thread>

#include <google/protobuf/util/json_util.h>
#include <nlohmann/json.hpp>
#include <yaml-cpp/yaml.h>

#include "app/calibration_service.h"
#include "app/rest_status.h"
#include "core/file_util.h"
#include "core/time.h"
#include "net/server.h"
#include "pipeline/live_pipeline.h"
#include "record/recorder.h"
#include "ttvision/v1/envelope.pb.h"

#ifndef TTV_VERSION
#define TTV_VERSION "0.0.0"
#endif

namespace ttv {
namespace {

using json = nlohmann::json;
using net::HttpRequest;
using net::HttpResponse;

constexpr uint32_t kSchemaVersion = 1;

// The settings PATCH /api/config may change while serving (dotted config keys). Anything else
// needs a restart. Per-camera exposure and gain come as {"cameras": {NAME: {exposure_s, gain_db}}}.
const std::set<std::string> kLiveKeys = {
    "log_level",
    "ball.detector.cr_min",
    "ball.detector.chroma_ratio",
    "ball.detector.min_saturation",
    "ball.detector.y_min",
    "ball.detector.white_chroma_max",
    "ball.detector.hue_min_deg",
    "ball.detector.hue_max_deg",
    "ball.detector.hsv_saturation_min",
    "ball.detector.value_min",
    "ball.detector.min_radius_px",
    "ball.detector.max_radius_px",
    "ball.detector.min_score",
    "ball.fusion.max_reprojection_px",
    "ball.tracker.forecast.hitting_plane_x",
    "ball.tracker.forecast.path_horizon_s",
    "racket.detector.hue_half_width_deg",
    "racket.detector.saturation_min",
    "racket.detector.value_min",
    "racket.pose.max_rms_px",
    "stroke.gate_threshold",
    "stroke.min_interval_s",
    "stroke.ball_contact_distance_m",
};

// Parses a JSON object body; an empty body is {}.
Result<json> ParseBody(const HttpRequest& request) {
  if (request.body.empty()) return json::object();
  try {
    json body = json::parse(request.body);
    if (!body.is_object()) return Status::Invalid("the body must be a JSON object");
    return body;
  } catch (const json::parse_error& e) {
    return Status::Invalid(StrCat("the body is not valid JSON: ", e.what()));
  }
}

HttpResponse BadJson(const Status& status) {
  return HttpResponse::Error(400, "bad_json", status.message());
}

std::string ProtoJson(const google::protobuf::Message& message) {
  std::string out;
  google::protobuf::util::JsonPrintOptions options;
  options.always_print_primitive_fields = true;
  options.always_print_enums_as_ints = false;
  (void)google::protobuf::util::MessageToJsonString(message, &out, options);
  return out;
}

// YAML (FormatAppConfig's) to JSON: scalars as bool, integer, number or string.
json YamlToJson(const YAML::Node& node) {
  if (node.IsMap()) {
    json out = json::object();
    for (const auto& kv : node) out[kv.first.as<std::string>()] = YamlToJson(kv.second);
    return out;
  }
  if (node.IsSequence()) {
    json out = json::array();
    for (const auto& item : node) out.push_back(YamlToJson(item));
    return out;
  }
  if (!node.IsScalar()) return nullptr;
  const std::string text = node.Scalar();
  if (node.Tag() == "!") return text;  // quoted in the YAML
  if (text == "true") return true;
  if (text == "false") return false;
  char* end = nullptr;
  const long long i = std::strtoll(text.c_str(), &end, 10);
  if (!text.empty() && *end == '\0') return i;
  const double d = std::strtod(text.c_str(), &end);
  if (!text.empty() && *end == '\0') return d;
  return text;
}

// Merges a JSON patch into a YAML map.
void MergeInto(const json& patch, YAML::Node node) {
  for (auto it = patch.begin(); it != patch.end(); ++it) {
    const json& value = it.value();
    if (value.is_object()) {
      YAML::Node child = node[it.key()];
      if (!child.IsMap()) {
        node[it.key()] = YAML::Node(YAML::NodeType::Map);
        child = node[it.key()];
      }
      MergeInto(value, child);
    } else if (value.is_string()) {
      node[it.key()] = value.get<std::string>();
    } else {
      node[it.key()] = YAML::Load(value.dump());
    }
  }
}

void FlattenKeys(const json& patch, const std::string& prefix, std::vector<std::string>* out) {
  for (auto it = patch.begin(); it != patch.end(); ++it) {
    const std::string key = prefix.empty() ? it.key() : prefix + "." + it.key();
    if (it.value().is_object()) {
      FlattenKeys(it.value(), key, out);
    } else {
      out->push_back(key);
    }
  }
}

ttvision::v1::CameraState ToProto(CameraState state) {
  switch (state) {
    case CameraState::kStarting: return ttvision::v1::CAMERA_STATE_STARTING;
    case CameraState::kStreaming: return ttvision::v1::CAMERA_STATE_STREAMING;
    case CameraState::kStalled: return ttvision::v1::CAMERA_STATE_STALLED;
    case CameraState::kDisconnected: return ttvision::v1::CAMERA_STATE_DISCONNECTED;
    case CameraState::kError: return ttvision::v1::CAMERA_STATE_ERROR;
  }
  return ttvision::v1::CAMERA_STATE_UNSPECIFIED;
}

bool ValidRecordingId(const std::string& id) {
  if (id.empty() || id.size() > 64) return false;
  for (const char c : id) {
    if (!std::isalnum(static_cast<unsigned char>(c)) && c != '-' && c != '_') return false;
  }
  return true;
}

std::string NewRecordingId() {
  const std::time_t now = std::time(nullptr);
  std::tm utc{};
  gmtime_r(&now, &utc);
  char stamp[32];
  std::strftime(stamp, sizeof(stamp), "%Y%m%dT%H%M%SZ", &utc);
  return std::string(stamp) + "-" + net::RandomToken().substr(0, 6);
}

// web_root as given when it exists, else the same folder in the source tree the build came from,
// else an installed dashboard beside the binary (<prefix>/bin/ttvision ->
// <prefix>/share/ttvision/web, as in the Docker image).
std::string ResolveWebRoot(const std::string& web_root) {
  const std::filesystem::path path(web_root);
  std::error_code error;
  if (path.is_absolute() || std::filesystem::exists(path, error)) return web_root;
  const std::filesystem::path config = ResolveConfigPath("config/ttvision.yaml");
  const std::filesystem::path in_tree = config.parent_path().parent_path() / path;
  if (std::filesystem::exists(in_tree, error)) return in_tree.string();
  const std::filesystem::path exe = std::filesystem::read_symlink("/proc/self/exe", error);
  const std::filesystem::path installed = exe.parent_path().parent_path() / "share" / "ttvision" / "web";
  if (!error && std::filesystem::exists(installed / "index.html", error)) return installed.string();
  return web_root;
}

// The recorder behind the live pipeline's sink interface.
class RecorderSink final : public RecordingSink {
 public:
  RecorderSink(std::unique_ptr<Recorder> recorder, bool previews)
      : recorder_(std::move(recorder)), previews_(previews) {}
  void WriteFrameSet(uint64_t frame, const std::vector<cv::Mat>& images,
                     const std::vector<int64_t>& timestamps_ns, int64_t received_ns) override {
    recorder_->WriteFrameSet(frame, images, timestamps_ns, received_ns);
  }
  void Write(std::shared_ptr<const ttvision::v1::Envelope> envelope) override {
    recorder_->Write(std::move(envelope));
  }
  bool wants_previews() const override { return previews_; }
  Recorder& recorder() { return *recorder_; }

 private:
  std::unique_ptr<Recorder> recorder_;
  bool previews_;
};

}  // namespace

struct ServerApp::Impl {
  AppConfig config;
  mutable std::mutex config_mutex;  // config (PATCH)
  std::string token;
  bool token_generated = false;
  int64_t start_ns = NowRealtimeNs();

  net::Hub hub;
  std::unique_ptr<net::Authenticator> auth;
  net::Router router;
  std::unique_ptr<LivePipeline> live;
  std::unique_ptr<CalibrationService> calibration;
  std::unique_ptr<net::Server> server;

  // Recordings: at most one running.
  std::mutex recording_mutex;
  std::shared_ptr<RecorderSink> recording;
  std::map<std::string, RecorderStats> finished;  // this run's stopped or failed ones

  std::thread status_thread;
  std::mutex status_mutex;
  std::condition_variable status_wake;
  bool stopping = false;
  std::vector<std::string> rig_names;

  // --- status --------------------------------------------------------------------------------
  ttvision::v1::PipelineStatus BuildStatus() {
    ttvision::v1::PipelineStatus s;
    const LiveStats stats = live->stats();
    const net::HubStats hub_stats = hub.stats();
    s.set_timestamp_ns(static_cast<uint64_t>(NowRealtimeNs()));
    s.set_uptime_s(NanosToSeconds(NowRealtimeNs() - start_ns));
    s.set_source(std::string(SourceTypeName(live->source().type())));
    for (const CameraHealth& h : live->source().Health()) {
      ttvision::v1::CameraStatus* c = s.add_cameras();
      c->set_name(h.name);
      c->set_state(ToProto(h.state));
      c->set_fps(h.fps);
      c->set_frames(h.frames);
      c->set_frames_dropped(h.frames_dropped);
      c->set_latency_p50_s(stats.capture_latency.p50_s + stats.processing.p50_s);
      c->set_latency_p99_s(stats.capture_latency.p99_s + stats.processing.p99_s);
      c->set_last_timestamp_ns(h.last_timestamp_ns < 0 ? 0 : static_cast<uint64_t>(h.last_timestamp_ns));
      c->set_message(h.message);
      c->set_exposure_s(h.exposure_s);
      c->set_gain_db(h.gain_db);
    }
    s.set_fps(stats.fps);
    s.set_latency_p50_s(stats.latency.p50_s);
    s.set_latency_p99_s(stats.latency.p99_s);
    s.set_frame_sets_processed(stats.frame_sets_processed);
    s.set_frame_sets_dropped(stats.frame_sets_dropped);
    s.set_clients(hub_stats.clients);
    s.set_messages_dropped(hub_stats.messages_dropped);
    s.set_capture_latency_p50_s(stats.capture_latency.p50_s);
    s.set_capture_latency_p99_s(stats.capture_latency.p99_s);
    s.set_processing_p50_s(stats.processing.p50_s);
    s.set_processing_p99_s(stats.processing.p99_s);
    s.set_calibration_id(calibration->calibration_id());
    std::lock_guard<std::mutex> lock(recording_mutex);
    if (recording) {
      const RecorderStats r = recording->recorder().stats();
      s.set_recording(r.state == RecorderState::kRecording);
      s.set_recording_write_rate_bps(r.write_rate_bps);
    }
    return s;
  }

  void SetServerInfo() {
    const Rig rig = live->source().rig();
    ttvision::v1::Envelope e;
    ttvision::v1::ServerInfo* info = e.mutable_server_info();
    info->set_schema_version(kSchemaVersion);
    info->set_server_version(TTV_VERSION);
    info->set_frame_rate(rig.frame_rate);
    info->set_source(std::string(SourceTypeName(live->source().type())));
    info->set_start_time_ns(static_cast<uint64_t>(start_ns));
    rig_names.clear();
    for (const RigCamera& c : rig.cameras) {
      ttvision::v1::CameraSummary* summary = info->add_cameras();
      summary->set_name(c.model.name);
      summary->set_role(std::string(CameraRoleName(c.role)));
      summary->set_image_width(static_cast<uint32_t>(c.model.image_width));
      summary->set_image_height(static_cast<uint32_t>(c.model.image_height));
      summary->set_frame_rate(rig.frame_rate);
      rig_names.push_back(c.model.name);
    }
    for (int t = 0; t < net::kTopicCount; ++t) {
      if (static_cast<net::Topic>(t) != net::Topic::kServerInfo) {
        info->add_topics(std::string(net::TopicName(static_cast<net::Topic>(t))));
      }
    }
    e.set_publish_time_ns(static_cast<uint64_t>(NowRealtimeNs()));
    auto body = std::make_shared<std::string>();
    e.SerializeToString(body.get());
    hub.SetServerInfo(std::move(body));
  }

  void PublishRecordingStatus(const RecorderStats& stats) {
    auto e = std::make_shared<ttvision::v1::Envelope>();
    FillRecordingStatus(stats, e->mutable_recording());
    e->set_publish_time_ns(static_cast<uint64_t>(NowRealtimeNs()));
    hub.Publish(e);
  }

  void StatusLoop() {
    double interval_s = 1.0;
    {
      std::lock_guard<std::mutex> lock(config_mutex);
      interval_s = config.server.status_interval_s;
    }
    std::unique_lock<std::mutex> lock(status_mutex);
    while (!status_wake.wait_for(lock, std::chrono::duration<double>(interval_s), [&] { return stopping; })) {
      lock.unlock();
      auto e = std::make_shared<ttvision::v1::Envelope>();
      *e->mutable_status() = BuildStatus();
      e->set_publish_time_ns(static_cast<uint64_t>(NowRealtimeNs()));
      hub.Publish(e);
      // A new rig (another scenario) gets a new server_info for the clients that join.
      const Rig rig = live->source().rig();
      bool changed = rig.cameras.size() != rig_names.size();
      for (size_t i = 0; !changed && i < rig.cameras.size(); ++i) changed = rig.cameras[i].model.name != rig_names[i];
      if (changed) SetServerInfo();
      {
        std::lock_guard<std::mutex> rec_lock(recording_mutex);
        if (recording) {
          recording->Write(e);
          const RecorderStats r = recording->recorder().stats();
          PublishRecordingStatus(r);
          if (r.state == RecorderState::kFailed) {
            TTV_LOG(ERROR) << "recording " << r.id << " failed: " << r.message;
            live->SetRecorder(nullptr);
            (void)recording->recorder().Stop();
            finished[r.id] = recording->recorder().stats();
            recording.reset();
          }
        }
      }
      lock.lock();
    }
  }

  // --- REST ----------------------------------------------------------------------------------
  void AddRoutes();

  HttpResponse PatchConfig(const HttpRequest& request);
  HttpResponse StartRecording(const HttpRequest& request);
  HttpResponse StopRecording(const std::string& id);
  HttpResponse ListRecordings();
  json RecordingJson(const RecorderStats& stats) const {
    ttvision::v1::RecordingStatus status;
    FillRecordingStatus(stats, &status);
    json out = json::parse(ProtoJson(status));
    out["path"] = stats.path;
    return out;
  }
  std::string RecordingPath(const std::string& id) const {
    std::lock_guard<std::mutex> lock(config_mutex);
    return (std::filesystem::path(config.server.recordings_dir) / (id + ".mcap")).string();
  }
};

void ServerApp::Impl::AddRoutes() {
  calibration->AddRoutes(&router);
  router.Add("GET", "/healthz", [this](const HttpRequest&) {
    return HttpResponse::Json(200, json{{"status", "ok"}, {"uptime_s", NanosToSeconds(NowRealtimeNs() - start_ns)}}.dump());
  });
  router.Add("GET", "/api/openapi.json", [](const HttpRequest&) {
    return HttpResponse::Json(200, OpenApiDocument(TTV_VERSION));
  });
  router.Add("GET", "/api/status", [this](const HttpRequest&) {
    return HttpResponse::Json(200, ProtoJson(BuildStatus()));
  });
  router.Add("GET", "/api/rig", [this](const HttpRequest&) {
    const Rig rig = live->rig();
    json cameras = json::array();
    for (const RigCamera& c : rig.cameras) {
      const CameraModel& m = c.model;
      json R = json::array(), t = json::array();
      for (int r = 0; r < 3; ++r) {
        for (int k = 0; k < 3; ++k) R.push_back(m.rotation_cam_from_table(r, k));
        t.push_back(m.translation_cam_from_table(r));
      }
      const Eigen::Vector3d centre = m.CenterInTable();
      cameras.push_back({{"name", m.name},
                         {"role", CameraRoleName(c.role)},
                         {"image_width", m.image_width},
                         {"image_height", m.image_height},
                         {"pixel_format", PixelFormatName(c.pixel_format)},
                         {"exposure_s", c.exposure_s},
                         {"camera_matrix", {m.fx, 0.0, m.cx, 0.0, m.fy, m.cy, 0.0, 0.0, 1.0}},
                         {"distortion_coefficients", m.distortion},
                         {"rotation_cam_from_table", R},
                         {"translation_cam_from_table", t},
                         {"centre_in_table", {centre.x(), centre.y(), centre.z()}}});
    }
    std::string source_calibration;
    const std::string calibration_id = calibration->calibration_id();
    {
      std::lock_guard<std::mutex> lock(config_mutex);
      source_calibration = std::filesystem::exists(config.calibration.file) ? config.calibration.file
                           : config.source.type == SourceType::kSim ? "simulated rig preset " + config.source.rig
                           : config.source.rig.ends_with(".yaml")   ? config.source.rig
                                                                    : config.source.path;
    }
    return HttpResponse::Json(200, json{{"frame_rate", rig.frame_rate},
                                        {"frame", "table"},
                                        {"calibration", source_calibration},
                                        {"calibration_id", calibration_id},
                                        {"cameras", cameras}}
                                       .dump());
  });
  router.Add("GET", "/api/config", [this](const HttpRequest&) {
    std::lock_guard<std::mutex> lock(config_mutex);
    return HttpResponse::Json(200, YamlToJson(YAML::Load(FormatAppConfig(config))).dump());
  });
  router.Add("PATCH", "/api/config", [this](const HttpRequest& r) { return PatchConfig(r); });
  router.Add("POST", "/api/sim/scenario", [this](const HttpRequest& request) {
    Result<json> body = ParseBody(request);
    if (!body.ok()) return BadJson(body.status());
    if (!body->contains("scenario") || !(*body)["scenario"].is_string()) {
      return HttpResponse::Error(400, "invalid_argument", "scenario: a scenario name or file is required");
    }
    int64_t seed = 1;
    if (body->contains("seed")) {
      if (!(*body)["seed"].is_number_integer() || (*body)["seed"].get<int64_t>() < 0) {
        return HttpResponse::Error(400, "invalid_argument", "seed: must be an integer >= 0");
      }
      seed = (*body)["seed"].get<int64_t>();
    }
    for (auto it = body->begin(); it != body->end(); ++it) {
      if (it.key() != "scenario" && it.key() != "seed") {
        return HttpResponse::Error(400, "invalid_argument", "unknown field \"" + it.key() + "\" (scenario, seed)");
      }
    }
    const std::string scenario = (*body)["scenario"].get<std::string>();
    const Status status = live->source().SwitchScenario(scenario, seed);
    if (!status.ok()) return ErrorFrom(status);
    return HttpResponse::Json(202, json{{"scenario", scenario}, {"seed", seed}, {"state", "switching"}}.dump());
  });
  router.Add("GET", "/api/session", [this](const HttpRequest& request) {
    return HttpResponse::Json(200, json{{"authenticated", request.authenticated},
                                        {"open_reads", auth->open_reads()}}
                                       .dump());
  });
  router.Add("POST", "/api/session", [this](const HttpRequest& request) {
    std::string presented;
    const std::string& header = request.query.count("__authorization") ? request.query.at("__authorization") : "";
    if (header.starts_with("Bearer ")) presented = header.substr(7);
    if (presented.empty()) {
      Result<json> body = ParseBody(request);
      if (!body.ok()) return BadJson(body.status());
      if (body->contains("token") && (*body)["token"].is_string()) presented = (*body)["token"].get<std::string>();
    }
    if (!auth->CheckToken(presented)) {
      return HttpResponse::Error(401, "unauthorized", "wrong or missing token");
    }
    HttpResponse r = HttpResponse::Json(200, json{{"session", "ok"}}.dump());
    r.headers.emplace_back("Set-Cookie", auth->NewSessionCookie());
    return r;
  });
  router.Add("POST", "/api/recordings", [this](const HttpRequest& r) { return StartRecording(r); });
  router.Add("GET", "/api/recordings", [this](const HttpRequest&) { return ListRecordings(); });
  router.Add("POST", "/api/recordings/{id}/stop", [this](const HttpRequest& r) {
    return StopRecording(r.params.at("id"));
  });
  router.Add("GET", "/api/recordings/{id}", [this](const HttpRequest& r) {
    const std::string& id = r.params.at("id");
    if (!ValidRecordingId(id)) return HttpResponse::Error(404, "not_found", "no recording " + id);
    const std::string path = RecordingPath(id);
    if (!std::filesystem::is_regular_file(path)) return HttpResponse::Error(404, "not_found", "no recording " + id);
    HttpResponse out;
    out.file_path = path;
    out.content_type = "application/octet-stream";
    out.headers.emplace_back("Content-Disposition", "attachment; filename=\"" + id + ".mcap\"");
    return out;
  });
  router.Add("DELETE", "/api/recordings/{id}", [this](const HttpRequest& r) {
    const std::string& id = r.params.at("id");
    if (!ValidRecordingId(id)) return HttpResponse::Error(404, "not_found", "no recording " + id);
    {
      std::lock_guard<std::mutex> lock(recording_mutex);
      if (recording && recording->recorder().id() == id) {
        return HttpResponse::Error(409, "recording_running", "recording " + id + " is running: stop it first");
      }
      finished.erase(id);
    }
    std::error_code ec;
    if (!std::filesystem::remove(RecordingPath(id), ec)) {
      return HttpResponse::Error(404, "not_found", "no recording " + id);
    }
    return HttpResponse::Json(204, "");
  });
}

HttpResponse ServerApp::Impl::PatchConfig(const HttpRequest& request) {
  Result<json> body = ParseBody(request);
  if (!body.ok()) return BadJson(body.status());
  json patch = *body;
  // Camera settings first: validated, applied after the config part is accepted.
  std::vector<std::pair<std::string, CameraControl>> controls;
  if (patch.contains("cameras")) {
    const json& cameras = patch["cameras"];
    if (!cameras.is_object()) {
      return HttpResponse::Error(400, "invalid_argument", "cameras: expected {NAME: {exposure_s, gain_db}}");
    }
    const Rig rig = live->source().rig();
    for (auto it = cameras.begin(); it != cameras.end(); ++it) {
      if (rig.Find(it.key()) == nullptr) {
        return HttpResponse::Error(400, "invalid_argument", "cameras." + it.key() + ": no such camera");
      }
      CameraControl control;
      if (!it.value().is_object()) return HttpResponse::Error(400, "invalid_argument", "cameras." + it.key() + ": expected an object");
      for (auto f = it.value().begin(); f != it.value().end(); ++f) {
        const std::string key = "cameras." + it.key() + "." + f.key();
        if (!f.value().is_number()) return HttpResponse::Error(400, "invalid_argument", key + ": expected a number");
        const double v = f.value().get<double>();
        if (f.key() == "exposure_s") {
          if (!(v > 0.0 && v <= 1.0)) return HttpResponse::Error(400, "invalid_argument", key + ": must be in (0, 1] s");
          control.exposure_s = v;
        } else if (f.key() == "gain_db") {
          if (!(v >= 0.0 && v <= 48.0)) return HttpResponse::Error(400, "invalid_argument", key + ": must be in [0, 48] dB");
          control.gain_db = v;
        } else {
          return HttpResponse::Error(400, "invalid_argument", key + ": unknown camera setting (exposure_s, gain_db)");
        }
      }
      controls.emplace_back(it.key(), control);
    }
    patch.erase("cameras");
  }
  std::vector<std::string> keys;
  FlattenKeys(patch, "", &keys);
  for (const std::string& key : keys) {
    if (!kLiveKeys.count(key)) {
      return HttpResponse::Error(409, "not_live",
                                 key + " cannot change while the server runs (edit the config file and "
                                       "restart); live settings: hitting plane, detector thresholds, "
                                       "stroke thresholds, camera exposure and gain");
    }
  }
  std::unique_lock<std::mutex> lock(config_mutex);
  Result<AppConfig> patched = config;
  if (!keys.empty()) {
    YAML::Node root;
    try {
      root = YAML::Load(config.text);
    } catch (const YAML::Exception& e) {
      return HttpResponse::Error(500, "internal", e.what());
    }
    if (!root.IsMap()) root = YAML::Node(YAML::NodeType::Map);
    MergeInto(patch, root);
    YAML::Emitter out;
    out << root;
    patched = LoadAppConfigFromText(out.c_str(), "PATCH /api/config", config.base_dir);
    if (!patched.ok()) return HttpResponse::Error(400, "invalid_argument", patched.status().message());
  }
  lock.unlock();
  for (const auto& [camera, control] : controls) {
    const Status status = live->source().SetControl(camera, control);
    if (!status.ok()) return ErrorFrom(status);
  }
  if (!keys.empty()) {
    const Status status = live->Reconfigure(patched->pipeline);
    if (!status.ok()) return ErrorFrom(status);
    SetLogLevel(patched->log_level);
    lock.lock();
    patched->file = config.file;
    config = std::move(*patched);
  } else {
    lock.lock();
  }
  std::vector<std::string> applied = keys;
  for (const auto& [camera, control] : controls) {
    if (control.exposure_s) applied.push_back("cameras." + camera + ".exposure_s");
    if (control.gain_db) applied.push_back("cameras." + camera + ".gain_db");
  }
  return HttpResponse::Json(200, json{{"applied", applied},
                                      {"config", YamlToJson(YAML::Load(FormatAppConfig(config)))}}
                                     .dump());
}

HttpResponse ServerApp::Impl::StartRecording(const HttpRequest& request) {
  Result<json> body = ParseBody(request);
  if (!body.ok()) return BadJson(body.status());
  RecordingRequest r;
  for (auto it = body->begin(); it != body->end(); ++it) {
    const std::string& key = it.key();
    if (key == "images") {
      if (!it.value().is_string() || !ParseRecordImages(it.value().get<std::string>(), &r.images)) {
        return HttpResponse::Error(400, "invalid_argument", "images: expected \"none\", \"preview\" or \"lossless\"");
      }
    } else if (key == "cameras") {
      if (!it.value().is_array()) return HttpResponse::Error(400, "invalid_argument", "cameras: expected a list of camera names");
      for (const json& name : it.value()) {
        if (!name.is_string()) return HttpResponse::Error(400, "invalid_argument", "cameras: expected a list of camera names");
        r.cameras.push_back(name.get<std::string>());
      }
    } else if (key == "image_rate_hz") {
      if (!it.value().is_number()) return HttpResponse::Error(400, "invalid_argument", "image_rate_hz: expected a number");
      r.image_rate_hz = it.value().get<double>();
    } else {
      return HttpResponse::Error(400, "invalid_argument",
                                 "unknown field \"" + key + "\" (images, cameras, image_rate_hz)");
    }
  }
  const Status checked = r.Check();
  if (!checked.ok()) return HttpResponse::Error(400, "invalid_argument", checked.ToString());
  const Rig rig = live->source().rig();
  for (const std::string& name : r.cameras) {
    if (rig.Find(name) == nullptr) return HttpResponse::Error(400, "invalid_argument", "cameras: no camera " + name);
  }
  std::lock_guard<std::mutex> lock(recording_mutex);
  if (recording) {
    return HttpResponse::Error(409, "recording_running",
                               "recording " + recording->recorder().id() + " is running: stop it first");
  }
  std::string dir;
  {
    std::lock_guard<std::mutex> config_lock(config_mutex);
    dir = config.server.recordings_dir;
  }
  const std::string id = NewRecordingId();
  Result<std::unique_ptr<Recorder>> recorder = Recorder::Start(dir, id, r, rig);
  if (!recorder.ok()) return ErrorFrom(recorder.status());
  recording = std::make_shared<RecorderSink>(std::move(recorder).value(), r.images == RecordImages::kPreview);
  live->SetRecorder(recording, r.images == RecordImages::kLossless);
  const RecorderStats stats = recording->recorder().stats();
  PublishRecordingStatus(stats);
  TTV_LOG(INFO) << "recording " << id << " started (" << RecordImagesName(r.images) << " images)";
  HttpResponse out = HttpResponse::Json(201, RecordingJson(stats).dump());
  out.headers.emplace_back("Location", "/api/recordings/" + id);
  return out;
}

HttpResponse ServerApp::Impl::StopRecording(const std::string& id) {
  std::shared_ptr<RecorderSink> stopping_now;
  {
    std::lock_guard<std::mutex> lock(recording_mutex);
    if (!recording || recording->recorder().id() != id) {
      if (finished.count(id)) return HttpResponse::Json(200, RecordingJson(finished[id]).dump());
      return HttpResponse::Error(404, "not_found", "no running recording " + id);
    }
    stopping_now = std::move(recording);
    recording.reset();
  }
  live->SetRecorder(nullptr);
  const Status status = stopping_now->recorder().Stop();
  const RecorderStats stats = stopping_now->recorder().stats();
  {
    std::lock_guard<std::mutex> lock(recording_mutex);
    finished[id] = stats;
  }
  PublishRecordingStatus(stats);
  if (!status.ok()) TTV_LOG(ERROR) << "recording " << id << ": " << status.ToString();
  TTV_LOG(INFO) << "recording " << id << " stopped: " << stats.bytes << " bytes, " << stats.messages << " messages";
  return HttpResponse::Json(200, RecordingJson(stats).dump());
}

HttpResponse ServerApp::Impl::ListRecordings() {
  std::string dir;
  {
    std::lock_guard<std::mutex> lock(config_mutex);
    dir = config.server.recordings_dir;
  }
  json list = json::array();
  std::lock_guard<std::mutex> lock(recording_mutex);
  std::error_code ec;
  std::vector<std::filesystem::path> files;
  for (const auto& entry : std::filesystem::directory_iterator(dir, ec)) {
    if (entry.path().extension() == ".mcap" && entry.is_regular_file()) files.push_back(entry.path());
  }
  std::sort(files.begin(), files.end());
  for (const auto& file : files) {
    const std::string id = file.stem().string();
    if (recording && recording->recorder().id() == id) {
      list.push_back(RecordingJson(recording->recorder().stats()));
    } else if (finished.count(id)) {
      list.push_back(RecordingJson(finished[id]));
    } else {
      RecorderStats stats;
      stats.id = id;
      stats.path = file.string();
      stats.state = RecorderState::kStopped;
      stats.bytes = std::filesystem::file_size(file, ec);
      list.push_back(RecordingJson(stats));
    }
  }
  return HttpResponse::Json(200, json{{"recordings", list}}.dump());
}

ServerApp::ServerApp(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}

ServerApp::~ServerApp() { Stop(); }

Result<std::unique_ptr<ServerApp>> ServerApp::Start(const AppConfig& config) {
  auto impl = std::make_unique<Impl>();
  impl->config = config;
  impl->token = config.server.token;
  if (impl->token.empty()) {
    if (const char* env = std::getenv("TTVISION_TOKEN"); env != nullptr && *env != '\0') impl->token = env;
  }
  if (impl->token.empty()) {
    impl->token = net::RandomToken();
    impl->token_generated = true;
  }
  impl->auth = std::make_unique<net::Authenticator>(impl->token, net::IsLoopback(config.server.host),
                                                    std::chrono::hours(12));
  Result<std::unique_ptr<FrameSource>> source = FrameSource::Create(config.source);
  if (!source.ok()) return source.status().WithPrefix("source");
  LivePipelineOptions live_options;
  live_options.preview_rate_hz = config.server.preview_rate_hz;
  live_options.preview_width = config.server.preview_width;
  live_options.preview_quality = config.server.preview_quality;
  Result<std::optional<Rig>> in_use = CalibrationService::LoadInUse(config.calibration);
  if (!in_use.ok()) return in_use.status();
  Result<std::unique_ptr<LivePipeline>> live =
      LivePipeline::Start(live_options, config.pipeline, std::move(source).value(), &impl->hub, *in_use);
  if (!live.ok()) return live.status().WithPrefix("pipeline");
  impl->live = std::move(live).value();
  if (*in_use) TTV_LOG(INFO) << "calibration: " << config.calibration.file;
  net::Hub* hub = &impl->hub;
  impl->calibration = std::make_unique<CalibrationService>(
      config, impl->live.get(), [hub](std::shared_ptr<const ttvision::v1::Envelope> e) { hub->Publish(std::move(e)); });
  impl->SetServerInfo();
  impl->AddRoutes();

  net::NetOptions net_options;
  net_options.host = config.server.host;
  net_options.port = config.server.port;
  net_options.web_root = ResolveWebRoot(config.server.web_root);
  net_options.threads = config.server.threads;
  net_options.max_body_bytes = static_cast<size_t>(config.server.max_body_bytes);
  net_options.max_ws_message_bytes = static_cast<size_t>(config.server.max_ws_message_bytes);
  net_options.client_queue_bytes = static_cast<size_t>(config.server.client_queue_bytes);
  Result<std::unique_ptr<net::Server>> server =
      net::Server::Start(net_options, &impl->router, &impl->hub, impl->auth.get());
  if (!server.ok()) {
    impl->live->Stop();
    return server.status();
  }
  impl->server = std::move(server).value();
  Impl* p = impl.get();
  impl->status_thread = std::thread([p] { p->StatusLoop(); });
  return std::unique_ptr<ServerApp>(new ServerApp(std::move(impl)));
}

uint16_t ServerApp::port() const { return impl_->server->port(); }
const std::string& ServerApp::token() const { return impl_->token; }
bool ServerApp::token_generated() const { return impl_->token_generated; }

void ServerApp::Stop() {
  {
    std::lock_guard<std::mutex> lock(impl_->status_mutex);
    if (impl_->stopping) return;
    impl_->stopping = true;
    impl_->status_wake.notify_all();
  }
  if (impl_->status_thread.joinable()) impl_->status_thread.join();
  impl_->calibration->Stop();
  // The pipeline first, so that the recording gets everything it processed.
  impl_->live->Stop();
  {
    std::lock_guard<std::mutex> lock(impl_->recording_mutex);
    if (impl_->recording) {
      const std::string id = impl_->recording->recorder().id();
      const Status status = impl_->recording->recorder().Stop();
      const RecorderStats stats = impl_->recording->recorder().stats();
      TTV_LOG(INFO) << "recording " << id << " finalised: " << stats.bytes << " bytes"
                    << (status.ok() ? "" : " (" + status.ToString() + ")");
      impl_->PublishRecordingStatus(stats);
      impl_->recording.reset();
    }
  }
  impl_->server->Stop();
}

}  // namespace ttv
