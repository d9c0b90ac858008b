#include "capture/clock_mapper.h"

#include <gtest/gtest.h>

#include <cmath>
#include <random>

namespace ttv {
namespace {

constexpr int64_t kMs = 1'000'000;
constexpr int64_t kUs = 1'000;

// A camera whose clock runs at (1 + drift) against the host, starting at `camera_epoch`, with
// frames ending their exposure every `period` on the host clock and arriving after a latency of
// `min_latency` plus an exponential jitter.
struct SimCamera {
  int64_t host_epoch = 1'750'000'000'000'000'000;
  int64_t camera_epoch = 123'456'789'000;
  double drift = 0.0;  // camera clock rate - 1
  int64_t period = 6'666'667;
  int64_t exposure = 4 * kMs;
  int64_t min_latency = 300 * kUs;
  double jitter_mean_ns = 400'000.0;
  std::mt19937_64 rng{7};

  int64_t HostEnd(int k) const { return host_epoch + k * period; }
  // Camera stamp of the start of exposure of frame k.
  int64_t CameraStart(int k) const {
    const int64_t host_start = HostEnd(k) - exposure - host_epoch;
    return camera_epoch + static_cast<int64_t>(std::llround(host_start * (1.0 + drift)));
  }
  int64_t Arrival(int k) {
    std::exponential_distribution<double> jitter(1.0 / jitter_mean_ns);
    return HostEnd(k) + min_latency + static_cast<int64_t>(jitter(rng));
  }
};

TEST(ClockMapperTest, OptionsCheck) {
  EXPECT_TRUE(ClockMapperOptions{}.Check().ok());
  ClockMapperOptions options;
  options.bucket_ns = 0;
  EXPECT_EQ(options.Check().field(), "bucket_ns");
  options = {};
  options.window_ns = options.bucket_ns - 1;
  EXPECT_EQ(options.Check().field(), "window_ns");
}

TEST(ClockMapperTest, ExactWithoutJitter) {
  SimCamera cam;
  cam.jitter_mean_ns = 1e-3;
  cam.min_latency = 0;
  ClockMapper mapper;
  for (int k = 0; k < 300; ++k) {
    const int64_t out = mapper.Map(cam.CameraStart(k), cam.HostEnd(k), cam.exposure);
    EXPECT_NEAR(out, cam.HostEnd(k), 2) << k;
  }
}

TEST(ClockMapperTest, ConvergesToTheShortestLatency) {
  SimCamera cam;
  ClockMapper mapper;
  double worst_after_1s = 0.0;
  for (int k = 0; k < 150 * 10; ++k) {
    const int64_t out = mapper.Map(cam.CameraStart(k), cam.Arrival(k), cam.exposure);
    const int64_t error = out - cam.HostEnd(k);
    // Never much before the shortest latency: arrivals are never early (the fitted drift may
    // tilt the estimate by a few microseconds).
    EXPECT_GE(error, cam.min_latency - 20 * kUs) << k;
    if (k >= 150) worst_after_1s = std::max(worst_after_1s, static_cast<double>(error));
  }
  // With ~37 samples per bucket, the minima sit within a few microseconds of the floor.
  EXPECT_LT(worst_after_1s, static_cast<double>(cam.min_latency + 60 * kUs));
}

TEST(ClockMapperTest, FollowsDrift) {
  for (const double ppm : {-100.0, -20.0, 20.0, 100.0}) {
    SimCamera cam;
    cam.drift = ppm * 1e-6;
    ClockMapper mapper;
    ClockMapperOptions no_fit;
    no_fit.fit_drift = false;
    ClockMapper plain(no_fit);
    double worst = 0.0, worst_plain = 0.0;
    for (int k = 0; k < 150 * 60; ++k) {
      const int64_t start = cam.CameraStart(k), arrival = cam.Arrival(k);
      const int64_t error = mapper.Map(start, arrival, cam.exposure) - cam.HostEnd(k);
      const int64_t error_plain = plain.Map(start, arrival, cam.exposure) - cam.HostEnd(k);
      if (k >= 150 * 7) {  // the drift is fitted from 6 s on
        worst = std::max(worst, std::abs(static_cast<double>(error - cam.min_latency)));
      }
      if (k >= 150 * 3) {
        worst_plain =
            std::max(worst_plain, std::abs(static_cast<double>(error_plain - cam.min_latency)));
      }
    }
    EXPECT_LT(worst, 40.0 * kUs) << ppm << " ppm";
    EXPECT_NEAR(mapper.drift_ppm(), -ppm, 2.0) << ppm << " ppm";
    // Without the fit, the 2 s window lags by up to drift x window (200 us at 100 ppm) when the
    // camera's clock is slow (the offset grows: the window's oldest minimum holds it back).
    EXPECT_LT(worst_plain, std::abs(ppm) * 1e-6 * 2.3e9 + 60.0 * kUs) << ppm << " ppm";
    if (ppm < 0) {
      EXPECT_GT(worst_plain, -ppm * 1e-6 * 1.5e9) << ppm << " ppm";
    }
  }
}

// 30 Hz and a latency jitter of milliseconds (as Aravis' fake camera's): the fit must not tilt
// the estimate beyond what the plain minimum does.
TEST(ClockMapperTest, NoisyLowRate) {
  SimCamera cam;
  cam.period = 33'333'333;
  cam.min_latency = 1'400 * kUs;
  cam.jitter_mean_ns = 2e6;
  cam.drift = 40e-6;
  ClockMapper mapper;
  double worst = 0.0;
  for (int k = 0; k < 30 * 60; ++k) {
    const int64_t error =
        mapper.Map(cam.CameraStart(k), cam.Arrival(k), cam.exposure) - cam.HostEnd(k);
    if (k >= 30 * 3)
      worst = std::max(worst, std::abs(static_cast<double>(error - cam.min_latency)));
  }
  EXPECT_LT(worst, 300.0 * kUs);
  EXPECT_NEAR(mapper.drift_ppm(), -40.0, 15.0);
}

TEST(ClockMapperTest, OutputStrictlyIncreases) {
  SimCamera cam;
  cam.jitter_mean_ns = 3e6;  // large jitter: the estimate steps down often at the start
  ClockMapper mapper;
  int64_t last = 0;
  for (int k = 0; k < 500; ++k) {
    const int64_t out = mapper.Map(cam.CameraStart(k), cam.Arrival(k), cam.exposure);
    if (k > 0) {
      EXPECT_GT(out, last) << k;
    }
    last = out;
  }
}

TEST(ClockMapperTest, LateFrameIsMappedNotLearnt) {
  SimCamera cam;
  cam.jitter_mean_ns = 1e-3;
  ClockMapper mapper;
  for (int k = 0; k < 100; ++k) mapper.Map(cam.CameraStart(k), cam.Arrival(k), cam.exposure);
  // One frame arrives 300 ms late (a stalled host): its stamp comes from the camera's clock.
  const int64_t out = mapper.Map(cam.CameraStart(100), cam.Arrival(100) + 300 * kMs, cam.exposure);
  EXPECT_NEAR(out, cam.HostEnd(100) + cam.min_latency, 10 * kUs);
  EXPECT_EQ(mapper.resets(), 0u);
}

TEST(ClockMapperTest, CameraClockJumpRestarts) {
  SimCamera cam;
  cam.jitter_mean_ns = 1e-3;
  ClockMapper mapper;
  for (int k = 0; k < 100; ++k) mapper.Map(cam.CameraStart(k), cam.Arrival(k), cam.exposure);
  // The camera rebooted: its clock starts again near zero (a large forward jump of the offset).
  cam.camera_epoch = 5 * kMs;
  for (int k = 100; k < 110; ++k) {
    const int64_t out = mapper.Map(cam.CameraStart(k), cam.Arrival(k), cam.exposure);
    if (k >= 100 + 5) {
      EXPECT_NEAR(out, cam.HostEnd(k) + cam.min_latency, 10 * kUs) << k;
    }
  }
  EXPECT_EQ(mapper.resets(), 1u);
  // The clock jumps the other way (stamps far ahead): the first sample restarts the estimate.
  cam.camera_epoch += 10'000 * kMs;
  const int64_t out = mapper.Map(cam.CameraStart(110), cam.Arrival(110), cam.exposure);
  EXPECT_NEAR(out, cam.HostEnd(110) + cam.min_latency, 10 * kUs);
  EXPECT_EQ(mapper.resets(), 2u);
}

TEST(ClockMapperTest, HostStampsOnly) {
  // A camera without a clock: Aravis gives the arrival as its stamp; the result is the arrival.
  ClockMapper mapper;
  for (int k = 0; k < 50; ++k) {
    const int64_t arrival = 1'750'000'000'000'000'000 + k * 6'666'667 + (k % 3) * 100'000;
    EXPECT_EQ(mapper.Map(arrival, arrival, 4 * kMs), arrival) << k;
  }
}

TEST(ClockMapperTest, ResetForgets) {
  SimCamera cam;
  ClockMapper mapper;
  for (int k = 0; k < 10; ++k) mapper.Map(cam.CameraStart(k), cam.Arrival(k), cam.exposure);
  EXPECT_EQ(mapper.samples(), 10u);
  mapper.Reset();
  EXPECT_EQ(mapper.samples(), 0u);
  EXPECT_EQ(mapper.OffsetAt(0), 0);
}

}  // namespace
}  // namespace ttv
