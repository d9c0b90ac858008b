#include "net/hub.h"

#include <algorithm>
#include <nlohmann/json.hpp>

#include "ttvision/v1/envelope.pb.h"

namespace ttv::net {
namespace {

constexpr std::string_view kNames[] = {"ball",   "prediction", "racket",  "stroke",
                                       "status", "calibration", "recording", "bounce",   "preview",
                                       "observations", "server_info"};

}  // namespace

std::string_view TopicName(Topic topic) { return kNames[static_cast<int>(topic)]; }

std::optional<Topic> TopicFromName(std::string_view name) {
  for (int i = 0; i < kTopicCount; ++i) {
    if (kNames[i] == name) return static_cast<Topic>(i);
  }
  return std::nullopt;
}

bool IsDroppable(Topic topic) {
  return topic == Topic::kBall || topic == Topic::kPrediction || topic == Topic::kRacket ||
         topic == Topic::kPreview || topic == Topic::kObservations;
}

TopicMask DefaultTopics() {
  TopicMask mask = 0;
  for (int i = 0; i < kTopicCount; ++i) {
    const Topic t = static_cast<Topic>(i);
    if (t != Topic::kPreview && t != Topic::kObservations) mask |= Bit(t);
  }
  return mask;
}

bool ParseSubscription(std::string_view message, bool is_text, TopicMask* mask, std::string* error) {
  *error = "expected a JSON text message {\"topics\": [\"ball\", ...]}";
  if (!is_text) {
    *error = "binary messages are not accepted; " + *error;
    return false;
  }
  const nlohmann::json parsed = nlohmann::json::parse(message, nullptr, false);
  if (!parsed.is_object() || parsed.size() != 1 || !parsed.contains("topics")) return false;
  const nlohmann::json& topics = parsed["topics"];
  std::string list;
  bool ok = topics.is_string();
  if (ok) list = topics.get<std::string>();
  if (topics.is_array()) {
    ok = true;
    for (const auto& t : topics) {
      if (!t.is_string()) {
        ok = false;
      } else {
        list += (list.empty() ? "" : ",") + t.get<std::string>();
      }
    }
  }
  if (!ok) {
    *error = "\"topics\" must be a string or a list of strings";
    return false;
  }
  return ParseTopics(list, mask, error);
}

bool ParseTopics(std::string_view list, TopicMask* mask, std::string* error) {
  TopicMask out = Bit(Topic::kServerInfo);
  size_t start = 0;
  while (start <= list.size()) {
    size_t end = list.find(',', start);
    if (end == std::string_view::npos) end = list.size();
    const std::string_view name = list.substr(start, end - start);
    if (!name.empty()) {
      const std::optional<Topic> topic = TopicFromName(name);
      if (!topic) {
        std::string known;
        for (int i = 0; i + 1 < kTopicCount; ++i) known += (i ? "," : "") + std::string(kNames[i]);
        *error = "unknown topic \"" + std::string(name) + "\" (" + known + ")";
        return false;
      }
      out |= Bit(*topic);
    }
    start = end + 1;
  }
  *mask = out;
  return true;
}

Topic TopicOfEnvelope(const ttvision::v1::Envelope& envelope) {
  using E = ttvision::v1::Envelope;
  switch (envelope.payload_case()) {
    case E::kServerInfo: return Topic::kServerInfo;
    case E::kBall: return Topic::kBall;
    case E::kPrediction: return Topic::kPrediction;
    case E::kRacket: return Topic::kRacket;
    case E::kStroke: return Topic::kStroke;
    case E::kStatus: return Topic::kStatus;
    case E::kObservations: return Topic::kObservations;
    case E::kImage: return Topic::kPreview;
    case E::kCalibration: return Topic::kCalibration;
    case E::kRecording: return Topic::kRecording;
    case E::kBounce: return Topic::kBounce;
    case E::PAYLOAD_NOT_SET: break;
  }
  return Topic::kCount;
}

void Hub::SetServerInfo(std::shared_ptr<const std::string> server_info_body) {
  std::lock_guard<std::mutex> lock(mutex_);
  server_info_ = std::move(server_info_body);
}

std::shared_ptr<const std::string> Hub::server_info() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return server_info_;
}

void Hub::Publish(std::shared_ptr<const ttvision::v1::Envelope> envelope) {
  const Topic topic = TopicOfEnvelope(*envelope);
  if (topic == Topic::kCount) return;
  std::vector<std::shared_ptr<ClientSink>> targets;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    for (const auto& c : clients_) {
      if (c->topics() & Bit(topic)) targets.push_back(c);
    }
  }
  ++published_;
  if (targets.empty()) return;
  // Serialised once, seq 0 (absent on the wire): each client prepends its own seq field.
  auto body = std::make_shared<std::string>();
  envelope->SerializeToString(body.get());
  std::shared_ptr<const std::string> shared = std::move(body);
  for (const auto& c : targets) c->Enqueue(topic, shared);
}

bool Hub::Wants(std::string_view topic) const {
  const std::optional<Topic> t = TopicFromName(topic);
  return t && (wanted_.load() & Bit(*t));
}

void Hub::Join(const std::shared_ptr<ClientSink>& client) {
  std::lock_guard<std::mutex> lock(mutex_);
  clients_.push_back(client);
  TopicMask mask = 0;
  for (const auto& c : clients_) mask |= c->topics();
  wanted_.store(mask);
}

void Hub::Leave(const ClientSink* client) {
  std::lock_guard<std::mutex> lock(mutex_);
  const auto it = std::find_if(clients_.begin(), clients_.end(),
                               [&](const auto& c) { return c.get() == client; });
  if (it == clients_.end()) return;
  dropped_by_departed_ += (*it)->dropped();
  clients_.erase(it);
  TopicMask mask = 0;
  for (const auto& c : clients_) mask |= c->topics();
  wanted_.store(mask);
}

void Hub::TopicsChanged() {
  std::lock_guard<std::mutex> lock(mutex_);
  TopicMask mask = 0;
  for (const auto& c : clients_) mask |= c->topics();
  wanted_.store(mask);
}

void Hub::ShutdownAll() {
  std::vector<std::shared_ptr<ClientSink>> all;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    all = clients_;
  }
  for (const auto& c : all) c->Shutdown();
}

HubStats Hub::stats() const {
  std::lock_guard<std::mutex> lock(mutex_);
  HubStats s;
  s.clients = static_cast<uint32_t>(clients_.size());
  s.messages_published = published_.load();
  s.messages_dropped = dropped_by_departed_;
  for (const auto& c : clients_) {
    s.messages_dropped += c->dropped();
    if (c->lagging()) ++s.clients_lagging;
  }
  return s;
}

}  // namespace ttv::net
