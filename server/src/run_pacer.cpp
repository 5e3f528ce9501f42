#include "run_pacer.hpp"

#include <algorithm>
#include <chrono>

namespace twomr::server {

RunPacer::RunPacer(Clock& clock, boost::asio::any_io_executor strand)
    : clock_(clock), timer_(clock.make_timer(std::move(strand))) {}

void RunPacer::start(double rate, double t_start_s) {
  active_ = true;
  waiting_ = false;
  ++generation_;
  rate_ = rate;
  t_start_s_ = t_start_s;
  wall_start_ = clock_.now();
}

void RunPacer::stop() {
  active_ = false;
  waiting_ = false;
  timer_->cancel();
}

bool RunPacer::due(double t_s, double next_s, std::function<void()> on_due) {
  if (!paced()) return true;
  const double middle_s = 0.5 * (t_s + next_s);
  const auto now = clock_.now();
  const double allowed_s = t_start_s_ + rate_ * std::chrono::duration<double>(now - wall_start_).count();
  if (middle_s <= allowed_s) return true;
  // Wake when the middle is due, but at least every second: a tiny rate would otherwise ask for a
  // wait beyond the clock's range. Waking early only re-checks.
  const double wait_s = std::min(1.0, std::max(0.001, (middle_s - allowed_s) / rate_));
  const auto wake = now + std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(wait_s));
  waiting_ = true;
  // A wake that was already on its way when the run stopped or restarted must not resume it.
  timer_->wait_until(wake, [this, generation = generation_, on_due = std::move(on_due)] {
    if (!active_ || generation != generation_) return;
    waiting_ = false;
    on_due();
  });
  return false;
}

}  // namespace twomr::server
