#include "core/time.h"

#include <ctime>

namespace ttv {
namespace {

int64_t ClockNs(clockid_t clock) {
  timespec ts{};
  clock_gettime(clock, &ts);
  return static_cast<int64_t>(ts.tv_sec) * kNanosPerSecond + ts.tv_nsec;
}

}  // namespace

int64_t NowRealtimeNs() { return ClockNs(CLOCK_REALTIME); }
int64_t NowMonotonicNs() { return ClockNs(CLOCK_MONOTONIC); }

}  // namespace ttv
