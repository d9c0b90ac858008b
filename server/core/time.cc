#include "core/time.h"

#include <atomic>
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

struct StepBook {
  std::atomic<int64_t> offset_ns{0};
  std::atomic<bool> known{false};
  std::mutex mutex;  // guards steps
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
  const int64_t mono = ClockNs(CLOCK_MONOTONIC);
  const int64_t offset = ClockNs(CLOCK_REALTIME) - mono;
  StepBook& book = Book();
  const int64_t last = book.offset_ns.exchange(offset, std::memory_order_relaxed);
  if (!book.known.exchange(true, std::memory_order_relaxed)) return offset;
  const int64_t step = offset - last;
  if (std::llabs(step) > kClockStepNs) {
    std::lock_guard<std::mutex> lock(book.mutex);
    ++book.steps.count;
    book.steps.last_step_ns = step;
    book.steps.last_step_at_ns = mono + offset;
  }
  return offset;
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
