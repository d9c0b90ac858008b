// Time conventions (CONTRACTS.md): timestamps are int64 nanoseconds since the Unix epoch on the
// host's realtime clock and mark the end of a frame's exposure.
#pragma once

#include <cstdint>

namespace ttv {

constexpr int64_t kNanosPerSecond = 1'000'000'000;

// Host realtime clock (CLOCK_REALTIME), nanoseconds since the Unix epoch.
int64_t NowRealtimeNs();
// Host monotonic clock (CLOCK_MONOTONIC), nanoseconds; for measuring durations.
int64_t NowMonotonicNs();

constexpr double NanosToSeconds(int64_t ns) { return static_cast<double>(ns) * 1e-9; }
constexpr int64_t SecondsToNanos(double s) {
  return static_cast<int64_t>(s * 1e9 + (s >= 0 ? 0.5 : -0.5));
}

// Maps a camera's start-of-exposure stamp to the contract's end-of-exposure stamp.
constexpr int64_t EndOfExposureNs(int64_t start_of_exposure_ns, double exposure_s) {
  return start_of_exposure_ns + SecondsToNanos(exposure_s);
}

}  // namespace ttv
