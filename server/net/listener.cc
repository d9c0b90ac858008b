#include <filesystem>
#include <thread>

#include "core/thread_priority.h"

#include "net/sessions.h"

namespace ttv::net {

Status NetOptions::Check() const {
  if (host.empty()) return Status::BadField("host", "must not be empty");
  TTV_OPTION_GE(port, 0);
  TTV_OPTION_LE(port, 65535);
  TTV_OPTION_GE(threads, 1);
  TTV_OPTION_GE(max_body_bytes, size_t{1024});
  TTV_OPTION_GE(max_ws_message_bytes, size_t{256});
  TTV_OPTION_GE(client_queue_bytes, size_t{4096});
  TTV_OPTION_GT(client_max_lag_s, 0.0);
  TTV_OPTION_GE(client_ping_interval_s, 0.0);
  TTV_OPTION_GE(max_connections, 4);
  TTV_OPTION_GT(read_timeout_s, 0.0);
  return Status::Ok();
}

void HttpSessionRegistry::Add(HttpSession* session) {
  std::lock_guard<std::mutex> lock(mutex_);
  sessions_.insert(session);
}

void HttpSessionRegistry::Remove(HttpSession* session) {
  std::lock_guard<std::mutex> lock(mutex_);
  sessions_.erase(session);
}

bool HttpSessionRegistry::EvictLongestWaiting() {
  std::lock_guard<std::mutex> lock(mutex_);
  HttpSession* oldest = nullptr;
  for (HttpSession* session : sessions_) {
    const int64_t since = session->waiting_since_ns();
    if (since != 0 && (oldest == nullptr || since < oldest->waiting_since_ns())) oldest = session;
  }
  // Under the lock: the session's destructor (which removes it) cannot finish meanwhile.
  return oldest != nullptr && oldest->Evict();
}

Listener::Listener(asio::io_context& ioc, const ServerContext* context)
    : ioc_(ioc), acceptor_(asio::make_strand(ioc)), backoff_(acceptor_.get_executor()), context_(context) {}

beast::error_code Listener::Open(const tcp::endpoint& endpoint) {
  beast::error_code ec;
  acceptor_.open(endpoint.protocol(), ec);
  if (ec) return ec;
  acceptor_.set_option(asio::socket_base::reuse_address(true), ec);
  if (ec) return ec;
  acceptor_.bind(endpoint, ec);
  if (ec) return ec;
  acceptor_.listen(asio::socket_base::max_listen_connections, ec);
  if (ec) return ec;
  port_ = acceptor_.local_endpoint().port();
  return ec;
}

void Listener::Close() {
  asio::post(acceptor_.get_executor(), [self = shared_from_this()] {
    beast::error_code ec;
    self->acceptor_.close(ec);
  });
}

void Listener::DoAccept() {
  acceptor_.async_accept(asio::make_strand(ioc_),
                         beast::bind_front_handler(&Listener::OnAccept, shared_from_this()));
}

void Listener::OnAccept(beast::error_code ec, tcp::socket socket) {
  if (ec == asio::error::operation_aborted || !acceptor_.is_open()) return;
  AtomicNetCounters& counters = context_->counters;
  if (ec) {
    // Out of file descriptors (or another transient failure): try again shortly rather than in
    // a busy loop; the pending connections wait in the backlog.
    ++counters.refused;
    static std::atomic<int64_t> last_logged_s{0};
    const int64_t now_s = std::chrono::duration_cast<std::chrono::seconds>(
                              std::chrono::steady_clock::now().time_since_epoch()).count();
    if (now_s - last_logged_s.exchange(now_s) >= 10) {
      TTV_LOG(WARNING) << "accept: " << ec.message() << " (counted in status: network.refused)";
    }
    backoff_.expires_after(std::chrono::milliseconds(50));
    backoff_.async_wait([self = shared_from_this()](beast::error_code) { self->DoAccept(); });
    return;
  }
  ++counters.connections;
  if (counters.open_connections.load() >= context_->options.max_connections &&
      !context_->http_sessions.EvictLongestWaiting()) {
    ++counters.refused;
    beast::error_code ignored;
    socket.close(ignored);
  } else {
    std::make_shared<HttpSession>(std::move(socket), context_)->Run();
  }
  DoAccept();
}

struct Server::Impl {
  ServerContext context;
  asio::io_context ioc;
  std::shared_ptr<Listener> listener;
  std::vector<std::thread> threads;
  std::optional<asio::executor_work_guard<asio::io_context::executor_type>> work;
  bool stopped = false;

  explicit Impl(int threads) : ioc(threads) {}
};

Server::Server(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
Server::~Server() { Stop(); }

Result<std::unique_ptr<Server>> Server::Start(const NetOptions& options, const Router* router,
                                              Hub* hub, Authenticator* auth) {
  TTV_RETURN_IF_ERROR(options.Check());
  auto impl = std::make_unique<Impl>(options.threads);
  impl->context.options = options;
  impl->context.router = router;
  impl->context.hub = hub;
  impl->context.auth = auth;
  if (!options.web_root.empty()) {
    std::error_code ec;
    const std::filesystem::path root = std::filesystem::canonical(options.web_root, ec);
    if (ec) {
      TTV_LOG(WARNING) << "web_root " << options.web_root << ": " << ec.message()
                       << " (the dashboard is not served)";
    } else {
      impl->context.web_root_canonical = root.string();
    }
  }
  beast::error_code ec;
  const asio::ip::address address = asio::ip::make_address(options.host, ec);
  if (ec) return Status::BadField("host", StrCat("\"", options.host, "\" is not an IP address"));
  impl->listener = std::make_shared<Listener>(impl->ioc, &impl->context);
  ec = impl->listener->Open(tcp::endpoint(address, static_cast<unsigned short>(options.port)));
  if (ec) {
    return Status(StatusCode::kUnavailable,
                  StrCat("cannot listen on ", options.host, ":", options.port, ": ", ec.message()));
  }
  impl->listener->Run();
  impl->work.emplace(impl->ioc.get_executor());
  for (int i = 0; i < options.threads; ++i) {
    impl->threads.emplace_back([ioc = &impl->ioc, nice = options.nice, i] {
      SetCurrentThreadName("net-" + std::to_string(i));
      // Behind the pipeline's threads: many viewers must not slow the processing.
      if (nice != 0) (void)SetCurrentThreadNice(nice);
      for (;;) {
        try {
          ioc->run();
          return;
        } catch (const std::exception& e) {
          TTV_LOG(ERROR) << "network thread: " << e.what() << " (serving on)";
        }
      }
    });
  }
  return std::unique_ptr<Server>(new Server(std::move(impl)));
}

uint16_t Server::port() const { return impl_->listener->port(); }

NetCounters Server::counters() const {
  const AtomicNetCounters& c = impl_->context.counters;
  NetCounters out;
  out.connections = c.connections.load();
  out.open_connections = static_cast<uint32_t>(std::max<int64_t>(0, c.open_connections.load()));
  out.refused = c.refused.load();
  out.evicted = c.evicted.load();
  out.http_requests = c.http_requests.load();
  out.http_rejected = c.http_rejected.load();
  out.read_timeouts = c.read_timeouts.load();
  out.websocket_closed = c.websocket_closed.load();
  return out;
}

void Server::Stop() {
  if (impl_->stopped) return;
  impl_->stopped = true;
  impl_->listener->Close();
  impl_->context.hub->ShutdownAll();
  // Let the close frames go out, then stop.
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::milliseconds(500);
  while (impl_->context.hub->stats().clients > 0 && std::chrono::steady_clock::now() < deadline) {
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  impl_->work.reset();
  impl_->ioc.stop();
  for (std::thread& t : impl_->threads) t.join();
}

}  // namespace ttv::net
