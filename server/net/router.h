// HTTP requests and responses as plain values, and the REST router: routes by method and path
// pattern ("/api/recordings/{id}"), the CONTRACTS.md error body. No Beast here: the HTTP
// session (http_session.cc) turns Beast's messages into these.
#pragma once

#include <functional>
#include <map>
#include <memory>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

namespace ttv::net {

struct HttpRequest {
  std::string method;                        // "GET", "POST", ...
  std::string path;                          // percent-decoded, without the query
  std::map<std::string, std::string> query;  // percent-decoded
  std::map<std::string, std::string> params; // from the route pattern, e.g. {"id", "..."}
  std::string body;
  std::string content_type;
  std::string range;                         // the Range header, if any
  bool authenticated = false;                // the token or a session cookie was presented
};

struct HttpResponse {
  int status = 200;
  std::string content_type = "application/json";
  std::string body;
  std::vector<std::pair<std::string, std::string>> headers;
  // When set, the body is this file (Range requests are honoured), sent as content_type.
  std::string file_path;

  static HttpResponse Json(int status, std::string body);
  // {"error": {"code": code, "message": message}}
  static HttpResponse Error(int status, std::string_view code, std::string_view message);
};

// Percent-decodes; false on a malformed escape or a NUL.
bool PercentDecode(std::string_view in, std::string* out);
// "a=1&b=x%20y" -> {a: 1, b: "x y"}; false on a malformed escape.
bool ParseQuery(std::string_view in, std::map<std::string, std::string>* out);
// JSON string escaping (for hand-built bodies).
std::string JsonEscape(std::string_view text);

// Completes one request: any thread may call it, once (later calls are ignored). A responder
// dropped without a call answers 500, so that no client waits forever.
class Responder {
 public:
  using Fn = std::function<void(HttpResponse)>;
  explicit Responder(Fn fn);
  void operator()(HttpResponse response) const;

 private:
  struct State;
  std::shared_ptr<State> state_;
};

class Router {
 public:
  using Handler = std::function<HttpResponse(const HttpRequest&)>;
  using AsyncHandler = std::function<void(const HttpRequest&, Responder)>;
  // Runs a task on another thread (the app's worker pool).
  using Executor = std::function<void(std::function<void()>)>;

  // `pattern` segments in braces match one path segment and land in request.params.
  // Add: a fast handler, run on the network thread (reads of in-memory state only).
  void Add(std::string method, std::string pattern, Handler handler);
  // AddSlow: a handler that may block (disk, joins, pipeline rebuilds, camera writes): run on the
  // executor given to SetExecutor (inline when none is set).
  void AddSlow(std::string method, std::string pattern, Handler handler);
  // AddAsync: the handler answers through the responder, from whatever thread it likes.
  void AddAsync(std::string method, std::string pattern, AsyncHandler handler);
  void SetExecutor(Executor executor) { executor_ = std::move(executor); }

  // 404 for an unknown path, 405 (with Allow) for a known path and another method. A handler
  // that throws answers 500 with the reason.
  void Dispatch(HttpRequest request, Responder respond) const;
  // Dispatches and waits for the answer (tests, fuzzing).
  HttpResponse DispatchAndWait(HttpRequest request) const;
  // Whether some route matches the path (whatever the method).
  bool Matches(std::string_view path) const;

 private:
  struct Route {
    std::string method;
    std::vector<std::string> segments;
    AsyncHandler handler;
  };
  static bool Match(const Route& route, const std::vector<std::string>& segments,
                    std::map<std::string, std::string>* params);
  std::vector<Route> routes_;
  Executor executor_;
};

}  // namespace ttv::net
