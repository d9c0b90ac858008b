// Beast's side of the server (private to net/*.cc): the listener, one HttpSession per TCP
// connection, upgraded to a WebSocketSession on /ws. The shape of Beast's chat-multi example.
#pragma once

#include <array>
#include <atomic>
#include <deque>
#include <map>
#include <memory>
#include <mutex>
#include <unordered_map>
#include <unordered_set>

#include <boost/asio/steady_timer.hpp>
#include <boost/asio/strand.hpp>
#include <boost/beast/core.hpp>
#include <boost/beast/http.hpp>
#include <boost/beast/websocket.hpp>

#include "net/flow_control.h"
#include "net/server.h"

namespace ttv::net {

namespace asio = boost::asio;
namespace beast = boost::beast;
namespace http = beast::http;
namespace websocket = beast::websocket;
using tcp = asio::ip::tcp;

class HttpSession;

// The counters of NetCounters, shared by the sessions (any thread).
struct AtomicNetCounters {
  std::atomic<uint64_t> connections{0}, refused{0}, evicted{0}, http_requests{0},
      http_rejected{0}, read_timeouts{0}, websocket_closed{0};
  std::atomic<int64_t> open_connections{0};
};

// The live HTTP sessions, for the connection limit (Listener::OnAccept).
class HttpSessionRegistry {
 public:
  void Add(HttpSession* session);
  void Remove(HttpSession* session);
  // Closes the session that has waited longest for its request; false when none waits.
  bool EvictLongestWaiting();

 private:
  std::mutex mutex_;
  std::unordered_set<HttpSession*> sessions_;
};

struct ServerContext {
  NetOptions options;
  const Router* router = nullptr;
  Hub* hub = nullptr;
  Authenticator* auth = nullptr;
  std::string web_root_canonical;  // empty: no static files
  mutable AtomicNetCounters counters;
  mutable HttpSessionRegistry http_sessions;
};

class Listener : public std::enable_shared_from_this<Listener> {
 public:
  Listener(asio::io_context& ioc, const ServerContext* context);
  beast::error_code Open(const tcp::endpoint& endpoint);
  void Run() { DoAccept(); }
  void Close();
  uint16_t port() const { return port_; }

 private:
  void DoAccept();
  void OnAccept(beast::error_code ec, tcp::socket socket);

  asio::io_context& ioc_;
  tcp::acceptor acceptor_;
  asio::steady_timer backoff_;  // after a failed accept (out of descriptors: no busy loop)
  const ServerContext* context_;
  uint16_t port_ = 0;
};

class HttpSession : public std::enable_shared_from_this<HttpSession> {
 public:
  HttpSession(tcp::socket&& socket, const ServerContext* context);
  ~HttpSession();
  void Run();
  // Since when it has waited for a request (NowMonotonicNs); 0 while handling one.
  int64_t waiting_since_ns() const { return evicted_.load() ? 0 : waiting_since_ns_.load(); }
  // Closes the connection (from any thread): the limit needs its room. False if it is ending.
  bool Evict();

 private:
  void DoRead();
  void OnRead(beast::error_code ec, size_t bytes);
  void Handle(http::request<http::string_body>&& request);
  // A REST answer (from any thread: posted onto this session's executor).
  void Respond(HttpResponse out, bool keep_alive, const std::string& range);
  void SendError(int status, std::string_view code, std::string_view message, bool keep_alive);
  template <typename Response>
  void Send(std::shared_ptr<Response> response);

  beast::tcp_stream stream_;
  beast::flat_buffer buffer_;
  const ServerContext* context_;
  std::optional<http::request_parser<http::string_body>> parser_;
  std::atomic<int64_t> waiting_since_ns_{0};
  std::atomic<bool> evicted_{false};
};

// What a WebSocket connection speaks: our stream (/ws: Envelopes with a per-connection seq, the
// topics chosen by the client) or Foxglove's (/foxglove: foxglove.websocket.v1, channels the
// client subscribes to, each message as opcode 0x01 + subscription id + time + payload).
enum class WsProtocol { kTtvision, kFoxglove };
inline constexpr const char* kFoxgloveSubprotocol = "foxglove.websocket.v1";

class WebSocketSession : public std::enable_shared_from_this<WebSocketSession>, public ClientSink {
 public:
  WebSocketSession(tcp::socket&& socket, const ServerContext* context, TopicMask topics,
                   WsProtocol protocol = WsProtocol::kTtvision);
  ~WebSocketSession() override;
  void Run(http::request<http::string_body> request);

  TopicMask topics() const override { return protocol_ == WsProtocol::kFoxglove ? 0 : topics_.load(); }
  void Enqueue(Topic topic, std::shared_ptr<const std::string> body) override;
  uint64_t dropped() const override { return dropped_.load(); }
  bool lagging() const override;
  void Shutdown() override;
  bool foxglove() const override { return protocol_ == WsProtocol::kFoxglove; }
  std::vector<uint32_t> channels() const override;
  void EnqueueChannel(uint32_t channel, uint64_t time_ns, std::shared_ptr<const std::string> data,
                      bool stream) override;
  void EnqueueText(std::shared_ptr<const std::string> json) override;

 private:
  struct Item {
    uint32_t key = 0;        // for the per-stream byte limit: a Topic, or kChannelKey + channel
    bool droppable = false;  // a stream message
    bool text = false;       // a text frame (Foxglove's JSON messages)
    int64_t enqueued_ns = 0;  // monotonic
    std::shared_ptr<const std::string> body;
    std::array<unsigned char, 13> prefix;  // our seq field, or Foxglove's message-data header
    size_t prefix_size = 0;
  };
  static constexpr uint32_t kChannelKey = 1u << 16;
  // Queues `item` (mutex_ held): flow control, the byte and age limits, the control backlog.
  // True when a write must be started.
  bool PushLocked(Item item, int64_t now_ns);
  void StartWrite();
  void OnAccept(beast::error_code ec);
  void DoRead();
  void OnRead(beast::error_code ec, size_t bytes);
  // A Foxglove client's message (subscribe, unsubscribe); anything else gets a status answer.
  void OnFoxgloveMessage(const std::string& text, bool is_text);
  void SendStatus(int level, const std::string& message);
  void DoWrite();
  void OnWrite(beast::error_code ec, size_t bytes);
  void CloseWith(websocket::close_code code, std::string reason);
  void DoClose();
  void Leave();
  // Flow control (strand): a ping every client_ping_interval_s; the answers feed flow_.
  void SchedulePing();
  void OnPingTimer(beast::error_code ec);
  void OnControl(websocket::frame_type kind, beast::string_view payload);
  size_t QueuedBytes() const { return control_bytes_ + stream_bytes_total_; }  // mutex_ held

  websocket::stream<beast::tcp_stream> ws_;
  asio::steady_timer ping_timer_;
  websocket::ping_data ping_payload_;  // of the ping being sent (strand)
  uint64_t pings_sent_ = 0;            // strand
  bool pinging_ = false;               // an async_ping under way (strand)
  beast::flat_buffer buffer_;
  const ServerContext* context_;
  const WsProtocol protocol_;
  std::atomic<TopicMask> topics_;
  std::atomic<uint64_t> dropped_{0};
  std::atomic<bool> joined_{false};

  mutable std::mutex mutex_;
  ClientFlow flow_;                  // what the client has read, from its answers to our pings
  uint64_t held_ = 0;                // stream messages held back since the last log line
  int64_t held_logged_ns_ = 0;
  std::deque<Item> queue_;
  std::unordered_map<uint32_t, size_t> stream_bytes_;  // queued, per Item::key
  size_t stream_bytes_total_ = 0;
  size_t control_bytes_ = 0;
  std::map<uint32_t, uint32_t> subscriptions_;  // Foxglove: subscription id -> channel
  bool writing_ = false;  // a write (or the close) is under way on the strand
  Item in_flight_;        // the message being written (strand only)
  websocket::close_reason close_reason_;
  bool closing_ = false;
  uint64_t next_seq_ = 0;
};

}  // namespace ttv::net
