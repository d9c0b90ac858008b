// The server's configuration file (config/ttvision.yaml) mapped onto Options structs. Each later
// module adds its own section; every key is optional and the defaults live here.
#pragma once

#include <string>

#include "core/logging.h"
#include "core/status.h"
#include "pipeline/pipeline.h"

namespace ttv {

struct ServerOptions {
  std::string host = "0.0.0.0";   // address to listen on
  int port = 8080;                // HTTP and WebSocket port
  std::string web_root = "web/dist";  // the dashboard's built files
  std::string token;              // control-endpoint token; empty: generated at start and logged

  Status Check() const;
};

enum class SourceType { kSim, kDataset, kAravis, kVideo, kImages, kReplay };
std::string_view SourceTypeName(SourceType type);

struct SourceOptions {
  SourceType type = SourceType::kSim;
  std::string scenario = "rally";  // simulated rig: scenario name or file
  std::string rig = "corners4";    // simulated rig preset name, or a rig.yaml path
  std::string path;                // dataset folder, video, image folder or recording
  int64_t seed = 1;                // simulator seed
  // Simulated rig image size. 480x384 keeps the live simulator at about 17 % of two cores at
  // 150 fps (~1.2 ms per 4-camera frame set), leaving the rest to the pipeline.
  int image_width = 480;
  int image_height = 384;

  Status Check() const;
};

struct AppConfig {
  std::string file;                  // where it was read from (empty: built-in defaults)
  LogLevel log_level = LogLevel::kInfo;
  ServerOptions server;
  SourceOptions source;
  PipelineOptions pipeline;  // the `ball` section (pipeline/pipeline_config.h)
};

// Reads and checks a config file. Errors are one line: "FILE:LINE: key.path: reason".
Result<AppConfig> LoadAppConfig(const std::string& path);
// The effective configuration as YAML, secrets redacted.
std::string FormatAppConfig(const AppConfig& config);

}  // namespace ttv
