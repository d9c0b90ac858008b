#include "ball/tracker.h"

#include <gtest/gtest.h>

#include <Eigen/Eigenvalues>
#include <Eigen/LU>
#include <algorithm>
#include <cmath>
#include <random>

#include "ball/messages.h"
#include "ttvision/v1/ball.pb.h"

namespace ttv::ball {
namespace {

constexpr int64_t kT0 = 1'700'000'000'000'000'000;  // ns since the epoch
constexpr double kFrameS = 1.0 / 150.0;

int64_t Ns(double seconds) { return kT0 + static_cast<int64_t>(std::llround(seconds * 1e9)); }

// A robot's ball towards the player's half, with spin.
BallState Serve() {
  BallState ball;
  ball.position = {1.3, 0.15, 0.30};
  ball.velocity = {-6.0, -0.3, 0.9};
  ball.spin = {0.0, -60.0, 15.0};
  return ball;
}

BallObservation Observe(uint64_t frame, double t, const Eigen::Vector3d& p, double sigma = 0.0015) {
  BallObservation o;
  o.frame = frame;
  o.timestamp_ns = Ns(t);
  o.position_in_table = p;
  o.covariance = Eigen::Matrix3d::Identity() * sigma * sigma;
  o.num_cameras = 2;
  o.reprojection_rms_px = 0.3;
  return o;
}

std::unique_ptr<BallTracker> MakeTracker(const BallTrackerOptions& options = {}) {
  Result<std::unique_ptr<BallTracker>> tracker = BallTracker::Create(options);
  EXPECT_TRUE(tracker.ok()) << tracker.status().ToString();
  return std::move(tracker).value();
}

TEST(BallTracker, OptionsCheckNamesTheField) {
  BallTrackerOptions options;
  options.confirm_observations = 1;
  const Status status = options.Check();
  EXPECT_EQ(status.field(), "confirm_observations");
  options = {};
  options.forecast.path_horizon_s = 0.2;
  EXPECT_EQ(options.Check().field(), "path_horizon_s");
  EXPECT_FALSE(BallTracker::Create(options).ok());
}

TEST(BallTracker, NoiseFreeFlightReproducesTruth) {
  const FlightModel model;
  const BallState serve = Serve();
  std::unique_ptr<BallTracker> tracker = MakeTracker();
  std::optional<BallTrackState> state;
  for (int i = 0; i < 45; ++i) {
    const double t = i * kFrameS;
    state = tracker->Update(
        Observe(static_cast<uint64_t>(i), t, Propagate(model, serve, t).state.position));
    if (i < 2) {
      EXPECT_FALSE(state.has_value()) << "confirming, frame " << i;
    } else {
      ASSERT_TRUE(state.has_value()) << "frame " << i;
      EXPECT_EQ(state->track_id, 1u);
      EXPECT_TRUE(state->measured);
      EXPECT_EQ(state->num_cameras, 2);
    }
  }
  const BallState truth = Propagate(model, serve, 44 * kFrameS).state;
  EXPECT_EQ(state->frame, 44u);
  EXPECT_EQ(state->timestamp_ns, Ns(44 * kFrameS));
  EXPECT_LT((state->position - truth.position).norm(), 2e-4);
  EXPECT_LT((state->velocity - truth.velocity).norm(), 0.02);
  const Eigen::Vector3d v = truth.velocity.normalized();
  const Eigen::Vector3d spin_error = state->spin - truth.spin;
  EXPECT_LT((spin_error - spin_error.dot(v) * v).norm(), 5.0);
  EXPECT_TRUE(state->spin_valid);
  // The forecast's bounce is the truth's (same model).
  const std::optional<BallForecast> forecast = tracker->Forecast();
  ASSERT_TRUE(forecast.has_value());
  const PropagateResult ahead = Propagate(model, truth, 1.0);
  ASSERT_TRUE(ahead.bounce_dt_s && forecast->next_bounce);
  EXPECT_NEAR((forecast->next_bounce->timestamp_ns - state->timestamp_ns) * 1e-9,
              *ahead.bounce_dt_s, 5e-4);
  EXPECT_LT((forecast->next_bounce->position - ahead.at_bounce.position).head<2>().norm(), 3e-3);
  EXPECT_EQ(forecast->track_id, 1u);
  EXPECT_EQ(forecast->frame, 44u);
}

TEST(BallTracker, BounceIsFoundAtItsTimeAndKeepsTheTrack) {
  const FlightModel model;
  const BallState serve = Serve();
  const PropagateResult ahead = Propagate(model, serve, 1.0);
  ASSERT_TRUE(ahead.bounce_dt_s.has_value());
  std::unique_ptr<BallTracker> tracker = MakeTracker();
  std::mt19937_64 rng(7);
  std::normal_distribution<double> noise(0.0, 0.0015);
  std::optional<int64_t> bounce_ns;
  int bounces = 0;
  for (int i = 0; i < 100; ++i) {
    const double t = i * kFrameS;
    const Eigen::Vector3d p = Propagate(model, serve, t).state.position +
                              Eigen::Vector3d(noise(rng), noise(rng), noise(rng));
    const std::optional<BallTrackState> state =
        tracker->Update(Observe(static_cast<uint64_t>(i), t, p));
    if (i < 2) continue;
    ASSERT_TRUE(state.has_value()) << "frame " << i;
    EXPECT_EQ(state->track_id, 1u) << "frame " << i;
    if (state->bounce_timestamp_ns) {
      bounce_ns = state->bounce_timestamp_ns;
      ++bounces;
    }
  }
  ASSERT_EQ(bounces, 1);
  EXPECT_NEAR((*bounce_ns - kT0) * 1e-9, *ahead.bounce_dt_s, 0.002);
}

TEST(BallTracker, RacketLikeReversalStartsANewTrack) {
  const FlightModel model;
  BallState ball = Serve();
  std::unique_ptr<BallTracker> tracker = MakeTracker();
  const double hit_t = 20 * kFrameS + 0.002;
  BallState returned;
  std::vector<uint32_t> ids;
  for (int i = 0; i < 40; ++i) {
    const double t = i * kFrameS;
    Eigen::Vector3d p;
    if (t < hit_t) {
      p = Propagate(model, ball, t).state.position;
    } else {
      if (ids.empty() || returned.velocity.isZero()) {
        returned = Propagate(model, ball, hit_t).state;
        returned.velocity = {7.0, 0.5, 1.5};
      }
      p = Propagate(model, returned, t - hit_t).state.position;
    }
    const std::optional<BallTrackState> state =
        tracker->Update(Observe(static_cast<uint64_t>(i), t, p));
    ids.push_back(state ? state->track_id : 0u);
  }
  EXPECT_EQ(ids[19], 1u);
  EXPECT_EQ(ids[20], 1u) << "the contact is inside this frame's gate? it is before it";
  // The first observations after the contact are rejected, then a new track is confirmed.
  EXPECT_EQ(ids[21], 0u);
  EXPECT_EQ(ids[22], 0u);
  EXPECT_EQ(ids[23], 2u);
  EXPECT_EQ(ids.back(), 2u);
}

TEST(BallTracker, GatingRejectsAnOutlierAndCoastingEnds) {
  const FlightModel model;
  const BallState serve = Serve();
  BallTrackerOptions options;
  options.max_coast_s = 0.05;
  std::unique_ptr<BallTracker> tracker = MakeTracker(options);
  for (int i = 0; i < 10; ++i) {
    const double t = i * kFrameS;
    tracker->Update(
        Observe(static_cast<uint64_t>(i), t, Propagate(model, serve, t).state.position));
  }
  const double t10 = 10 * kFrameS;
  const Eigen::Vector3d outlier =
      Propagate(model, serve, t10).state.position + Eigen::Vector3d(0, 0.05, 0);
  EXPECT_FALSE(tracker->Update(Observe(10, t10, outlier)).has_value());
  // The next good one is still the same track.
  const double t11 = 11 * kFrameS;
  std::optional<BallTrackState> state =
      tracker->Update(Observe(11, t11, Propagate(model, serve, t11).state.position));
  ASSERT_TRUE(state.has_value());
  EXPECT_EQ(state->track_id, 1u);
  EXPECT_TRUE(state->measured);
  EXPECT_LT((state->position - Propagate(model, serve, t11).state.position).norm(), 1e-3);

  // PredictTo does not change the filter; Coast predicts and says so.
  const std::optional<BallTrackState> ahead = tracker->PredictTo(Ns(12 * kFrameS));
  ASSERT_TRUE(ahead.has_value());
  EXPECT_FALSE(ahead->measured);
  const std::optional<BallTrackState> coasted = tracker->Coast(12, Ns(12 * kFrameS));
  ASSERT_TRUE(coasted.has_value());
  EXPECT_FALSE(coasted->measured);
  EXPECT_EQ(coasted->num_cameras, 0);
  EXPECT_EQ(coasted->frame, 12u);
  EXPECT_LT((coasted->position - ahead->position).norm(), 1e-12);
  EXPECT_LT((coasted->position - Propagate(model, serve, 12 * kFrameS).state.position).norm(),
            1e-3);
  // Beyond max_coast_s without observations the track ends.
  EXPECT_TRUE(tracker->Coast(13, Ns(t11 + 0.04)).has_value());
  EXPECT_FALSE(tracker->Coast(14, Ns(t11 + 0.06)).has_value());
  EXPECT_FALSE(tracker->has_track());
  EXPECT_FALSE(tracker->Forecast().has_value());
}

// Adaptation: balls from the robot's end, one every 2 s (each its own track), varied in speed,
// direction and spin, each bouncing once on the player's half.
BallState Launch(int k) {
  BallState ball;
  ball.position = {1.3, 0.15 - 0.05 * (k % 4), 0.30};
  ball.velocity = {-4.3 - 0.5 * (k % 5), -0.3 + 0.15 * (k % 3), 1.2 + 0.15 * (k % 3)};
  ball.spin = {10.0 * (k % 3) - 10.0, -60.0 + 25.0 * (k % 4), 15.0};
  return ball;
}

constexpr double kFlightStartS = 2.0;  // between launches, > max_coast_s

// Feeds flight `k` of `world` noise-free from its start up to `until_s` after it (or 0.7 s).
void Fly(const FlightModel& world, int k, BallTracker* tracker, double until_s = 0.7) {
  const BallState ball = Launch(k);
  const double t0 = k * kFlightStartS;
  for (int i = 0; i * kFrameS <= until_s + 1e-9; ++i) {
    const double t = i * kFrameS;
    const Eigen::Vector3d p = Propagate(world, ball, t).state.position;
    if (p.z() < 0.0) break;
    tracker->Update(Observe(static_cast<uint64_t>(k * 1000 + i), t0 + t, p));
  }
}

// Forecast of flight `k` issued 0.2 s before its bounce: the error of the landing point and of
// the path 0.3 s after the bounce (m).
std::pair<double, double> ForecastErrors(const FlightModel& world, int k, BallTracker* tracker) {
  const BallState ball = Launch(k);
  const PropagateResult ahead = Propagate(world, ball, 1.0);
  EXPECT_TRUE(ahead.bounce_dt_s.has_value());
  const double bounce_s = ahead.bounce_dt_s.value_or(0.0);
  Fly(world, k, tracker, bounce_s - 0.2);
  const std::optional<BallForecast> forecast = tracker->Forecast();
  if (!forecast || !forecast->next_bounce) {
    ADD_FAILURE() << "no forecast bounce, flight " << k;
    return {1.0, 1.0};
  }
  const double landing =
      (forecast->next_bounce->position - ahead.at_bounce.position).head<2>().norm();
  const int64_t target_ns = Ns(k * kFlightStartS + bounce_s + 0.3);
  const TimedPosition* nearest = &forecast->path.front();
  for (const TimedPosition& point : forecast->path) {
    if (std::abs(point.timestamp_ns - target_ns) < std::abs(nearest->timestamp_ns - target_ns)) {
      nearest = &point;
    }
  }
  const double at_s = (nearest->timestamp_ns - Ns(k * kFlightStartS)) * 1e-9;
  const double path = (nearest->position - Propagate(world, ball, at_s).state.position).norm();
  return {landing, path};
}

TEST(BallTracker, AdaptsRestitutionAndDragToTheTable) {
  const FlightModel believed;  // the tracker's configured table and drag
  FlightModel world;
  world.table.restitution = 0.80;
  world.aero.drag_kd *= 1.1;
  std::unique_ptr<BallTracker> adapting = MakeTracker();
  BallTrackerOptions fixed_options;
  fixed_options.adapt_bounce = false;
  fixed_options.adapt_drag = false;
  std::unique_ptr<BallTracker> fixed = MakeTracker(fixed_options);
  std::vector<double> restitution;
  for (int k = 0; k < 5; ++k) {
    Fly(world, k, adapting.get());
    Fly(world, k, fixed.get());
    restitution.push_back(adapting->model().table.restitution);
  }
  EXPECT_GE(adapting->adaptation().bounces, 5);
  EXPECT_GE(adapting->adaptation().drag_samples, 5);
  // Persists across tracks and converges within a few bounces.
  EXPECT_LT(restitution[0], believed.table.restitution);
  EXPECT_NEAR(restitution[2], 0.80, 0.025);
  EXPECT_NEAR(restitution[4], 0.80, 0.01);  // the prior (1.0) still weighs a little
  EXPECT_NEAR(adapting->adaptation().drag_scale, 1.1, 0.02);
  EXPECT_NEAR(adapting->model().aero.drag_kd, world.aero.drag_kd, 0.02 * world.aero.drag_kd);
  EXPECT_NEAR(adapting->model().table.friction, world.table.friction, 0.02);
  EXPECT_EQ(fixed->model().table.restitution, believed.table.restitution);
  EXPECT_EQ(fixed->adaptation().bounces, 0);
  for (int k = 5; k < 9; ++k) {
    const auto [landing, path] = ForecastErrors(world, k, adapting.get());
    const auto [fixed_landing, fixed_path] = ForecastErrors(world, k, fixed.get());
    EXPECT_LT(landing, 0.005) << "flight " << k;
    EXPECT_LT(path, 0.025) << "flight " << k;
    EXPECT_GT(fixed_path, 0.06) << "flight " << k;
    EXPECT_LT(path, 0.35 * fixed_path) << "flight " << k;
    EXPECT_LT(landing, fixed_landing) << "flight " << k;
  }
}

TEST(BallTracker, AdaptationMatchesTheConfiguredWorld) {
  // The tracker's own world: the estimates stay where they are.
  const FlightModel world;
  std::unique_ptr<BallTracker> tracker = MakeTracker();
  for (int k = 0; k < 6; ++k) Fly(world, k, tracker.get());
  EXPECT_GE(tracker->adaptation().bounces, 6);
  EXPECT_NEAR(tracker->model().table.restitution, world.table.restitution, 0.003);
  EXPECT_NEAR(tracker->model().table.friction, world.table.friction, 0.01);
  EXPECT_NEAR(tracker->adaptation().drag_scale, 1.0, 0.01);
}

TEST(BallTracker, AdaptsTheLinearBounceModel) {
  FlightModel world;
  world.bounce_model = BounceModel::kLinear;
  world.linear = {0.70, 0.55, 0.82, 0.25, 0.10};
  BallTrackerOptions options;
  options.model.bounce_model = BounceModel::kLinear;  // believes the seed's Table 2
  std::unique_ptr<BallTracker> tracker = MakeTracker(options);
  for (int k = 0; k < 10; ++k) Fly(world, k, tracker.get());
  EXPECT_GE(tracker->adaptation().bounces, 10);
  // The adapted model bounces like the world over the launches' range of incoming velocities.
  for (const Eigen::Vector3d& v :
       {Eigen::Vector3d(-4.2, -0.2, -2.6), Eigen::Vector3d(-5.0, 0.2, -2.8)}) {
    BallState in;
    in.position = {-0.5, 0.0, kBallRadius};
    in.velocity = v;
    const Eigen::Vector3d believed = ApplyBounce(tracker->model(), in).velocity;
    const Eigen::Vector3d truth = ApplyBounce(world, in).velocity;
    EXPECT_LT((believed - truth).norm(), 0.07)
        << believed.transpose() << " vs " << truth.transpose();
    const Eigen::Vector3d configured = ApplyBounce(options.model, in).velocity;
    EXPECT_GT((configured - truth).norm(), 0.2);
  }
}

TEST(BallTracker, GatingHoldsWhileAdapting) {
  FlightModel world;
  world.table.restitution = 0.80;
  std::unique_ptr<BallTracker> tracker = MakeTracker();
  for (int k = 0; k < 4; ++k) Fly(world, k, tracker.get());
  const double learnt = tracker->model().table.restitution;
  ASSERT_NEAR(learnt, 0.80, 0.01);
  // A flight with outliers just after its bounce: they are rejected, the track keeps its id and
  // the estimate is not thrown off.
  const int k = 4;
  const BallState ball = Launch(k);
  const double bounce_s = *Propagate(world, ball, 1.0).bounce_dt_s;
  const double t0 = k * kFlightStartS;
  std::optional<uint32_t> id;
  int rejected = 0;
  for (int i = 0; i * kFrameS <= 0.7; ++i) {
    const double t = i * kFrameS;
    Eigen::Vector3d p = Propagate(world, ball, t).state.position;
    const bool outlier = t > bounce_s && t < bounce_s + 0.05 && i % 2 == 0;
    if (outlier) p += Eigen::Vector3d(0.0, 0.06, 0.04);
    const std::optional<BallTrackState> state =
        tracker->Update(Observe(static_cast<uint64_t>(i), t0 + t, p));
    if (outlier) {
      rejected += state ? 0 : 1;
    } else if (state) {
      if (!id) id = state->track_id;
      EXPECT_EQ(state->track_id, *id) << "frame " << i;
    }
  }
  EXPECT_GE(rejected, 3);
  EXPECT_GE(tracker->adaptation().bounces, 5);
  EXPECT_NEAR(tracker->model().table.restitution, 0.80, 0.01);
}

TEST(BallTracker, AdaptationOptionsAreChecked) {
  BallTrackerOptions options;
  options.adapt_forgetting = 0.0;
  EXPECT_EQ(options.Check().field(), "adapt_forgetting");
  options = {};
  options.adapt_restitution_max = 0.5;
  EXPECT_EQ(options.Check().field(), "adapt_restitution_max");
  options = {};
  options.adapt_after_observations = 2;
  EXPECT_EQ(options.Check().field(), "adapt_after_observations");
}

TEST(BallTracker, MessagesCarryEveryField) {
  BallTrackState state;
  state.frame = 9;
  state.timestamp_ns = 123;
  state.position = {1, 2, 3};
  state.velocity = {4, 5, 6};
  state.spin = {7, 8, 9};
  state.spin_valid = true;
  state.measured = true;
  state.track_id = 4;
  state.position_covariance << 1, 2, 3, 4, 5, 6, 7, 8, 9;
  state.num_cameras = 3;
  state.reprojection_rms_px = 0.25;
  ttvision::v1::BallState message;
  ToMessage(state, &message);
  EXPECT_EQ(message.frame(), 9u);
  EXPECT_EQ(message.timestamp_ns(), 123u);
  EXPECT_EQ(message.position().z(), 3.0);
  EXPECT_EQ(message.velocity().x(), 4.0);
  EXPECT_EQ(message.spin().y(), 8.0);
  EXPECT_TRUE(message.spin_valid());
  EXPECT_TRUE(message.measured());
  EXPECT_EQ(message.track_id(), 4u);
  ASSERT_EQ(message.position_covariance_size(), 9);
  EXPECT_EQ(message.position_covariance(1), 2.0);  // row-major
  EXPECT_EQ(message.position_covariance(3), 4.0);
  EXPECT_EQ(message.num_cameras(), 3u);

  BallForecast forecast;
  forecast.frame = 9;
  forecast.timestamp_ns = 100;
  forecast.track_id = 4;
  forecast.next_bounce = TimedPosition{150, {0.5, 0.1, kBallRadius}};
  forecast.path = {{110, {1, 1, 1}}, {120, {2, 2, 2}}};
  forecast.hitting_plane = HitPlaneForecast{1.5, 170, {1.5, 0, 0.2}, {3, 0, 1}};
  forecast.bounce_model = BounceModel::kLinear;
  ttvision::v1::BallPrediction prediction;
  ToMessage(forecast, &prediction);
  EXPECT_EQ(prediction.next_bounce().timestamp_ns(), 150u);
  EXPECT_EQ(prediction.path_size(), 2);
  EXPECT_EQ(prediction.path(1).position().y(), 2.0);
  EXPECT_EQ(prediction.hitting_plane().x(), 1.5);
  EXPECT_EQ(prediction.hitting_plane().point().timestamp_ns(), 170u);
  EXPECT_EQ(prediction.hitting_plane().velocity().z(), 1.0);
  EXPECT_EQ(prediction.bounce_model(), ttvision::v1::BOUNCE_MODEL_LINEAR);
  forecast.next_bounce.reset();
  forecast.hitting_plane.reset();
  ToMessage(forecast, &prediction);
  EXPECT_FALSE(prediction.has_next_bounce());
  EXPECT_FALSE(prediction.has_hitting_plane());
}

// A topspin ball towards the player's half, sampled at the real flights' 6.93 ms with 0.5 mm
// noise; `jitter` stamps each frame up to +-1 ms off and rounds to 1 ms (as the real rig).
// Feeds the tracker up to `lead_s` before the bounce and returns the forecast there, and the
// true bounce.
struct LandingCase {
  std::optional<BallForecast> forecast;
  Eigen::Vector3d bounce = Eigen::Vector3d::Zero();
  double bounce_s = 0.0;
};
LandingCase PredictLanding(const BallTrackerOptions& options, uint64_t seed, bool jitter,
                           double lead_s, double sigma_m = 0.0005) {
  const FlightModel model;
  BallState ball;
  ball.position = {1.2, 0.1, 0.30};
  ball.velocity = {-6.5, -0.3, 0.6};
  ball.spin = {0.0, -150.0, 30.0};
  const PropagateResult whole = Propagate(model, ball, 1.0, 1);
  LandingCase out;
  out.bounce_s = *whole.bounce_dt_s;
  out.bounce = Propagate(model, ball, out.bounce_s, 0).state.position;
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> noise(0.0, sigma_m);
  std::uniform_real_distribution<double> stamp_error(-0.001, 0.001);
  std::unique_ptr<BallTracker> tracker = MakeTracker(options);
  constexpr double kPeriod = 0.00693;
  for (int i = 0;; ++i) {
    const double t = i * kPeriod;
    if (t > out.bounce_s - lead_s) break;
    const Eigen::Vector3d p = Propagate(model, ball, t, 0).state.position +
                              Eigen::Vector3d(noise(rng), noise(rng), noise(rng));
    const double stamped = jitter ? std::round((t + stamp_error(rng)) * 1000.0) / 1000.0 : t;
    tracker->Update(Observe(static_cast<uint64_t>(i), stamped, p, sigma_m));
  }
  out.forecast = tracker->Forecast();
  return out;
}

double LandingError(const LandingCase& c) {
  if (!c.forecast || !c.forecast->next_bounce) return 1.0;
  return (c.forecast->next_bounce->position.head<2>() - c.bounce.head<2>()).norm();
}

TEST(BallTracker, JitteredStampsStillPredictTheLanding) {
  BallTrackerOptions raw;  // no frame clock, no timing term
  raw.clock.enabled = false;
  raw.timing_sigma_s = 0.0;
  std::vector<double> regular_errors, raw_errors;
  for (uint64_t seed = 1; seed <= 15; ++seed) {
    regular_errors.push_back(LandingError(PredictLanding({}, seed, true, 0.2)));
    raw_errors.push_back(LandingError(PredictLanding(raw, seed, true, 0.2)));
  }
  std::sort(regular_errors.begin(), regular_errors.end());
  std::sort(raw_errors.begin(), raw_errors.end());
  const double regular = regular_errors[regular_errors.size() / 2];
  const double unregular = raw_errors[raw_errors.size() / 2];
  EXPECT_LT(regular, 0.03) << "median landing error 200 ms ahead, frame clock on";
  EXPECT_LT(regular, unregular) << "the frame clock must help: off gives " << unregular;
}

TEST(BallTracker, ForecastCovarianceHoldsTheLandings) {
  int covered = 0, cases = 0;
  for (uint64_t seed = 1; seed <= 60; ++seed) {
    const LandingCase c = PredictLanding({}, seed, false, 0.15, 0.0015);
    ASSERT_TRUE(c.forecast && c.forecast->next_bounce) << seed;
    const Eigen::Matrix3d& cov = c.forecast->next_bounce_covariance;
    const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eigen(cov);
    ASSERT_GT(eigen.eigenvalues().minCoeff(), 0.0) << cov;
    EXPECT_LT(std::sqrt(cov(2, 2)), 0.01) << "bounce time sigma, s";
    const Eigen::Vector2d d = c.forecast->next_bounce->position.head<2>() - c.bounce.head<2>();
    covered += d.dot(cov.topLeftCorner<2, 2>().inverse() * d) <= 5.991 ? 1 : 0;
    ++cases;
    if (c.forecast->hitting_plane) {
      const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> plane(c.forecast->hitting_plane->covariance);
      EXPECT_GT(plane.eigenvalues().minCoeff(), 0.0);
    }
  }
  const double coverage = static_cast<double>(covered) / cases;
  EXPECT_GT(coverage, 0.85);
  EXPECT_LE(coverage, 1.0);
}

TEST(BallTracker, EarlyForecastsAreLowConfidence) {
  const FlightModel model;
  const BallState serve = Serve();
  std::unique_ptr<BallTracker> tracker = MakeTracker();
  std::vector<bool> low;
  for (int i = 0; i < 10; ++i) {
    const double t = i * kFrameS;
    if (!tracker->Update(Observe(static_cast<uint64_t>(i), t, Propagate(model, serve, t).state.position))) {
      continue;
    }
    low.push_back(tracker->Forecast()->low_confidence);
  }
  ASSERT_EQ(low.size(), 8u);  // the track starts on the third observation
  EXPECT_TRUE(low[0]);   // 3 observations
  EXPECT_TRUE(low[1]);   // 4
  EXPECT_FALSE(low[2]);  // 5
  EXPECT_FALSE(low.back());
  ttvision::v1::BallPrediction message;
  ToMessage(*tracker->Forecast(), &message);
  EXPECT_FALSE(message.low_confidence());
  EXPECT_EQ(message.next_bounce_covariance_size(), 9);
}

}  // namespace
}  // namespace ttv::ball
