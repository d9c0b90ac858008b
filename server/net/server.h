// The HTTP and WebSocket server (Boost.Beast; only net/*.cc see it): the dashboard's static
// files, the REST router, and the /ws stream fed by the hub.
#pragma once

#include <cstdint>
#include <memory>
#include <string>

#include "core/status.h"
#include "net/auth.h"
#include "net/hub.h"
#include "net/router.h"

namespace ttv::net {

struct NetOptions {
  std::string host = "127.0.0.1";
  int port = 8080;                  // 0: a free port (see Server::port())
  std::string web_root;             // static files; empty: none
  int threads = 1;
  int nice = 4;                     // the network threads' nice level (0: unchanged)
  size_t max_body_bytes = 64 * 1024;
  size_t max_ws_message_bytes = 4096;
  size_t client_queue_bytes = 1 << 20;  // per client and stream topic

  Status Check() const;
};

class Server {
 public:
  // Binds and starts serving. `router`, `hub` and `auth` must outlive the server.
  static Result<std::unique_ptr<Server>> Start(const NetOptions& options, const Router* router,
                                               Hub* hub, Authenticator* auth);
  ~Server();
  uint16_t port() const;
  // Closes every WebSocket (1001 going away), stops accepting, joins the threads.
  void Stop();

 private:
  struct Impl;
  explicit Server(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

}  // namespace ttv::net
