#include "sim/ball_world.h"

#include <gtest/gtest.h>

#include <cmath>

namespace ttv::sim {
namespace {

TEST(BallWorld, FindsTheBounceAtItsExactTime) {
  BallWorldOptions options;
  options.aero.drag_kd = 0.0;
  options.aero.magnus_km = 0.0;
  BallWorld world(options);
  BallState start;
  start.position = {0.5, 0.0, 0.3};
  start.velocity = {1.0, 0.0, 0.0};
  world.Reset(0.0, start);
  std::vector<FlightEvent> events;
  const double expected_t = std::sqrt(2.0 * (0.3 - kBallRadius) / kGravity);
  world.AdvanceTo(expected_t + 0.01, &events);
  ASSERT_EQ(events.size(), 1u);
  EXPECT_EQ(events[0].type, FlightEventType::kBounce);
  EXPECT_NEAR(events[0].time_s, expected_t, 1e-9);
  EXPECT_NEAR(events[0].position.x(), 0.5 + expected_t, 1e-8);
  EXPECT_NEAR(events[0].position.z(), kBallRadius, 1e-12);
  EXPECT_GT(world.state().velocity.z(), 0.0);
}

TEST(BallWorld, LowBallHitsTheNetAndOffTableBallReachesTheFloor) {
  BallWorld world;
  BallState low;
  low.position = {-0.5, 0.0, 0.1};
  low.velocity = {5.0, 0.0, 0.0};
  world.Reset(0.0, low);
  std::vector<FlightEvent> events;
  world.AdvanceTo(0.2, &events);
  ASSERT_FALSE(events.empty());
  EXPECT_EQ(events[0].type, FlightEventType::kNet);
  EXPECT_LT(world.state().velocity.x(), 0.0);

  BallState wide;
  wide.position = {0.0, 1.5, 0.2};
  wide.velocity = {0.0, 1.0, 0.0};
  world.Reset(0.0, wide);
  events.clear();
  world.AdvanceTo(2.0, &events);
  ASSERT_EQ(events.size(), 1u);
  EXPECT_EQ(events[0].type, FlightEventType::kFloor);
  EXPECT_FALSE(world.in_play());
  EXPECT_NEAR(world.time(), 2.0, 1e-12);
}

}  // namespace
}  // namespace ttv::sim
