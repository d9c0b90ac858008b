#include "ball/frame_clock.h"

#include <gtest/gtest.h>

#include <cmath>
#include <random>

namespace ttv::ball {
namespace {

constexpr int64_t kT0 = 1'700'000'000'000'000'000;  // ns

// Stamps of a camera at `period_s` stamped with uniform jitter of +-jitter_s and rounded to
// `quantum_s` (what the real flights' rig does: 6.93 ms, +-1 ms, 1 ms).
std::vector<int64_t> Stamps(int n, double period_s, double jitter_s, double quantum_s,
                            std::vector<int64_t>* truth, uint64_t seed = 1) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> jitter(-jitter_s, jitter_s);
  std::vector<int64_t> stamps;
  for (int i = 0; i < n; ++i) {
    const double t = i * period_s;
    truth->push_back(kT0 + std::llround(t * 1e9));
    const double stamped = std::round((t + jitter(rng)) / quantum_s) * quantum_s;
    stamps.push_back(kT0 + std::llround(stamped * 1e9));
  }
  return stamps;
}

TEST(FrameClock, JitteredStampsFallBackOntoTheRegularClock) {
  std::vector<int64_t> truth;
  const std::vector<int64_t> stamps = Stamps(60, 0.00693, 0.001, 0.001, &truth);
  FrameClock clock;
  double raw_error = 0.0, regular_error = 0.0;
  int counted = 0;
  for (size_t i = 0; i < stamps.size(); ++i) {
    const int64_t index = clock.Add(stamps[i]);
    EXPECT_EQ(index, static_cast<int64_t>(i));
    if (i < 20) continue;
    // The newest stamps, regularised with what the clock knows now.
    raw_error += std::abs(static_cast<double>(stamps[i] - truth[i])) * 1e-9;
    regular_error += std::abs(static_cast<double>(clock.Regular(index, stamps[i]) - truth[i])) * 1e-9;
    ++counted;
  }
  ASSERT_TRUE(clock.regular());
  EXPECT_NEAR(clock.period_s(), 0.00693, 0.00005);
  EXPECT_GT(clock.jitter_s(), 0.0003);
  EXPECT_LT(clock.jitter_s(), 0.0009);
  // The regular clock is off by a constant offset at most (the jitter's mean), far less than
  // the stamps' own scatter.
  EXPECT_LT(regular_error / counted, 0.5 * raw_error / counted);
}

TEST(FrameClock, DroppedFramesKeepTheirIndex) {
  FrameClock clock;
  int64_t t = kT0;
  std::vector<int64_t> indices;
  for (int i = 0; i < 30; ++i) {
    const int frames = (i == 10 || i == 20) ? 3 : 1;  // two frames lost twice
    t += frames * 5'000'000;
    indices.push_back(clock.Add(t));
  }
  EXPECT_EQ(indices[9] - indices[8], 1);
  EXPECT_EQ(indices[10] - indices[9], 3);
  EXPECT_EQ(indices[20] - indices[19], 3);
  EXPECT_TRUE(clock.regular());
  EXPECT_NEAR(clock.period_s(), 0.005, 1e-9);
  EXPECT_LT(clock.jitter_s(), 1e-9);
  EXPECT_EQ(clock.Regular(indices.back(), t), t);
}

TEST(FrameClock, IrregularStampsPassThrough) {
  std::mt19937_64 rng(3);
  std::uniform_real_distribution<double> interval(0.002, 0.02);
  FrameClock clock;
  int64_t t = kT0;
  for (int i = 0; i < 50; ++i) {
    t += std::llround(interval(rng) * 1e9);
    const int64_t index = clock.Add(t);
    if (!clock.regular()) EXPECT_EQ(clock.Regular(index, t), t);
  }
  EXPECT_FALSE(clock.regular());
}

TEST(FrameClock, AGapStartsAgainAndOptionsAreChecked) {
  FrameClock clock;
  int64_t t = kT0;
  for (int i = 0; i < 20; ++i) clock.Add(t += 7'000'000);
  EXPECT_TRUE(clock.regular());
  EXPECT_EQ(clock.Add(t += 1'000'000'000), 0);  // a second later: a new clock
  EXPECT_FALSE(clock.regular());
  EXPECT_EQ(clock.samples(), 1);
  FrameClockOptions options;
  options.max_jitter_fraction = 0.7;
  EXPECT_EQ(options.Check().field(), "max_jitter_fraction");
  options = {};
  options.window = 2;
  EXPECT_EQ(options.Check().field(), "window");
}

TEST(FrameClock, DisabledNeverRegularises) {
  FrameClockOptions options;
  options.enabled = false;
  FrameClock clock(options);
  std::vector<int64_t> truth;
  for (int64_t stamp : Stamps(30, 0.007, 0.001, 0.001, &truth)) {
    const int64_t index = clock.Add(stamp);
    EXPECT_EQ(clock.Regular(index, stamp), stamp);
  }
  EXPECT_GT(clock.jitter_s(), 0.0);  // still measured (status)
}

}  // namespace
}  // namespace ttv::ball
