// Who may do what. The control token comes from the config or TTVISION_TOKEN, else one is made
// at start. Bound to loopback, reads are open and POST/PATCH/DELETE need the token; bound beyond
// loopback, everything does. A browser (which cannot set headers on a WebSocket) trades the
// token once for an HttpOnly SameSite=Strict session cookie (POST /api/session).
#pragma once

#include <chrono>
#include <mutex>
#include <string>
#include <string_view>
#include <unordered_map>

namespace ttv::net {

// Equal strings, in time that depends only on their lengths.
bool ConstantTimeEquals(std::string_view a, std::string_view b);
// 32 random bytes as 64 hex digits (from /dev/urandom).
std::string RandomToken();
// Whether `host` is a loopback address ("127.0.0.1", "::1", "localhost", 127.x.x.x).
bool IsLoopback(std::string_view host);

class Authenticator {
 public:
  static constexpr char kCookieName[] = "ttvision_session";

  Authenticator(std::string token, bool open_reads, std::chrono::seconds session_lifetime);

  // True when the Authorization header carries "Bearer <token>" or the Cookie header carries a
  // live session.
  bool Authenticate(std::string_view authorization, std::string_view cookie) const;
  bool open_reads() const { return open_reads_; }
  bool CheckToken(std::string_view token) const { return ConstantTimeEquals(token, token_); }
  // A new session; returns its Set-Cookie header value.
  std::string NewSessionCookie();

 private:
  std::string token_;
  bool open_reads_;
  std::chrono::seconds lifetime_;
  mutable std::mutex mutex_;
  std::unordered_map<std::string, std::chrono::steady_clock::time_point> sessions_;  // id -> expiry
};

}  // namespace ttv::net
