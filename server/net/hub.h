// The fan-out of the WebSocket stream (Beast's chat-multi pattern without Beast in the header):
// each Envelope is serialised once into a shared string and handed to every subscribed client
// outside the lock. Each client keeps its own bounded queues (websocket_session.cc).
#pragma once

#include <atomic>
#include <cstdint>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "core/rig.h"
#include "pipeline/live_pipeline.h"

namespace ttv::net {

// WebSocket topics (?topics=...). Control topics are never dropped from a client's queue.
enum class Topic : int {
  kBall,
  kPrediction,
  kRacket,
  kStroke,
  kStatus,
  kCalibration,
  kRecording,
  kBounce,
  kPreview,
  kObservations,
  kServerInfo,
  kCount
};
constexpr int kTopicCount = static_cast<int>(Topic::kCount);
std::string_view TopicName(Topic topic);
std::optional<Topic> TopicFromName(std::string_view name);
// Stream topics lose their oldest messages when a client falls behind; the others never do.
bool IsDroppable(Topic topic);
using TopicMask = uint32_t;
constexpr TopicMask Bit(Topic t) { return TopicMask{1} << static_cast<int>(t); }
// Everything but preview and observations, plus server_info.
TopicMask DefaultTopics();
// "ball,racket" -> mask (server_info always included); an error names the unknown topic.
bool ParseTopics(std::string_view list, TopicMask* mask, std::string* error);
// The one message a WebSocket client may send: the text {"topics": "ball,racket"} or
// {"topics": ["ball", ...]}. False with the reason (sent in the close frame) otherwise.
bool ParseSubscription(std::string_view message, bool is_text, TopicMask* mask, std::string* error);

// A Foxglove client's message (foxglove.websocket.v1): subscribe or unsubscribe. Anything else
// is answered with a status message (`error` says why), not by closing the connection.
struct FoxgloveRequest {
  enum class Op { kSubscribe, kUnsubscribe, kInvalid, kUnsupported };
  Op op = Op::kInvalid;
  std::vector<std::pair<uint32_t, uint32_t>> subscribe;  // (subscription id, channel id)
  std::vector<uint32_t> unsubscribe;                      // subscription ids
  std::string error;  // the invalid entries or the unsupported op; empty when all was fine
};
FoxgloveRequest ParseFoxgloveRequest(std::string_view message, bool is_text);
// Foxglove's status message: {"op": "status", "level": 0 info | 1 warning | 2 error, "message"}.
std::string FoxgloveStatusJson(int level, const std::string& message);

// One connected client, as the hub sees it.
class ClientSink {
 public:
  virtual ~ClientSink() = default;
  virtual TopicMask topics() const = 0;
  // Must not block: queue, drop the oldest if over the limit, start a write.
  virtual void Enqueue(Topic topic, std::shared_ptr<const std::string> body) = 0;
  virtual uint64_t dropped() const = 0;
  // Its stream topics are held back: it answers the server's pings too late (a slow reader).
  virtual bool lagging() const { return false; }
  // Closes the connection (1001 going away) after what is queued.
  virtual void Shutdown() = 0;

  // A Foxglove client (the /foxglove endpoint, foxglove.websocket.v1): its topics() are 0, it
  // takes the messages of the channels it subscribed to instead.
  virtual bool foxglove() const { return false; }
  virtual std::vector<uint32_t> channels() const { return {}; }
  // A message on `channel` (each subscription to it gets one); `stream`: may be dropped.
  virtual void EnqueueChannel(uint32_t /*channel*/, uint64_t /*time_ns*/,
                              std::shared_ptr<const std::string> /*data*/, bool /*stream*/) {}
  // A JSON text message (advertise, unadvertise, status); never dropped.
  virtual void EnqueueText(std::shared_ptr<const std::string> /*json*/) {}
};

struct HubStats {
  uint32_t clients = 0;
  uint64_t messages_published = 0;
  uint64_t messages_dropped = 0;  // over all clients, past and present
  uint32_t clients_lagging = 0;   // now: stream topics held back (ClientSink::lagging)
};

class Hub final : public Publisher {
 public:
  Hub();
  ~Hub() override;

  // The first message of every connection (its seq and publish time are set per client).
  void SetServerInfo(std::shared_ptr<const std::string> server_info_body);
  std::shared_ptr<const std::string> server_info() const;

  void Publish(std::shared_ptr<const ttvision::v1::Envelope> envelope) override;
  bool Wants(std::string_view topic) const override;

  void Join(const std::shared_ptr<ClientSink>& client);
  void Leave(const ClientSink* client);
  // A client changed its topics.
  void TopicsChanged();
  void ShutdownAll();
  HubStats stats() const;

  // The Foxglove side (foxglove/foxglove.h): the rig its channels describe. Advertises the
  // cameras' channels anew when the cameras change, and sends the rig's messages (the table,
  // /tf, each camera's calibration) to the Foxglove clients. Call at start and about once a second.
  void SetRig(const Rig& rig);
  // A new Foxglove client's first messages: serverInfo and advertise (JSON).
  std::vector<std::shared_ptr<const std::string>> FoxgloveHello() const;
  // Whether `channel` is advertised now.
  bool HasChannel(uint32_t channel) const;
  // A Foxglove client subscribed: it gets the rig's latest messages at once.
  void FoxgloveSubscribed(ClientSink* client);

 private:
  struct Foxglove;
  TopicMask WantedLocked() const;  // mutex_ held
  std::unique_ptr<Foxglove> foxglove_;
  mutable std::mutex mutex_;
  std::vector<std::shared_ptr<ClientSink>> clients_;
  std::shared_ptr<const std::string> server_info_;
  std::atomic<uint64_t> published_{0};
  uint64_t dropped_by_departed_ = 0;
  std::atomic<TopicMask> wanted_{0};
};

// The topic of an envelope's payload (kCount when none).
Topic TopicOfEnvelope(const ttvision::v1::Envelope& envelope);

}  // namespace ttv::net
