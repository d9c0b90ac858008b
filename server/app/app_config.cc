#include "app/app_config.h"

#include <filesystem>

#include <yaml-cpp/yaml.h>

#include "core/config_reader.h"
#include "pipeline/pipeline_config.h"

namespace ttv {

Status ServerOptions::Check() const {
  if (host.empty()) return Status::BadField("host", "must not be empty");
  TTV_OPTION_GE(port, 1);
  TTV_OPTION_LE(port, 65535);
  return Status::Ok();
}

std::string_view SourceTypeName(SourceType type) {
  switch (type) {
    case SourceType::kSim: return "sim";
    case SourceType::kDataset: return "dataset";
    case SourceType::kAravis: return "aravis";
    case SourceType::kVideo: return "video";
    case SourceType::kImages: return "images";
    case SourceType::kReplay: return "replay";
  }
  return "sim";
}

Status SourceOptions::Check() const {
  if (type == SourceType::kSim) {
    if (scenario.empty()) return Status::BadField("scenario", "must not be empty for type sim");
    if (rig.empty()) return Status::BadField("rig", "must not be empty for type sim");
  } else if (type != SourceType::kAravis && path.empty()) {
    return Status::BadField("path", StrCat("is required for type ", SourceTypeName(type)));
  }
  TTV_OPTION_GE(seed, 0);
  TTV_OPTION_GE(image_width, 64);
  TTV_OPTION_GE(image_height, 48);
  if (image_width * 4 != image_height * 5) {
    return Status::BadField("image_width", StrCat("the simulated rig is 5:4, got ", image_width,
                                                  "x", image_height));
  }
  return Status::Ok();
}

Result<AppConfig> LoadAppConfig(const std::string& path) {
  Result<ConfigReader> reader = ConfigReader::FromFile(path);
  if (!reader.ok()) return reader.status();
  AppConfig config;
  config.file = path;
  ConfigSection root = reader->Root();

  root.GetEnum("log_level",
               {{"trace", LogLevel::kTrace},
                {"debug", LogLevel::kDebug},
                {"info", LogLevel::kInfo},
                {"warning", LogLevel::kWarning},
                {"error", LogLevel::kError},
                {"off", LogLevel::kOff}},
               &config.log_level);

  ConfigSection server = root.Section("server");
  server.Get("host", &config.server.host);
  server.Get("port", &config.server.port);
  server.Get("web_root", &config.server.web_root);
  server.Get("token", &config.server.token);
  server.Check(config.server.Check());

  ConfigSection source = root.Section("source");
  source.GetEnum("type",
                 {{"sim", SourceType::kSim},
                  {"dataset", SourceType::kDataset},
                  {"aravis", SourceType::kAravis},
                  {"video", SourceType::kVideo},
                  {"images", SourceType::kImages},
                  {"replay", SourceType::kReplay}},
                 &config.source.type);
  source.Get("scenario", &config.source.scenario);
  source.Get("rig", &config.source.rig);
  source.Get("path", &config.source.path);
  source.Get("seed", &config.source.seed);
  source.Get("image_width", &config.source.image_width);
  source.Get("image_height", &config.source.image_height);
  source.Check(config.source.Check());
  ReadPipelineOptions(root.Section("ball"), std::filesystem::path(path).parent_path().string(),
                      &config.pipeline);
  ReadRacketStageOptions(root.Section("racket"), &config.pipeline.racket);
  ReadStrokeStageOptions(root.Section("stroke"), std::filesystem::path(path).parent_path().string(),
                         &config.pipeline.stroke);

  TTV_RETURN_IF_ERROR(reader->Finish());
  return config;
}

std::string FormatAppConfig(const AppConfig& config) {
  static constexpr const char* kLevels[] = {"trace", "debug", "info", "warning", "error", "off"};
  YAML::Emitter out;
  out.SetDoublePrecision(6);
  out << YAML::BeginMap;
  out << YAML::Key << "log_level" << YAML::Value
      << kLevels[static_cast<int>(config.log_level)];
  out << YAML::Key << "server" << YAML::Value << YAML::BeginMap;
  out << YAML::Key << "host" << YAML::Value << config.server.host;
  out << YAML::Key << "port" << YAML::Value << config.server.port;
  out << YAML::Key << "web_root" << YAML::Value << config.server.web_root;
  out << YAML::Key << "token" << YAML::Value
      << (config.server.token.empty() ? "" : "<redacted>");
  out << YAML::EndMap;
  out << YAML::Key << "source" << YAML::Value << YAML::BeginMap;
  out << YAML::Key << "type" << YAML::Value << std::string(SourceTypeName(config.source.type));
  out << YAML::Key << "scenario" << YAML::Value << config.source.scenario;
  out << YAML::Key << "rig" << YAML::Value << config.source.rig;
  out << YAML::Key << "path" << YAML::Value << config.source.path;
  out << YAML::Key << "seed" << YAML::Value << config.source.seed;
  out << YAML::Key << "image_width" << YAML::Value << config.source.image_width;
  out << YAML::Key << "image_height" << YAML::Value << config.source.image_height;
  out << YAML::EndMap;
  const PipelineOptions& p = config.pipeline;
  out << YAML::Key << "ball" << YAML::Value << YAML::BeginMap;
  out << YAML::Key << "roi" << YAML::Value << p.ball_roi;
  out << YAML::Key << "threads" << YAML::Value << p.threads;
  out << YAML::Key << "detector" << YAML::Value << YAML::BeginMap;
  out << YAML::Key << "colour" << YAML::Value << (p.detector.colour == ball::BallColour::kOrange ? "orange" : "white");
  out << YAML::Key << "colour_space" << YAML::Value
      << (p.detector.colour_space == ball::ColourSpace::kYCbCr ? "ycbcr" : "hsv");
  out << YAML::Key << "centre_method" << YAML::Value << std::string(ball::CentreMethodName(p.detector.centre_method));
  out << YAML::Key << "shadow_correction" << YAML::Value << p.detector.shadow_correction;
  out << YAML::EndMap;
  out << YAML::Key << "fusion" << YAML::Value << YAML::BeginMap;
  out << YAML::Key << "pixel_sigma" << YAML::Value << p.fusion.pixel_sigma;
  out << YAML::Key << "max_reprojection_px" << YAML::Value << p.fusion.max_reprojection_px;
  out << YAML::EndMap;
  out << YAML::Key << "tracker" << YAML::Value << YAML::BeginMap;
  out << YAML::Key << "bounce_model" << YAML::Value << ball::BounceModelName(p.tracker.model.bounce_model);
  out << YAML::Key << "table_restitution" << YAML::Value << p.tracker.model.table.restitution;
  out << YAML::Key << "table_friction" << YAML::Value << p.tracker.model.table.friction;
  out << YAML::Key << "drag_kd" << YAML::Value << p.tracker.model.aero.drag_kd;
  out << YAML::Key << "magnus_km" << YAML::Value << p.tracker.model.aero.magnus_km;
  out << YAML::Key << "hitting_plane_x" << YAML::Value << p.tracker.forecast.hitting_plane_x;
  out << YAML::EndMap;
  out << YAML::EndMap;
  const RacketStageOptions& r = p.racket;
  out << YAML::Key << "racket" << YAML::Value << YAML::BeginMap;
  out << YAML::Key << "enabled" << YAML::Value << r.enabled;
  out << YAML::Key << "roi" << YAML::Value << r.roi;
  out << YAML::Key << "detector" << YAML::Value << YAML::BeginMap;
  out << YAML::Key << "hue_half_width_deg" << YAML::Value << r.detector.hue_half_width_deg;
  out << YAML::Key << "saturation_min" << YAML::Value << r.detector.saturation_min;
  out << YAML::Key << "value_min" << YAML::Value << r.detector.value_min;
  out << YAML::Key << "fit" << YAML::Value << std::string(racket::EllipseFitName(r.detector.fit));
  out << YAML::Key << "bucket_fill" << YAML::Value << r.detector.bucket_fill;
  out << YAML::EndMap;
  out << YAML::Key << "pose" << YAML::Value << YAML::BeginMap;
  out << YAML::Key << "rubber_semi_along_m" << YAML::Value << r.pose.rubber_semi_along_m;
  out << YAML::Key << "rubber_semi_across_m" << YAML::Value << r.pose.rubber_semi_across_m;
  out << YAML::Key << "refine" << YAML::Value << r.pose.refine;
  out << YAML::Key << "max_rms_px" << YAML::Value << r.pose.max_rms_px;
  out << YAML::EndMap;
  out << YAML::Key << "tracker" << YAML::Value << YAML::BeginMap;
  out << YAML::Key << "jerk_psd" << YAML::Value << r.tracker.jerk_psd;
  out << YAML::Key << "normal_accel_psd" << YAML::Value << r.tracker.normal_accel_psd;
  out << YAML::Key << "max_coast_s" << YAML::Value << r.tracker.max_coast_s;
  out << YAML::EndMap;
  out << YAML::EndMap;
  const StrokeStageOptions& st = p.stroke;
  out << YAML::Key << "stroke" << YAML::Value << YAML::BeginMap;
  out << YAML::Key << "enabled" << YAML::Value << st.enabled;
  out << YAML::Key << "model_path" << YAML::Value << st.model_path;
  out << YAML::Key << "gate_path" << YAML::Value << st.gate_path;
  out << YAML::Key << "gate_threshold" << YAML::Value << st.classifier.gate_threshold;
  out << YAML::Key << "min_interval_s" << YAML::Value << st.classifier.min_interval_s;
  out << YAML::EndMap;
  out << YAML::EndMap;
  return std::string(out.c_str()) + "\n";
}

}  // namespace ttv
