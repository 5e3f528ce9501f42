#pragma once
// A fixed pool of worker threads with a blocking parallel_for: the caller waits until every index
// has run. Work is split by index only, so results never depend on the number of threads.
// The calling thread works on its own parallel_for too (so N-way concurrency needs N - 1 workers),
// which also makes parallel_for safe to call from several threads at once and from inside a task.
#include <condition_variable>
#include <cstddef>
#include <functional>
#include <memory>
#include <mutex>
#include <thread>
#include <vector>

namespace twomr::sim {

class ThreadPool {
 public:
  explicit ThreadPool(std::size_t threads);  // 0 = hardware concurrency
  ~ThreadPool();
  ThreadPool(const ThreadPool&) = delete;
  ThreadPool& operator=(const ThreadPool&) = delete;

  std::size_t size() const;  // worker threads
  // Runs fn(i) for i in [0, n); rethrows the exception of the lowest failing index.
  void parallel_for(std::size_t n, const std::function<void(std::size_t)>& fn);

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace twomr::sim
