#include "core/ball_physics.h"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>

namespace ttv {
namespace {

TEST(BallPhysics, WithoutAirAParabolaTo1e6) {
  AeroOptions vacuum;
  vacuum.drag_kd = 0.0;
  vacuum.magnus_km = 0.0;
  BallState state;
  state.position = {-1.2, 0.3, 0.4};
  state.velocity = {6.0, -0.5, 2.0};
  state.spin = {0.0, 150.0, 0.0};
  const BallState start = state;
  const double dt = 0.001;
  double t = 0.0;
  for (int i = 0; i < 600; ++i) {
    state = Rk4Step(vacuum, state, dt);
    t += dt;
  }
  const Eigen::Vector3d expected =
      start.position + start.velocity * t + 0.5 * t * t * Eigen::Vector3d(0, 0, -kGravity);
  EXPECT_LT((state.position - expected).norm(), 1e-6);
  EXPECT_LT((state.velocity - (start.velocity + t * Eigen::Vector3d(0, 0, -kGravity))).norm(),
            1e-6);
}

TEST(BallPhysics, DragOnlyFallFollowsTanhToTerminalVelocity) {
  AeroOptions air;
  air.magnus_km = 0.0;
  const double terminal = std::sqrt(air.mass * air.gravity / air.drag_kd);
  // m/s: why a lob drifts down slowly (8.37 with the literature's C_d = 0.5; the drag fitted
  // to real flights, C_d = 0.64, gives 7.43).
  EXPECT_NEAR(terminal, 7.43, 0.02);
  BallState state;
  const double dt = 0.001;
  for (int i = 1; i <= 5000; ++i) {
    state = Rk4Step(air, state, dt);
    const double t = i * dt;
    const double expected = -terminal * std::tanh(air.gravity * t / terminal);
    ASSERT_NEAR(state.velocity.z(), expected, 1e-6) << "t = " << t;
  }
  EXPECT_NEAR(state.velocity.z(), -terminal, 1e-3);
}

TEST(BallPhysics, TopspinDipsBackspinFloats) {
  const AeroOptions air;
  BallState top, back;
  top.velocity = back.velocity = {8.0, 0.0, 1.0};
  top.spin = {0.0, 300.0, 0.0};   // w x v points down for a ball flying +x with +y spin
  back.spin = {0.0, -300.0, 0.0};
  for (int i = 0; i < 300; ++i) {
    top = Rk4Step(air, top, 0.001);
    back = Rk4Step(air, back, 0.001);
  }
  EXPECT_LT(top.position.z(), back.position.z() - 0.1);
}

double KineticEnergy(const BallState& s) {
  const double m = kBallMass, r = kBallRadius;
  return 0.5 * m * s.velocity.squaredNorm() + 0.5 * (2.0 / 3.0) * m * r * r * s.spin.squaredNorm();
}

TEST(BallPhysics, VerticalBounceKeepsRestitutionSquaredOfTheEnergy) {
  ContactOptions table;
  BallState ball;
  ball.velocity = {0.0, 0.0, -3.0};
  const BallState out = Collide(table, ball, Eigen::Vector3d::UnitZ());
  EXPECT_NEAR(out.velocity.z(), 3.0 * table.restitution, 1e-12);
  EXPECT_NEAR(KineticEnergy(out) / KineticEnergy(ball), table.restitution * table.restitution,
              1e-12);
}

// Closed forms of the impulse model for a shell (I = 2/3 m r^2) and no incoming spin:
// sliding: vx' = vx - mu (1 + e) |vz|, w' = -(3 / 2r) mu (1 + e) |vz| about y (sign below);
// rolling: vx' = 3/5 vx, and the contact point leaves at rest.
TEST(BallPhysics, ObliqueBounceEnergyMatchesTheFrictionModel) {
  ContactOptions table;
  table.restitution = 0.9;
  table.friction = 0.2;
  const double e = table.restitution, mu = table.friction, r = kBallRadius;
  {
    BallState ball;  // fast and flat: slides throughout
    ball.velocity = {8.0, 0.0, -2.0};
    const BallState out = Collide(table, ball, Eigen::Vector3d::UnitZ());
    const double vx = 8.0 - mu * (1 + e) * 2.0;
    const double wy = 1.5 / r * mu * (1 + e) * 2.0;
    EXPECT_NEAR(out.velocity.x(), vx, 1e-12);
    EXPECT_NEAR(out.spin.y(), wy, 1e-9);  // topspin: the table drags the bottom backwards
    const double expected = 0.5 * kBallMass * (vx * vx + e * e * 4.0) +
                            0.5 * (2.0 / 3.0) * kBallMass * r * r * wy * wy;
    EXPECT_NEAR(KineticEnergy(out) / KineticEnergy(ball), expected / KineticEnergy(ball), 1e-12);
  }
  {
    BallState ball;  // slow and steep: reaches rolling
    ball.velocity = {0.5, 0.0, -3.0};
    const BallState out = Collide(table, ball, Eigen::Vector3d::UnitZ());
    EXPECT_NEAR(out.velocity.x(), 0.3, 1e-12);
    EXPECT_NEAR(out.velocity.x() - r * out.spin.y(), 0.0, 1e-12);  // contact point at rest
    const double expected_energy = 0.5 * kBallMass * (0.09 + e * e * 9.0) +
                                   0.5 * (2.0 / 3.0) * kBallMass * r * r *
                                       std::pow(0.3 / r, 2);
    EXPECT_NEAR(KineticEnergy(out), expected_energy, 1e-15);
  }
}

TEST(BallPhysics, MovingRacketSendsTheBallBack) {
  ContactOptions rubber;
  rubber.restitution = 0.8;
  rubber.friction = 0.6;
  BallState ball;
  ball.velocity = {-5.0, 0.0, -1.0};
  const Eigen::Vector3d normal(1.0, 0.0, 0.0);  // red face towards the robot
  const BallState out = Collide(rubber, ball, normal, Eigen::Vector3d(6.0, 0.0, 3.0));
  // Normal: v' = u + e (u - v) along x = 6 + 0.8 * 11.
  EXPECT_NEAR(out.velocity.x(), 6.0 + 0.8 * 11.0, 1e-12);
  EXPECT_GT(out.velocity.z(), 0.0);   // an upward brush lifts the ball
  EXPECT_GT(out.spin.y(), 0.0);       // ... and topspin: +y spin for a ball flying +x
  const BallState receding = Collide(rubber, out, normal, Eigen::Vector3d(6.0, 0.0, 3.0));
  EXPECT_EQ(receding.velocity, out.velocity);  // leaving: no second contact
}

TEST(BallPhysics, LinearBounceModel) {
  const LinearBounceOptions linear;
  BallState ball;
  ball.velocity = {4.0, 1.0, -3.0};
  const BallState out = LinearBounce(linear, ball);
  EXPECT_NEAR(out.velocity.x(), 0.78 * 4.0 + 0.14, 1e-12);
  EXPECT_NEAR(out.velocity.y(), 0.63, 1e-12);
  EXPECT_NEAR(out.velocity.z(), 0.78 * 3.0 + 0.18, 1e-12);
}

}  // namespace
}  // namespace ttv
