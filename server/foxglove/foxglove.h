// ttvision as Foxglove (and its open fork Lichtblick) sees it: the channels of the live Foxglove
// endpoint (/foxglove) and of a recording's Foxglove channels, and our messages turned into
// Foxglove's schemas, so that the 3D panel shows the table, the ball with its trail, the
// predicted path and bounce, and the racket without any code.
//
// Channels (protobuf encoding; schema data a FileDescriptorSet, as Foxglove's convention asks):
// - our own topics, one channel each with the payload's type (ttvision.v1.BallState on /ball, ...,
//   ttvision.v1.CameraImage on /<camera>/image), as recordings carry them;
// - /foxglove/scene     foxglove.SceneUpdate: entities "table" (surface, lines, net), "ball" (a
//   sphere) and "ball_trail" (its last 0.5 s), "prediction" (the path) and "predicted_bounce",
//   "racket" (red face, black face, handle, normal), "bounce" (measured), all in frame "table";
// - /tf                 foxglove.FrameTransforms: each camera's frame under "table";
// - /<camera>/image/compressed  foxglove.CompressedImage: the JPEG previews;
// - /<camera>/calibration       foxglove.CameraCalibration: the camera's intrinsics.
// The schemas' .proto files come from the npm package @foxglove/schemas at build time
// (proto/foxglove). Protobuf headers stay in foxglove.cc.
#pragma once

#include <array>
#include <cstdint>
#include <deque>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "core/rig.h"

namespace ttvision::v1 {
class Envelope;
}  // namespace ttvision::v1

namespace ttv::foxglove {

inline constexpr const char* kSceneTopic = "/foxglove/scene";
inline constexpr const char* kTransformsTopic = "/tf";
inline constexpr const char* kTableFrame = "table";

struct ChannelSpec {
  std::string topic;
  std::string schema_name;  // e.g. "foxglove.SceneUpdate", "ttvision.v1.BallState"
  std::string schema_data;  // a serialized google.protobuf.FileDescriptorSet
  bool stream = false;      // may be dropped for a slow client (ball, scene, images, ...)
};

// Every channel for a rig: our topics, then Foxglove's.
std::vector<ChannelSpec> Channels(const Rig& rig);
// Only Foxglove's (what a recording adds to its own channels).
std::vector<ChannelSpec> FoxgloveChannels(const Rig& rig);
// One channel's spec by topic; null when no channel has that topic.
const ChannelSpec* ChannelOf(const std::vector<ChannelSpec>& channels, const std::string& topic);

// A message on one channel, serialized.
struct Message {
  std::string topic;
  uint64_t time_ns = 0;  // the instant it describes, ns since the Unix epoch
  std::shared_ptr<const std::string> data;
};

// Our message on its own channel: the payload alone (not the Envelope). Empty data when the
// envelope has no payload (or is server_info, which has no channel).
Message OwnMessage(const ttvision::v1::Envelope& envelope);

struct SceneOptions {
  double trail_s = 0.5;  // the ball's trail
  double ball_lifetime_s = 0.5;  // entities vanish when not renewed within this
  double racket_lifetime_s = 0.5;
  double bounce_lifetime_s = 2.0;
};

// Turns our messages into Foxglove's; keeps the ball's recent positions for its trail. Not
// thread-safe.
class SceneConverter {
 public:
  explicit SceneConverter(const Rig& rig, const SceneOptions& options = {});
  void SetRig(const Rig& rig);
  const Rig& rig() const { return rig_; }

  // The Foxglove messages for one of ours: a SceneUpdate for ball, prediction, racket and
  // bounce; a CompressedImage for a JPEG preview; nothing for the others.
  std::vector<Message> Convert(const ttvision::v1::Envelope& envelope);
  // The rig's, at `time_ns`: the table entity, /tf and every camera's calibration (send them
  // to a new client and about once a second).
  std::vector<Message> RigMessages(uint64_t time_ns) const;

 private:
  Rig rig_;
  SceneOptions options_;
  uint32_t trail_track_ = 0;
  std::deque<std::pair<uint64_t, std::array<double, 3>>> trail_;  // (time, position)
};

}  // namespace ttv::foxglove
