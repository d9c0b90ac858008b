// Time conventions (CONTRACTS.md): timestamps are int64 nanoseconds since the Unix epoch on the
// host's realtime clock and mark the end of a frame's exposure.
//
// The realtime clock can be stepped (an NTP or PTP correction, a person setting the date), so
// nothing waits or paces on it: waits, rates and frame schedules run on the monotonic clock, and
// an instant becomes a timestamp through the current offset between the two
// (HostFromMonotonicNs). A step therefore moves the timestamps that follow it by the step, as the
// contract asks, but never makes a source sleep for the step's length or skip frames to catch up.
// Every read of the offset watches for steps; HostClockSteps() reports them (status).
#pragma once

#include <cstdint>

namespace ttv {

constexpr int64_t kNanosPerSecond = 1'000'000'000;

// Host realtime clock (CLOCK_REALTIME), nanoseconds since the Unix epoch.
int64_t NowRealtimeNs();
// Host monotonic clock (CLOCK_MONOTONIC), nanoseconds; for measuring durations.
int64_t NowMonotonicNs();

// realtime - monotonic now. A change of more than kClockStepNs since the previous read counts
// as a step of the realtime clock.
int64_t HostOffsetNs();
constexpr int64_t kClockStepNs = 20'000'000;
inline int64_t HostFromMonotonicNs(int64_t monotonic_ns) { return monotonic_ns + HostOffsetNs(); }
inline int64_t MonotonicFromHostNs(int64_t host_ns) { return host_ns - HostOffsetNs(); }
// Sleeps until the monotonic clock reaches `monotonic_ns` (returns at once if it has).
void SleepUntilMonotonicNs(int64_t monotonic_ns);

// Steps of the realtime clock seen since the process started.
struct ClockSteps {
  uint64_t count = 0;
  int64_t last_step_ns = 0;        // signed: + the clock jumped ahead
  int64_t last_step_at_ns = 0;     // host timestamp just after the last step; 0: none
};
ClockSteps HostClockSteps();

constexpr double NanosToSeconds(int64_t ns) { return static_cast<double>(ns) * 1e-9; }
constexpr int64_t SecondsToNanos(double s) {
  return static_cast<int64_t>(s * 1e9 + (s >= 0 ? 0.5 : -0.5));
}

// Maps a camera's start-of-exposure stamp to the contract's end-of-exposure stamp.
constexpr int64_t EndOfExposureNs(int64_t start_of_exposure_ns, double exposure_s) {
  return start_of_exposure_ns + SecondsToNanos(exposure_s);
}

}  // namespace ttv
