#include "net/sessions.h"

#include <iomanip>

#include "core/time.h"

namespace ttv::net {
namespace {

// A Foxglove client's subscriptions at most.
constexpr size_t kMaxSubscriptions = 1024;

// A client whose never-dropped messages pile up this far past its queue limit is gone.
constexpr size_t kControlBacklogFactor = 8;

size_t EncodeSeq(uint64_t seq, std::array<unsigned char, 13>* out) {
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

WebSocketSession::WebSocketSession(tcp::socket&& socket, const ServerContext* context, TopicMask topics,
                                   WsProtocol protocol)
    : ws_(std::move(socket)),
      ping_timer_(ws_.get_executor()),
      context_(context),
      protocol_(protocol),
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
  const bool foxglove = protocol_ == WsProtocol::kFoxglove;
  ws_.set_option(websocket::stream_base::decorator([foxglove](websocket::response_type& response) {
    response.set(http::field::server, "ttvision");
    if (foxglove) response.set(http::field::sec_websocket_protocol, kFoxgloveSubprotocol);
  }));
  // A Foxglove client subscribes to many channels in one message.
  ws_.read_message_max(foxglove ? std::max<size_t>(context_->options.max_ws_message_bytes, 64 * 1024)
                                : context_->options.max_ws_message_bytes);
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
  if (protocol_ == WsProtocol::kFoxglove) {
    for (std::shared_ptr<const std::string> hello : context_->hub->FoxgloveHello()) EnqueueText(std::move(hello));
  } else if (std::shared_ptr<const std::string> info = context_->hub->server_info()) {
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
  if (protocol_ == WsProtocol::kFoxglove) {
    OnFoxgloveMessage(text, ws_.got_text());
    return DoRead();
  }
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
    stream_bytes_.clear();
    stream_bytes_total_ = 0;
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
    Item item;
    item.key = static_cast<uint32_t>(topic);
    item.droppable = IsDroppable(topic);
    item.prefix_size = EncodeSeq(next_seq_++, &item.prefix);  // held or dropped, the gap shows
    item.body = std::move(body);
    start = PushLocked(std::move(item), NowMonotonicNs());
  }
  if (start) StartWrite();
}

std::vector<uint32_t> WebSocketSession::channels() const {
  std::lock_guard<std::mutex> lock(mutex_);
  std::vector<uint32_t> out;
  for (const auto& [id, channel] : subscriptions_) out.push_back(channel);
  return out;
}

void WebSocketSession::EnqueueChannel(uint32_t channel, uint64_t time_ns, std::shared_ptr<const std::string> data,
                                      bool stream) {
  bool start = false;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    const int64_t now_ns = NowMonotonicNs();
    for (const auto& [id, subscribed] : subscriptions_) {
      if (subscribed != channel) continue;
      Item item;
      item.key = kChannelKey + channel;
      item.droppable = stream;
      // Foxglove's message data: opcode 0x01, subscription id (u32 LE), log time (u64 LE, ns).
      item.prefix[0] = 0x01;
      for (int b = 0; b < 4; ++b) item.prefix[1 + b] = static_cast<unsigned char>(id >> (8 * b));
      for (int b = 0; b < 8; ++b) item.prefix[5 + b] = static_cast<unsigned char>(time_ns >> (8 * b));
      item.prefix_size = 13;
      item.body = data;
      start = PushLocked(std::move(item), now_ns) || start;
    }
  }
  if (start) StartWrite();
}

void WebSocketSession::EnqueueText(std::shared_ptr<const std::string> json) {
  bool start = false;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    Item item;
    item.key = static_cast<uint32_t>(Topic::kServerInfo);
    item.text = true;
    item.body = std::move(json);
    start = PushLocked(std::move(item), NowMonotonicNs());
  }
  if (start) StartWrite();
}

void WebSocketSession::StartWrite() {
  asio::post(ws_.get_executor(), beast::bind_front_handler(&WebSocketSession::DoWrite, shared_from_this()));
}

bool WebSocketSession::PushLocked(Item item, int64_t now_ns) {
  if (closing_) return false;
  if (item.droppable && !flow_.Admit(QueuedBytes(), now_ns)) {
    // What the client has not read yet would keep it busy for about client_max_lag_s already.
    ++dropped_;
    ++held_;
    if (now_ns - held_logged_ns_ > 30'000'000'000) {
      TTV_LOG(INFO) << "websocket client reads slower than the stream (" << std::fixed << std::setprecision(1)
                    << flow_.read_rate_bps() / 1024.0 << " KiB/s, last ping answered after "
                    << flow_.last_answer_s() << " s): " << held_ << " stream messages held back";
      held_logged_ns_ = now_ns;
      held_ = 0;
    }
    return false;
  }
  const uint32_t key = item.key;
  const bool droppable = item.droppable;
  item.enqueued_ns = now_ns;
  const size_t size = item.body->size() + item.prefix_size;
  queue_.push_back(std::move(item));
  const size_t limit = context_->options.client_queue_bytes;
  // Drops queue_[i], a stream message.
  auto drop = [this](size_t i) {
    const size_t bytes = queue_[i].body->size() + queue_[i].prefix_size;
    stream_bytes_[queue_[i].key] -= bytes;
    stream_bytes_total_ -= bytes;
    queue_.erase(queue_.begin() + static_cast<std::ptrdiff_t>(i));
    ++dropped_;
  };
  if (droppable) {
    size_t& bytes = stream_bytes_[key];
    bytes += size;
    stream_bytes_total_ += size;
    // Drop this stream's oldest messages, never the one just queued.
    for (size_t i = 0; stream_bytes_[key] > limit && i + 1 < queue_.size();) {
      if (queue_[i].droppable && queue_[i].key == key) {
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
    if (queue_[i].droppable) {
      drop(i);
    } else {
      ++i;
    }
  }
  if (control_bytes_ > kControlBacklogFactor * limit) {
    closing_ = true;
    TTV_LOG(WARNING) << "websocket client stopped reading: closing it";
    asio::post(ws_.get_executor(), [self = shared_from_this()] {
      self->Leave();
      beast::error_code ec;
      beast::get_lowest_layer(self->ws_).socket().close(ec);
    });
    return false;
  }
  if (writing_) return false;
  writing_ = true;
  return true;
}

void WebSocketSession::OnFoxgloveMessage(const std::string& text, bool is_text) {
  const FoxgloveRequest request = ParseFoxgloveRequest(text, is_text);
  using Op = FoxgloveRequest::Op;
  if (!request.error.empty()) SendStatus(request.op == Op::kUnsupported ? 1 : 2, request.error);
  bool changed = false, subscribed = false;
  for (const auto& [id, channel] : request.subscribe) {
    if (!context_->hub->HasChannel(channel)) {
      SendStatus(2, StrCat("no channel ", channel, " is advertised"));
      continue;
    }
    bool full = false;
    {
      std::lock_guard<std::mutex> lock(mutex_);
      full = subscriptions_.size() >= kMaxSubscriptions && !subscriptions_.count(id);
      if (!full) subscriptions_[id] = channel;
    }
    if (full) {
      SendStatus(2, StrCat("at most ", kMaxSubscriptions, " subscriptions per client"));
      continue;
    }
    changed = subscribed = true;
  }
  {
    std::lock_guard<std::mutex> lock(mutex_);
    for (uint32_t id : request.unsubscribe) changed = subscriptions_.erase(id) > 0 || changed;
  }
  if (subscribed) context_->hub->FoxgloveSubscribed(this);
  if (changed) context_->hub->TopicsChanged();
}

void WebSocketSession::SendStatus(int level, const std::string& message) {
  EnqueueText(std::make_shared<const std::string>(FoxgloveStatusJson(level, message)));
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
      if (in_flight_.droppable) {
        stream_bytes_[in_flight_.key] -= size;
        stream_bytes_total_ -= size;
      } else {
        control_bytes_ -= size;
      }
    }
  }
  if (close) return DoClose();
  ws_.text(in_flight_.text);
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
