#include "net/auth.h"

#include <fstream>
#include <random>

namespace ttv::net {

bool ConstantTimeEquals(std::string_view a, std::string_view b) {
  const size_t n = std::max(a.size(), b.size());
  unsigned char diff = a.size() == b.size() ? 0 : 1;
  for (size_t i = 0; i < n; ++i) {
    const unsigned char x = i < a.size() ? static_cast<unsigned char>(a[i]) : 0;
    const unsigned char y = i < b.size() ? static_cast<unsigned char>(b[i]) : 0;
    diff |= static_cast<unsigned char>(x ^ y);
  }
  return diff == 0 && !b.empty();
}

std::string RandomToken() {
  unsigned char bytes[32] = {};
  std::ifstream urandom("/dev/urandom", std::ios::binary);
  if (!urandom.read(reinterpret_cast<char*>(bytes), sizeof(bytes))) {
    std::random_device device;
    for (unsigned char& b : bytes) b = static_cast<unsigned char>(device());
  }
  static constexpr char kHex[] = "0123456789abcdef";
  std::string out;
  for (unsigned char b : bytes) {
    out += kHex[b >> 4];
    out += kHex[b & 15];
  }
  return out;
}

bool IsLoopback(std::string_view host) {
  return host == "localhost" || host == "::1" || host.starts_with("127.");
}

Authenticator::Authenticator(std::string token, bool open_reads, std::chrono::seconds session_lifetime)
    : token_(std::move(token)), open_reads_(open_reads), lifetime_(session_lifetime) {}

bool Authenticator::Authenticate(std::string_view authorization, std::string_view cookie) const {
  constexpr std::string_view kBearer = "Bearer ";
  if (authorization.starts_with(kBearer) && CheckToken(authorization.substr(kBearer.size()))) {
    return true;
  }
  // Cookie: a=b; ttvision_session=ID; c=d
  const std::string key = std::string(kCookieName) + "=";
  size_t start = 0;
  while (start < cookie.size()) {
    while (start < cookie.size() && (cookie[start] == ' ' || cookie[start] == ';')) ++start;
    size_t end = cookie.find(';', start);
    if (end == std::string_view::npos) end = cookie.size();
    const std::string_view pair = cookie.substr(start, end - start);
    if (pair.starts_with(key)) {
      const std::string id(pair.substr(key.size()));
      std::lock_guard<std::mutex> lock(mutex_);
      const auto it = sessions_.find(id);
      if (it != sessions_.end() && it->second > std::chrono::steady_clock::now()) return true;
    }
    start = end + 1;
  }
  return false;
}

std::string Authenticator::NewSessionCookie() {
  const std::string id = RandomToken();
  const auto now = std::chrono::steady_clock::now();
  {
    std::lock_guard<std::mutex> lock(mutex_);
    for (auto it = sessions_.begin(); it != sessions_.end();) {
      it = it->second <= now ? sessions_.erase(it) : std::next(it);
    }
    sessions_[id] = now + lifetime_;
  }
  return std::string(kCookieName) + "=" + id + "; Path=/; HttpOnly; SameSite=Strict; Max-Age=" +
         std::to_string(lifetime_.count());
}

}  // namespace ttv::net
