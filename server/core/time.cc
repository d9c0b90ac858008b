#include "core/time.h"

#include <chrono>
#include <cstdlib>
#include <ctime>
#include <mutex>
#include <thread>

namespace ttv {
namespace {

int64_t ClockNs(clockid_t clock) {
  timespec ts{};
  clock_gettime(clock, &ts);
  return static_cast<int64_t>(ts.tv_sec) * kNanosPerSecond + ts.tv_nsec;
}

constexpr int64_t kOffsetChangeNs = 1'000'000;  // 1 ms

// The offset read between two monotonic reads close together (a thread descheduled between the
// reads would see a false step), under one lock, so that reads are compared in order.
int64_t ReadOffsetNs(int64_t* monotonic_ns) {
  int64_t best_gap = -1, offset = 0, mono = 0;
  for (int attempt = 0; attempt < 4; ++attempt) {
    const int64_t m1 = ClockNs(CLOCK_MONOTONIC);
    const int64_t real = ClockNs(CLOCK_REALTIME);
    const int64_t m2 = ClockNs(CLOCK_MONOTONIC);
    if (best_gap < 0 || m2 - m1 < best_gap) {
      best_gap = m2 - m1;
      mono = m1 + (m2 - m1) / 2;
      offset = real - mono;
    }
    if (best_gap < 100'000) break;  // 0.1 ms
  }
  *monotonic_ns = mono;
  return offset;
}

struct StepBook {
  StepBook() {
    int64_t mono = 0;
    offset_ns = ReadOffsetNs(&mono);
  }
  std::mutex mutex;
  int64_t offset_ns = 0;  // the last read
  ClockSteps steps;
};

StepBook& Book() {
  static StepBook* book = new StepBook();  // never destroyed: read by threads until exit
  return *book;
}

}  // namespace

int64_t NowRealtimeNs() { return ClockNs(CLOCK_REALTIME); }
int64_t NowMonotonicNs() { return ClockNs(CLOCK_MONOTONIC); }

int64_t HostOffsetNs() {
  StepBook& book = Book();
  std::lock_guard<std::mutex> lock(book.mutex);
  int64_t mono = 0;
  const int64_t offset = ReadOffsetNs(&mono);
  const int64_t change = offset - book.offset_ns;
  // The two clocks run at one rate (NTP slews both), so the offset is held until it moved by
  // more than the reads' noise: intervals between timestamps stay exact.
  if (std::llabs(change) > kOffsetChangeNs) {
    book.offset_ns = offset;
    if (std::llabs(change) > kClockStepNs) {
      ++book.steps.count;
      book.steps.last_step_ns = change;
      book.steps.last_step_at_ns = mono + offset;
    }
  }
  return book.offset_ns;
}

void SleepUntilMonotonicNs(int64_t monotonic_ns) {
  const int64_t wait_ns = monotonic_ns - NowMonotonicNs();
  if (wait_ns > 0) std::this_thread::sleep_for(std::chrono::nanoseconds(wait_ns));
}

ClockSteps HostClockSteps() {
  HostOffsetNs();  // a step since the last read shows now
  StepBook& book = Book();
  std::lock_guard<std::mutex> lock(book.mutex);
  return book.steps;
}

}  // namespace ttv
