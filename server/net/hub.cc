#include "net/hub.h"

#include <algorithm>
#include <boost/beast/core/detail/base64.hpp>
#include <map>
#include <nlohmann/json.hpp>

#include "core/time.h"
#include "foxglove/foxglove.h"
#include "ttvision/v1/envelope.pb.h"

namespace ttv::net {
namespace {

constexpr std::string_view kNames[] = {"ball",   "prediction", "racket",  "stroke",
                                       "status", "calibration", "recording", "bounce",   "preview",
                                       "observations", "server_info"};

std::string Base64(const std::string& bytes) {
  namespace b64 = boost::beast::detail::base64;
  std::string out(b64::encoded_size(bytes.size()), '\0');
  out.resize(b64::encode(out.data(), bytes.data(), bytes.size()));
  return out;
}

// Which of our topics a Foxglove channel is made from (what the pipeline must produce for it).
TopicMask NeedsOf(const std::string& topic) {
  if (topic == foxglove::kSceneTopic) {
    return Bit(Topic::kBall) | Bit(Topic::kPrediction) | Bit(Topic::kRacket) | Bit(Topic::kBounce);
  }
  if (topic.ends_with("/image/compressed") || topic.ends_with("/image")) return Bit(Topic::kPreview);
  if (topic.ends_with("/observations")) return Bit(Topic::kObservations);
  if (const std::optional<Topic> t = TopicFromName(std::string_view(topic).substr(1))) return Bit(*t);
  return 0;  // /tf, /<camera>/calibration: the rig's, sent by SetRig
}

}  // namespace

// The channels of the Foxglove endpoint and the conversion of our messages (foxglove/foxglove.h).
struct Hub::Foxglove {
  struct Channel {
    uint32_t id = 0;
    foxglove::ChannelSpec spec;
    TopicMask needs = 0;
  };
  mutable std::mutex mutex;
  foxglove::SceneConverter converter{Rig{}};
  std::vector<std::string> camera_names;
  std::vector<Channel> channels;
  std::map<std::string, uint32_t> ids;  // topic -> channel id; an id is never reused
  uint32_t next_id = 1;
  std::shared_ptr<const std::string> advertise;
  std::vector<foxglove::Message> rig_messages;  // made when a Foxglove client needs them
  bool rig_messages_stale = true;               // the rig changed since

  // Each message to every sink (shared or plain pointers) on its channel (mutex held).
  template <typename Sinks>
  void Send(const std::vector<foxglove::Message>& messages, const Sinks& sinks) const {
    for (const foxglove::Message& m : messages) {
      const Channel* channel = Find(m.topic);
      if (channel == nullptr) continue;  // a camera not in the rig
      for (const auto& c : sinks) c->EnqueueChannel(channel->id, m.time_ns, m.data, channel->spec.stream);
    }
  }

  // The rig's messages, made anew after a change (mutex held).
  const std::vector<foxglove::Message>& RigMessages() {
    if (rig_messages_stale) {
      rig_messages = converter.RigMessages(static_cast<uint64_t>(NowRealtimeNs()));
      rig_messages_stale = false;
    }
    return rig_messages;
  }

  Foxglove() { Advertise(Rig{}); }

  const Channel* Find(const std::string& topic) const {
    const auto it = ids.find(topic);
    if (it == ids.end()) return nullptr;
    for (const Channel& c : channels) {
      if (c.id == it->second) return &c;
    }
    return nullptr;
  }

  // New channels for `rig`; returns the ids no longer advertised.
  std::vector<uint32_t> Advertise(const Rig& rig) {
    std::vector<uint32_t> gone;
    for (const Channel& c : channels) gone.push_back(c.id);
    channels.clear();
    nlohmann::json list = nlohmann::json::array();
    for (foxglove::ChannelSpec& spec : foxglove::Channels(rig)) {
      auto [it, added] = ids.try_emplace(spec.topic, next_id);
      if (added) ++next_id;
      Channel c{it->second, std::move(spec), 0};
      c.needs = NeedsOf(c.spec.topic);
      list.push_back({{"id", c.id}, {"topic", c.spec.topic}, {"encoding", "protobuf"},
                      {"schemaName", c.spec.schema_name}, {"schema", Base64(c.spec.schema_data)},
                      {"schemaEncoding", "protobuf"}});
      gone.erase(std::remove(gone.begin(), gone.end(), c.id), gone.end());
      channels.push_back(std::move(c));
    }
    advertise = std::make_shared<const std::string>(nlohmann::json{{"op", "advertise"}, {"channels", list}}.dump());
    camera_names.clear();
    for (const RigCamera& c : rig.cameras) camera_names.push_back(c.model.name);
    return gone;
  }

  TopicMask Needs(const std::vector<uint32_t>& subscribed) const {
    TopicMask mask = 0;
    for (const Channel& c : channels) {
      if (std::find(subscribed.begin(), subscribed.end(), c.id) != subscribed.end()) mask |= c.needs;
    }
    return mask;
  }
};

Hub::Hub() : foxglove_(std::make_unique<Foxglove>()) {}
Hub::~Hub() = default;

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

FoxgloveRequest ParseFoxgloveRequest(std::string_view text, bool is_text) {
  using Op = FoxgloveRequest::Op;
  FoxgloveRequest r;
  const nlohmann::json message = is_text ? nlohmann::json::parse(text, nullptr, false) : nlohmann::json();
  if (!message.is_object() || !message.contains("op") || !message["op"].is_string()) {
    r.error = "expected a JSON text message with an \"op\" (subscribe, unsubscribe)";
    return r;
  }
  const std::string op = message["op"].get<std::string>();
  auto u32 = [](const nlohmann::json& v) { return v.is_number_unsigned() && v.get<uint64_t>() <= UINT32_MAX; };
  if (op == "subscribe") {
    if (!message.contains("subscriptions") || !message["subscriptions"].is_array()) {
      r.error = "subscribe needs \"subscriptions\": [{\"id\": <uint32>, \"channelId\": <uint32>}, ...]";
      return r;
    }
    r.op = Op::kSubscribe;
    for (const nlohmann::json& s : message["subscriptions"]) {
      if (!s.is_object() || !s.contains("id") || !s.contains("channelId") || !u32(s["id"]) || !u32(s["channelId"])) {
        r.error = "a subscription is {\"id\": <uint32>, \"channelId\": <uint32>}";
        continue;
      }
      r.subscribe.emplace_back(s["id"].get<uint32_t>(), s["channelId"].get<uint32_t>());
    }
    return r;
  }
  if (op == "unsubscribe") {
    if (!message.contains("subscriptionIds") || !message["subscriptionIds"].is_array()) {
      r.error = "unsubscribe needs \"subscriptionIds\": [<uint32>, ...]";
      return r;
    }
    r.op = Op::kUnsubscribe;
    for (const nlohmann::json& id : message["subscriptionIds"]) {
      if (u32(id)) {
        r.unsubscribe.push_back(id.get<uint32_t>());
      } else {
        r.error = "a subscription id is a uint32";
      }
    }
    return r;
  }
  r.op = Op::kUnsupported;
  r.error = "\"" + op.substr(0, 40) + "\" is not supported (subscribe and unsubscribe are)";
  return r;
}

std::string FoxgloveStatusJson(int level, const std::string& message) {
  return nlohmann::json{{"op", "status"}, {"level", level}, {"message", message}}.dump(
      -1, ' ', false, nlohmann::json::error_handler_t::replace);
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
  std::vector<std::shared_ptr<ClientSink>> targets, foxglove_targets;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    for (const auto& c : clients_) {
      if (c->topics() & Bit(topic)) targets.push_back(c);
      if (c->foxglove()) foxglove_targets.push_back(c);
    }
  }
  ++published_;
  if (!foxglove_targets.empty()) {
    // Our message on its own channel, and what Foxglove's schemas make of it.
    std::lock_guard<std::mutex> lock(foxglove_->mutex);
    foxglove::Message own = foxglove::OwnMessage(*envelope);
    std::vector<foxglove::Message> converted = foxglove_->converter.Convert(*envelope);
    if (own.data != nullptr) converted.push_back(std::move(own));
    foxglove_->Send(converted, foxglove_targets);
  }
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

TopicMask Hub::WantedLocked() const {
  TopicMask mask = 0;
  for (const auto& c : clients_) {
    mask |= c->topics();
    if (c->foxglove()) {
      std::lock_guard<std::mutex> lock(foxglove_->mutex);
      mask |= foxglove_->Needs(c->channels());
    }
  }
  return mask;
}

void Hub::Join(const std::shared_ptr<ClientSink>& client) {
  std::lock_guard<std::mutex> lock(mutex_);
  clients_.push_back(client);
  wanted_.store(WantedLocked());
}

void Hub::Leave(const ClientSink* client) {
  std::lock_guard<std::mutex> lock(mutex_);
  const auto it = std::find_if(clients_.begin(), clients_.end(),
                               [&](const auto& c) { return c.get() == client; });
  if (it == clients_.end()) return;
  dropped_by_departed_ += (*it)->dropped();
  clients_.erase(it);
  wanted_.store(WantedLocked());
}

void Hub::TopicsChanged() {
  std::lock_guard<std::mutex> lock(mutex_);
  wanted_.store(WantedLocked());
}

void Hub::SetRig(const Rig& rig) {
  std::shared_ptr<const std::string> advertise, unadvertise;
  {
    std::lock_guard<std::mutex> lock(foxglove_->mutex);
    std::vector<std::string> names;
    for (const RigCamera& c : rig.cameras) names.push_back(c.model.name);
    if (names != foxglove_->camera_names) {
      const std::vector<uint32_t> gone = foxglove_->Advertise(rig);
      advertise = foxglove_->advertise;
      if (!gone.empty()) {
        unadvertise = std::make_shared<const std::string>(
            nlohmann::json{{"op", "unadvertise"}, {"channelIds", gone}}.dump());
      }
    }
    foxglove_->converter.SetRig(rig);
    foxglove_->rig_messages_stale = true;  // also their time: sent about once a second
  }
  std::vector<std::shared_ptr<ClientSink>> targets;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    for (const auto& c : clients_) {
      if (c->foxglove()) targets.push_back(c);
    }
    if (advertise != nullptr) wanted_.store(WantedLocked());
  }
  for (const auto& c : targets) {
    if (unadvertise != nullptr) c->EnqueueText(unadvertise);
    if (advertise != nullptr) c->EnqueueText(advertise);
  }
  if (targets.empty()) return;
  std::lock_guard<std::mutex> lock(foxglove_->mutex);
  foxglove_->Send(foxglove_->RigMessages(), targets);
}

std::vector<std::shared_ptr<const std::string>> Hub::FoxgloveHello() const {
  const nlohmann::json info = {{"op", "serverInfo"},
                               {"name", "ttvision"},
                               {"capabilities", nlohmann::json::array()},
                               {"supportedEncodings", nlohmann::json::array()},
                               {"metadata", {{"frame", "table"}}}};
  std::lock_guard<std::mutex> lock(foxglove_->mutex);
  return {std::make_shared<const std::string>(info.dump()), foxglove_->advertise};
}

bool Hub::HasChannel(uint32_t channel) const {
  std::lock_guard<std::mutex> lock(foxglove_->mutex);
  return std::any_of(foxglove_->channels.begin(), foxglove_->channels.end(),
                     [channel](const Foxglove::Channel& c) { return c.id == channel; });
}

void Hub::FoxgloveSubscribed(ClientSink* client) {
  std::lock_guard<std::mutex> lock(foxglove_->mutex);
  foxglove_->Send(foxglove_->RigMessages(), std::vector<ClientSink*>{client});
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
