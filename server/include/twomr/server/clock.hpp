#pragma once
// The server's wall clock, injectable: run pacing (sim.run's rate), uptime and the per-second log
// budget read it. SteadyClock is the real one (std::chrono::steady_clock and asio's steady_timer);
// ManualClock only moves when a test advances it, so pacing is tested without sleeping.
//
// How long integration takes is not asked of this clock: work slices and piece sizes measure the
// CPU work itself, on std::chrono::steady_clock, whatever the server is given here.
#include <chrono>
#include <condition_variable>
#include <cstddef>
#include <cstdint>
#include <functional>
#include <memory>
#include <mutex>
#include <vector>

#include <boost/asio/any_io_executor.hpp>

namespace twomr::server {

class Timer {
 public:
  using time_point = std::chrono::steady_clock::time_point;
  virtual ~Timer() = default;
  // Calls handler once, on the timer's executor, when the clock reaches `when`. A new wait
  // replaces the pending one; a replaced or cancelled wait never calls its handler.
  virtual void wait_until(time_point when, std::function<void()> handler) = 0;
  virtual void cancel() = 0;
};

class Clock {
 public:
  using time_point = std::chrono::steady_clock::time_point;
  using duration = std::chrono::steady_clock::duration;
  virtual ~Clock() = default;
  virtual time_point now() const = 0;
  // A timer whose handlers run on `executor` (a simulation's strand).
  virtual std::unique_ptr<Timer> make_timer(boost::asio::any_io_executor executor) = 0;
};

class SteadyClock final : public Clock {
 public:
  time_point now() const override { return std::chrono::steady_clock::now(); }
  std::unique_ptr<Timer> make_timer(boost::asio::any_io_executor executor) override;
};

// Starts at steady_clock's epoch plus one hour (so that no time before it is negative) and moves
// only by advance(). Thread-safe.
class ManualClock final : public Clock {
 public:
  ManualClock();
  time_point now() const override;
  std::unique_ptr<Timer> make_timer(boost::asio::any_io_executor executor) override;

  // Moves the clock on; every wait due by then is handed to its executor, earliest first.
  void advance(duration by);
  // Blocks until at least `count` waits are pending (each due after now), or until `limit` of
  // real time has passed; returns whether they are. A paced run that has caught up with the clock
  // waits on its timer, so this is how a test knows the server is done with a step of the clock.
  bool wait_for_pending(std::size_t count = 1, std::chrono::milliseconds limit = std::chrono::seconds(30)) const;
  std::size_t pending() const;

  struct State;  // shared with the timers, which may outlive the clock

 private:
  std::shared_ptr<State> state_;
};

}  // namespace twomr::server
