// serve, config and version.
#include <filesystem>
#include <iostream>

#include "app/app_config.h"
#include "app/cli.h"
#include "app/commands.h"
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

}  // namespace

int RunVersion(const std::vector<std::string>& args) {
  ArgParser parser("version", "Print ttvision's version and its message schema version.");
  if (auto exit = parser.Parse(args)) return *exit;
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
                   "WebSocket stream and REST API. Default source: the simulated rig.");
  parser.Option("config", "FILE", "configuration file", kDefaultConfig);
  if (auto exit = parser.Parse(args)) return *exit;
  const Result<AppConfig> config = ResolveConfig(parser);
  if (!config.ok()) return parser.BadInput(config.status().message());
  SetLogLevel(config->log_level);
  const SourceOptions& source = config->source;
  if (source.type == SourceType::kSim && source.rig.ends_with(".yaml")) {
    const Result<Rig> rig = ReadRig(source.rig);
    if (!rig.ok()) return parser.BadInput(rig.status().message());
    TTV_LOG(INFO) << "rig " << source.rig << ": " << rig->cameras.size() << " cameras at "
                  << rig->frame_rate << " fps";
  }
  TTV_LOG(INFO) << "config " << (config->file.empty() ? "(defaults)" : config->file)
                << ": source " << SourceTypeName(source.type) << ", listening address "
                << config->server.host << ":" << config->server.port;
  // The frame sources, pipeline and network layer are the next modules to land (issues 3-7);
  // until then serve validates its configuration and says so rather than pretending to run.
  return parser.Failure(
      "the live pipeline and network server are not built yet (see the README's roadmap); "
      "configuration checked and valid");
}

}  // namespace ttv
