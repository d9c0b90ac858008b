#include "racket/tracker.h"

#include <gtest/gtest.h>

#include <cmath>
#include <random>

namespace ttv::racket {
namespace {

constexpr int64_t kT0 = 1'700'000'000'000'000'000;  // ns since the epoch
constexpr double kFrameS = 1.0 / 150.0;
constexpr double kDeg = M_PI / 180.0;

int64_t Ns(double seconds) { return kT0 + static_cast<int64_t>(std::llround(seconds * 1e9)); }

double Angle(const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
  return std::atan2(a.cross(b).norm(), a.dot(b));
}

RacketMeasurement Measure(uint64_t frame,
                          double t,
                          const Eigen::Vector3d& position,
                          const Eigen::Vector3d& normal) {
  RacketMeasurement m;
  m.frame = frame;
  m.timestamp_ns = Ns(t);
  m.position = position;
  m.normal = normal.normalized();
  m.position_sigma_m = 0.001;
  m.normal_sigma_rad = 0.6 * kDeg;
  m.num_cameras = 2;
  m.confidence = 0.9f;
  return m;
}

// `v` turned by small random angles (sigma per axis) about two axes perpendicular to it.
Eigen::Vector3d Perturb(const Eigen::Vector3d& v, double sigma, std::mt19937_64& rng) {
  std::normal_distribution<double> angle(0.0, sigma);
  const Eigen::Vector3d a = v.unitOrthogonal();
  const Eigen::Vector3d b = v.cross(a).normalized();
  return (Eigen::AngleAxisd(angle(rng), a) * Eigen::AngleAxisd(angle(rng), b) * v).normalized();
}

std::unique_ptr<RacketTracker> MakeTracker(const RacketTrackerOptions& options = {}) {
  Result<std::unique_ptr<RacketTracker>> tracker = RacketTracker::Create(options);
  EXPECT_TRUE(tracker.ok()) << tracker.status().ToString();
  return std::move(tracker).value();
}

const Eigen::Vector3d kPosition(-1.7, -0.2, 0.25);
const Eigen::Vector3d kNormal = Eigen::Vector3d(1.0, 0.2, -0.3).normalized();

TEST(RacketTracker, OptionsCheckNamesTheField) {
  EXPECT_TRUE(RacketTrackerOptions().Check().ok());
  RacketTrackerOptions options;
  options.jerk_psd = -1.0;
  EXPECT_EQ(options.Check().field(), "jerk_psd");
  EXPECT_FALSE(RacketTracker::Create(options).ok());
  options = {};
  options.max_coast_s = 0.0;
  EXPECT_EQ(options.Check().field(), "max_coast_s");
  options = {};
  options.max_normal_jump_deg = 200.0;
  EXPECT_EQ(options.Check().field(), "max_normal_jump_deg");
  options = {};
  options.gate_chi2 = 0.0;
  EXPECT_EQ(options.Check().field(), "gate_chi2");
  options = {};
  options.initial_velocity_sigma_mps = 0.0;
  const Status status = options.Check();
  EXPECT_EQ(status.field(), "initial_velocity_sigma_mps");
  EXPECT_EQ(status.code(), StatusCode::kInvalidArgument);
}

TEST(RacketTracker, FirstMeasurementStartsTrack) {
  auto tracker = MakeTracker();
  EXPECT_FALSE(tracker->has_track());
  EXPECT_FALSE(tracker->PredictTo(Ns(0.0)));
  EXPECT_FALSE(tracker->Coast(0, Ns(0.0)));
  RacketMeasurement m = Measure(7, 0.0, kPosition, kNormal);
  m.face = RacketFace::kBlack;
  const RacketTrackState s = tracker->Update(m);
  EXPECT_TRUE(tracker->has_track());
  EXPECT_TRUE(s.measured);
  EXPECT_EQ(s.track_id, 1u);
  EXPECT_EQ(s.frame, 7u);
  EXPECT_EQ(s.timestamp_ns, m.timestamp_ns);
  EXPECT_EQ(s.position, m.position);
  EXPECT_LT((s.normal - m.normal).norm(), 1e-15);
  EXPECT_EQ(s.velocity, Eigen::Vector3d::Zero());
  EXPECT_EQ(s.acceleration, Eigen::Vector3d::Zero());
  EXPECT_EQ(s.num_cameras, 2);
  EXPECT_FLOAT_EQ(s.confidence, 0.9f);
  EXPECT_EQ(s.face, RacketFace::kBlack);
  EXPECT_FALSE(s.orientation_valid);  // no tip
  EXPECT_NEAR(s.position_covariance(0, 0), 1e-6, 1e-12);
}

// Eqs. (16)-(18) hold exactly for constant acceleration: with exact measurements at uneven
// intervals the filter converges to the motion.
TEST(RacketTracker, ConstantAccelerationIsTrackedExactly) {
  auto tracker = MakeTracker();
  const Eigen::Vector3d p0(-2.0, 0.3, 0.1), v0(1.5, -2.0, 0.5), a(40.0, 10.0, -25.0);
  std::mt19937_64 rng(1);
  std::uniform_real_distribution<double> jitter(0.5, 1.5);
  double t = 0.0;
  RacketTrackState s;
  for (uint64_t frame = 0; t < 0.6; ++frame, t += jitter(rng) * kFrameS) {
    s = tracker->Update(Measure(frame, t, p0 + v0 * t + 0.5 * a * t * t, kNormal));
    ASSERT_EQ(s.track_id, 1u) << "frame " << frame;
  }
  t = static_cast<double>(s.timestamp_ns - kT0) / 1e9;
  EXPECT_LT((s.position - (p0 + v0 * t + 0.5 * a * t * t)).norm(), 1e-7);
  EXPECT_LT((s.velocity - (v0 + a * t)).norm(), 1e-5);
  EXPECT_LT((s.acceleration - a).norm(), 1e-3);
  EXPECT_LT(Angle(s.normal, kNormal), 1e-9);
  EXPECT_LT(s.normal_rate.norm(), 1e-9);
  // The prediction follows the same parabola.
  const double ahead = t + 0.05;
  const std::optional<RacketTrackState> predicted = tracker->PredictTo(Ns(ahead));
  ASSERT_TRUE(predicted);
  EXPECT_FALSE(predicted->measured);
  EXPECT_LT((predicted->position - (p0 + v0 * ahead + 0.5 * a * ahead * ahead)).norm(), 1e-6);
}

TEST(RacketTracker, TurningNormalGivesAngularVelocity) {
  auto tracker = MakeTracker();
  const Eigen::Vector3d axis = Eigen::Vector3d(0.1, 0.2, 1.0).normalized();
  const Eigen::Vector3d n0 = axis.unitOrthogonal();
  const double rate = 3.0;  // rad/s
  RacketTrackState s;
  for (uint64_t frame = 0; frame < 90; ++frame) {
    const double t = frame * kFrameS;
    s = tracker->Update(Measure(frame, t, kPosition, Eigen::AngleAxisd(rate * t, axis) * n0));
  }
  const Eigen::Vector3d truth = Eigen::AngleAxisd(rate * 89 * kFrameS, axis) * n0;
  EXPECT_LT(Angle(s.normal, truth), 0.2 * kDeg);
  EXPECT_NEAR(s.normal.norm(), 1.0, 1e-12);
  EXPECT_NEAR(s.normal.dot(s.normal_rate), 0.0, 1e-9);
  EXPECT_LT((s.angular_velocity - rate * axis).norm(), 0.05 * rate);
}

// The figures of the header's tuning, as a floor: 30 frames hold the filtered error to about
// 0.85 of the raw one.
TEST(RacketTracker, StaticPoseIsSmoothed) {
  auto tracker = MakeTracker();
  std::mt19937_64 rng(7);
  std::normal_distribution<double> noise(0.0, 0.001);
  double filtered_p = 0, raw_p = 0, filtered_n = 0, raw_n = 0;
  for (uint64_t frame = 0; frame < 300; ++frame) {
    RacketMeasurement m = Measure(frame, frame * kFrameS, kPosition, kNormal);
    m.position += Eigen::Vector3d(noise(rng), noise(rng), noise(rng));
    m.normal = Perturb(kNormal, 0.6 * kDeg, rng);
    const RacketTrackState s = tracker->Update(m);
    ASSERT_EQ(s.track_id, 1u);
    if (frame < 100) continue;
    filtered_p += (s.position - kPosition).squaredNorm();
    raw_p += (m.position - kPosition).squaredNorm();
    filtered_n += std::pow(Angle(s.normal, kNormal), 2);
    raw_n += std::pow(Angle(m.normal, kNormal), 2);
  }
  EXPECT_LT(std::sqrt(filtered_p / raw_p), 0.92);
  EXPECT_LT(std::sqrt(filtered_n / raw_n), 0.92);
}

TEST(RacketTracker, JumpBeyondTheGateStartsNewTrack) {
  auto tracker = MakeTracker();
  uint64_t frame = 0;
  double t = 0.0;
  auto hold = [&](const Eigen::Vector3d& p, const Eigen::Vector3d& n, int frames) {
    RacketTrackState s;
    for (int i = 0; i < frames; ++i, ++frame, t += kFrameS)
      s = tracker->Update(Measure(frame, t, p, n));
    return s;
  };
  EXPECT_EQ(hold(kPosition, kNormal, 30).track_id, 1u);
  // 1 mm: the same track.
  EXPECT_EQ(hold(kPosition + Eigen::Vector3d(0.001, 0, 0), kNormal, 1).track_id, 1u);

  // Each jump from the pose the track holds: a position offset, a turn of the normal.
  const struct {
    const char* what;
    Eigen::Vector3d offset;
    double turn_deg;
  } jumps[] = {
      {"0.3 m (max_position_jump_m)", Eigen::Vector3d(0.0, 0.3, 0.0), 0.0},
      {"8 cm (gate_chi2)", Eigen::Vector3d(0.0, -0.048, 0.064), 0.0},
      {"70 deg (max_normal_jump_deg)", Eigen::Vector3d::Zero(), 70.0},
      {"35 deg (gate_chi2)", Eigen::Vector3d::Zero(), -35.0},
  };
  uint32_t id = 1;
  Eigen::Vector3d position = kPosition, normal = kNormal;
  for (const auto& jump : jumps) {
    ASSERT_EQ(hold(position, normal, 20).track_id, id) << jump.what;
    position += jump.offset;
    normal = Eigen::AngleAxisd(jump.turn_deg * kDeg, Eigen::Vector3d::UnitZ()) * normal;
    const RacketMeasurement m = Measure(frame++, t, position, normal);
    t += kFrameS;
    const RacketTrackState s = tracker->Update(m);
    EXPECT_EQ(s.track_id, ++id) << jump.what;
    EXPECT_TRUE(s.measured);
    EXPECT_EQ(s.position, m.position) << jump.what;
    EXPECT_LT(Angle(s.normal, m.normal), 1e-12) << jump.what;
    EXPECT_EQ(s.velocity, Eigen::Vector3d::Zero()) << jump.what;
  }
  tracker->Reset();
  EXPECT_FALSE(tracker->has_track());
  EXPECT_EQ(tracker->Update(Measure(frame, t, kPosition, kNormal)).track_id, id + 1);
}

TEST(RacketTracker, CoastPredictsAndEnds) {
  RacketTrackerOptions options;
  options.max_coast_s = 0.05;
  auto tracker = MakeTracker(options);
  const Eigen::Vector3d v(2.0, 1.0, 0.0);
  uint64_t frame = 0;
  double t = 0.0;
  for (; frame < 60; ++frame, t = frame * kFrameS) {
    tracker->Update(Measure(frame, t, kPosition + v * t, kNormal));
  }
  const double last = (frame - 1) * kFrameS;
  for (int k = 1; k * kFrameS <= 0.05; ++k, ++frame) {
    t = last + k * kFrameS;
    const std::optional<RacketTrackState> s = tracker->Coast(frame, Ns(t));
    ASSERT_TRUE(s) << "frame " << frame;
    EXPECT_FALSE(s->measured);
    EXPECT_EQ(s->frame, frame);
    EXPECT_EQ(s->timestamp_ns, Ns(t));
    EXPECT_EQ(s->track_id, 1u);
    EXPECT_EQ(s->num_cameras, 0);
    EXPECT_EQ(s->face, RacketFace::kUnknown);
    EXPECT_LT((s->position - (kPosition + v * t)).norm(), 1e-4);
    EXPECT_NEAR(s->normal.norm(), 1.0, 1e-12);
  }
  EXPECT_TRUE(tracker->has_track());
  EXPECT_FALSE(tracker->Coast(frame, Ns(last + 0.0501)));
  EXPECT_FALSE(tracker->has_track());
  EXPECT_FALSE(tracker->PredictTo(Ns(last + 0.06)));
  const RacketTrackState s = tracker->Update(Measure(frame, last + 0.06, kPosition, kNormal));
  EXPECT_EQ(s.track_id, 2u);
}

TEST(RacketTracker, MeasurementAfterLongGapStartsNewTrack) {
  auto tracker = MakeTracker();
  tracker->Update(Measure(0, 0.0, kPosition, kNormal));
  tracker->Update(Measure(1, kFrameS, kPosition, kNormal));
  // Within max_coast_s (0.1 s): the same track, also without Coast calls.
  EXPECT_EQ(tracker->Update(Measure(2, kFrameS + 0.09, kPosition, kNormal)).track_id, 1u);
  EXPECT_EQ(tracker->Update(Measure(3, kFrameS + 0.2, kPosition, kNormal)).track_id, 2u);
}

TEST(RacketTracker, OrientationFollowsContract) {
  auto tracker = MakeTracker();
  const Eigen::Vector3d axis = Eigen::Vector3d::UnitZ();
  const Eigen::Vector3d n0 = Eigen::Vector3d::UnitX();
  const Eigen::Vector3d tip0 = Eigen::Vector3d(0.0, 1.0, 1.0).normalized();
  const double rate = 8.0;  // rad/s about z
  auto normal_at = [&](double t) -> Eigen::Vector3d {
    return Eigen::AngleAxisd(rate * t, axis) * n0;
  };
  auto tip_at = [&](double t) -> Eigen::Vector3d {
    return Eigen::AngleAxisd(rate * t, axis) * tip0;
  };
  auto expect_contract = [](const RacketTrackState& s) {
    ASSERT_TRUE(s.orientation_valid);
    EXPECT_NEAR(s.orientation.norm(), 1.0, 1e-12);
    EXPECT_LT(((s.orientation * Eigen::Vector3d::UnitZ()) - s.normal).norm(), 1e-9);
    const Eigen::Vector3d x = s.orientation * Eigen::Vector3d::UnitX();
    EXPECT_NEAR(x.dot(s.normal), 0.0, 1e-9);
    const Eigen::Vector3d y = s.orientation * Eigen::Vector3d::UnitY();
    EXPECT_LT((y - s.normal.cross(x)).norm(), 1e-9);
  };
  uint64_t frame = 0;
  double t = 0.0;
  for (; frame < 30; ++frame, t = frame * kFrameS) {
    RacketMeasurement m = Measure(frame, t, kPosition, normal_at(t));
    // A tip that is not quite perpendicular to the normal: re-orthogonalised.
    m.tip = (tip_at(t) + 0.05 * normal_at(t)).normalized();
    const RacketTrackState s = tracker->Update(m);
    expect_contract(s);
    EXPECT_LT(Angle(s.orientation * Eigen::Vector3d::UnitX(), tip_at(t)), 1.0 * kDeg);
  }
  // No tip for a while: the carried tip turns with the normal.
  const double last_tip = (frame - 1) * kFrameS;
  for (; t <= last_tip + 0.03; ++frame, t = frame * kFrameS) {
    const RacketTrackState s = tracker->Update(Measure(frame, t, kPosition, normal_at(t)));
    expect_contract(s);
    EXPECT_LT(Angle(s.orientation * Eigen::Vector3d::UnitX(), tip_at(t)), 1.0 * kDeg);
    const std::optional<RacketTrackState> ahead = tracker->PredictTo(s.timestamp_ns + 1'000'000);
    ASSERT_TRUE(ahead);
    expect_contract(*ahead);
  }
  // After a gap of 0.06 s (0.5 rad) without measurements; re-orthogonalising the old tip
  // without turning it would be 5 deg off.
  t = last_tip + 0.095;
  RacketTrackState s = tracker->Update(Measure(frame++, t, kPosition, normal_at(t)));
  EXPECT_TRUE(s.measured);
  expect_contract(s);
  EXPECT_LT(Angle(s.orientation * Eigen::Vector3d::UnitX(), tip_at(t)), 1.0 * kDeg);
  // More than max_coast_s since the last measured tip: no orientation.
  t = last_tip + 0.11;
  s = tracker->Update(Measure(frame++, t, kPosition, normal_at(t)));
  EXPECT_EQ(s.track_id, 1u);
  EXPECT_FALSE(s.orientation_valid);
  // A tip along the normal cannot give an orientation.
  RacketMeasurement m = Measure(frame++, t + kFrameS, kPosition, normal_at(t + kFrameS));
  m.tip = normal_at(t + kFrameS);
  EXPECT_FALSE(tracker->Update(m).orientation_valid);
  // A measured tip makes it valid again; a new track does not inherit it.
  t += 2 * kFrameS;
  m = Measure(frame++, t, kPosition, normal_at(t));
  m.tip = tip_at(t);
  expect_contract(tracker->Update(m));
  t += kFrameS;
  const RacketTrackState jumped =
      tracker->Update(Measure(frame++, t, kPosition + Eigen::Vector3d(0.5, 0, 0), normal_at(t)));
  EXPECT_EQ(jumped.track_id, 2u);
  EXPECT_FALSE(jumped.orientation_valid);
}

TEST(RacketTracker, OutOfOrderAndInvalidMeasurementsAreIgnored) {
  auto tracker = MakeTracker();
  const Eigen::Vector3d v(1.0, 0.0, 0.5);
  uint64_t frame = 0;
  for (; frame < 20; ++frame) {
    const double t = frame * kFrameS;
    tracker->Update(Measure(frame, t, kPosition + v * t, kNormal));
  }
  const double next = frame * kFrameS;
  const RacketTrackState before = *tracker->PredictTo(Ns(next));

  // Older than the state: ignored, reported at its own instant with measured = false.
  const double old = 10.5 * kFrameS;
  const RacketTrackState ignored =
      tracker->Update(Measure(99, old, kPosition + Eigen::Vector3d(0, 0, 0.01), kNormal));
  EXPECT_FALSE(ignored.measured);
  EXPECT_EQ(ignored.frame, 99u);
  EXPECT_EQ(ignored.timestamp_ns, Ns(old));
  EXPECT_EQ(ignored.track_id, 1u);
  EXPECT_LT((ignored.position - (kPosition + v * old)).norm(), 1e-3);
  // Non-finite values and a zero normal: ignored too.
  RacketMeasurement bad = Measure(frame, next, kPosition, kNormal);
  bad.position.x() = std::nan("");
  EXPECT_FALSE(tracker->Update(bad).measured);
  bad = Measure(frame, next, kPosition, kNormal);
  bad.normal = Eigen::Vector3d::Zero();
  EXPECT_FALSE(tracker->Update(bad).measured);
  // An older Coast does not move the filter either.
  const std::optional<RacketTrackState> coasted = tracker->Coast(98, Ns(old));
  ASSERT_TRUE(coasted);
  EXPECT_FALSE(coasted->measured);
  EXPECT_EQ(coasted->timestamp_ns, Ns(old));

  const RacketTrackState after = *tracker->PredictTo(Ns(next));
  EXPECT_EQ(after.position, before.position);
  EXPECT_EQ(after.velocity, before.velocity);
  EXPECT_EQ(after.normal, before.normal);

  // The filter carries on, and a second measurement at the same instant is accepted.
  const RacketTrackState s = tracker->Update(Measure(frame, next, kPosition + v * next, kNormal));
  EXPECT_TRUE(s.measured);
  EXPECT_EQ(s.track_id, 1u);
  EXPECT_LT((s.position - (kPosition + v * next)).norm(), 1e-3);
  const RacketTrackState same =
      tracker->Update(Measure(frame, next, kPosition + v * next, kNormal));
  EXPECT_TRUE(same.measured);
  EXPECT_EQ(same.track_id, 1u);
  EXPECT_TRUE(same.position.allFinite() && same.position_covariance.allFinite());
}

TEST(RacketTracker, PredictToDoesNotChangeTheFilter) {
  auto tracker = MakeTracker();
  for (uint64_t frame = 0; frame < 10; ++frame) {
    const double t = frame * kFrameS;
    tracker->Update(Measure(frame, t, kPosition + Eigen::Vector3d(3.0 * t, 0, 0), kNormal));
  }
  const RacketTrackState a = *tracker->PredictTo(Ns(0.08));
  tracker->PredictTo(Ns(0.07));
  tracker->PredictTo(Ns(0.2));
  const RacketTrackState b = *tracker->PredictTo(Ns(0.08));
  EXPECT_EQ(a.position, b.position);
  EXPECT_EQ(a.position_covariance, b.position_covariance);
  // Coasting in steps ends where one prediction does (the discretisation is exact).
  tracker->Coast(11, Ns(0.075));
  const RacketTrackState c = *tracker->Coast(12, Ns(0.08));
  EXPECT_LT((c.position - a.position).norm(), 1e-12);
  EXPECT_LT((c.position_covariance - a.position_covariance).norm(), 1e-15);
  EXPECT_LT((c.normal - a.normal).norm(), 1e-12);
}

}  // namespace
}  // namespace ttv::racket
