// serve, config and version.
#include <algorithm>
#include <csignal>
#include <cstdlib>
#include <filesystem>
#include <pthread.h>
#include <iostream>
#include <thread>
#if defined(__GLIBC__)
#include <malloc.h>
#endif

#include "app/app_config.h"
#include "app/cli.h"
#include "app/commands.h"
#include "app/server_app.h"
#include "core/rig.h"

#ifndef TTV_VERSION
#define TTV_VERSION "0.0.0"
#endif

namespace ttv {
namespace {

constexpr int kSchemaVersion = 1;  // ttvision.v1
constexpr char kDefaultConfig[] = "config/ttvision.yaml";

// --config FILE, else config/ttvision.yaml when it exists, else the built-in defaults.
Result<AppConfig> ResolveConfig(const ArgParser& parser) {
  if (parser.Has("config")) return LoadAppConfig(parser.Get("config"));
  if (std::filesystem::exists(kDefaultConfig)) return LoadAppConfig(kDefaultConfig);
  return AppConfig{};
}

// A server runs for days. glibc gives each thread that allocates an arena of its own, up to 8
// per core; what a burst on one thread (a calibration session, a scene switch, a recording)
// leaves there is kept by that arena, so the RSS of a long run rises with every kind of burst.
// One arena per core (at least two) keeps the heap compact at no measured cost (the soak,
// tests/serve/soak_test.py; MALLOC_ARENA_MAX, when set, is left to decide).
void LimitHeapArenas() {
#if defined(__GLIBC__)
  if (std::getenv("MALLOC_ARENA_MAX") != nullptr) return;
  const int cores = static_cast<int>(std::thread::hardware_concurrency());
  mallopt(M_ARENA_MAX, std::max(2, cores));
#endif
}

}  // namespace

int RunVersion(const std::vector<std::string>& args) {
  ArgParser parser("version", "Print ttvision's version and its message schema version.");
  parser.Flag("openapi", "print the REST API's OpenAPI 3 document instead (as served at /api/openapi.json)");
  if (auto exit = parser.Parse(args)) return *exit;
  if (parser.IsSet("openapi")) {
    std::cout << OpenApiDocument(TTV_VERSION) << "\n";
    return kExitOk;
  }
  std::cout << "ttvision " << TTV_VERSION << " (schema ttvision.v" << kSchemaVersion << ")\n";
  return kExitOk;
}

int RunConfig(const std::vector<std::string>& args) {
  ArgParser parser("config",
                   "Check a configuration file (exit 2 with the file, line, key and reason if it "
                   "is bad) or print the effective configuration.");
  parser.Positional("ACTION", "check | show");
  parser.Option("config", "FILE", "configuration file", kDefaultConfig);
  if (auto exit = parser.Parse(args)) return *exit;
  const std::string& action = parser.Get("ACTION");
  if (action != "check" && action != "show") {
    return parser.BadInput("unknown action \"" + action + "\" (check | show)");
  }
  const Result<AppConfig> config = LoadAppConfig(parser.Get("config"));
  if (!config.ok()) return parser.BadInput(config.status().message());
  if (action == "check") {
    std::cout << parser.Get("config") << ": ok\n";
  } else {
    std::cout << FormatAppConfig(*config);
  }
  return kExitOk;
}

int RunServe(const std::vector<std::string>& args) {
  ArgParser parser("serve",
                   "Run the live server: capture, ball/racket/stroke pipeline, dashboard, "
                   "WebSocket stream (/ws) and REST API (/api/openapi.json). Default source: the "
                   "simulated rig. SIGINT or SIGTERM finalise a running recording and close the "
                   "clients.");
  parser.Option("config", "FILE", "configuration file", kDefaultConfig);
  parser.Option("port", "N", "listen on this port instead of the config's (0: a free one)");
  parser.Option("host", "ADDRESS", "listen on this address instead of the config's (beyond loopback, everything needs the token)");
  if (auto exit = parser.Parse(args)) return *exit;
  Result<AppConfig> config = ResolveConfig(parser);
  if (!config.ok()) return parser.BadInput(config.status().message());
  if (parser.Has("port")) {
    char* end = nullptr;
    const long port = std::strtol(parser.Get("port").c_str(), &end, 10);
    if (*end != '\0' || port < 0 || port > 65535) return parser.BadInput("--port: expected 0..65535");
    config->server.port = static_cast<int>(port);
  }
  if (parser.Has("host")) {
    config->server.host = parser.Get("host");
    const Status checked = config->server.Check();
    if (!checked.ok()) return parser.BadInput("--host: " + checked.message());
  }
  SetLogLevel(config->log_level);
  LimitHeapArenas();
  // Signals go to the thread that waits for them, not to the worker threads started below.
  sigset_t signals;
  sigemptyset(&signals);
  sigaddset(&signals, SIGINT);
  sigaddset(&signals, SIGTERM);
  pthread_sigmask(SIG_BLOCK, &signals, nullptr);
  std::signal(SIGPIPE, SIG_IGN);

  Result<std::unique_ptr<ServerApp>> app = ServerApp::Start(*config);
  if (!app.ok()) {
    const bool bad_input = app.status().code() == StatusCode::kInvalidArgument ||
                           app.status().code() == StatusCode::kNotFound;
    return bad_input ? parser.BadInput(app.status().ToString()) : parser.Failure(app.status().ToString());
  }
  const std::string url = StrCat("http://", config->server.host, ":", (*app)->port());
  std::cout << "ttvision serve: listening on " << url << " (dashboard), "
            << "ws://" << config->server.host << ":" << (*app)->port() << "/ws (stream), "
            << "ws://" << config->server.host << ":" << (*app)->port() << "/foxglove (Foxglove), "
            << url << "/api/openapi.json (REST)" << std::endl;
  if ((*app)->token_generated()) {
    std::cout << "ttvision serve: control token (generated; set server.token or TTVISION_TOKEN): "
              << (*app)->token() << std::endl;
  }
  TTV_LOG(INFO) << "config " << (config->file.empty() ? "(defaults)" : config->file) << ": source "
                << SourceTypeName(config->source.type);
  int signal_number = 0;
  sigwait(&signals, &signal_number);
  TTV_LOG(INFO) << "signal " << signal_number << ": shutting down";
  (*app)->Stop();
  std::cout << "ttvision serve: stopped" << std::endl;
  return kExitOk;
}

}  // namespace ttv
