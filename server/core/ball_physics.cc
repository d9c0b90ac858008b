#include "core/ball_physics.h"

#include <Eigen/Geometry>
#include <cmath>

namespace ttv {

Status AeroOptions::Check() const {
  TTV_OPTION_GT(gravity, 0.0);
  TTV_OPTION_GT(mass, 0.0);
  TTV_OPTION_GE(drag_kd, 0.0);
  TTV_OPTION_GE(magnus_km, 0.0);
  TTV_OPTION_GE(spin_decay_per_s, 0.0);
  return Status::Ok();
}

Status ContactOptions::Check() const {
  TTV_OPTION_GE(restitution, 0.0);
  TTV_OPTION_LE(restitution, 1.0);
  TTV_OPTION_GE(friction, 0.0);
  return Status::Ok();
}

Eigen::Vector3d BallAcceleration(const AeroOptions& options, const BallState& state) {
  const Eigen::Vector3d& v = state.velocity;
  return Eigen::Vector3d(0.0, 0.0, -options.gravity) -
         (options.drag_kd / options.mass) * v.norm() * v +
         (options.magnus_km / options.mass) * state.spin.cross(v);
}

BallState Rk4Step(const AeroOptions& options, const BallState& s, double dt) {
  // Spin decays exponentially and is treated as constant within the step for the forces.
  auto derivative = [&](const BallState& x) { return BallAcceleration(options, x); };
  BallState k2_state = s, k3_state = s, k4_state = s;
  const Eigen::Vector3d a1 = derivative(s);
  const Eigen::Vector3d v1 = s.velocity;
  k2_state.position = s.position + 0.5 * dt * v1;
  k2_state.velocity = s.velocity + 0.5 * dt * a1;
  const Eigen::Vector3d a2 = derivative(k2_state);
  const Eigen::Vector3d v2 = k2_state.velocity;
  k3_state.position = s.position + 0.5 * dt * v2;
  k3_state.velocity = s.velocity + 0.5 * dt * a2;
  const Eigen::Vector3d a3 = derivative(k3_state);
  const Eigen::Vector3d v3 = k3_state.velocity;
  k4_state.position = s.position + dt * v3;
  k4_state.velocity = s.velocity + dt * a3;
  const Eigen::Vector3d a4 = derivative(k4_state);
  const Eigen::Vector3d v4 = k4_state.velocity;
  BallState next;
  next.position = s.position + dt / 6.0 * (v1 + 2.0 * v2 + 2.0 * v3 + v4);
  next.velocity = s.velocity + dt / 6.0 * (a1 + 2.0 * a2 + 2.0 * a3 + a4);
  next.spin = s.spin * std::exp(-options.spin_decay_per_s * dt);
  return next;
}

BallState Collide(const ContactOptions& options,
                  const BallState& ball,
                  const Eigen::Vector3d& normal,
                  const Eigen::Vector3d& surface_velocity) {
  const Eigen::Vector3d n = normal.normalized();
  const Eigen::Vector3d relative = ball.velocity - surface_velocity;
  const double approach = relative.dot(n);
  if (approach >= 0.0) return ball;
  constexpr double kInertia = 2.0 / 3.0;  // I / (m r^2) for a thin shell
  const double r = kBallRadius;
  // Impulses per unit mass.
  const double normal_impulse = -(1.0 + options.restitution) * approach;
  // Velocity of the ball's contact point (at -r n from the centre) relative to the surface.
  const Eigen::Vector3d contact = relative + ball.spin.cross(-r * n);
  const Eigen::Vector3d slip = contact - contact.dot(n) * n;
  // A tangential impulse J changes the contact point's velocity by J (1 + 1 / kInertia).
  Eigen::Vector3d tangential_impulse = -slip * (kInertia / (1.0 + kInertia));
  const double limit = options.friction * normal_impulse;
  if (tangential_impulse.norm() > limit) {
    tangential_impulse *= limit / tangential_impulse.norm();
  }
  BallState out = ball;
  out.velocity = ball.velocity + normal_impulse * n + tangential_impulse;
  // Torque of the impulse at the contact point: (-r n) x J, divided by I = kInertia m r^2.
  out.spin = ball.spin + (-r * n).cross(tangential_impulse) / (kInertia * r * r);
  return out;
}

BallState LinearBounce(const LinearBounceOptions& options, const BallState& ball) {
  BallState out = ball;
  const Eigen::Vector3d& v = ball.velocity;
  out.velocity.x() = options.kx * v.x() + (v.x() >= 0.0 ? options.bx : -options.bx);
  out.velocity.y() = options.ky * v.y();
  out.velocity.z() = -options.kz * v.z() + options.bz;
  return out;
}

}  // namespace ttv
