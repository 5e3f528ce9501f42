// ThreadPool: workers take indices of queued parallel_for jobs. The calling thread works on its own
// job too, so a parallel_for never waits on workers that are busy elsewhere (several simulations may
// share one pool from different strands, and a task may itself call parallel_for). Which thread runs
// an index never changes what fn(i) computes, so results are independent of the thread count.
#include "twomr/scenario/thread_pool.hpp"

#include <algorithm>
#include <atomic>
#include <deque>
#include <exception>
#include <limits>
#include <memory>

namespace twomr::sim {
namespace {

struct Job {
  Job(std::size_t n_, const std::function<void(std::size_t)>& fn_) : n(n_), fn(&fn_) {}

  const std::size_t n;
  const std::function<void(std::size_t)>* fn;
  std::atomic<std::size_t> next{0};  // next index to claim

  std::mutex mutex;                 // guards finished, first_error*
  std::condition_variable all_done;
  std::size_t finished = 0;
  std::size_t first_error_index = std::numeric_limits<std::size_t>::max();
  std::exception_ptr first_error;

  // Claims and runs indices until none is left; returns when this thread can claim no more.
  void work() {
    for (;;) {
      const std::size_t i = next.fetch_add(1, std::memory_order_relaxed);
      if (i >= n) return;
      std::exception_ptr error;
      try {
        (*fn)(i);
      } catch (...) {
        error = std::current_exception();
      }
      std::lock_guard lock(mutex);
      if (error && i < first_error_index) {
        first_error_index = i;
        first_error = error;
      }
      if (++finished == n) all_done.notify_all();
    }
  }
  bool exhausted() const { return next.load(std::memory_order_relaxed) >= n; }
};

}  // namespace

struct ThreadPool::Impl {
  std::mutex mutex;  // guards jobs, stopping
  std::condition_variable work_available;
  std::deque<std::shared_ptr<Job>> jobs;  // jobs that may still have unclaimed indices
  bool stopping = false;
  std::vector<std::thread> workers;

  void worker_loop() {
    for (;;) {
      std::shared_ptr<Job> job;
      {
        std::unique_lock lock(mutex);
        work_available.wait(lock, [&] { return stopping || !jobs.empty(); });
        if (stopping) return;
        job = jobs.front();
        // An exhausted job leaves the queue so that workers move on to the next one.
        if (job->exhausted()) {
          jobs.pop_front();
          continue;
        }
      }
      job->work();
      remove(job);
    }
  }

  void remove(const std::shared_ptr<Job>& job) {
    std::lock_guard lock(mutex);
    const auto it = std::find(jobs.begin(), jobs.end(), job);
    if (it != jobs.end()) jobs.erase(it);
  }
};

ThreadPool::ThreadPool(std::size_t threads) : impl_(std::make_unique<Impl>()) {
  if (threads == 0) threads = std::max(1u, std::thread::hardware_concurrency());
  impl_->workers.reserve(threads);
  for (std::size_t i = 0; i < threads; ++i) {
    impl_->workers.emplace_back([impl = impl_.get()] { impl->worker_loop(); });
  }
}

ThreadPool::~ThreadPool() {
  {
    std::lock_guard lock(impl_->mutex);
    impl_->stopping = true;
  }
  impl_->work_available.notify_all();
  for (std::thread& worker : impl_->workers) worker.join();
}

std::size_t ThreadPool::size() const { return impl_->workers.size(); }

void ThreadPool::parallel_for(std::size_t n, const std::function<void(std::size_t)>& fn) {
  if (n == 0) return;
  auto job = std::make_shared<Job>(n, fn);
  if (n > 1) {
    {
      std::lock_guard lock(impl_->mutex);
      impl_->jobs.push_back(job);
    }
    impl_->work_available.notify_all();
  }
  job->work();
  if (n > 1) impl_->remove(job);
  {
    std::unique_lock lock(job->mutex);
    job->all_done.wait(lock, [&] { return job->finished == job->n; });
  }
  if (job->first_error) std::rethrow_exception(job->first_error);
}

}  // namespace twomr::sim
