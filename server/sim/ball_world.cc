#include "sim/ball_world.h"

#include <algorithm>
#include <cmath>

#include "core/enum_names.h"

namespace ttv::sim {

Status BallWorldOptions::Check() const {
  TTV_RETURN_IF_ERROR(aero.Check().WithPrefix("aero"));
  TTV_RETURN_IF_ERROR(table.Check().WithPrefix("table"));
  TTV_OPTION_GE(net_restitution, 0.0);
  TTV_OPTION_LE(net_restitution, 1.0);
  TTV_OPTION_GT(max_step_s, 0.0);
  TTV_OPTION_LE(max_step_s, 0.001);
  return Status::Ok();
}

namespace {
constexpr auto kFlightEvents = MakeEnumNames<FlightEventType>(
    {{FlightEventType::kBounce, "bounce"}, {FlightEventType::kNet, "net"}, {FlightEventType::kFloor, "floor"}});
}  // namespace

const char* FlightEventName(FlightEventType type) { return kFlightEvents.Name(type, "bounce").data(); }

BallWorld::BallWorld(BallWorldOptions options) : options_(std::move(options)) {
  TTV_CHECK(options_.Check().ok()) << options_.Check().ToString();
}

void BallWorld::Reset(double time_s, const BallState& state) {
  time_ = time_s;
  state_ = state;
  in_play_ = true;
}

void BallWorld::AdvanceTo(double time_s, std::vector<FlightEvent>* events) {
  while (time_ < time_s - 1e-12) {
    const double dt = std::min(options_.max_step_s, time_s - time_);
    if (!in_play_) {
      time_ += dt;
      continue;
    }
    Step(dt, events);
  }
  time_ = std::max(time_, time_s);
}

namespace {

enum class Contact { kNone, kTable, kNet, kFloor };

// The first contact the straight-ish move from `a` to `b` makes, if any.
Contact Detect(const BallState& a, const BallState& b) {
  const double r = kBallRadius;
  if (b.velocity.z() < 0.0 || a.velocity.z() < 0.0) {
    if (a.position.z() >= r && b.position.z() < r && OnTable(b.position.x(), b.position.y())) {
      return Contact::kTable;
    }
  }
  // The ball's leading surface reaches the net plane x = 0.
  const double lead = a.velocity.x() > 0.0 ? r : -r;
  const bool crosses_net = (a.position.x() + lead) * (b.position.x() + lead) <= 0.0 &&
                           (a.position.x() + lead) != 0.0;
  if (crosses_net && a.velocity.x() != 0.0 && b.position.z() < kNetHeight &&
      b.position.z() > -r && std::abs(b.position.y()) <= 0.5 * kTableWidth + kNetOverhang) {
    return Contact::kNet;
  }
  if (a.position.z() >= r - kTableHeight && b.position.z() < r - kTableHeight) {
    return Contact::kFloor;
  }
  return Contact::kNone;
}

}  // namespace

void BallWorld::Step(double dt, std::vector<FlightEvent>* events) {
  const BallState start = state_;
  const BallState end = Rk4Step(options_.aero, start, dt);
  const Contact contact = Detect(start, end);
  if (contact == Contact::kNone) {
    state_ = end;
    time_ += dt;
    return;
  }
  // Bisection for the instant of contact.
  double lo = 0.0, hi = dt;
  for (int i = 0; i < 40; ++i) {
    const double mid = 0.5 * (lo + hi);
    if (Detect(start, Rk4Step(options_.aero, start, mid)) == contact) {
      hi = mid;
    } else {
      lo = mid;
    }
  }
  BallState at = Rk4Step(options_.aero, start, hi);
  FlightEvent event;
  event.time_s = time_ + hi;
  event.velocity_in = at.velocity;
  switch (contact) {
    case Contact::kTable:
      at.position.z() = kBallRadius;
      at = options_.bounce_model == BounceModel::kPhysical
               ? Collide(options_.table, at, Eigen::Vector3d::UnitZ())
               : LinearBounce(options_.linear, at);
      event.type = FlightEventType::kBounce;
      // A ball that no longer bounces (it would roll) is dead; this also ends the Zeno sequence
      // of ever smaller bounces.
      if (at.velocity.z() < 0.1) in_play_ = false;
      break;
    case Contact::kNet: {
      const double side = start.velocity.x() > 0.0 ? -1.0 : 1.0;
      at.position.x() = side * kBallRadius;
      at.velocity.x() *= -options_.net_restitution;
      at.velocity.y() *= 0.5;
      at.velocity.z() *= 0.5;
      at.spin *= 0.3;
      event.type = FlightEventType::kNet;
      break;
    }
    case Contact::kFloor:
      at.position.z() = kBallRadius - kTableHeight;
      at.velocity.setZero();
      at.spin.setZero();
      in_play_ = false;
      event.type = FlightEventType::kFloor;
      break;
    case Contact::kNone: break;
  }
  event.position = at.position;
  event.velocity_out = at.velocity;
  if (events != nullptr) events->push_back(event);
  state_ = at;
  time_ += hi;
  // The rest of the step continues from the contact.
  const double rest = dt - hi;
  if (rest <= 1e-12) return;
  if (in_play_) {
    Step(rest, events);
  } else {
    time_ += rest;
  }
}

}  // namespace ttv::sim
