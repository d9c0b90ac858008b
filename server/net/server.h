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
  // A stream message (ball, prediction, racket, preview, observations) that has waited longer
  // than this in a client's queue is dropped: a slow client gets fresh data late rather than old
  // data later and later, and its pings' answers are not held up behind it.
  double client_max_lag_s = 2.0;
  // The server pings every client this often (0: never) and measures how long each answer takes:
  // an answer waits behind everything sent before the ping, in the socket buffers and the
  // client's own, so its delay is the client's lag. While an answer is overdue by more than
  // client_max_lag_s, that client's stream messages are dropped before queueing (its control
  // messages still come), so a slow reader's lag stays bounded instead of growing until the
  // keep-alive closes it.
  double client_ping_interval_s = 0.1;
  // Open connections (HTTP and WebSocket) at most. A connection beyond it closes the HTTP
  // connection that has waited longest for its request (a slow or idle client), or is closed at
  // once when every connection is busy or a WebSocket.
  int max_connections = 256;
  // A request (headers and body) must arrive within this, else the connection is closed.
  double read_timeout_s = 30.0;

  Status Check() const;
};

// What the network side has handled since the start (PipelineStatus.network).
struct NetCounters {
  uint64_t connections = 0;       // accepted TCP connections
  uint32_t open_connections = 0;  // now, HTTP and WebSocket
  uint64_t refused = 0;           // closed at once: the limit reached with every connection busy,
                                  // or the accept failed (e.g. out of file descriptors)
  uint64_t evicted = 0;           // idle or slow HTTP connections closed to make room
  uint64_t http_requests = 0;
  uint64_t http_rejected = 0;     // malformed, headers or body too large: 4xx before any handler
  uint64_t read_timeouts = 0;     // a request not complete within read_timeout_s
  uint64_t websocket_closed = 0;  // clients closed for a bad, binary or oversized message
};

class Server {
 public:
  // Binds and starts serving. `router`, `hub` and `auth` must outlive the server.
  static Result<std::unique_ptr<Server>> Start(const NetOptions& options, const Router* router,
                                               Hub* hub, Authenticator* auth);
  ~Server();
  uint16_t port() const;
  NetCounters counters() const;
  // Closes every WebSocket (1001 going away), stops accepting, joins the threads.
  void Stop();

 private:
  struct Impl;
  explicit Server(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

}  // namespace ttv::net
