// `ttvision serve` assembled from its services: the source and live pipeline, the hub, the REST
// router with its worker pool, calibration, recordings, configuration and the status publisher.
#include "app/server_app.h"

#include <atomic>
#include <cstdlib>
#include <filesystem>

#include <nlohmann/json.hpp>

#include "app/calibration_service.h"
#include "app/config_service.h"
#include "app/recording_service.h"
#include "app/rest_body.h"
#include "app/status_publisher.h"
#include "core/file_util.h"
#include "core/time.h"
#include "core/worker_pool.h"
#include "net/server.h"
#include "pipeline/live_pipeline.h"
#include "ttvision/v1/envelope.pb.h"
#include "ttvision/v1/rest.pb.h"

#ifndef TTV_VERSION
#define TTV_VERSION "0.0.0"
#endif

namespace ttv {
namespace {

using json = nlohmann::json;
using net::HttpRequest;
using net::HttpResponse;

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

}  // namespace

struct ServerApp::Impl {
  std::string token;
  bool token_generated = false;
  int64_t start_ns = NowRealtimeNs();
  int64_t start_mono_ns = NowMonotonicNs();

  net::Hub hub;
  std::unique_ptr<net::Authenticator> auth;
  net::Router router;
  // Slow REST handlers (disk, joins, rebuilds, camera writes): never on the network thread.
  // At the default priority: a calibration session started here runs its detection on threads
  // that inherit it.
  WorkerPool workers{2, "rest", 0};
  std::unique_ptr<LivePipeline> live;
  std::unique_ptr<CalibrationService> calibration;
  std::unique_ptr<RecordingService> recordings;
  std::unique_ptr<ConfigService> config;
  std::unique_ptr<StatusPublisher> status;
  std::unique_ptr<net::Server> server;
  std::atomic<const net::Server*> listening{nullptr};  // `server` once it serves (status thread)
  bool stopped = false;

  void AddRoutes() {
    router.SetExecutor([this](std::function<void()> task) { workers.Post(std::move(task)); });
    calibration->AddRoutes(&router);
    recordings->AddRoutes(&router);
    config->AddRoutes(&router);
    status->AddRoutes(&router);
    router.Add("GET", "/healthz", [this](const HttpRequest&) {
      return HttpResponse::Json(200, json{{"status", "ok"}, {"uptime_s", NanosToSeconds(NowMonotonicNs() - start_mono_ns)}}.dump());
    });
    router.Add("GET", "/api/openapi.json", [](const HttpRequest&) {
      return HttpResponse::Json(200, OpenApiDocument(TTV_VERSION));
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
        ttvision::v1::SessionRequest body;
        const Status parsed = ParseRequestBody(request, &body);
        if (!parsed.ok()) return BodyError(parsed);
        presented = body.token();
      }
      if (!auth->CheckToken(presented)) return HttpResponse::Error(401, "unauthorized", "wrong or missing token");
      HttpResponse r = HttpResponse::Json(200, json{{"session", "ok"}}.dump());
      r.headers.emplace_back("Set-Cookie", auth->NewSessionCookie());
      return r;
    });
  }
};

ServerApp::ServerApp(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}

ServerApp::~ServerApp() { Stop(); }

Result<std::unique_ptr<ServerApp>> ServerApp::Start(const AppConfig& config) {
  auto impl = std::make_unique<Impl>();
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
  live_options.max_sync_spread_s = config.server.max_sync_spread_s;
  live_options.preview_width = config.server.preview_width;
  live_options.preview_quality = config.server.preview_quality;
  Result<std::optional<Rig>> in_use = CalibrationService::LoadInUse(config.calibration);
  if (!in_use.ok()) return in_use.status();
  Result<std::unique_ptr<LivePipeline>> live =
      LivePipeline::Start(live_options, config.pipeline, std::move(source).value(), &impl->hub, *in_use);
  if (!live.ok()) return live.status().WithPrefix("pipeline");
  impl->live = std::move(live).value();
  if (*in_use) TTV_LOG(INFO) << "calibration: " << config.calibration.file;

  Impl* p = impl.get();
  auto publish = [p](std::shared_ptr<const ttvision::v1::Envelope> e) { p->hub.Publish(std::move(e)); };
  impl->calibration = std::make_unique<CalibrationService>(config, impl->live.get(), publish, [p] {
    if (p->status) p->status->Wake();
  });
  RecordingServiceOptions recording_options;
  recording_options.dir = config.server.recordings_dir;
  impl->recordings = std::make_unique<RecordingService>(recording_options, impl->live.get(), publish);
  impl->config = std::make_unique<ConfigService>(config, impl->live.get(), [p] { return p->calibration->calibration_id(); });
  StatusSources sources;
  sources.activity = [p](std::string* detail) { return p->calibration->Activity(detail); };
  sources.calibration_id = [p] { return p->calibration->calibration_id(); };
  sources.recording = [p](double* rate) { return p->recordings->running(rate); };
  sources.on_status = [p](std::shared_ptr<const ttvision::v1::Envelope> e) { p->recordings->Tick(std::move(e)); };
  sources.network = [p](net::NetCounters* counters) {
    const net::Server* server = p->listening.load();
    if (server != nullptr) *counters = server->counters();
    return server != nullptr;
  };
  impl->status = std::make_unique<StatusPublisher>(impl->live.get(), &impl->hub, std::move(sources),
                                                   config.server.status_interval_s, impl->start_ns);
  impl->AddRoutes();

  net::NetOptions net_options;
  net_options.host = config.server.host;
  net_options.port = config.server.port;
  net_options.web_root = ResolveWebRoot(config.server.web_root);
  net_options.threads = config.server.threads;
  net_options.max_body_bytes = static_cast<size_t>(config.server.max_body_bytes);
  net_options.max_ws_message_bytes = static_cast<size_t>(config.server.max_ws_message_bytes);
  net_options.client_queue_bytes = static_cast<size_t>(config.server.client_queue_bytes);
  net_options.client_max_lag_s = config.server.client_max_lag_s;
  net_options.client_ping_interval_s = config.server.client_ping_interval_s;
  net_options.max_connections = config.server.max_connections;
  net_options.read_timeout_s = config.server.read_timeout_s;
  Result<std::unique_ptr<net::Server>> server =
      net::Server::Start(net_options, &impl->router, &impl->hub, impl->auth.get());
  if (!server.ok()) {
    impl->status->Stop();
    impl->live->Stop();
    return server.status();
  }
  impl->server = std::move(server).value();
  impl->listening = impl->server.get();
  return std::unique_ptr<ServerApp>(new ServerApp(std::move(impl)));
}

uint16_t ServerApp::port() const { return impl_->server->port(); }
const std::string& ServerApp::token() const { return impl_->token; }
bool ServerApp::token_generated() const { return impl_->token_generated; }

void ServerApp::Stop() {
  if (impl_->stopped) return;
  impl_->stopped = true;
  impl_->status->Stop();
  impl_->calibration->Stop();
  // The pipeline first, so that the recording gets everything it processed.
  impl_->live->Stop();
  impl_->recordings->Stop();
  impl_->server->Stop();
  impl_->workers.Stop();
}

}  // namespace ttv
