#include "twomr/server/clock.hpp"

#include <algorithm>
#include <map>
#include <utility>

#include <boost/asio/post.hpp>
#include <boost/asio/steady_timer.hpp>

namespace twomr::server {

namespace asio = boost::asio;

namespace {

class SteadyTimer final : public Timer {
 public:
  explicit SteadyTimer(asio::any_io_executor executor) : timer_(std::move(executor)) {}
  void wait_until(time_point when, std::function<void()> handler) override {
    timer_.expires_at(when);  // cancels the pending wait, whose handler then sees the abort
    timer_.async_wait([handler = std::move(handler)](const boost::system::error_code& ec) {
      if (!ec) handler();
    });
  }
  void cancel() override { timer_.cancel(); }

 private:
  asio::steady_timer timer_;
};

}  // namespace

std::unique_ptr<Timer> SteadyClock::make_timer(asio::any_io_executor executor) {
  return std::make_unique<SteadyTimer>(std::move(executor));
}

struct ManualClock::State {
  struct Wait {
    Clock::time_point when;
    asio::any_io_executor executor;
    std::function<void()> handler;
  };
  mutable std::mutex mutex;
  mutable std::condition_variable changed;
  Clock::time_point now = Clock::time_point{} + std::chrono::hours(1);
  std::uint64_t next_timer = 1;
  std::map<std::uint64_t, Wait> waits;  // by timer; one pending wait per timer
};

namespace {

class ManualTimer final : public Timer {
 public:
  ManualTimer(std::shared_ptr<ManualClock::State> state, asio::any_io_executor executor)
      : state_(std::move(state)), executor_(std::move(executor)) {
    std::lock_guard lock(state_->mutex);
    id_ = state_->next_timer++;
  }
  ~ManualTimer() override { cancel(); }

  void wait_until(time_point when, std::function<void()> handler) override {
    std::function<void()> replaced;  // destroyed unlocked: it may own what owns this timer
    bool due = false;
    {
      std::lock_guard lock(state_->mutex);
      if (auto it = state_->waits.find(id_); it != state_->waits.end()) {
        replaced = std::move(it->second.handler);
        state_->waits.erase(it);
      }
      due = when <= state_->now;
      if (!due) state_->waits.emplace(id_, ManualClock::State::Wait{when, executor_, std::move(handler)});
    }
    if (due) asio::post(executor_, std::move(handler));  // as a steady_timer already expired would
    state_->changed.notify_all();
  }

  void cancel() override {
    std::function<void()> cancelled;
    {
      std::lock_guard lock(state_->mutex);
      auto it = state_->waits.find(id_);
      if (it == state_->waits.end()) return;
      cancelled = std::move(it->second.handler);
      state_->waits.erase(it);
    }
    state_->changed.notify_all();
  }

 private:
  std::shared_ptr<ManualClock::State> state_;
  asio::any_io_executor executor_;
  std::uint64_t id_ = 0;
};

}  // namespace

ManualClock::ManualClock() : state_(std::make_shared<State>()) {}

Clock::time_point ManualClock::now() const {
  std::lock_guard lock(state_->mutex);
  return state_->now;
}

std::unique_ptr<Timer> ManualClock::make_timer(asio::any_io_executor executor) {
  return std::make_unique<ManualTimer>(state_, std::move(executor));
}

void ManualClock::advance(duration by) {
  std::vector<State::Wait> due;
  {
    std::lock_guard lock(state_->mutex);
    state_->now += by;
    for (auto it = state_->waits.begin(); it != state_->waits.end();) {
      if (it->second.when <= state_->now) {
        due.push_back(std::move(it->second));
        it = state_->waits.erase(it);
      } else {
        ++it;
      }
    }
  }
  std::stable_sort(due.begin(), due.end(), [](const State::Wait& a, const State::Wait& b) { return a.when < b.when; });
  for (auto& wait : due) asio::post(wait.executor, std::move(wait.handler));
  state_->changed.notify_all();
}

bool ManualClock::wait_for_pending(std::size_t count, std::chrono::milliseconds limit) const {
  std::unique_lock lock(state_->mutex);
  return state_->changed.wait_for(lock, limit, [&] { return state_->waits.size() >= count; });
}

std::size_t ManualClock::pending() const {
  std::lock_guard lock(state_->mutex);
  return state_->waits.size();
}

}  // namespace twomr::server
