#include "net/sessions.h"

#include <iomanip>

#include "core/time.h"

namespace ttv::net {
namespace {

// A client whose never-dropped messages pile up this far past its queue limit is gone.
constexpr size_t kControlBacklogFactor = 8;

size_t EncodeSeq(uint64_t seq, std::array<unsigned char, 11>* out) {
  size_t n = 0;
  (*out)[n++] = 0x08;  // Envelope.seq: field 1, varint
  do {
    unsigned char byte = seq & 0x7f;
    seq >>= 7;
    if (seq != 0) byte |= 0x80;
    (*out)[n++] = byte;
  } while (seq != 0);
  return n;
}

}  // namespace

WebSocketSession::WebSocketSession(tcp::socket&& socket, const ServerContext* context, TopicMask topics)
    : ws_(std::move(socket)),
      ping_timer_(ws_.get_executor()),
      context_(context),
      topics_(topics),
      flow_(context->options.client_max_lag_s) {
  ++context_->counters.open_connections;
}

WebSocketSession::~WebSocketSession() { --context_->counters.open_connections; }

void WebSocketSession::Run(http::request<http::string_body> request) {
  beast::get_lowest_layer(ws_).expires_never();
  beast::error_code ec;
  beast::get_lowest_layer(ws_).socket().set_option(tcp::no_delay(true), ec);
  websocket::stream_base::timeout timeout;
  timeout.handshake_timeout = std::chrono::seconds(10);
  timeout.idle_timeout = std::chrono::seconds(30);
  timeout.keep_alive_pings = true;
  ws_.set_option(timeout);
  ws_.set_option(websocket::stream_base::decorator([](websocket::response_type& response) {
    response.set(http::field::server, "ttvision");
  }));
  ws_.read_message_max(context_->options.max_ws_message_bytes);
  ws_.binary(true);
  ws_.control_callback([this](websocket::frame_type kind, beast::string_view payload) { OnControl(kind, payload); });
  auto shared_request = std::make_shared<http::request<http::string_body>>(std::move(request));
  ws_.async_accept(*shared_request, [self = shared_from_this(), shared_request](beast::error_code e) {
    self->OnAccept(e);
  });
}

void WebSocketSession::OnAccept(beast::error_code ec) {
  if (ec) {
    TTV_LOG(DEBUG) << "websocket accept: " << ec.message();
    return;
  }
  if (std::shared_ptr<const std::string> info = context_->hub->server_info()) {
    Enqueue(Topic::kServerInfo, std::move(info));
  }
  joined_ = true;
  context_->hub->Join(shared_from_this());
  DoRead();
  SchedulePing();
}

bool WebSocketSession::lagging() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return !closing_ && !flow_.WouldAdmit(QueuedBytes(), NowMonotonicNs());
}

size_t WebSocketSession::QueuedBytes() const {
  size_t n = control_bytes_;
  for (size_t b : bytes_) n += b;
  return n;
}

void WebSocketSession::SchedulePing() {
  if (context_->options.client_ping_interval_s <= 0.0 || !joined_) return;
  ping_timer_.expires_after(std::chrono::nanoseconds(static_cast<int64_t>(context_->options.client_ping_interval_s * 1e9)));
  ping_timer_.async_wait(beast::bind_front_handler(&WebSocketSession::OnPingTimer, shared_from_this()));
}

void WebSocketSession::OnPingTimer(beast::error_code ec) {
  if (ec || !joined_) return;
  bool send = false;
  if (!pinging_) {
    std::lock_guard<std::mutex> lock(mutex_);
    if (!closing_ && flow_.CanPing()) {
      flow_.PingSent(++pings_sent_, NowMonotonicNs());
      send = true;
    }
  }
  if (send) {
    ping_payload_ = websocket::ping_data(StrCat("ttv", pings_sent_));
    pinging_ = true;
    // Beast sends it after the message being written, so it marks a place in the stream.
    ws_.async_ping(ping_payload_, [self = shared_from_this()](beast::error_code) { self->pinging_ = false; });
  }
  SchedulePing();
}

void WebSocketSession::OnControl(websocket::frame_type kind, beast::string_view payload) {
  // Beast's own keep-alive pings carry no payload; ours are "ttv<id>".
  if (kind != websocket::frame_type::pong || payload.size() < 4 || payload.substr(0, 3) != "ttv") return;
  uint64_t id = 0;
  for (char c : payload.substr(3)) {
    if (c < '0' || c > '9') return;
    id = id * 10 + static_cast<uint64_t>(c - '0');
  }
  std::lock_guard<std::mutex> lock(mutex_);
  flow_.Pong(id, NowMonotonicNs());
}

void WebSocketSession::DoRead() {
  ws_.async_read(buffer_, beast::bind_front_handler(&WebSocketSession::OnRead, shared_from_this()));
}

void WebSocketSession::OnRead(beast::error_code ec, size_t) {
  if (ec == websocket::error::message_too_big) {
    ++context_->counters.websocket_closed;
    return CloseWith(websocket::close_code::too_big,
                     StrCat("messages are limited to ", context_->options.max_ws_message_bytes, " bytes"));
  }
  if (ec) return Leave();
  const std::string text = beast::buffers_to_string(buffer_.data());
  buffer_.consume(buffer_.size());
  std::string error;
  TopicMask mask = 0;
  if (ParseSubscription(text, ws_.got_text(), &mask, &error)) {
    topics_ = mask;
    context_->hub->TopicsChanged();
    return DoRead();
  }
  TTV_LOG(INFO) << "websocket client closed: " << error;
  ++context_->counters.websocket_closed;
  CloseWith(websocket::close_code::policy_error, error);
}

void WebSocketSession::CloseWith(websocket::close_code code, std::string reason) {
  if (reason.size() > 120) reason.resize(120);  // a close frame's reason is short
  bool now = false;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    if (closing_) return;
    closing_ = true;
    queue_.clear();
    bytes_.fill(0);
    control_bytes_ = 0;
    close_reason_ = websocket::close_reason(code, reason);
    if (!writing_) {
      writing_ = true;  // no write may start after the close
      now = true;
    }
  }
  Leave();
  if (now) DoClose();
}

void WebSocketSession::DoClose() {
  ws_.async_close(close_reason_, [self = shared_from_this()](beast::error_code) {});
}

void WebSocketSession::Leave() {  // strand
  if (joined_.exchange(false)) context_->hub->Leave(this);
  ping_timer_.cancel();
}

void WebSocketSession::Shutdown() {
  asio::post(ws_.get_executor(), [self = shared_from_this()] {
    self->CloseWith(websocket::close_code::going_away, "server shutting down");
  });
}

void WebSocketSession::Enqueue(Topic topic, std::shared_ptr<const std::string> body) {
  bool start = false;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    if (closing_) return;
    const int64_t now_ns = NowMonotonicNs();
    if (IsDroppable(topic) && !flow_.Admit(QueuedBytes(), now_ns)) {
      // What the client has not read yet would keep it busy for about client_max_lag_s already.
      ++next_seq_;  // the gap shows
      ++dropped_;
      ++held_;
      if (now_ns - held_logged_ns_ > 30'000'000'000) {
        TTV_LOG(INFO) << "websocket client reads slower than the stream (" << std::fixed << std::setprecision(1)
                      << flow_.read_rate_bps() / 1024.0 << " KiB/s, last ping answered after "
                      << flow_.last_answer_s() << " s): " << held_ << " stream messages held back";
        held_logged_ns_ = now_ns;
        held_ = 0;
      }
      return;
    }
    Item item;
    item.topic = topic;
    item.enqueued_ns = now_ns;
    item.prefix_size = EncodeSeq(next_seq_++, &item.prefix);
    item.body = std::move(body);
    const size_t size = item.body->size() + item.prefix_size;
    queue_.push_back(std::move(item));
    const size_t limit = context_->options.client_queue_bytes;
    // Drops queue_[i], a stream message.
    auto drop = [this](size_t i) {
      bytes_[static_cast<int>(queue_[i].topic)] -= queue_[i].body->size() + queue_[i].prefix_size;
      queue_.erase(queue_.begin() + static_cast<std::ptrdiff_t>(i));
      ++dropped_;
    };
    if (IsDroppable(topic)) {
      bytes_[static_cast<int>(topic)] += size;
      // Drop this topic's oldest messages, never the one being written.
      for (size_t i = 0; bytes_[static_cast<int>(topic)] > limit && i + 1 < queue_.size();) {
        if (queue_[i].topic == topic) {
          drop(i);
        } else {
          ++i;
        }
      }
    } else {
      control_bytes_ += size;
    }
    // Stream messages older than client_max_lag_s are stale: dropped, oldest first (the queue is
    // in time order), never the one just queued; control messages wait their turn.
    const int64_t stale_ns = now_ns - static_cast<int64_t>(context_->options.client_max_lag_s * 1e9);
    for (size_t i = 0; i + 1 < queue_.size() && queue_[i].enqueued_ns < stale_ns;) {
      if (IsDroppable(queue_[i].topic)) {
        drop(i);
      } else {
        ++i;
      }
    }
    if (!writing_) {
      writing_ = true;
      start = true;
    }
    if (control_bytes_ > kControlBacklogFactor * limit) {
      closing_ = true;
      TTV_LOG(WARNING) << "websocket client stopped reading: closing it";
      asio::post(ws_.get_executor(), [self = shared_from_this()] {
        self->Leave();
        beast::error_code ec;
        beast::get_lowest_layer(self->ws_).socket().close(ec);
      });
      return;
    }
  }
  if (start) {
    asio::post(ws_.get_executor(), beast::bind_front_handler(&WebSocketSession::DoWrite, shared_from_this()));
  }
}

void WebSocketSession::DoWrite() {
  bool close = false;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    if (queue_.empty()) {
      if (closing_) {
        close = true;  // writing_ stays true: nothing is written after the close
      } else {
        writing_ = false;
        return;
      }
    } else {
      in_flight_ = std::move(queue_.front());
      queue_.pop_front();
      const size_t size = in_flight_.body->size() + in_flight_.prefix_size;
      flow_.Written(size);
      if (IsDroppable(in_flight_.topic)) {
        bytes_[static_cast<int>(in_flight_.topic)] -= size;
      } else {
        control_bytes_ -= size;
      }
    }
  }
  if (close) return DoClose();
  const std::array<asio::const_buffer, 2> buffers = {
      asio::const_buffer(in_flight_.prefix.data(), in_flight_.prefix_size),
      asio::const_buffer(in_flight_.body->data(), in_flight_.body->size())};
  ws_.async_write(buffers, beast::bind_front_handler(&WebSocketSession::OnWrite, shared_from_this()));
}

void WebSocketSession::OnWrite(beast::error_code ec, size_t) {
  in_flight_.body.reset();
  if (ec) {
    {
      std::lock_guard<std::mutex> lock(mutex_);
      closing_ = true;
      queue_.clear();
    }
    return Leave();
  }
  DoWrite();
}

}  // namespace ttv::net
