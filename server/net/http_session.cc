#include <filesystem>
#include <fstream>

#include "core/time.h"
#include "net/sessions.h"

namespace ttv::net {
namespace {


std::string_view MimeType(const std::filesystem::path& path) {
  const std::string ext = path.extension().string();
  if (ext == ".html" || ext == ".htm") return "text/html; charset=utf-8";
  if (ext == ".js" || ext == ".mjs") return "text/javascript; charset=utf-8";
  if (ext == ".css") return "text/css; charset=utf-8";
  if (ext == ".json" || ext == ".map") return "application/json";
  if (ext == ".svg") return "image/svg+xml";
  if (ext == ".png") return "image/png";
  if (ext == ".jpg" || ext == ".jpeg") return "image/jpeg";
  if (ext == ".ico") return "image/x-icon";
  if (ext == ".wasm") return "application/wasm";
  if (ext == ".txt") return "text/plain; charset=utf-8";
  if (ext == ".woff2") return "font/woff2";
  if (ext == ".mcap") return "application/octet-stream";
  return "application/octet-stream";
}

bool IsMutating(http::verb method) {
  return method == http::verb::post || method == http::verb::put || method == http::verb::patch ||
         method == http::verb::delete_;
}

// "bytes=a-b", "bytes=a-", "bytes=-n" for a file of `size` bytes -> [first, last].
bool ParseRange(std::string_view range, uint64_t size, uint64_t* first, uint64_t* last) {
  if (!range.starts_with("bytes=") || size == 0) return false;
  range.remove_prefix(6);
  if (range.find(',') != std::string_view::npos) return false;  // one range only
  const size_t dash = range.find('-');
  if (dash == std::string_view::npos) return false;
  const std::string a(range.substr(0, dash)), b(range.substr(dash + 1));
  char* end = nullptr;
  if (a.empty()) {
    if (b.empty()) return false;
    const unsigned long long n = std::strtoull(b.c_str(), &end, 10);
    if (*end != '\0' || n == 0) return false;
    *first = n >= size ? 0 : size - n;
    *last = size - 1;
    return true;
  }
  *first = std::strtoull(a.c_str(), &end, 10);
  if (*end != '\0' || *first >= size) return false;
  if (b.empty()) {
    *last = size - 1;
  } else {
    *last = std::strtoull(b.c_str(), &end, 10);
    if (*end != '\0' || *last < *first) return false;
    *last = std::min<uint64_t>(*last, size - 1);
  }
  return true;
}

}  // namespace

HttpSession::HttpSession(tcp::socket&& socket, const ServerContext* context)
    : stream_(std::move(socket)), context_(context) {
  ++context_->counters.open_connections;
  context_->http_sessions.Add(this);
}

HttpSession::~HttpSession() {
  context_->http_sessions.Remove(this);
  --context_->counters.open_connections;
}

bool HttpSession::Evict() {
  std::shared_ptr<HttpSession> self = weak_from_this().lock();
  if (!self || evicted_.exchange(true)) return false;  // ending already
  ++context_->counters.evicted;
  // On the session's executor: its pending read completes with operation_aborted and it ends.
  asio::post(stream_.get_executor(), [self = std::move(self)] { self->stream_.cancel(); });
  return true;
}

void HttpSession::Run() {
  asio::dispatch(stream_.get_executor(),
                 beast::bind_front_handler(&HttpSession::DoRead, shared_from_this()));
}

void HttpSession::DoRead() {
  parser_.emplace();
  parser_->body_limit(context_->options.max_body_bytes);
  parser_->header_limit(16 * 1024);
  stream_.expires_after(std::chrono::duration_cast<std::chrono::steady_clock::duration>(
      std::chrono::duration<double>(context_->options.read_timeout_s)));
  waiting_since_ns_ = NowMonotonicNs();
  http::async_read(stream_, buffer_, *parser_,
                   beast::bind_front_handler(&HttpSession::OnRead, shared_from_this()));
}

void HttpSession::OnRead(beast::error_code ec, size_t) {
  waiting_since_ns_ = 0;
  if (evicted_) ec = asio::error::operation_aborted;
  AtomicNetCounters& counters = context_->counters;
  if (ec == beast::error::timeout) ++counters.read_timeouts;
  if (ec == http::error::end_of_stream || ec == beast::error::timeout ||
      ec == asio::error::connection_reset || ec == asio::error::operation_aborted) {
    beast::error_code ignored;
    stream_.socket().shutdown(tcp::socket::shutdown_send, ignored);
    return;
  }
  if (ec) ++counters.http_rejected;
  if (ec == http::error::body_limit) {
    return SendError(413, "payload_too_large",
                     StrCat("the request body is larger than ", context_->options.max_body_bytes,
                            " bytes"),
                     false);
  }
  if (ec == http::error::header_limit) {
    return SendError(431, "headers_too_large", "the request headers are larger than 16 KiB", false);
  }
  if (ec) return SendError(400, "bad_request", "malformed HTTP request: " + ec.message(), false);
  ++counters.http_requests;
  Handle(parser_->release());
}

template <typename Response>
void HttpSession::Send(std::shared_ptr<Response> response) {
  response->set(http::field::server, "ttvision");
  response->prepare_payload();
  const bool keep_alive = response->keep_alive();
  http::async_write(stream_, *response,
                    [self = shared_from_this(), response, keep_alive](beast::error_code ec, size_t) {
                      if (ec || !keep_alive) {
                        beast::error_code ignored;
                        self->stream_.socket().shutdown(tcp::socket::shutdown_send, ignored);
                        return;
                      }
                      self->DoRead();
                    });
}

void HttpSession::SendError(int status, std::string_view code, std::string_view message,
                            bool keep_alive) {
  const HttpResponse r = HttpResponse::Error(status, code, message);
  auto response = std::make_shared<http::response<http::string_body>>(
      static_cast<http::status>(status), 11);
  response->set(http::field::content_type, r.content_type);
  response->keep_alive(keep_alive);
  response->body() = r.body;
  Send(std::move(response));
}

void HttpSession::Respond(HttpResponse out, bool keep_alive, const std::string& range) {
  if (!out.file_path.empty()) {
    beast::error_code ec;
    http::file_body::value_type file;
    file.open(out.file_path.c_str(), beast::file_mode::scan, ec);
    if (ec) return SendError(404, "not_found", "the file is gone: " + ec.message(), keep_alive);
    const uint64_t size = file.size();
    uint64_t first = 0, last = 0;
    if (!range.empty()) {
      if (!ParseRange(range, size, &first, &last)) {
        auto r = std::make_shared<http::response<http::string_body>>(http::status::range_not_satisfiable, 11);
        r->set(http::field::content_type, "application/json");
        r->set(http::field::content_range, StrCat("bytes */", size));
        r->keep_alive(keep_alive);
        r->body() = HttpResponse::Error(416, "range_not_satisfiable",
                                        StrCat("the range does not fit the file's ", size, " bytes"))
                        .body;
        return Send(std::move(r));
      }
      // A range up to 64 MiB is read and sent; a larger one gets the whole file (RFC 9110
      // lets a server ignore Range).
      if (last - first + 1 <= (uint64_t{64} << 20)) {
        std::string part(last - first + 1, '\0');
        std::ifstream in_file(out.file_path, std::ios::binary);
        in_file.seekg(static_cast<std::streamoff>(first));
        if (!in_file.read(part.data(), static_cast<std::streamsize>(part.size()))) {
          return SendError(500, "io_error", "cannot read the file", keep_alive);
        }
        auto r = std::make_shared<http::response<http::string_body>>(http::status::partial_content, 11);
        r->set(http::field::content_type, out.content_type);
        r->set(http::field::accept_ranges, "bytes");
        r->set(http::field::content_range, StrCat("bytes ", first, "-", last, "/", size));
        for (const auto& [key, value] : out.headers) r->set(key, value);
        r->keep_alive(keep_alive);
        r->body() = std::move(part);
        return Send(std::move(r));
      }
    }
    auto r = std::make_shared<http::response<http::file_body>>(http::status::ok, 11);
    r->set(http::field::content_type, out.content_type);
    r->set(http::field::accept_ranges, "bytes");
    for (const auto& [key, value] : out.headers) r->set(key, value);
    r->body() = std::move(file);
    r->keep_alive(keep_alive);
    return Send(std::move(r));
  }
  auto r = std::make_shared<http::response<http::string_body>>(static_cast<http::status>(out.status), 11);
  r->set(http::field::content_type, out.content_type);
  r->set(http::field::cache_control, "no-store");
  for (const auto& [key, value] : out.headers) r->set(key, value);
  r->keep_alive(keep_alive);
  r->body() = std::move(out.body);
  return Send(std::move(r));
}

void HttpSession::Handle(http::request<http::string_body>&& request) {
  const bool keep_alive = request.keep_alive();
  const std::string_view target(request.target().data(), request.target().size());
  const size_t q = target.find('?');
  HttpRequest in;
  in.method = std::string(request.method_string());
  if (!PercentDecode(target.substr(0, q), &in.path) ||
      (q != std::string_view::npos && !ParseQuery(target.substr(q + 1), &in.query))) {
    return SendError(400, "bad_path", "malformed percent-encoding in the request target", keep_alive);
  }
  {
    // An escaped slash would change how the path splits into segments after decoding.
    const std::string_view raw = target.substr(0, q);
    if (raw.find("%2F") != std::string_view::npos || raw.find("%2f") != std::string_view::npos) {
      return SendError(400, "bad_path", "escaped slashes (%2F) are not allowed in a path", keep_alive);
    }
  }
  if (in.path.empty() || in.path[0] != '/') {
    return SendError(400, "bad_path", "the request target must be an absolute path", keep_alive);
  }
  // No ".." segment (after decoding: %2e%2e too) and no backslash anywhere.
  for (size_t start = 0; start < in.path.size();) {
    size_t end = in.path.find('/', start + 1);
    if (end == std::string::npos) end = in.path.size();
    const std::string_view segment = std::string_view(in.path).substr(start + 1, end - start - 1);
    if (segment == "..") return SendError(400, "bad_path", "\"..\" is not allowed in a path", keep_alive);
    start = end;
  }
  if (in.path.find('\\') != std::string::npos) {
    return SendError(400, "bad_path", "backslashes are not allowed in a path", keep_alive);
  }
  const std::string_view authorization(request[http::field::authorization].data(),
                                       request[http::field::authorization].size());
  const std::string_view cookie(request[http::field::cookie].data(), request[http::field::cookie].size());
  in.authenticated = context_->auth->Authenticate(authorization, cookie);
  const bool needs_auth = !context_->auth->open_reads() || IsMutating(request.method());

  // The stream: ours on /ws, Foxglove's on /foxglove.
  if (in.path == "/ws" || in.path == "/foxglove") {
    if (!websocket::is_upgrade(request)) {
      return SendError(426, "upgrade_required", in.path + " is a WebSocket endpoint", keep_alive);
    }
    if (!context_->auth->open_reads() && !in.authenticated) {
      return SendError(401, "unauthorized",
                       "this server needs authentication: send Authorization: Bearer <token> or "
                       "trade the token for a session cookie at POST /api/session",
                       false);
    }
    if (in.path == "/foxglove") {
      const std::string_view offered(request[http::field::sec_websocket_protocol].data(),
                                     request[http::field::sec_websocket_protocol].size());
      if (offered.find(kFoxgloveSubprotocol) == std::string_view::npos) {
        return SendError(400, "bad_subprotocol",
                         StrCat("/foxglove speaks the WebSocket subprotocol ", kFoxgloveSubprotocol,
                                " (Sec-WebSocket-Protocol)"),
                         false);
      }
      std::make_shared<WebSocketSession>(stream_.release_socket(), context_, 0, WsProtocol::kFoxglove)
          ->Run(std::move(request));
      return;
    }
    TopicMask topics = DefaultTopics();
    std::string error;
    if (in.query.count("topics") && !ParseTopics(in.query["topics"], &topics, &error)) {
      return SendError(400, "bad_topics", error, false);
    }
    std::make_shared<WebSocketSession>(stream_.release_socket(), context_, topics)
        ->Run(std::move(request));
    return;
  }

  // The REST API.
  if (in.path == "/healthz" || in.path.starts_with("/api/")) {
    // POST /api/session signs in; GET /api/session says whether this client is signed in.
    const bool session_login = in.path == "/api/session" && request.method() == http::verb::post;
    const bool session_query = in.path == "/api/session" && request.method() == http::verb::get;
    if (needs_auth && !in.authenticated && !session_login && !session_query &&
        !(in.path == "/healthz" && !IsMutating(request.method()))) {
      auto r = std::make_shared<http::response<http::string_body>>(http::status::unauthorized, 11);
      r->set(http::field::content_type, "application/json");
      r->set(http::field::www_authenticate, "Bearer");
      r->keep_alive(keep_alive);
      r->body() = HttpResponse::Error(401, "unauthorized",
                                      IsMutating(request.method())
                                          ? "this endpoint needs Authorization: Bearer <token>"
                                          : "this server needs authentication: send Authorization: "
                                            "Bearer <token> or log in at POST /api/session")
                      .body;
      return Send(std::move(r));
    }
    in.body = std::move(request.body());
    in.content_type = std::string(request[http::field::content_type]);
    in.range = std::string(request[http::field::range]);
    if (session_login) in.query["__authorization"] = std::string(authorization);
    const std::string range = in.range;
    context_->router->Dispatch(
        std::move(in), Responder([self = shared_from_this(), keep_alive, range](HttpResponse out) {
          asio::post(self->stream_.get_executor(), [self, out = std::move(out), keep_alive, range]() mutable {
            self->Respond(std::move(out), keep_alive, range);
          });
        }));
    return;
  }

  // The dashboard's static files.
  if (request.method() != http::verb::get && request.method() != http::verb::head) {
    return SendError(405, "method_not_allowed", "static files are GET only", keep_alive);
  }
  if (context_->web_root_canonical.empty()) {
    return SendError(404, "not_found", "no dashboard is installed (server.web_root)", keep_alive);
  }
  std::filesystem::path path = std::filesystem::path(context_->web_root_canonical) / in.path.substr(1);
  std::error_code fec;
  if (std::filesystem::is_directory(path, fec)) path /= "index.html";
  const std::filesystem::path canonical = std::filesystem::weakly_canonical(path, fec);
  const std::string root = context_->web_root_canonical + "/";
  if (fec || !(canonical.string() + "/").starts_with(root) ||
      !std::filesystem::is_regular_file(canonical, fec)) {
    return SendError(404, "not_found", "no such file: " + in.path, keep_alive);
  }
  beast::error_code ec;
  http::file_body::value_type file;
  file.open(canonical.c_str(), beast::file_mode::scan, ec);
  if (ec) return SendError(404, "not_found", "no such file: " + in.path, keep_alive);
  auto r = std::make_shared<http::response<http::file_body>>(http::status::ok, 11);
  r->set(http::field::content_type, std::string(MimeType(canonical)));
  r->set("X-Content-Type-Options", "nosniff");
  r->body() = std::move(file);
  r->keep_alive(keep_alive);
  if (request.method() == http::verb::head) {
    auto h = std::make_shared<http::response<http::empty_body>>(http::status::ok, 11);
    h->set(http::field::content_type, std::string(MimeType(canonical)));
    h->keep_alive(keep_alive);
    h->content_length(r->body().size());
    h->set(http::field::server, "ttvision");
    const bool ka = keep_alive;
    http::async_write(stream_, *h, [self = shared_from_this(), h, ka](beast::error_code e, size_t) {
      if (e || !ka) return;
      self->DoRead();
    });
    return;
  }
  Send(std::move(r));
}

}  // namespace ttv::net
