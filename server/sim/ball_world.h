// The simulator's ball world: a ball in flight over the table with its bounces, net and floor
// contacts found at their exact time. The flight model and contacts are core/ball_physics.h.
#pragma once

#include <vector>

#include "core/ball_physics.h"
#include "core/status.h"

namespace ttv::sim {

enum class FlightEventType { kBounce, kNet, kFloor };
const char* FlightEventName(FlightEventType type);  // "bounce", "net", "floor"

struct FlightEvent {
  FlightEventType type = FlightEventType::kBounce;
  double time_s = 0.0;                                 // exact time of the contact
  Eigen::Vector3d position = Eigen::Vector3d::Zero();  // ball centre at the contact, m
  Eigen::Vector3d velocity_in = Eigen::Vector3d::Zero();   // just before and after, m/s
  Eigen::Vector3d velocity_out = Eigen::Vector3d::Zero();
};

struct BallWorldOptions {
  AeroOptions aero;
  BounceModel bounce_model = BounceModel::kPhysical;
  ContactOptions table;
  LinearBounceOptions linear;
  double net_restitution = 0.15;  // the net absorbs most of the ball's speed
  double max_step_s = 0.0005;     // RK4 step, seconds (<= 1 ms)

  Status Check() const;
};

// A ball in flight over the table: advances time, finds bounces, net contacts and the floor at
// their exact time (bisection on the step) and applies them.
class BallWorld {
 public:
  explicit BallWorld(BallWorldOptions options = {});

  void Reset(double time_s, const BallState& state);
  // Advances to `time_s` (>= time()); events that happened on the way are appended to `events`.
  // After the ball reaches the floor, or stops bouncing on the table (vertical speed after a
  // bounce below 0.1 m/s), it stays where it is and `in_play()` is false.
  void AdvanceTo(double time_s, std::vector<FlightEvent>* events = nullptr);

  double time() const { return time_; }
  const BallState& state() const { return state_; }
  bool in_play() const { return in_play_; }
  const BallWorldOptions& options() const { return options_; }

 private:
  // Integrates one step of at most max_step_s, handling at most one contact inside it.
  void Step(double dt, std::vector<FlightEvent>* events);

  BallWorldOptions options_;
  double time_ = 0.0;
  BallState state_;
  bool in_play_ = true;
};

}  // namespace ttv::sim
