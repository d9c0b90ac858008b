#include "ttvision_client/client.h"

#include <boost/asio/connect.hpp>
#include <boost/asio/io_context.hpp>
#include <boost/asio/ip/tcp.hpp>
#include <boost/asio/steady_timer.hpp>
#include <boost/beast/core.hpp>
#include <boost/beast/websocket.hpp>

#include <algorithm>
#include <chrono>
#include <deque>
#include <optional>

#include "ttvision/v1/envelope.pb.h"

namespace ttvision_client {

namespace asio = boost::asio;
namespace beast = boost::beast;
namespace websocket = beast::websocket;
using tcp = asio::ip::tcp;

bool ParseUrl(const std::string& url, std::string* host, std::string* port, std::string* target,
              std::string* error) {
  const std::string scheme = "ws://";
  if (url.rfind(scheme, 0) != 0) {
    *error = "the URL must start with ws:// (got \"" + url + "\")";
    return false;
  }
  const std::string rest = url.substr(scheme.size());
  const size_t slash = rest.find('/');
  const std::string authority = rest.substr(0, slash);
  *target = slash == std::string::npos ? "/" : rest.substr(slash);
  const size_t colon = authority.rfind(':');
  *host = colon == std::string::npos ? authority : authority.substr(0, colon);
  *port = colon == std::string::npos ? "80" : authority.substr(colon + 1);
  if (host->empty() || port->empty() ||
      !std::all_of(port->begin(), port->end(), [](char c) { return c >= '0' && c <= '9'; })) {
    *error = "cannot read host and port from \"" + url + "\"";
    return false;
  }
  return true;
}

int64_t NowRealtimeNs() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(std::chrono::system_clock::now().time_since_epoch())
      .count();
}

namespace {

std::string TopicsJson(const std::vector<std::string>& topics) {
  std::string out = "{\"topics\": [";
  for (size_t i = 0; i < topics.size(); ++i) out += (i ? ", \"" : "\"") + topics[i] + "\"";
  return out + "]}";
}

std::string Join(const std::vector<std::string>& topics) {
  std::string out;
  for (size_t i = 0; i < topics.size(); ++i) out += (i ? "," : "") + topics[i];
  return out;
}

}  // namespace

struct Client::Impl {
  explicit Impl(Options o) : options(std::move(o)), resolver(io), timer(io) {}

  Options options;
  Callback on_message;
  asio::io_context io;
  tcp::resolver resolver;
  asio::steady_timer timer;
  std::optional<websocket::stream<beast::tcp_stream>> ws;
  beast::flat_buffer buffer;
  std::deque<std::string> writes;  // text messages waiting to be sent (one write at a time)
  std::thread thread;
  bool stopping = false;
  bool open = false;
  double backoff_s = 0.0;
  int64_t last_seq = -1;
  std::string host, port, target;

  mutable std::mutex stats_mutex;
  Stats stats;

  void Fail(const std::string& what, beast::error_code ec) {
    {
      std::lock_guard<std::mutex> lock(stats_mutex);
      stats.connected = false;
      if (!stopping) stats.last_error = what + ": " + ec.message();  // not the close Stop() asked for
    }
    open = false;  // the stream object stays until the next Connect() (an operation may still hold it)
    if (stopping || !options.reconnect) return;
    timer.expires_after(std::chrono::milliseconds(static_cast<int64_t>(backoff_s * 1000)));
    backoff_s = std::min(backoff_s * 2, options.max_backoff_s);
    timer.async_wait([this](beast::error_code e) {
      if (!e && !stopping) Connect();
    });
  }

  void Connect() {
    ws.emplace(io);
    resolver.async_resolve(host, port, [this](beast::error_code resolve_ec, tcp::resolver::results_type results) {
      if (resolve_ec) return Fail("resolve " + host, resolve_ec);
      beast::get_lowest_layer(*ws).expires_after(std::chrono::seconds(10));
      beast::get_lowest_layer(*ws).async_connect(results, [this](beast::error_code connect_ec, const tcp::endpoint&) {
        if (connect_ec) return Fail("connect " + host + ":" + port, connect_ec);
        beast::get_lowest_layer(*ws).socket().set_option(tcp::no_delay(true));
        beast::get_lowest_layer(*ws).expires_never();
        websocket::stream_base::timeout timeouts = websocket::stream_base::timeout::suggested(beast::role_type::client);
        timeouts.handshake_timeout = std::chrono::seconds(10);
        ws->set_option(timeouts);
        ws->read_message_max(options.max_message_bytes);
        ws->set_option(websocket::stream_base::decorator([this](websocket::request_type& request) {
          request.set(beast::http::field::user_agent, "ttvision-cpp-client");
          if (!options.token.empty()) request.set(beast::http::field::authorization, "Bearer " + options.token);
        }));
        const std::string path = options.topics.empty() ? target
                                 : target + (target.find('?') == std::string::npos ? "?" : "&") + "topics=" +
                                       Join(options.topics);
        ws->async_handshake(host + ":" + port, path, [this](beast::error_code ec) {
          if (ec) return Fail("WebSocket handshake", ec);
          open = true;
          backoff_s = options.min_backoff_s;
          last_seq = -1;
          {
            std::lock_guard<std::mutex> lock(stats_mutex);
            ++stats.connects;
            stats.connected = true;
          }
          Read();
          if (!writes.empty()) Write();
        });
      });
    });
  }

  void Read() {
    ws->async_read(buffer, [this](beast::error_code ec, size_t) {
      if (ec) return Fail(ec == websocket::error::closed ? "closed by the server" : "read", ec);
      if (ws->got_binary()) {
        ttvision::v1::Envelope envelope;
        const auto data = buffer.data();
        if (envelope.ParseFromArray(data.data(), static_cast<int>(data.size()))) {
          {
            std::lock_guard<std::mutex> lock(stats_mutex);
            ++stats.messages;
            const int64_t seq = static_cast<int64_t>(envelope.seq());
            if (last_seq >= 0 && seq > last_seq + 1) stats.gaps += static_cast<uint64_t>(seq - last_seq - 1);
            last_seq = seq;
          }
          if (on_message) on_message(envelope);
        } else {
          std::lock_guard<std::mutex> lock(stats_mutex);
          stats.last_error = "an undecodable message was skipped";
        }
      }
      buffer.consume(buffer.size());
      Read();
    });
  }

  void Write() {
    ws->text(true);
    ws->async_write(asio::buffer(writes.front()), [this](beast::error_code ec, size_t) {
      if (ec) return;  // the read side reports the failure
      writes.pop_front();
      if (!writes.empty() && open) Write();
    });
  }
};

Client::Client(Options options) : impl_(std::make_unique<Impl>(std::move(options))) {}

Client::~Client() { Stop(); }

void Client::Start(Callback on_message) {
  Impl& m = *impl_;
  std::string error;
  if (!ParseUrl(m.options.url, &m.host, &m.port, &m.target, &error)) {
    std::lock_guard<std::mutex> lock(m.stats_mutex);
    m.stats.last_error = error;
    return;
  }
  m.on_message = std::move(on_message);
  m.backoff_s = m.options.min_backoff_s;
  asio::post(m.io, [&m] { m.Connect(); });
  m.thread = std::thread([&m] { m.io.run(); });
}

void Client::Stop() {
  Impl& m = *impl_;
  if (!m.thread.joinable()) return;
  asio::post(m.io, [&m] {
    m.stopping = true;
    m.timer.cancel();
    m.resolver.cancel();
    if (m.ws && m.open) {
      m.ws->async_close(websocket::close_code::normal, [&m](beast::error_code) {
        if (m.ws) beast::get_lowest_layer(*m.ws).close();
      });
    } else if (m.ws) {
      beast::get_lowest_layer(*m.ws).close();
    }
  });
  // A server that never answers the close: give up on it after 2 s.
  std::thread watchdog([&m] {
    for (int i = 0; i < 200 && !m.io.stopped(); ++i) std::this_thread::sleep_for(std::chrono::milliseconds(10));
    m.io.stop();
  });
  m.thread.join();
  watchdog.join();
}

void Client::SetTopics(std::vector<std::string> topics) {
  Impl& m = *impl_;
  asio::post(m.io, [&m, topics = std::move(topics)] {
    m.options.topics = topics;
    m.writes.push_back(TopicsJson(topics));
    if (m.open && m.writes.size() == 1) m.Write();
  });
}

Stats Client::stats() const {
  std::lock_guard<std::mutex> lock(impl_->stats_mutex);
  return impl_->stats;
}

}  // namespace ttvision_client
