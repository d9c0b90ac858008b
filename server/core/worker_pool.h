// A small fixed pool of threads running tasks in the order posted: the REST handlers that may
// block (disk, joins, pipeline rebuilds, camera writes) run here instead of on the network
// thread.
#pragma once

#include <condition_variable>
#include <deque>
#include <functional>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

namespace ttv {

class WorkerPool {
 public:
  // `nice`: the workers' nice level (see core/thread_priority.h); 0 leaves it.
  explicit WorkerPool(int threads, std::string name = "worker", int nice = 0);
  ~WorkerPool();
  WorkerPool(const WorkerPool&) = delete;
  WorkerPool& operator=(const WorkerPool&) = delete;

  // Queues a task. After Stop, runs it on the caller's thread.
  void Post(std::function<void()> task);
  // Runs what is queued, then joins the threads. Idempotent.
  void Stop();
  size_t pending() const;

 private:
  void Loop();

  mutable std::mutex mutex_;
  std::condition_variable wake_;
  std::deque<std::function<void()>> tasks_;
  bool stopping_ = false;
  std::vector<std::thread> threads_;
};

}  // namespace ttv
