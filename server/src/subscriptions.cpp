#include "subscriptions.hpp"

#include <cmath>
#include <optional>

#include "session.hpp"
#include "twomr/protocol/jsonrpc.hpp"
#include "twomr/protocol/results.hpp"

namespace twomr::server {

namespace {

// Multiples of every_s are compared with a little slack, so that 3 * 0.1 counts as reached at the
// sample time 0.3.
double slack(double every_s) { return 1e-9 * every_s; }

double first_multiple_after(double t_s, double every_s) { return std::floor(t_s / every_s + 1e-9) + 1; }

}  // namespace

void Subscriptions::add(std::string id, std::weak_ptr<Session> session, double every_s, double t_s) {
  list_.push_back(Subscription{std::move(id), std::move(session), every_s, first_multiple_after(t_s, every_s)});
}

void Subscriptions::remove(const std::string& id) {
  std::erase_if(list_, [&](const Subscription& s) { return s.id == id; });
}

void Subscriptions::emit(const std::string& sim_id, const sim::Simulation& simulation) {
  // Counted over every event found, not the ones held: the window drops old ones from the front.
  const std::vector<sim::SimEvent>& events = simulation.events();
  const std::uint64_t dropped = simulation.events_dropped();
  const std::uint64_t found = dropped + events.size();
  if (list_.empty()) {
    events_sent_ = found;  // a subscription hears the events found after it, not before
    return;
  }
  if (events_sent_ > found) events_sent_ = found;
  if (events_sent_ < dropped) events_sent_ = dropped;
  for (; events_sent_ < found; ++events_sent_) {
    for (const Subscription& s : list_) {
      auto session = s.session.lock();
      if (!session || !session->is_open()) continue;
      session->send_event(protocol::serialize_notification(
          "sim.event", protocol::event_notification(sim_id, s.id, events[events_sent_ - dropped])));
    }
  }
  const double t = simulation.t();
  std::optional<std::vector<sim::RobotState>> states;
  for (auto it = list_.begin(); it != list_.end();) {
    auto session = it->session.lock();
    if (!session || !session->is_open()) {
      it = list_.erase(it);
      continue;
    }
    if (t + slack(it->every_s) >= it->next_k * it->every_s) {
      if (!states) states = simulation.states();
      std::size_t params_at = 0;
      std::string line = protocol::serialize_notification_text(
          "sim.state", protocol::state_notification_text(sim_id, it->id, t, *states), params_at);
      // "dropped":N, goes just inside the params object, should the connection drop some.
      session->send_state(it->id, std::move(line), params_at + 1);
      it->next_k = first_multiple_after(t, it->every_s);
    }
    ++it;
  }
}

void Subscriptions::end_all() {
  for (const auto& s : list_) {
    if (auto session = s.session.lock()) session->forget_subscription(s.id);
  }
  list_.clear();
}

}  // namespace twomr::server
