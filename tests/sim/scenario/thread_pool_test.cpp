// ThreadPool: every index runs once, errors surface by lowest index, concurrent and nested use.
#include <gtest/gtest.h>

#include <atomic>
#include <cmath>
#include <stdexcept>
#include <thread>

#include "twomr/scenario/thread_pool.hpp"

namespace twomr::sim {
namespace {

TEST(ThreadPool, RunsEveryIndexExactlyOnce) {
  ThreadPool pool(4);
  EXPECT_EQ(pool.size(), 4u);
  for (std::size_t n : {0u, 1u, 2u, 7u, 1000u}) {
    std::vector<std::atomic<int>> hits(n);
    pool.parallel_for(n, [&](std::size_t i) { hits[i].fetch_add(1); });
    for (std::size_t i = 0; i < n; ++i) EXPECT_EQ(hits[i].load(), 1) << "n " << n << " i " << i;
  }
}

TEST(ThreadPool, ResultsDoNotDependOnThreadCount) {
  auto compute = [](std::size_t threads) {
    ThreadPool pool(threads);
    std::vector<double> out(257);
    pool.parallel_for(out.size(), [&](std::size_t i) {
      double acc = 0;
      for (int k = 1; k < 2000; ++k) acc += std::sin(static_cast<double>(i * k)) / k;
      out[i] = acc;
    });
    return out;
  };
  const auto one = compute(1);
  EXPECT_EQ(one, compute(2));
  EXPECT_EQ(one, compute(5));
}

TEST(ThreadPool, RethrowsTheLowestFailingIndex) {
  ThreadPool pool(3);
  std::atomic<int> ran{0};
  try {
    pool.parallel_for(50, [&](std::size_t i) {
      ran.fetch_add(1);
      if (i == 31 || i == 7 || i == 44) throw std::runtime_error("index " + std::to_string(i));
    });
    FAIL();
  } catch (const std::runtime_error& e) {
    EXPECT_STREQ(e.what(), "index 7");
  }
  EXPECT_EQ(ran.load(), 50);  // a failure does not cancel the other indices
  // The pool is still fine afterwards.
  std::atomic<int> again{0};
  pool.parallel_for(10, [&](std::size_t) { again.fetch_add(1); });
  EXPECT_EQ(again.load(), 10);
}

TEST(ThreadPool, ServesConcurrentCallersAndNestedCalls) {
  ThreadPool pool(2);
  std::atomic<long> total{0};
  std::vector<std::thread> callers;
  for (int c = 0; c < 4; ++c) {
    callers.emplace_back([&] {
      for (int round = 0; round < 20; ++round) {
        pool.parallel_for(8, [&](std::size_t) {
          // Nested use from inside a task must not deadlock: the caller works on its own job.
          pool.parallel_for(3, [&](std::size_t) { total.fetch_add(1); });
        });
      }
    });
  }
  for (auto& t : callers) t.join();
  EXPECT_EQ(total.load(), 4L * 20 * 8 * 3);
}

TEST(ThreadPool, ZeroMeansHardwareConcurrency) {
  ThreadPool pool(0);
  EXPECT_GE(pool.size(), 1u);
}

}  // namespace
}  // namespace twomr::sim
