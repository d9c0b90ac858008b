#include "core/worker_pool.h"

#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <future>

#include "core/thread_priority.h"

namespace ttv {
namespace {

TEST(WorkerPool, RunsEveryTaskOffTheCallersThread) {
  WorkerPool pool(2, "test");
  std::atomic<int> done{0};
  std::atomic<int> on_caller{0};
  const std::thread::id caller = std::this_thread::get_id();
  for (int i = 0; i < 100; ++i) {
    pool.Post([&] {
      if (std::this_thread::get_id() == caller) ++on_caller;
      ++done;
    });
  }
  pool.Stop();  // runs what is queued first
  EXPECT_EQ(done.load(), 100);
  EXPECT_EQ(on_caller.load(), 0);
}

TEST(WorkerPool, ABlockedTaskDoesNotHoldTheOthers) {
  WorkerPool pool(2, "test");
  std::promise<void> release;
  std::shared_future<void> released = release.get_future().share();
  pool.Post([released] { released.wait(); });
  std::promise<int> answer;
  pool.Post([&] { answer.set_value(42); });
  std::future<int> got = answer.get_future();
  ASSERT_EQ(got.wait_for(std::chrono::seconds(10)), std::future_status::ready);
  EXPECT_EQ(got.get(), 42);
  release.set_value();
}

TEST(WorkerPool, AfterStopTasksRunOnTheCaller) {
  WorkerPool pool(1, "test");
  pool.Stop();
  bool ran = false;
  pool.Post([&] { ran = true; });
  EXPECT_TRUE(ran);
}

TEST(WorkerPool, AThrowingTaskKeepsThePoolRunning) {
  WorkerPool pool(1, "test");
  pool.Post([] { throw std::runtime_error("boom"); });
  std::promise<void> next;
  pool.Post([&] { next.set_value(); });
  EXPECT_EQ(next.get_future().wait_for(std::chrono::seconds(10)), std::future_status::ready);
}

TEST(ThreadPriority, RaisingTheNiceLevelIsAlwaysAllowed) {
  std::thread t([] {
    const int before = CurrentThreadNice();
    EXPECT_TRUE(SetCurrentThreadNice(std::min(19, before + 3)));
    EXPECT_EQ(CurrentThreadNice(), std::min(19, before + 3));
  });
  t.join();
}

}  // namespace
}  // namespace ttv
