#include "app/config_service.h"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <mutex>
#include <regex>
#include <set>

#include <nlohmann/json.hpp>
#include <yaml-cpp/yaml.h>

#include "app/rest_body.h"
#include "app/rest_status.h"
#include "core/logging.h"
#include "pipeline/live_pipeline.h"
#include "pipeline/pipeline_config.h"
#include "ttvision/v1/rest.pb.h"

namespace ttv {
namespace {

using json = nlohmann::json;
using net::HttpRequest;
using net::HttpResponse;

const char* kPatchName = "PATCH /api/config";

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
    if (it.value().is_object() && !it.value().empty()) {
      FlattenKeys(it.value(), key, out);
    } else {
      out->push_back(key);
    }
  }
}

// The loader's message without the line of a YAML text the client never saw.
std::string WithoutLine(const std::string& message) {
  static const std::regex kLine(R"(^PATCH /api/config:\d+: )");
  return std::regex_replace(message, kLine, "");
}

HttpResponse Invalid(const std::string& message) { return HttpResponse::Error(400, "invalid_argument", message); }

// The dotted keys PATCH /api/config may change while serving.
const std::vector<std::string>& LiveConfigKeys() {
  static const std::vector<std::string> kKeys = {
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
  return kKeys;
}

}  // namespace

struct ConfigService::Impl {
  mutable std::mutex mutex;  // config
  std::mutex patch_mutex;    // one PATCH at a time
  AppConfig config;
  LivePipeline* live = nullptr;
  std::function<std::string()> calibration_id;

  // Each camera's controls, checked; nothing applied yet.
  Status ReadCameras(const json& cameras, std::vector<std::pair<std::string, CameraControl>>* out) {
    if (!cameras.is_object()) return Status::BadField("cameras", "expected {NAME: {exposure_s, gain_db}}");
    const Rig rig = live->source().rig();
    for (auto it = cameras.begin(); it != cameras.end(); ++it) {
      const std::string prefix = "cameras." + it.key();
      if (rig.Find(it.key()) == nullptr) return Status::BadField(prefix, "no such camera");
      if (!it.value().is_object()) return Status::BadField(prefix, "expected an object {exposure_s, gain_db}");
      ttvision::v1::CameraControlRequest request;
      const Status parsed = JsonToMessage(it.value(), &request);
      if (!parsed.ok()) return Status::Invalid(StrCat(prefix, ": ", parsed.message()));
      CameraControl control;
      if (request.has_exposure_s()) {
        if (!(request.exposure_s() > 0.0 && request.exposure_s() <= 1.0)) {
          return Status::BadField(prefix + ".exposure_s", StrCat("must be in (0, 1] s, got ", request.exposure_s()));
        }
        control.exposure_s = request.exposure_s();
      }
      if (request.has_gain_db()) {
        if (!(request.gain_db() >= 0.0 && request.gain_db() <= 48.0)) {
          return Status::BadField(prefix + ".gain_db", StrCat("must be in [0, 48] dB, got ", request.gain_db()));
        }
        control.gain_db = request.gain_db();
      }
      out->emplace_back(it.key(), control);
    }
    return Status::Ok();
  }

  HttpResponse Patch(const std::string& body_text) {
    std::lock_guard<std::mutex> one_at_a_time(patch_mutex);
    // Valid JSON, an object, finite numbers; the keys are the config loader's to check.
    json patch;
    const Status shape = ParseJsonObject(body_text, &patch);
    if (!shape.ok()) return BodyError(shape);
    std::vector<std::pair<std::string, CameraControl>> controls;
    if (patch.contains("cameras")) {
      const Status read = ReadCameras(patch["cameras"], &controls);
      if (!read.ok()) return Invalid(read.ToString());
      patch.erase("cameras");
    }
    std::vector<std::string> keys;
    FlattenKeys(patch, "", &keys);
    const std::vector<std::string>& live_keys = LiveConfigKeys();
    std::vector<std::string> not_live;
    for (const std::string& key : keys) {
      if (std::find(live_keys.begin(), live_keys.end(), key) == live_keys.end()) not_live.push_back(key);
    }
    Result<AppConfig> patched = Status::Invalid("not read");
    {
      std::lock_guard<std::mutex> lock(mutex);
      patched = config;
      if (!keys.empty()) {
        YAML::Node root;
        try {
          root = YAML::Load(config.text);
        } catch (const YAML::Exception&) {
          root = YAML::Node(YAML::NodeType::Map);
        }
        if (!root.IsMap()) root = YAML::Node(YAML::NodeType::Map);
        MergeInto(patch, root);
        YAML::Emitter out;
        out << root;
        patched = LoadAppConfigFromText(out.c_str(), kPatchName, config.base_dir);
      }
    }
    // The loader names unknown keys, wrong types and values out of range; a key that exists but is
    // not live is a 409 whatever else the loader says of it.
    if (!patched.ok() && (not_live.empty() || patched.status().message().find("unknown key") != std::string::npos)) {
      return Invalid(WithoutLine(patched.status().message()));
    }
    if (!not_live.empty()) {
      return HttpResponse::Error(409, "not_live",
                                 not_live.front() +
                                     " cannot change while the server runs (edit the config file and restart); "
                                     "live settings: hitting plane, detector thresholds, stroke thresholds, camera "
                                     "exposure and gain");
    }
    if (!keys.empty()) {
      const Status updated = live->UpdateLive(patched->pipeline);
      if (!updated.ok()) return Invalid(WithoutLine(updated.ToString()));
      SetLogLevel(patched->log_level);
    }
    std::vector<std::string> applied = keys;
    for (const auto& [camera, control] : controls) {
      const Status status = live->source().SetControl(camera, control);
      if (!status.ok()) return ErrorFrom(status);
      if (control.exposure_s) applied.push_back("cameras." + camera + ".exposure_s");
      if (control.gain_db) applied.push_back("cameras." + camera + ".gain_db");
    }
    std::lock_guard<std::mutex> lock(mutex);
    if (!keys.empty()) {
      patched->file = config.file;
      config = std::move(*patched);
    }
    return HttpResponse::Json(200, json{{"applied", applied},
                                        {"config", YamlToJson(YAML::Load(FormatAppConfig(config)))}}
                                       .dump());
  }

  HttpResponse GetRig() const {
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
    {
      std::lock_guard<std::mutex> lock(mutex);
      std::error_code ec;
      source_calibration = std::filesystem::exists(config.calibration.file, ec) ? config.calibration.file
                           : config.source.type == SourceType::kSim ? "simulated rig preset " + config.source.rig
                           : config.source.rig.ends_with(".yaml")   ? config.source.rig
                                                                    : config.source.path;
    }
    return HttpResponse::Json(200, json{{"frame_rate", rig.frame_rate},
                                        {"frame", "table"},
                                        {"calibration", source_calibration},
                                        {"calibration_id", calibration_id()},
                                        {"cameras", cameras}}
                                       .dump());
  }

  HttpResponse SwitchScenario(const HttpRequest& request) {
    ttvision::v1::ScenarioRequest body;
    const Status parsed = ParseRequestBody(request, &body);
    if (!parsed.ok()) return BodyError(parsed);
    if (body.scenario().empty()) return Invalid("scenario: a scenario name or file is required");
    if (body.scenario().size() > 1024 ||
        std::any_of(body.scenario().begin(), body.scenario().end(), [](char c) { return static_cast<unsigned char>(c) < 0x20; })) {
      return Invalid("scenario: must be a name or a path of printable characters, at most 1024");
    }
    if (body.has_seed() && body.seed() < 0) return Invalid(StrCat("seed: must be an integer >= 0, got ", body.seed()));
    const int64_t seed = body.has_seed() ? body.seed() : 1;
    const Status status = live->source().SwitchScenario(body.scenario(), seed);
    // Any source but the simulated rig: 409; a scenario that cannot be read: the client's error.
    if (!status.ok()) {
      return status.code() == StatusCode::kFailedPrecondition ? ErrorFrom(status) : Invalid(status.ToString());
    }
    return HttpResponse::Json(202, json{{"scenario", body.scenario()}, {"seed", seed}, {"state", "switching"}}.dump());
  }

  HttpResponse SimulateOutage(const HttpRequest& request) {
    ttvision::v1::OutageRequest body;
    const Status parsed = ParseRequestBody(request, &body);
    if (!parsed.ok()) return BodyError(parsed);
    if (body.camera().empty()) return Invalid("camera: a rig camera's name is required");
    const Status status = live->source().SimulateOutage(body.camera(), body.seconds());
    if (!status.ok()) {
      return status.code() == StatusCode::kFailedPrecondition || status.code() == StatusCode::kNotFound
                 ? ErrorFrom(status)
                 : Invalid(status.ToString());
    }
    return HttpResponse::Json(202, json{{"camera", body.camera()}, {"seconds", body.seconds()}, {"state", "dark"}}.dump());
  }
};

ConfigService::ConfigService(const AppConfig& config, LivePipeline* live, std::function<std::string()> calibration_id)
    : impl_(std::make_unique<Impl>()) {
  impl_->config = config;
  impl_->live = live;
  impl_->calibration_id = std::move(calibration_id);
}

ConfigService::~ConfigService() = default;

void ConfigService::AddRoutes(net::Router* router) {
  Impl* impl = impl_.get();
  router->Add("GET", "/api/config", [impl](const HttpRequest&) {
    std::lock_guard<std::mutex> lock(impl->mutex);
    return HttpResponse::Json(200, YamlToJson(YAML::Load(FormatAppConfig(impl->config))).dump());
  });
  // Camera controls are GenICam writes: off the network thread, as the whole PATCH.
  router->AddSlow("PATCH", "/api/config", [impl](const HttpRequest& r) { return impl->Patch(r.body); });
  router->Add("GET", "/api/rig", [impl](const HttpRequest&) { return impl->GetRig(); });
  // Reads the scenario file: off the network thread (the scene itself builds in the background).
  router->AddSlow("POST", "/api/sim/scenario", [impl](const HttpRequest& r) { return impl->SwitchScenario(r); });
  router->Add("POST", "/api/sim/outage", [impl](const HttpRequest& r) { return impl->SimulateOutage(r); });
}

}  // namespace ttv
