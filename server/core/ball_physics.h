// Ball flight and contacts in the table frame (README "Conventions"): gravity, quadratic drag
// and the Magnus force, integrated with RK4; impulse contacts with friction that couple spin and
// tangential velocity (table and racket); the ball seed paper's linear bounce model. Shared by
// the simulator (sim/ball_world.h, the ground-truth world) and the tracker (ball/tracker.h).
//
// Flight model: a = -g z - (k_d / m) |v| v + (k_m / m) (w x v).
//   k_d = rho C_d A / 2 with rho = 1.20 kg/m^3, A = pi r^2 (r = 0.020 m);
//   k_m = rho C_m A r / 2 (C_m per rad/s of spin).
// The literature's C_d ~ 0.5 and C_m ~ 0.32 (k_d = 3.77e-4 kg/m, k_m = 4.86e-6 kg/rad; e.g.
// Nakashima et al., "Modeling of rebound phenomenon of a rigid ball with friction and elastic
// effects", 2010; Zhang et al., "Real-time spin estimation of ping-pong ball using its natural
// brand", 2015) fit real balls worse than C_d = 0.64, C_m = 0.53 (k_d = 4.8e-4, k_m = 8.0e-6),
// fitted to 232 real flights with measured spin by `ttvision fit-flight` (5-fold
// cross-validation, README "Prediction on real flights"); the simulator's balls fly by the same
// values. m = 2.7 g (ITTF).
#pragma once

#include <Eigen/Core>
#include <cmath>

#include "core/status.h"

namespace ttv {

constexpr double kBallRadius = 0.020;   // m
constexpr double kBallMass = 0.0027;    // kg
constexpr double kGravity = 9.81;       // m/s^2
constexpr double kTableLength = 2.74;   // m, along x
constexpr double kTableWidth = 1.525;   // m, along y
constexpr double kTableHeight = 0.76;   // m, surface above the floor
constexpr double kNetHeight = 0.1525;   // m, top of the net above the surface
constexpr double kNetOverhang = 0.1525; // m, the net reaches this far beyond each side line

struct BallState {
  Eigen::Vector3d position = Eigen::Vector3d::Zero();  // ball centre, m, table frame
  Eigen::Vector3d velocity = Eigen::Vector3d::Zero();  // m/s
  Eigen::Vector3d spin = Eigen::Vector3d::Zero();      // angular velocity, rad/s
};

struct AeroOptions {
  double gravity = kGravity;       // m/s^2
  double mass = kBallMass;         // kg
  double drag_kd = 4.8e-4;         // kg/m (fitted to real flights, `ttvision fit-flight`)
  double magnus_km = 8.0e-6;       // kg/rad (fitted to real flights, `ttvision fit-flight`)
  double spin_decay_per_s = 0.05;  // fraction of spin lost per second to air torque

  Status Check() const;
};

// d(velocity)/dt for the flight model above.
Eigen::Vector3d BallAcceleration(const AeroOptions& options, const BallState& state);
// One classical Runge-Kutta step of `dt` seconds.
BallState Rk4Step(const AeroOptions& options, const BallState& state, double dt);

// An impulsive contact of the ball (a thin spherical shell, I = 2/3 m r^2) with a surface:
// normal restitution, and Coulomb friction at the contact point that either stops the slip
// (the ball leaves rolling) or saturates at friction * normal impulse.
struct ContactOptions {
  double restitution = 0.89;  // table: a ball dropped from 305 mm bounces to ~240 mm (ITTF)
  double friction = 0.25;     // Coulomb coefficient at the contact point

  Status Check() const;
};

// `normal` points from the surface towards the ball; `surface_velocity` is the velocity of the
// surface at the contact point (zero for the table). Returns the ball unchanged if it is not
// approaching the surface.
BallState Collide(const ContactOptions& options,
                  const BallState& ball,
                  const Eigen::Vector3d& normal,
                  const Eigen::Vector3d& surface_velocity = Eigen::Vector3d::Zero());

// The ball seed paper's linear bounce model (section 4.4), in the table frame:
// vx' = Kx vx + Bx sign(vx), vy' = Ky vy, vz' = -Kz vz + Bz. Its Table 2 (header garbled, values
// in a camera frame) gives Kx 0.78, Ky 0.63, Kz 0.78, Bx 0.14, Bz 0.18: a starting point.
// Spin is left as it is; the model has none.
struct LinearBounceOptions {
  double kx = 0.78;
  double ky = 0.63;
  double kz = 0.78;
  double bx = 0.14;  // m/s
  double bz = 0.18;  // m/s
};
BallState LinearBounce(const LinearBounceOptions& options, const BallState& ball);

enum class BounceModel { kPhysical, kLinear };

// True if (x, y) lies on the playing surface.
inline bool OnTable(double x, double y) {
  return std::abs(x) <= 0.5 * kTableLength && std::abs(y) <= 0.5 * kTableWidth;
}

}  // namespace ttv
