// A dataset's ground truth (truth.jsonl, CONTRACTS.md "Datasets") and the truth at any instant
// between its frames, so that results stamped at their own instant (unsynchronised cameras)
// are compared with the truth at that instant rather than at a frame index.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "core/rig.h"
#include "core/status.h"

namespace ttv {

struct TruthBall {
  Eigen::Vector3d position = Eigen::Vector3d::Zero();  // ball centre, metres, table frame
  std::optional<Eigen::Vector3d> velocity;             // m/s, table frame; may be absent
  std::optional<Eigen::Vector3d> spin;                 // rad/s, table frame; may be absent
  std::vector<std::string> visible_in;                 // cameras that see it unoccluded
};

struct TruthRacket {
  Eigen::Vector3d position = Eigen::Vector3d::Zero();  // centre of the red rubber, metres
  Eigen::Vector3d normal = Eigen::Vector3d::UnitZ();   // unit, out of the red face
  std::optional<double> speed;                         // m/s; may be absent
  std::optional<Eigen::Vector3d> tip;  // handle -> tip (unit), from "orientation" [w, x, y, z]
  std::vector<std::string> visible_in;                 // cameras that see the red face
  std::string look;  // the simulator's racket look (sim/racket_look.h); empty when not given
};

struct TruthStroke {
  int type = 0;      // ttvision.v1.StrokeType value, 1..5 (COUNTER_HIT..BACK_SPIN)
  bool hit = false;  // the frame nearest the racket's contact with the ball
};

enum class TruthEventType { kBounce, kNet, kHit };

struct TruthEvent {
  TruthEventType type = TruthEventType::kBounce;
  int64_t timestamp_ns = 0;                 // exact instant of the event
  std::optional<Eigen::Vector3d> position;  // metres, table frame; may be absent
  // The ball just before and after the contact, m/s; may be absent.
  std::optional<Eigen::Vector3d> velocity_in, velocity_out;
};

struct TruthFrame {
  int64_t frame = 0;
  int64_t timestamp_ns = 0;       // cam0's end of exposure for this frame
  std::optional<TruthBall> ball;  // absent or out of view
  std::optional<TruthRacket> racket;
  std::optional<TruthStroke> stroke;  // absent between strokes
  std::vector<TruthEvent> events;     // what happened since the previous frame
  int line = 0;                       // line in truth.jsonl (0 when built in code)
};

struct Truth {
  Rig rig;                         // frame_rate and the cameras' names and roles
  std::vector<TruthFrame> frames;  // strictly increasing timestamp_ns

  // Nanoseconds between frames, from rig.frame_rate.
  double FramePeriodNs() const { return 1e9 / rig.frame_rate; }
};

// "bounce" | "net" | "hit".
std::string_view TruthEventTypeName(TruthEventType type);

// Parses truth.jsonl text (one JSON object per line, blank lines allowed); `name` stands for the
// file in errors, which name the line and the key: "truth.jsonl:7: ball.position: expected an
// array of 3 numbers". timestamp_ns may be a JSON integer or a decimal string. Unknown keys are
// ignored. Cameras in visible_in must be in `rig`; timestamps must increase strictly.
Result<std::vector<TruthFrame>> ParseTruthFrames(std::string_view text,
                                                 const std::string& name,
                                                 const Rig& rig);
// Reads DATASET/rig.yaml and DATASET/truth.jsonl; an error names the file that is missing or bad.
Result<Truth> ReadTruth(const std::string& dataset_dir);

// The ball or racket of a frame counts as visible when it is present and at least two cameras
// that can see it (role ball|both, resp. racket|both) have it in visible_in.
bool BallVisible(const Truth& truth, const TruthFrame& frame);
bool RacketVisible(const Truth& truth, const TruthFrame& frame);

// Index of the frame nearest to `timestamp_ns` (the earlier one on a tie); nullopt when there are
// no frames or the nearest is more than `max_offset_ns` away.
std::optional<size_t> NearestFrame(const Truth& truth, int64_t timestamp_ns, double max_offset_ns);

// The ball centre at `timestamp_ns`: cubic Hermite between the two frames around it from their
// positions and velocities (linear where a velocity is absent). Across a frame pair with a
// bounce, net or hit event between them it extrapolates, with its velocity, the frame on the
// same side of the event(s) as `timestamp_ns` (the nearer frame when it lies between two
// events); likewise when only one of the pair has a ball, or before the first and after the last
// frame. nullopt when neither neighbouring frame has a ball.
std::optional<Eigen::Vector3d> BallPositionAt(const Truth& truth, int64_t timestamp_ns);

struct RacketPoseTruth {
  Eigen::Vector3d position = Eigen::Vector3d::Zero();
  Eigen::Vector3d normal = Eigen::Vector3d::UnitZ();
};

// The racket at `timestamp_ns`: position linearly interpolated between the two frames around
// it and normal by normalised lerp; the nearer frame's pose when only one has a racket, or
// when both have speeds and the racket moved farther than they allow (it jumped).
std::optional<RacketPoseTruth> RacketPoseAt(const Truth& truth, int64_t timestamp_ns);

}  // namespace ttv
