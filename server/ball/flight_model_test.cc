#include "ball/flight_model.h"

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>

#include "ball/flight_fit.h"
#include "ball/forecast.h"

namespace ttv::ball {
namespace {

FlightModel Vacuum() {
  FlightModel model;
  model.aero.drag_kd = 0.0;
  model.aero.magnus_km = 0.0;
  return model;
}

TEST(FlightModel, BounceAtTheExactTimeInVacuum) {
  const FlightModel model = Vacuum();
  BallState start;
  start.position = {-0.2, 0.1, 0.5};
  start.velocity = {2.0, 0.0, 0.0};
  const double expected_t = std::sqrt(2.0 * (0.5 - kBallRadius) / kGravity);
  const PropagateResult moved = Propagate(model, start, expected_t + 0.05);
  ASSERT_TRUE(moved.bounce_dt_s.has_value());
  EXPECT_NEAR(*moved.bounce_dt_s, expected_t, 1e-9);
  EXPECT_NEAR(moved.at_bounce.position.x(), -0.2 + 2.0 * expected_t, 1e-9);
  EXPECT_NEAR(moved.at_bounce.position.z(), kBallRadius, 1e-12);
  // Physical model, no spin, vertical: vz' = e |vz|.
  EXPECT_NEAR(moved.at_bounce.velocity.z(), model.table.restitution * kGravity * expected_t, 1e-6);
  // After the bounce: a parabola from the contact.
  const double after = 0.05;
  const double vz = moved.at_bounce.velocity.z();
  EXPECT_NEAR(moved.state.position.z(), kBallRadius + vz * after - 0.5 * kGravity * after * after,
              1e-9);
}

TEST(FlightModel, LinearBounceAsDocumented) {
  FlightModel model = Vacuum();
  model.bounce_model = BounceModel::kLinear;
  model.linear = {0.7, 0.6, 0.8, 0.1, 0.2};
  BallState ball;
  ball.position = {0.3, 0.0, kBallRadius};
  ball.velocity = {-4.0, 1.0, -3.0};
  const BallState out = ApplyBounce(model, ball);
  EXPECT_NEAR(out.velocity.x(), 0.7 * -4.0 - 0.1, 1e-12);
  EXPECT_NEAR(out.velocity.y(), 0.6, 1e-12);
  EXPECT_NEAR(out.velocity.z(), 0.8 * 3.0 + 0.2, 1e-12);
}

TEST(FlightModel, OffTheTableNoBounceAndBackwardsRetracesTheFlight) {
  const FlightModel model;
  BallState wide;
  wide.position = {0.0, 1.0, 0.1};
  wide.velocity = {1.0, 0.0, -1.0};
  EXPECT_FALSE(Propagate(model, wide, 0.3).bounce_dt_s.has_value());
  BallState ball;
  ball.position = {-1.0, 0.0, 0.3};
  ball.velocity = {5.0, 0.5, 1.0};
  ball.spin = {10.0, 80.0, -20.0};
  const BallState there = Propagate(model, ball, 0.1).state;
  const BallState back = Propagate(model, there, -0.1).state;
  // RK4 at 10 ms steps: micrometres.
  EXPECT_LT((back.position - ball.position).norm(), 1e-5);
  EXPECT_LT((back.velocity - ball.velocity).norm(), 1e-4);
}

TEST(FlightModel, LinearCoefficientsFileRoundTripAndErrors) {
  const std::filesystem::path dir = std::filesystem::temp_directory_path() /
                                    ("ttv_flight_model_test_" + std::to_string(::getpid()));
  std::filesystem::create_directories(dir);
  const std::string good = (dir / "good.yaml").string();
  std::ofstream(good)
      << "bounce_model: linear\nbounces: 12\nlinear:\n  kx: 0.7\n  ky: 0.6\n"
         "  kz: 0.9\n  bx: 0.1\n  bz: 0.05\nstandard_errors: {kx: 0.01, ky: null}\n";
  const Result<LinearBounceOptions> read = ReadLinearBounceFile(good);
  ASSERT_TRUE(read.ok()) << read.status().ToString();
  EXPECT_EQ(read->kx, 0.7);
  EXPECT_EQ(read->bz, 0.05);
  const std::string missing = (dir / "missing.yaml").string();
  std::ofstream(missing) << "linear:\n  kx: 0.7\n  ky: 0.6\n  kz: 0.9\n  bx: 0.1\n";
  const Result<LinearBounceOptions> bad = ReadLinearBounceFile(missing);
  ASSERT_FALSE(bad.ok());
  EXPECT_NE(bad.status().message().find("linear.bz: missing"), std::string::npos)
      << bad.status().message();
  const std::string negative = (dir / "negative.yaml").string();
  std::ofstream(negative) << "linear: {kx: 0.7, ky: 0.6, kz: -1, bx: 0.1, bz: 0.1}\n";
  EXPECT_FALSE(ReadLinearBounceFile(negative).ok());
  std::filesystem::remove_all(dir);
}

// The forecast against a direct fine RK4 integration with an exactly located bounce.
TEST(Forecast, NextBounceAndPathMatchDirectIntegration) {
  const FlightModel model;
  ForecastOptions options;
  options.hitting_plane_x = -1.5;  // the ball flies towards -x
  BallState start;
  start.position = {1.3, 0.2, 0.35};
  start.velocity = {-6.0, -0.4, 0.5};
  start.spin = {5.0, -60.0, 20.0};
  const int64_t t0 = 1'000'000'000;
  const BallForecast forecast = ForecastFlight(model, options, start, t0);
  ASSERT_TRUE(forecast.next_bounce.has_value());
  ASSERT_EQ(forecast.path.size(), 100u);
  EXPECT_EQ(forecast.path[0].timestamp_ns, t0 + 10'000'000);
  EXPECT_EQ(forecast.path.back().timestamp_ns, t0 + 1'000'000'000);

  // Reference: 0.05 ms steps, bisection for the contact.
  const double h = 5e-5;
  BallState s = start;
  double bounce_t = -1.0;
  Eigen::Vector3d bounce_p = Eigen::Vector3d::Zero();
  std::vector<BallState> at_path;
  for (int k = 1; k <= 100; ++k) {
    for (int j = 0; j < 200; ++j) {
      BallState e = Rk4Step(model.aero, s, h);
      if (bounce_t < 0 && e.position.z() < kBallRadius && e.velocity.z() < 0) {
        double lo = 0.0, hi = h;
        for (int i = 0; i < 60; ++i) {
          const double mid = 0.5 * (lo + hi);
          (Rk4Step(model.aero, s, mid).position.z() < kBallRadius ? hi : lo) = mid;
        }
        BallState contact = Rk4Step(model.aero, s, hi);
        bounce_t = (k - 1) * 0.01 + j * h + hi;
        bounce_p = contact.position;
        contact = ApplyBounce(model, contact);
        e = Rk4Step(model.aero, contact, h - hi);
      }
      if (e.position.z() < kBallRadius - kTableHeight) {  // rests on the floor
        e.position.z() = kBallRadius - kTableHeight;
        e.velocity.setZero();
        e.spin.setZero();
      }
      s = e;
    }
    at_path.push_back(s);
  }
  ASSERT_GT(bounce_t, 0.0);
  // The forecast's 10 ms RK4 steps are good to micrometres (and microseconds).
  EXPECT_NEAR((forecast.next_bounce->timestamp_ns - t0) * 1e-9, bounce_t, 1e-5);
  EXPECT_LT((forecast.next_bounce->position.head<2>() - bounce_p.head<2>()).norm(), 5e-5);
  double worst = 0.0;
  for (size_t i = 0; i < forecast.path.size(); ++i) {
    if (at_path[i].velocity.isZero()) {  // on the floor: where it landed, to the step's chord
      EXPECT_NEAR(forecast.path[i].position.z(), kBallRadius - kTableHeight, 1e-12);
      EXPECT_LT((forecast.path[i].position - at_path[i].position).norm(), 5e-3);
      continue;
    }
    worst = std::max(worst, (forecast.path[i].position - at_path[i].position).norm());
  }
  EXPECT_LT(worst, 1e-4) << "path vs fine integration, m";
  ASSERT_TRUE(forecast.hitting_plane.has_value());
  EXPECT_NEAR(forecast.hitting_plane->position.x(), -1.5, 1e-9);
  EXPECT_LT(forecast.hitting_plane->velocity.x(), 0.0);
}

TEST(Forecast, NoBounceOffTheTableAndRestsOnTheFloor) {
  const FlightModel model;
  ForecastOptions options;
  BallState wide;
  wide.position = {0.0, 1.2, 0.3};
  wide.velocity = {0.0, 2.0, 0.0};
  const BallForecast forecast = ForecastFlight(model, options, wide, 0);
  EXPECT_FALSE(forecast.next_bounce.has_value());
  EXPECT_FALSE(forecast.hitting_plane.has_value());
  ASSERT_EQ(forecast.path.size(), 100u);
  EXPECT_NEAR(forecast.path.back().position.z(), kBallRadius - kTableHeight, 1e-12);
}

TEST(FlightFit, RecoversTheStateAndSpinOfANoiseFreeFlight) {
  const FlightModel model;
  BallState truth;
  truth.position = {1.2, -0.2, 0.3};
  truth.velocity = {-7.0, 0.6, 1.0};
  truth.spin = {0.0, 100.0, -40.0};  // perpendicular to the velocity mostly
  std::vector<TimedObservation> observations;
  for (int i = 0; i < 40; ++i) {
    const double t = i / 150.0;
    observations.push_back({t, Propagate(model, truth, t).state.position, SqrtInformation(1e-5)});
  }
  const double t_ref = observations.back().time_s;
  const BallState at_ref = Propagate(model, truth, t_ref).state;
  BallState guess = at_ref;
  guess.velocity += Eigen::Vector3d(0.1, -0.1, 0.05);
  guess.spin.setZero();
  const std::optional<FlightFit> fit =
      FitFlight(model.aero, observations, t_ref, guess, Eigen::Vector3d::Zero(),
                Eigen::Matrix3d::Identity() * 60.0 * 60.0, 5);
  ASSERT_TRUE(fit.has_value());
  EXPECT_LT((fit->state.position - at_ref.position).norm(), 1e-7);
  EXPECT_LT((fit->state.velocity - at_ref.velocity).norm(), 1e-6);
  // Perpendicular to the velocity the spin is determined.
  const Eigen::Vector3d v = at_ref.velocity.normalized();
  const Eigen::Vector3d error = fit->state.spin - at_ref.spin;
  EXPECT_LT((error - error.dot(v) * v).norm(), 0.1);
  EXPECT_LT(fit->rms_m, 1e-6);
  EXPECT_LT(SpinConfidenceSigma(fit->covariance.bottomRightCorner<3, 3>(), at_ref.velocity), 1.0);
}

}  // namespace
}  // namespace ttv::ball
