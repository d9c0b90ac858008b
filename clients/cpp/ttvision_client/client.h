// A small C++ client of the ttvision WebSocket stream (Boost.Beast underneath, kept out of this
// header): connect, choose topics, a callback per decoded ttvision.v1.Envelope, automatic
// reconnect with a growing delay, and seq-gap counting.
//
//   ttvision_client::Options options;
//   options.url = "ws://127.0.0.1:8080/ws";
//   options.topics = {"ball", "prediction"};
//   ttvision_client::Client client(options);
//   client.Start([](const ttvision::v1::Envelope& e) { ... });   // a background thread
//   ...
//   client.Stop();
#pragma once

#include <atomic>
#include <cstdint>
#include <functional>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

namespace ttvision::v1 {
class Envelope;
}

namespace ttvision_client {

struct Options {
  std::string url = "ws://127.0.0.1:8080/ws";  // ws://HOST[:PORT]/PATH (no TLS)
  std::vector<std::string> topics;             // empty: the server's defaults
  std::string token;                           // sent as Authorization: Bearer when set
  bool reconnect = true;
  double min_backoff_s = 0.5;                  // doubles after each failed attempt...
  double max_backoff_s = 5.0;                  // ...up to this
  size_t max_message_bytes = 16u << 20;
};

struct Stats {
  uint64_t connects = 0;   // connections opened
  uint64_t messages = 0;   // envelopes decoded
  uint64_t gaps = 0;       // messages the server dropped for this client (seq gaps)
  bool connected = false;
  std::string last_error;  // why the last connection ended or failed
};

// Splits ws://host:port/path; false (and `error`) when it is not such a URL.
bool ParseUrl(const std::string& url, std::string* host, std::string* port, std::string* target,
              std::string* error);

// The current time as ns since the Unix epoch (the clock of publish_time_ns).
int64_t NowRealtimeNs();

class Client {
 public:
  using Callback = std::function<void(const ttvision::v1::Envelope&)>;

  explicit Client(Options options);
  ~Client();  // Stop()s
  Client(const Client&) = delete;
  Client& operator=(const Client&) = delete;

  // Connects in a background thread and calls `on_message` there for every envelope, across
  // reconnects, until Stop(). The first envelope of every connection is server_info.
  void Start(Callback on_message);
  // Closes the connection and joins the thread.
  void Stop();
  // Replaces the topics on the open connection (and for later ones).
  void SetTopics(std::vector<std::string> topics);
  Stats stats() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace ttvision_client
