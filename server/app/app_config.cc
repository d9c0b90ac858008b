#include "app/app_config.h"

#include <filesystem>

#include <yaml-cpp/yaml.h>

#include "core/config_reader.h"
#include "core/file_util.h"
#include "pipeline/pipeline_config.h"

namespace ttv {

Status ServerOptions::Check() const {
  if (host.empty()) return Status::BadField("host", "must not be empty");
  TTV_OPTION_GE(port, 0);  // 0: a free one (ServerApp::port() says which)
  TTV_OPTION_LE(port, 65535);
  if (recordings_dir.empty()) return Status::BadField("recordings_dir", "must not be empty");
  TTV_OPTION_GE(threads, 1);
  TTV_OPTION_LE(threads, 16);
  TTV_OPTION_GE(max_body_bytes, 1024);
  TTV_OPTION_GE(max_ws_message_bytes, 256);
  TTV_OPTION_GE(client_queue_bytes, 64 * 1024);
  TTV_OPTION_GT(client_max_lag_s, 0.0);
  TTV_OPTION_LE(client_max_lag_s, 3600.0);
  TTV_OPTION_GE(client_ping_interval_s, 0.0);
  TTV_OPTION_LE(client_ping_interval_s, 60.0);
  TTV_OPTION_GE(max_connections, 4);
  TTV_OPTION_LE(max_connections, 100000);
  TTV_OPTION_GT(read_timeout_s, 0.0);
  TTV_OPTION_LE(read_timeout_s, 3600.0);
  TTV_OPTION_GT(preview_rate_hz, 0.0);
  TTV_OPTION_LE(preview_rate_hz, 60.0);
  TTV_OPTION_GT(max_sync_spread_s, 0.0);
  TTV_OPTION_GE(preview_width, 32);
  TTV_OPTION_GE(preview_quality, 1);
  TTV_OPTION_LE(preview_quality, 100);
  TTV_OPTION_GT(status_interval_s, 0.0);
  return Status::Ok();
}

Result<AppConfig> LoadAppConfig(const std::string& path) {
  Result<std::string> text = ReadFileToString(path);
  if (!text.ok()) return text.status();
  return LoadAppConfigFromText(*text, path, std::filesystem::path(path).parent_path().string());
}

Result<AppConfig> LoadAppConfigFromText(const std::string& text, const std::string& name,
                                        const std::string& base_dir) {
  Result<ConfigReader> reader = ConfigReader::FromString(text, name);
  if (!reader.ok()) return reader.status();
  AppConfig config;
  config.file = name;
  config.text = text;
  config.base_dir = base_dir;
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
  server.Get("recordings_dir", &config.server.recordings_dir);
  server.Get("threads", &config.server.threads);
  server.Get("max_body_bytes", &config.server.max_body_bytes);
  server.Get("max_ws_message_bytes", &config.server.max_ws_message_bytes);
  server.Get("client_queue_bytes", &config.server.client_queue_bytes);
  server.Get("client_max_lag_s", &config.server.client_max_lag_s);
  server.Get("client_ping_interval_s", &config.server.client_ping_interval_s);
  server.Get("max_connections", &config.server.max_connections);
  server.Get("read_timeout_s", &config.server.read_timeout_s);
  server.Get("preview_rate_hz", &config.server.preview_rate_hz);
  server.Get("max_sync_spread_s", &config.server.max_sync_spread_s);
  server.Get("preview_width", &config.server.preview_width);
  server.Get("preview_quality", &config.server.preview_quality);
  server.Get("status_interval_s", &config.server.status_interval_s);
  server.Check(config.server.Check());

  ConfigSection source = root.Section("source");
  source.GetEnum("type", kSourceTypes, &config.source.type);
  source.Get("scenario", &config.source.scenario);
  source.Get("rig", &config.source.rig);
  source.Get("path", &config.source.path);
  source.Get("seed", &config.source.seed);
  source.Get("image_width", &config.source.image_width);
  source.Get("image_height", &config.source.image_height);
  source.Get("frame_rate", &config.source.frame_rate);
  source.Get("realtime", &config.source.realtime);
  source.Get("loop", &config.source.loop);
  for (ConfigSection camera : source.List("cameras")) {
    AravisCameraOptions c;
    camera.Get("name", &c.name);
    camera.Get("address", &c.address);
    camera.Get("serial", &c.serial);
    camera.Get("device_id", &c.device_id);
    camera.Get("pixel_format", &c.pixel_format);
    camera.Get("exposure_s", &c.exposure_s);
    camera.Get("gain_db", &c.gain_db);
    camera.Get("frame_rate", &c.frame_rate);
    camera.Get("trigger", &c.trigger);
    camera.Get("packet_size", &c.packet_size);
    camera.Get("buffers", &c.buffers);
    camera.Get("roi_x", &c.roi_x);
    camera.Get("roi_y", &c.roi_y);
    camera.Get("roi_width", &c.roi_width);
    camera.Get("roi_height", &c.roi_height);
    camera.Get("binning", &c.binning);
    camera.Check(c.Check());
    config.source.cameras.push_back(std::move(c));
  }
  // Paths in the config are relative to its file.
  if (config.source.rig.ends_with(".yaml")) config.source.rig = PathRelativeTo(base_dir, config.source.rig);
  if (!config.source.path.empty()) config.source.path = PathRelativeTo(base_dir, config.source.path);
  source.Check(config.source.Check());
  ReadPipelineOptions(root.Section("ball"), base_dir, &config.pipeline);
  ReadRacketStageOptions(root.Section("racket"), &config.pipeline.racket);
  ReadStrokeStageOptions(root.Section("stroke"), base_dir, &config.pipeline.stroke);

  ConfigSection calibration = root.Section("calibration");
  calibration.Get("file", &config.calibration.file);
  calib::SessionOptions& session = config.calibration.session;
  calibration.Get("max_rms_px", &session.max_rms_px);
  calibration.Get("time_limit_s", &session.time_limit_s);
  calibration.Get("auto_capture", &session.auto_capture);
  calibration.Get("intrinsics_views", &session.intrinsics_views);
  calibration.Get("intrinsics_coverage", &session.intrinsics_coverage);
  calibration.Get("extrinsics_views", &session.extrinsics_views);
  calibration.Get("table_views", &session.table_views);
  calibration.Get("still_px", &session.still_px);
  ReadBoardSpec(calibration.Section("board"), &session.board);
  std::vector<ConfigSection> placements = calibration.List("placements");
  if (!placements.empty()) session.placements.clear();
  for (ConfigSection placement : placements) {
    calib::TablePlacement p;
    placement.Get("x_m", &p.x_m);
    placement.Get("y_m", &p.y_m);
    placement.Get("yaw_deg", &p.yaw_deg);
    placement.Get("thickness_m", &p.thickness_m);
    session.placements.push_back(p);
  }
  calibration.Check(config.calibration.Check());

  TTV_RETURN_IF_ERROR(reader->Finish());
  return config;
}

void ReadBoardSpec(ConfigSection section, calib::BoardSpec* board) {
  section.GetEnum("type", {{"checkerboard", calib::BoardKind::kCheckerboard}, {"charuco", calib::BoardKind::kCharuco}},
                  &board->kind);
  section.Get("columns", &board->columns);
  section.Get("rows", &board->rows);
  section.Get("square_m", &board->square_m);
  section.Get("marker_m", &board->marker_m);
  section.Get("dictionary", &board->dictionary);
}

Status CalibrationConfig::Check() const {
  if (file.empty()) return Status::BadField("file", "must not be empty");
  return session.Check();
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
  out << YAML::Key << "recordings_dir" << YAML::Value << config.server.recordings_dir;
  out << YAML::Key << "threads" << YAML::Value << config.server.threads;
  out << YAML::Key << "max_body_bytes" << YAML::Value << config.server.max_body_bytes;
  out << YAML::Key << "max_ws_message_bytes" << YAML::Value << config.server.max_ws_message_bytes;
  out << YAML::Key << "client_queue_bytes" << YAML::Value << config.server.client_queue_bytes;
  out << YAML::Key << "client_max_lag_s" << YAML::Value << config.server.client_max_lag_s;
  out << YAML::Key << "client_ping_interval_s" << YAML::Value << config.server.client_ping_interval_s;
  out << YAML::Key << "max_connections" << YAML::Value << config.server.max_connections;
  out << YAML::Key << "read_timeout_s" << YAML::Value << config.server.read_timeout_s;
  out << YAML::Key << "preview_rate_hz" << YAML::Value << config.server.preview_rate_hz;
  out << YAML::Key << "max_sync_spread_s" << YAML::Value << config.server.max_sync_spread_s;
  out << YAML::Key << "preview_width" << YAML::Value << config.server.preview_width;
  out << YAML::Key << "preview_quality" << YAML::Value << config.server.preview_quality;
  out << YAML::Key << "status_interval_s" << YAML::Value << config.server.status_interval_s;
  out << YAML::EndMap;
  out << YAML::Key << "source" << YAML::Value << YAML::BeginMap;
  out << YAML::Key << "type" << YAML::Value << std::string(SourceTypeName(config.source.type));
  out << YAML::Key << "scenario" << YAML::Value << config.source.scenario;
  out << YAML::Key << "rig" << YAML::Value << config.source.rig;
  out << YAML::Key << "path" << YAML::Value << config.source.path;
  out << YAML::Key << "seed" << YAML::Value << config.source.seed;
  out << YAML::Key << "image_width" << YAML::Value << config.source.image_width;
  out << YAML::Key << "image_height" << YAML::Value << config.source.image_height;
  out << YAML::Key << "frame_rate" << YAML::Value << config.source.frame_rate;
  out << YAML::Key << "realtime" << YAML::Value << config.source.realtime;
  out << YAML::Key << "loop" << YAML::Value << config.source.loop;
  if (!config.source.cameras.empty()) {
    out << YAML::Key << "cameras" << YAML::Value << YAML::BeginSeq;
    for (const AravisCameraOptions& c : config.source.cameras) {
      out << YAML::BeginMap;
      out << YAML::Key << "name" << YAML::Value << c.name;
      if (!c.address.empty()) out << YAML::Key << "address" << YAML::Value << c.address;
      if (!c.serial.empty()) out << YAML::Key << "serial" << YAML::Value << c.serial;
      if (!c.device_id.empty()) out << YAML::Key << "device_id" << YAML::Value << c.device_id;
      out << YAML::Key << "pixel_format" << YAML::Value << c.pixel_format;
      out << YAML::Key << "exposure_s" << YAML::Value << c.exposure_s;
      out << YAML::Key << "gain_db" << YAML::Value << c.gain_db;
      out << YAML::Key << "frame_rate" << YAML::Value << c.frame_rate;
      out << YAML::Key << "trigger" << YAML::Value << c.trigger;
      out << YAML::Key << "packet_size" << YAML::Value << c.packet_size;
      out << YAML::Key << "buffers" << YAML::Value << c.buffers;
      out << YAML::Key << "roi_x" << YAML::Value << c.roi_x;
      out << YAML::Key << "roi_y" << YAML::Value << c.roi_y;
      out << YAML::Key << "roi_width" << YAML::Value << c.roi_width;
      out << YAML::Key << "roi_height" << YAML::Value << c.roi_height;
      out << YAML::Key << "binning" << YAML::Value << c.binning;
      out << YAML::EndMap;
    }
    out << YAML::EndSeq;
  }
  out << YAML::EndMap;
  const PipelineOptions& p = config.pipeline;
  out << YAML::Key << "ball" << YAML::Value << YAML::BeginMap;
  out << YAML::Key << "roi" << YAML::Value << p.ball_roi;
  out << YAML::Key << "threads" << YAML::Value << p.threads;
  out << YAML::Key << "detector" << YAML::Value << YAML::BeginMap;
  out << YAML::Key << "method" << YAML::Value
      << (p.detector.method == ball::DetectionMethod::kMotion ? "motion" : "background");
  out << YAML::Key << "colour" << YAML::Value << (p.detector.colour == ball::BallColour::kOrange ? "orange" : "white");
  out << YAML::Key << "motion_min_contrast" << YAML::Value << p.detector.motion_min_contrast;
  out << YAML::Key << "colour_space" << YAML::Value
      << (p.detector.colour_space == ball::ColourSpace::kYCbCr ? "ycbcr" : "hsv");
  out << YAML::Key << "centre_method" << YAML::Value << std::string(ball::CentreMethodName(p.detector.centre_method));
  out << YAML::Key << "shadow_correction" << YAML::Value << p.detector.shadow_correction;
  const ball::BallDetectorOptions& d = p.detector;
  out << YAML::Key << "cr_min" << YAML::Value << d.cr_min;
  out << YAML::Key << "chroma_ratio" << YAML::Value << d.chroma_ratio;
  out << YAML::Key << "min_saturation" << YAML::Value << d.min_saturation;
  out << YAML::Key << "y_min" << YAML::Value << d.y_min;
  out << YAML::Key << "white_chroma_max" << YAML::Value << d.white_chroma_max;
  out << YAML::Key << "hue_min_deg" << YAML::Value << d.hue_min_deg;
  out << YAML::Key << "hue_max_deg" << YAML::Value << d.hue_max_deg;
  out << YAML::Key << "hsv_saturation_min" << YAML::Value << d.hsv_saturation_min;
  out << YAML::Key << "value_min" << YAML::Value << d.value_min;
  out << YAML::Key << "min_radius_px" << YAML::Value << d.min_radius_px;
  out << YAML::Key << "max_radius_px" << YAML::Value << d.max_radius_px;
  out << YAML::Key << "min_score" << YAML::Value << d.min_score;
  out << YAML::EndMap;
  out << YAML::Key << "monocular" << YAML::Value << YAML::BeginMap;
  out << YAML::Key << "enabled" << YAML::Value << p.monocular.enabled;
  out << YAML::Key << "before_s" << YAML::Value << p.monocular.before_s;
  out << YAML::Key << "after_s" << YAML::Value << p.monocular.after_s;
  out << YAML::Key << "max_rms_px" << YAML::Value << p.monocular.max_rms_px;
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
  out << YAML::Key << "forecast" << YAML::Value << YAML::BeginMap;
  out << YAML::Key << "path_horizon_s" << YAML::Value << p.tracker.forecast.path_horizon_s;
  out << YAML::Key << "hitting_plane_x" << YAML::Value << p.tracker.forecast.hitting_plane_x;
  out << YAML::EndMap;
  out << YAML::EndMap;
  out << YAML::EndMap;
  const RacketStageOptions& r = p.racket;
  out << YAML::Key << "racket" << YAML::Value << YAML::BeginMap;
  out << YAML::Key << "enabled" << YAML::Value << r.enabled;
  out << YAML::Key << "roi" << YAML::Value << r.roi;
  out << YAML::Key << "detector" << YAML::Value << YAML::BeginMap;
  out << YAML::Key << "rubber_hue_deg" << YAML::Value << r.detector.rubber_hue_deg;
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
  out << YAML::Key << "ball_contact_distance_m" << YAML::Value << st.classifier.ball_contact_distance_m;
  out << YAML::EndMap;
  out << YAML::EndMap;
  return std::string(out.c_str()) + "\n";
}

}  // namespace ttv
