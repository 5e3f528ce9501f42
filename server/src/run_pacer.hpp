#pragma once
// The pacing of sim.run with a rate: the next piece is taken once the wall clock has passed its
// middle, so sim time stays within half a sample of rate x wall time, ahead or behind. When a
// piece is not due yet the pacer arms its timer and the run sleeps until it is. The wall clock is
// the server's Clock, so tests pace runs with a ManualClock instead of sleeping.
#include <cstdint>
#include <functional>
#include <memory>

#include <boost/asio/any_io_executor.hpp>

#include "twomr/server/clock.hpp"

namespace twomr::server {

class RunPacer {
 public:
  // Timer handlers run on `strand`, the simulation's; every member is called on it too.
  RunPacer(Clock& clock, boost::asio::any_io_executor strand);

  // A run from sim time t_start_s; rate 0 is not paced (as fast as possible).
  void start(double rate, double t_start_s);
  void stop();  // the run ended: a pending wake is dropped
  bool paced() const { return rate_ > 0; }
  bool waiting() const { return waiting_; }

  // Whether the piece from t_s to next_s is due now. If not, arms the timer and returns false:
  // on_due then runs on the strand when the piece is due (or after at most a second, to re-check),
  // unless the run was stopped or restarted meanwhile.
  bool due(double t_s, double next_s, std::function<void()> on_due);

 private:
  Clock& clock_;
  std::unique_ptr<Timer> timer_;
  bool active_ = false;
  bool waiting_ = false;
  std::uint64_t generation_ = 0;
  double rate_ = 0;  // sim s per wall s
  double t_start_s_ = 0;
  Clock::time_point wall_start_{};
};

}  // namespace twomr::server
