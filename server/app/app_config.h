// The server's configuration file (config/ttvision.yaml) mapped onto Options structs. Each later
// module adds its own section; every key is optional and the defaults live here.
#pragma once

#include <string>

#include "core/logging.h"
#include "calib/session.h"
#include "capture/frame_source.h"
#include "core/config_reader.h"
#include "core/status.h"
#include "pipeline/pipeline.h"

namespace ttv {

struct ServerOptions {
  // Address to listen on. Loopback: GETs are open and POST/PATCH/DELETE need the token; any
  // other address: every endpoint, /ws and downloads included, needs it (or the session cookie).
  std::string host = "127.0.0.1";
  int port = 8080;                    // HTTP and WebSocket port; 0 picks a free one
  std::string web_root = "web/dist";  // the dashboard's built files
  // Control token; empty: the TTVISION_TOKEN environment variable, else one is generated at
  // start and printed once.
  std::string token;
  std::string recordings_dir = "recordings";  // where recordings are written
  int threads = 1;                    // network threads
  int max_body_bytes = 64 * 1024;     // REST request bodies; larger: 413
  int max_ws_message_bytes = 4096;    // inbound WebSocket messages; larger closes that client
  int client_queue_bytes = 1 << 20;   // per client and topic; older stream messages are dropped
  double client_max_lag_s = 2.0;      // stream messages waiting longer for a slow client are dropped
  double client_ping_interval_s = 0.1;  // the server's pings measuring each client's lag (0: off)
  // Open connections at most: beyond it the longest-waiting idle or slow HTTP connection is
  // closed to make room (or the new one, when all are busy); status network.* counts them.
  int max_connections = 256;
  double read_timeout_s = 30.0;       // a request must arrive whole within this
  double preview_rate_hz = 5.0;       // JPEG camera previews (topic preview)
  // Status reports the cameras' clocks in sync while frame sets spread at most this, s.
  double max_sync_spread_s = 0.001;
  int preview_width = 320;            // pixels
  int preview_quality = 70;           // JPEG quality, 1..100
  double status_interval_s = 1.0;     // /status every this

  Status Check() const;
};

// The `calibration` section: where the calibration in use lives and the defaults of new
// sessions (POST /api/calibration may override mode, board, cameras and the view targets).
struct CalibrationConfig {
  // The calibration in use (rig.yaml), relative to the working folder. Apply writes it
  // atomically and keeps the one before as FILE.prev (POST /api/calibration/rollback). When it
  // exists at start, the pipeline runs on it instead of the source's own calibration.
  std::string file = "calibration/rig.yaml";
  calib::SessionOptions session;

  Status Check() const;
};

struct AppConfig {
  std::string file;                  // where it was read from (empty: built-in defaults)
  std::string text;                  // the file's YAML as read (live changes are merged into it)
  std::string base_dir;              // relative paths in it are relative to this
  LogLevel log_level = LogLevel::kInfo;
  ServerOptions server;
  SourceOptions source;
  PipelineOptions pipeline;  // the `ball` section (pipeline/pipeline_config.h)
  CalibrationConfig calibration;
};

// A board from a config section or a REST body's keys: type (checkerboard | charuco), columns,
// rows, square_m, marker_m, dictionary.
void ReadBoardSpec(ConfigSection section, calib::BoardSpec* board);

// Reads and checks a config file. Errors are one line: "FILE:LINE: key.path: reason".
Result<AppConfig> LoadAppConfig(const std::string& path);
// The same from YAML text; `name` stands for the file in errors, `base_dir` resolves its paths.
Result<AppConfig> LoadAppConfigFromText(const std::string& text, const std::string& name,
                                        const std::string& base_dir);
// The effective configuration as YAML, secrets redacted.
std::string FormatAppConfig(const AppConfig& config);

}  // namespace ttv
