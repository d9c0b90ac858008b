#include "ball/bounce_fit.h"

#include <gtest/gtest.h>

#include <cmath>
#include <random>

namespace ttv::ball {
namespace {

const LinearBounceOptions kKnown{0.74, 0.61, 0.83, 0.11, 0.21};

TEST(BounceFit, LeastSquaresRecoversKnownCoefficientsExactly) {
  std::mt19937_64 rng(3);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  std::vector<BouncePair> pairs;
  for (int i = 0; i < 20; ++i) {
    BouncePair pair;
    pair.velocity_in = {6.0 * u(rng), 1.5 * u(rng), -1.0 - 3.0 * std::abs(u(rng))};
    BallState in;
    in.velocity = pair.velocity_in;
    pair.velocity_out = LinearBounce(kKnown, in).velocity;
    pairs.push_back(pair);
  }
  const Result<LinearBounceFit> fit = FitLinearBounce(pairs);
  ASSERT_TRUE(fit.ok()) << fit.status().ToString();
  EXPECT_NEAR(fit->coefficients.kx, kKnown.kx, 1e-12);
  EXPECT_NEAR(fit->coefficients.ky, kKnown.ky, 1e-12);
  EXPECT_NEAR(fit->coefficients.kz, kKnown.kz, 1e-12);
  EXPECT_NEAR(fit->coefficients.bx, kKnown.bx, 1e-12);
  EXPECT_NEAR(fit->coefficients.bz, kKnown.bz, 1e-12);
  EXPECT_LT(fit->standard_errors.kx, 1e-10);
  EXPECT_LT(fit->rms_mps.norm(), 1e-12);
  EXPECT_EQ(fit->bounces, 20u);
  const std::string table = FormatBounceTable(*fit);
  EXPECT_NE(table.find("20 bounces"), std::string::npos) << table;
  EXPECT_NE(table.find("  0.7400"), std::string::npos) << table;
}

TEST(BounceFit, TooFewOrDegenerateBouncesAreErrors) {
  BouncePair pair;
  pair.velocity_in = {4.0, 0.5, -2.0};
  pair.velocity_out = {3.0, 0.3, 1.8};
  EXPECT_FALSE(FitLinearBounce({pair, pair}).ok());
  const Result<LinearBounceFit> alike = FitLinearBounce({pair, pair, pair});
  ASSERT_FALSE(alike.ok());
  EXPECT_NE(alike.status().message().find("Kx from Bx"), std::string::npos);
}

// Noise-free flights bouncing by a known linear model, sampled at 150 Hz: the bounces are found
// (from the positions alone, and at known times) and the coefficients recovered.
TEST(BounceFit, FindsBouncesInTrajectoriesAndRecoversTheModel) {
  FlightModel model;
  model.bounce_model = BounceModel::kLinear;
  model.linear = kKnown;
  std::mt19937_64 rng(5);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  std::vector<TrajectoryPoint> points;
  std::vector<double> bounce_times;
  for (uint32_t track = 1; track <= 12; ++track) {
    BallState ball;
    const double direction = track % 2 == 0 ? 1.0 : -1.0;
    ball.position = {-0.9 * direction, 0.3 * u(rng), 0.25 + 0.1 * u(rng)};
    ball.velocity = {direction * (4.0 + 2.0 * u(rng)), 0.8 * u(rng), 0.5 * u(rng)};
    ball.spin = {10.0 * u(rng), 80.0 * u(rng), 30.0 * u(rng)};
    const double t0 = track * 10.0 + 0.003 * u(rng);
    const PropagateResult flight = Propagate(model, ball, 1.0);
    ASSERT_TRUE(flight.bounce_dt_s.has_value());
    bounce_times.push_back(t0 + *flight.bounce_dt_s);
    for (int i = 0; i < 150; ++i) {
      const double t = i / 150.0;
      if (t > *flight.bounce_dt_s + 0.15) break;
      points.push_back({t0 + t, Propagate(model, ball, t, 1).state.position, track});
    }
  }
  BounceFindOptions options;
  options.position_sigma_m = 1e-5;  // noise-free samples: the spin prior must not bias the fits
  for (const bool known : {true, false}) {
    const std::vector<BouncePair> pairs =
        FindBounces(model, options, points, known ? &bounce_times : nullptr);
    ASSERT_EQ(pairs.size(), 12u) << (known ? "known times" : "from positions");
    for (size_t i = 0; i < pairs.size(); ++i) {
      EXPECT_NEAR(pairs[i].time_s, bounce_times[i], known ? 1e-12 : 1e-5);
      EXPECT_NEAR(pairs[i].position.z(), kBallRadius, 1e-4);
    }
    const Result<LinearBounceFit> fit = FitLinearBounce(pairs);
    ASSERT_TRUE(fit.ok()) << fit.status().ToString();
    EXPECT_NEAR(fit->coefficients.kx, kKnown.kx, 2e-3) << known;
    EXPECT_NEAR(fit->coefficients.ky, kKnown.ky, 2e-3) << known;
    EXPECT_NEAR(fit->coefficients.kz, kKnown.kz, 2e-3) << known;
    EXPECT_NEAR(fit->coefficients.bx, kKnown.bx, 1e-2) << known;
    EXPECT_NEAR(fit->coefficients.bz, kKnown.bz, 1e-2) << known;
  }
}

// Bounces of a world whose table has `world`'s bounce, incoming velocities and spins like a
// rally's, the outgoing velocities with `noise_mps` per component.
std::vector<BouncePair> WorldBounces(const FlightModel& world, int n, double noise_mps) {
  std::mt19937_64 rng(11);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  std::normal_distribution<double> noise(0.0, noise_mps);
  std::vector<BouncePair> pairs;
  for (int i = 0; i < n; ++i) {
    BouncePair pair;
    pair.position = {0.5 * u(rng), 0.5 * u(rng), kBallRadius};
    pair.velocity_in = {6.0 * u(rng), 1.0 * u(rng), -1.5 - 2.0 * std::abs(u(rng))};
    pair.spin_in = {100.0 * u(rng), 200.0 * u(rng), 50.0 * u(rng)};
    pair.velocity_out = PredictBounce(world, pair);
    for (int a = 0; a < 3; ++a) pair.velocity_out[a] += noise(rng);
    pairs.push_back(pair);
  }
  return pairs;
}

std::vector<int> Folds(size_t n, int folds) {
  std::vector<int> out;
  for (size_t i = 0; i < n; ++i) out.push_back(static_cast<int>(i % folds));
  return out;
}

TEST(BounceModels, CrossValidationFindsAPhysicalTableAndItsCoefficients) {
  FlightModel world;
  world.table = {0.80, 0.30};
  const std::vector<BouncePair> pairs = WorldBounces(world, 60, 0.02);
  const Result<BounceModelComparison> comparison =
      CompareBounceModels(FlightModel{}, pairs, Folds(pairs.size(), 5), 5);
  ASSERT_TRUE(comparison.ok()) << comparison.status().ToString();
  ASSERT_EQ(comparison->models.size(), 4u);
  EXPECT_EQ(comparison->bounces, 60u);
  EXPECT_EQ(comparison->best, 1u) << FormatBounceComparison(*comparison);
  const BounceModelScore& fitted = comparison->models[1];
  EXPECT_NEAR(fitted.model.table.restitution, 0.80, 0.01);
  EXPECT_NEAR(fitted.model.table.friction, 0.30, 0.02);
  // The held-out error of the right model is the noise's (sqrt(3) * 0.02 * ~0.9 median).
  EXPECT_LT(fitted.median_mps, 0.05);
  EXPECT_GT(comparison->models[0].median_mps, 3.0 * fitted.median_mps);
  const std::string yaml = FormatBounceModelYaml(*comparison, "test");
  EXPECT_NE(yaml.find("bounce_model: physical"), std::string::npos) << yaml;
  EXPECT_NE(yaml.find("table_restitution: 0.80"), std::string::npos) << yaml;
}

TEST(BounceModels, CrossValidationPrefersTheLinearModelForALinearTable) {
  FlightModel world;
  world.bounce_model = BounceModel::kLinear;
  world.linear = kKnown;
  const std::vector<BouncePair> pairs = WorldBounces(world, 60, 0.02);
  const Result<BounceModelComparison> comparison =
      CompareBounceModels(FlightModel{}, pairs, Folds(pairs.size(), 5), 5);
  ASSERT_TRUE(comparison.ok()) << comparison.status().ToString();
  EXPECT_EQ(comparison->best, 3u) << FormatBounceComparison(*comparison);
  EXPECT_NEAR(comparison->models[3].model.linear.kz, kKnown.kz, 0.02);
  EXPECT_NE(FormatBounceModelYaml(*comparison, "test").find("bounce_model: linear"),
            std::string::npos);
}

TEST(BounceModels, NothingBetterKeepsTheConfiguredModel) {
  const FlightModel configured;
  const std::vector<BouncePair> pairs = WorldBounces(configured, 40, 0.0);
  const Result<BounceModelComparison> comparison =
      CompareBounceModels(configured, pairs, Folds(pairs.size(), 4), 4);
  ASSERT_TRUE(comparison.ok()) << comparison.status().ToString();
  EXPECT_EQ(comparison->best, 0u) << FormatBounceComparison(*comparison);
  EXPECT_NE(FormatBounceComparison(*comparison).find("nothing beats the configured"),
            std::string::npos);
}

TEST(BounceModels, BadFoldsAreErrors) {
  const std::vector<BouncePair> pairs = WorldBounces(FlightModel{}, 6, 0.01);
  EXPECT_FALSE(CompareBounceModels(FlightModel{}, pairs, Folds(pairs.size(), 2), 1).ok());
  EXPECT_FALSE(CompareBounceModels(FlightModel{}, pairs, Folds(5, 2), 2).ok());
  // Fold 3 of 3 is empty.
  const Result<BounceModelComparison> empty =
      CompareBounceModels(FlightModel{}, pairs, Folds(pairs.size(), 2), 3);
  ASSERT_FALSE(empty.ok());
  EXPECT_NE(empty.status().message().find("fold 3 has no bounces"), std::string::npos)
      << empty.status().ToString();
  // Three pairs in three folds: each fold trains on two.
  const std::vector<BouncePair> three(pairs.begin(), pairs.begin() + 3);
  const Result<BounceModelComparison> few = CompareBounceModels(FlightModel{}, three, Folds(3, 3), 3);
  ASSERT_FALSE(few.ok());
  EXPECT_NE(few.status().message().find("fewer than 3"), std::string::npos)
      << few.status().ToString();
}

}  // namespace
}  // namespace ttv::ball
