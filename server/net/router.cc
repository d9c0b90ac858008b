#include "net/router.h"

#include <atomic>
#include <cstdio>
#include <future>

#include "core/logging.h"

namespace ttv::net {
namespace {

std::vector<std::string> Split(std::string_view path) {
  std::vector<std::string> out;
  size_t start = 0;
  while (start <= path.size()) {
    const size_t slash = path.find('/', start);
    const size_t end = slash == std::string_view::npos ? path.size() : slash;
    if (end > start) out.emplace_back(path.substr(start, end - start));
    if (slash == std::string_view::npos) break;
    start = slash + 1;
  }
  return out;
}

int HexValue(char c) {
  if (c >= '0' && c <= '9') return c - '0';
  if (c >= 'a' && c <= 'f') return c - 'a' + 10;
  if (c >= 'A' && c <= 'F') return c - 'A' + 10;
  return -1;
}

}  // namespace

HttpResponse HttpResponse::Json(int status, std::string body) {
  HttpResponse r;
  r.status = status;
  r.body = std::move(body);
  return r;
}

HttpResponse HttpResponse::Error(int status, std::string_view code, std::string_view message) {
  return Json(status, "{\"error\": {\"code\": \"" + JsonEscape(code) + "\", \"message\": \"" +
                          JsonEscape(message) + "\"}}");
}

// The length of the valid UTF-8 sequence at text[i] (0: invalid).
size_t Utf8Length(std::string_view text, size_t i) {
  const auto b = static_cast<unsigned char>(text[i]);
  size_t n = b < 0x80 ? 1 : (b >> 5) == 0x6 ? 2 : (b >> 4) == 0xe ? 3 : (b >> 3) == 0x1e ? 4 : 0;
  if (n == 0 || i + n > text.size()) return 0;
  for (size_t k = 1; k < n; ++k) {
    if ((static_cast<unsigned char>(text[i + k]) >> 6) != 0x2) return 0;
  }
  return n;
}

std::string JsonEscape(std::string_view text) {
  std::string out;
  out.reserve(text.size() + 8);
  for (size_t i = 0; i < text.size(); ++i) {
    const char c = text[i];
    if (static_cast<unsigned char>(c) >= 0x80) {
      // Bytes that are not UTF-8 (a client's path or body quoted back) become U+FFFD.
      const size_t n = Utf8Length(text, i);
      if (n == 0) {
        out += "\ufffd";
      } else {
        out.append(text.substr(i, n));
        i += n - 1;
      }
      continue;
    }
    switch (c) {
      case '"': out += "\\\""; break;
      case '\\': out += "\\\\"; break;
      case '\n': out += "\\n"; break;
      case '\r': out += "\\r"; break;
      case '\t': out += "\\t"; break;
      default:
        if (static_cast<unsigned char>(c) < 0x20) {
          char buffer[8];
          std::snprintf(buffer, sizeof(buffer), "\\u%04x", c);
          out += buffer;
        } else {
          out += c;
        }
    }
  }
  return out;
}

bool PercentDecode(std::string_view in, std::string* out) {
  out->clear();
  for (size_t i = 0; i < in.size(); ++i) {
    char c = in[i];
    if (c == '%') {
      if (i + 2 >= in.size()) return false;
      const int hi = HexValue(in[i + 1]), lo = HexValue(in[i + 2]);
      if (hi < 0 || lo < 0) return false;
      c = static_cast<char>(hi * 16 + lo);
      i += 2;
    }
    if (c == '\0') return false;
    *out += c;
  }
  return true;
}

bool ParseQuery(std::string_view in, std::map<std::string, std::string>* out) {
  size_t start = 0;
  while (start < in.size()) {
    size_t end = in.find('&', start);
    if (end == std::string_view::npos) end = in.size();
    std::string_view pair = in.substr(start, end - start);
    const size_t eq = pair.find('=');
    std::string key, value;
    std::string raw_value(eq == std::string_view::npos ? "" : pair.substr(eq + 1));
    for (char& c : raw_value) {
      if (c == '+') c = ' ';
    }
    if (!PercentDecode(pair.substr(0, eq), &key) || !PercentDecode(raw_value, &value)) return false;
    if (!key.empty()) (*out)[key] = value;
    start = end + 1;
  }
  return true;
}

struct Responder::State {
  Fn fn;
  std::atomic<bool> done{false};
  ~State() {
    if (!done.load() && fn) fn(HttpResponse::Error(500, "internal", "the request was dropped without an answer"));
  }
};

Responder::Responder(Fn fn) : state_(std::make_shared<State>()) { state_->fn = std::move(fn); }

void Responder::operator()(HttpResponse response) const {
  if (state_->done.exchange(true)) return;
  state_->fn(std::move(response));
}

namespace {

HttpResponse Guarded(const Router::Handler& handler, const HttpRequest& request) {
  try {
    return handler(request);
  } catch (const std::exception& e) {
    TTV_LOG(ERROR) << request.method << " " << request.path << ": " << e.what();
    return HttpResponse::Error(500, "internal", e.what());
  }
}

}  // namespace

void Router::Add(std::string method, std::string pattern, Handler handler) {
  AddAsync(std::move(method), std::move(pattern),
           [handler = std::move(handler)](const HttpRequest& request, Responder respond) {
             respond(Guarded(handler, request));
           });
}

void Router::AddSlow(std::string method, std::string pattern, Handler handler) {
  AddAsync(std::move(method), std::move(pattern),
           [this, handler = std::move(handler)](const HttpRequest& request, Responder respond) {
             if (!executor_) return respond(Guarded(handler, request));
             executor_([handler, request, respond] { respond(Guarded(handler, request)); });
           });
}

void Router::AddAsync(std::string method, std::string pattern, AsyncHandler handler) {
  routes_.push_back({std::move(method), Split(pattern), std::move(handler)});
}

bool Router::Match(const Route& route, const std::vector<std::string>& segments,
                   std::map<std::string, std::string>* params) {
  if (route.segments.size() != segments.size()) return false;
  std::map<std::string, std::string> found;
  for (size_t i = 0; i < segments.size(); ++i) {
    const std::string& s = route.segments[i];
    if (s.size() > 2 && s.front() == '{' && s.back() == '}') {
      found[s.substr(1, s.size() - 2)] = segments[i];
    } else if (s != segments[i]) {
      return false;
    }
  }
  if (params != nullptr) *params = std::move(found);
  return true;
}

bool Router::Matches(std::string_view path) const {
  const std::vector<std::string> segments = Split(path);
  for (const Route& route : routes_) {
    if (Match(route, segments, nullptr)) return true;
  }
  return false;
}

HttpResponse Router::DispatchAndWait(HttpRequest request) const {
  auto promise = std::make_shared<std::promise<HttpResponse>>();
  std::future<HttpResponse> answer = promise->get_future();
  Dispatch(std::move(request), Responder([promise](HttpResponse r) { promise->set_value(std::move(r)); }));
  return answer.get();
}

void Router::Dispatch(HttpRequest request, Responder respond) const {
  const std::vector<std::string> segments = Split(request.path);
  std::string allow;
  for (const Route& route : routes_) {
    std::map<std::string, std::string> params;
    if (!Match(route, segments, &params)) continue;
    if (route.method != request.method) {
      allow += allow.empty() ? route.method : ", " + route.method;
      continue;
    }
    request.params = std::move(params);
    try {
      route.handler(request, respond);
    } catch (const std::exception& e) {
      TTV_LOG(ERROR) << request.method << " " << request.path << ": " << e.what();
      respond(HttpResponse::Error(500, "internal", e.what()));
    }
    return;
  }
  if (!allow.empty()) {
    HttpResponse r = HttpResponse::Error(405, "method_not_allowed",
                                         request.method + " is not allowed on " + request.path + " (" + allow + ")");
    r.headers.emplace_back("Allow", allow);
    return respond(std::move(r));
  }
  respond(HttpResponse::Error(404, "not_found", "no such endpoint: " + request.path));
}

}  // namespace ttv::net
