#include "ball/fusion.h"

#include <gtest/gtest.h>

#include <random>

#include "core/test_rigs.h"

namespace ttv::ball {
namespace {

struct Rig4 {
  std::vector<CameraModel> cameras;
  explicit Rig4(uint64_t seed) {
    std::mt19937_64 rng(seed);
    for (int i = 0; i < 4; ++i) cameras.push_back(testing::RandomCamera(rng, "cam" + std::to_string(i)));
  }
};

BallCandidate At(const Eigen::Vector2d& pixel) {
  BallCandidate c;
  c.centre_px = pixel;
  c.radius_px = 8.0;
  return c;
}

TEST(FuseBall, ExactPointFromEveryCamera) {
  for (uint64_t seed = 0; seed < 20; ++seed) {
    const Rig4 rig(seed);
    std::mt19937_64 rng(seed + 100);
    const Eigen::Vector3d ball = testing::RandomPointAboveTable(rng);
    std::vector<CameraBalls> views;
    for (const CameraModel& m : rig.cameras) {
      const auto pixel = m.Project(ball);
      ASSERT_TRUE(pixel);
      views.push_back({&m, 1000, {At(*pixel)}});
    }
    const std::optional<FusedBall> fused = FuseBall({}, views, std::nullopt);
    ASSERT_TRUE(fused);
    EXPECT_EQ(fused->num_cameras, 4);
    EXPECT_LT((fused->position_in_table - ball).norm(), 1e-9);
    EXPECT_EQ(fused->timestamp_ns, 1000);
  }
}

TEST(FuseBall, AssociatesAmongDistractorsAndDropsAnOutlierView) {
  const Rig4 rig(7);
  const Eigen::Vector3d ball(0.4, -0.2, 0.3), other(-0.9, 0.5, 0.1);
  std::vector<CameraBalls> views;
  for (size_t i = 0; i < rig.cameras.size(); ++i) {
    const CameraModel& m = rig.cameras[i];
    CameraBalls v{&m, 0, {}};
    // The distractor first, so that order does not decide.
    v.candidates.push_back(At(*m.Project(other) + Eigen::Vector2d(40.0 * i, 0)));
    Eigen::Vector2d p = *m.Project(ball);
    if (i == 2) p += Eigen::Vector2d(12.0, -9.0);  // camera 2 saw something else near the ball
    v.candidates.push_back(At(p));
    views.push_back(v);
  }
  FusionOptions options;
  options.association_gate_px = 8.0;
  const std::optional<FusedBall> fused = FuseBall(options, views, std::nullopt);
  ASSERT_TRUE(fused);
  EXPECT_EQ(fused->num_cameras, 3);
  EXPECT_EQ(fused->used[2], -1);
  EXPECT_EQ(fused->used[0], 1);
  EXPECT_LT((fused->position_in_table - ball).norm(), 1e-9);
}

TEST(FuseBall, CompensatesUnsynchronisedCamerasWithThePriorVelocity) {
  const Rig4 rig(3);
  const Eigen::Vector3d velocity(12.0, -2.0, 1.5);
  const Eigen::Vector3d at_ref(0.2, 0.1, 0.25);
  const int64_t t_ref = 5'000'000;
  const int64_t offsets_ns[4] = {2'000'000, 0, 1'300'000, 600'000};
  std::vector<CameraBalls> views;
  for (size_t i = 0; i < 4; ++i) {
    const int64_t t = t_ref - offsets_ns[i];
    const Eigen::Vector3d ball = at_ref - velocity * (1e-9 * offsets_ns[i]);
    views.push_back({&rig.cameras[i], t, {At(*rig.cameras[i].Project(ball))}});
  }
  const MotionPrior prior{t_ref - 6'666'667, at_ref - velocity * 0.006666667, velocity};
  const std::optional<FusedBall> fused = FuseBall({}, views, prior);
  ASSERT_TRUE(fused);
  EXPECT_EQ(fused->timestamp_ns, t_ref);
  EXPECT_EQ(fused->num_cameras, 4);
  EXPECT_LT((fused->position_in_table - at_ref).norm(), 1e-8);
  // Without the prior the 24 mm of motion between exposures shows as error.
  const std::optional<FusedBall> plain = FuseBall({}, views, std::nullopt);
  ASSERT_TRUE(plain);
  EXPECT_GT((plain->position_in_table - at_ref).norm(), 1e-3);
}

TEST(FuseBall, NeedsTwoCameras) {
  const Rig4 rig(1);
  const Eigen::Vector3d ball(0, 0, 0.3);
  std::vector<CameraBalls> views = {{&rig.cameras[0], 0, {At(*rig.cameras[0].Project(ball))}},
                                    {&rig.cameras[1], 0, {}}};
  EXPECT_FALSE(FuseBall({}, views, std::nullopt));
}

}  // namespace
}  // namespace ttv::ball
