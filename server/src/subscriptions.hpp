#pragma once
// A simulation's sim.subscribe subscriptions: which connection hears every_s, and the next
// multiple of every_s each is due at. Strand-only, like the simulation that owns them.
#include <cstddef>
#include <memory>
#include <string>
#include <vector>

#include "twomr/scenario/simulation.hpp"

namespace twomr::server {

class Session;

class Subscriptions {
 public:
  void add(std::string id, std::weak_ptr<Session> session, double every_s, double t_s);
  void remove(const std::string& id);
  bool empty() const { return list_.empty(); }
  // Sends every event the simulation found since the last call as a sim.event to every
  // subscription (never dropped), then a sim.state to every subscription due at the simulation's
  // time, and forgets those whose connection has closed.
  void emit(const std::string& sim_id, const sim::Simulation& simulation);
  // The simulation is destroyed: every connection forgets its subscriptions to it.
  void end_all();

 private:
  struct Subscription {
    std::string id;
    std::weak_ptr<Session> session;
    double every_s = 0;
    double next_k = 1;  // the next multiple of every_s to report
  };
  std::vector<Subscription> list_;
  // Events of the simulation already sent (or found while nobody listened); a roll-back can
  // shorten the list, and then the cursor follows it.
  std::uint64_t events_sent_ = 0;  // of every event the simulation found (Simulation::events_dropped)
};

}  // namespace twomr::server
