// What comes in over the network: whole HTTP requests (Beast's parser, targets and headers, the
// router, auth, and every REST route's body) sent to a real server on loopback; inbound
// WebSocket messages; and the names a request carries into a path (recording ids, percent-
// encoded targets and queries).
#include <arpa/inet.h>
#include <netinet/in.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <cstdlib>
#include <cstring>
#include <filesystem>

#include "app/app_config.h"
#include "app/recording_service.h"
#include "app/server_app.h"
#include "core/file_util.h"
#include "core/logging.h"
#include "net/hub.h"
#include "net/router.h"
#include "fuzz_target.h"

using namespace ttv;

namespace {

constexpr char kToken[] = "fuzz-token";

// The server of config/ttvision.yaml with a small simulated rig, on a free loopback port, its
// recordings and calibration in a scratch folder. Started once, never stopped (the process ends).
ServerApp& TheServer() {
  static ServerApp* server = [] {
    const std::string scratch = std::filesystem::temp_directory_path() /
                                ("ttv-fuzz-server-" + std::to_string(::getpid()));
    std::filesystem::create_directories(scratch);
    const std::string yaml = StrCat(
        "log_level: off\n"
        "server: {host: 127.0.0.1, port: 0, token: ", kToken, ", recordings_dir: ", scratch,
        "/recordings, web_root: ", scratch, "/web, status_interval_s: 1, preview_rate_hz: 1}\n"
        "source: {type: sim, image_width: 160, image_height: 128, frame_rate: 10}\n"
        "calibration: {file: ", scratch, "/calibration/rig.yaml}\n");
    Result<AppConfig> config = LoadAppConfigFromText(yaml, "fuzz.yaml", scratch);
    TTV_FUZZ_CHECK(config.ok());
    SetLogLevel(LogLevel::kOff);
    Result<std::unique_ptr<ServerApp>> app = ServerApp::Start(*config);
    if (!app.ok()) std::fprintf(stderr, "fuzz: server: %s\n", app.status().ToString().c_str());
    TTV_FUZZ_CHECK(app.ok());
    ServerApp* started = app->release();
    // Stopped before static destructors run (OpenCV's among them), which the pipeline's and a
    // calibration session's threads would otherwise still use.
    fuzz::AtTeardown([started] { started->Stop(); });
    return started;
  }();
  return *server;
}

// Sends `request` on a new connection, half-closes it and reads until the server closes.
// False if the server neither answers nor closes within `timeout`.
bool Exchange(uint16_t port, std::string_view request, std::string* response,
              std::chrono::milliseconds timeout) {
  const int fd = ::socket(AF_INET, SOCK_STREAM, 0);
  TTV_FUZZ_CHECK(fd >= 0);
  sockaddr_in address{};
  address.sin_family = AF_INET;
  address.sin_port = htons(port);
  address.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  // libFuzzer's timeout check is a SIGALRM every (-timeout / 2 + 1) s: any of these calls can
  // return EINTR, and poll() is never restarted. Taking that for the server's silence was the
  // "stall" of earlier campaigns (open-stall-1 to -4).
  int connected;
  do {
    connected = ::connect(fd, reinterpret_cast<sockaddr*>(&address), sizeof address);
  } while (connected != 0 && (errno == EINTR || errno == EALREADY));
  if (connected != 0 && errno == EISCONN) connected = 0;  // an interrupted connect went on
  TTV_FUZZ_CHECK(connected == 0);
  size_t sent = 0;
  while (sent < request.size()) {
    const ssize_t n = ::send(fd, request.data() + sent, request.size() - sent, MSG_NOSIGNAL);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) break;  // the server closed early (an error answered, a limit hit)
    sent += static_cast<size_t>(n);
  }
  ::shutdown(fd, SHUT_WR);
  const auto deadline = std::chrono::steady_clock::now() + timeout;
  char buffer[16384];
  bool closed = false;
  while (!closed) {
    const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(deadline - std::chrono::steady_clock::now());
    if (left.count() <= 0) break;
    pollfd p{fd, POLLIN, 0};
    const int ready = ::poll(&p, 1, static_cast<int>(left.count()));
    if (ready < 0 && errno == EINTR) continue;
    if (ready <= 0) break;
    const ssize_t n = ::recv(fd, buffer, sizeof buffer, 0);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) {
      closed = true;
    } else if (response->size() < (1u << 20)) {
      response->append(buffer, static_cast<size_t>(n));
    }
  }
  ::close(fd);
  return closed;
}

int StatusOf(const std::string& response) {
  if (response.rfind("HTTP/1.1 ", 0) != 0 || response.size() < 12) return -1;
  return std::atoi(response.substr(9, 3).c_str());
}

}  // namespace

TTV_FUZZ_TARGET(http_server) {
  // The input is the bytes a client sends (seeds: one request per route, with and without the
  // token). The server must answer well-formed HTTP or close, never hang, never answer 500
  // (a handler's exception or an unhandled input), and keep serving others.
  // "@ID@" in the input stands for the last id a response named (a recording, a calibration
  // session), so that inputs reach the routes under /{id}.
  ServerApp& server = TheServer();
  static std::string last_id = "none";
  std::string request(fuzz::AsText(data, size));
  for (size_t at = request.find("@ID@"); at != std::string::npos; at = request.find("@ID@", at)) {
    request.replace(at, 4, last_id);
    at += last_id.size();
  }
  std::string response;
  const auto started = std::chrono::steady_clock::now();
  // 60 s: the network thread runs at nice 4 behind the pipeline, and a sanitizer build on a busy
  // two-core machine is slow; a server that neither answers nor closes in a minute hangs.
  const bool closed = Exchange(server.port(), request, &response, std::chrono::seconds(60));
  const size_t id_at = response.find("\"id\":");
  if (id_at != std::string::npos) {
    const size_t open = response.find('"', id_at + 5);
    const size_t close = open == std::string::npos ? open : response.find('"', open + 1);
    if (close != std::string::npos && close - open <= 65) last_id = response.substr(open + 1, close - open - 1);
  }
  const double exchange_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - started).count();
  if (!closed) {
    // Which part hangs: the whole network thread (then /healthz does not answer either) or
    // this request's route (a slow route waits for a REST worker).
    std::string health;
    const auto t0 = std::chrono::steady_clock::now();
    const bool answered = Exchange(server.port(), "GET /healthz HTTP/1.1\r\nHost: x\r\n\r\n", &health,
                                   std::chrono::seconds(30));
    const double took = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    std::fprintf(stderr, "stalled request: %.80s\nits response so far: %zu bytes in %.1f s\n/healthz after it: %s in %.1f s (%.40s)\n",
                 request.c_str(), response.size(), exchange_s, answered ? "answered" : "no answer", took,
                 health.c_str());
  }
  TTV_FUZZ_CHECK(closed);
  static const bool verbose = std::getenv("TTV_FUZZ_VERBOSE") != nullptr;
  if (verbose) std::fprintf(stderr, "  -> %s\n", response.substr(0, response.find('\r')).c_str());
  if (!response.empty()) {
    const int status = StatusOf(response);
    TTV_FUZZ_CHECK(status >= 100 && status <= 599);
    TTV_FUZZ_CHECK(status != 500);
  }
  static int count = 0;
  if (++count % 32 == 0) {
    std::string health;
    TTV_FUZZ_CHECK(Exchange(server.port(), "GET /healthz HTTP/1.1\r\nHost: x\r\n\r\n", &health,
                            std::chrono::seconds(60)));
    TTV_FUZZ_CHECK(StatusOf(health) == 200);
  }
  return 0;
}

TTV_FUZZ_TARGET(ws_subscribe) {
  // The first byte says text (odd) or binary; the rest is the message.
  if (size == 0) return 0;
  net::TopicMask mask = 0;
  std::string error;
  const bool ok = net::ParseSubscription(fuzz::AsText(data + 1, size - 1), (data[0] & 1) != 0, &mask, &error);
  TTV_FUZZ_CHECK(ok || !error.empty());
  if (ok) TTV_FUZZ_CHECK(mask != 0);
  // The same bytes as a Foxglove client's message (/foxglove).
  const net::FoxgloveRequest request = net::ParseFoxgloveRequest(fuzz::AsText(data + 1, size - 1), (data[0] & 1) != 0);
  using Op = net::FoxgloveRequest::Op;
  TTV_FUZZ_CHECK(request.op != Op::kInvalid || !request.error.empty());
  TTV_FUZZ_CHECK(request.op == Op::kSubscribe || request.subscribe.empty());
  TTV_FUZZ_CHECK(request.op == Op::kUnsubscribe || request.unsubscribe.empty());
  if (!request.error.empty()) TTV_FUZZ_CHECK(!net::FoxgloveStatusJson(2, request.error).empty());
  return 0;
}

TTV_FUZZ_TARGET(request_names) {
  const std::string_view text = fuzz::AsText(data, size);
  // A recording id that passes the check names a file inside the recordings folder.
  const std::string id(text);
  if (ValidRecordingId(id)) {
    TTV_FUZZ_CHECK(IsPlainName(id));
    const std::filesystem::path dir = "/data/recordings";
    const std::filesystem::path path = (dir / (id + ".mcap")).lexically_normal();
    TTV_FUZZ_CHECK(path.parent_path() == dir);
    TTV_FUZZ_CHECK(id.find('/') == std::string::npos && id != "." && id != "..");
  }
  // Percent-decoding never yields a NUL, and a query parses into decoded pairs.
  std::string decoded;
  if (net::PercentDecode(text, &decoded)) TTV_FUZZ_CHECK(decoded.find('\0') == std::string::npos);
  std::map<std::string, std::string> query;
  if (net::ParseQuery(text, &query)) {
    for (const auto& [key, value] : query) {
      TTV_FUZZ_CHECK(key.find('\0') == std::string::npos && value.find('\0') == std::string::npos);
    }
  }
  return 0;
}
