#pragma once
// The JSON shapes of docs/protocol.md "Data shapes" built from sim's types: a robot state, a
// trajectory, a scenario result (what scenario.run and twomr-sim answer with) and a parameter set.
// The member lists are written only here: to_json builds its objects from them and the text
// writer of results.cpp walks them.
#include <nlohmann/json.hpp>

#include "twomr/scenario/simulation.hpp"

namespace twomr::protocol {

// The members of a robot state, each once, as visit(key, value) with value a double, a Vec3, the
// id string or the EnergyState (whose own members the second overload lists). They come in
// ascending key order because that is the order in which nlohmann's std::map objects dump, and
// the text writer must emit exactly those bytes without sorting anything.
template <class Visit>
void for_each_member(const sim::EnergyState& energy, Visit&& visit) {
  visit("dissipated", energy.dissipated_J);
  visit("stored", energy.stored_J);
  visit("supplied", energy.supplied_J);
}

template <class Visit>
void for_each_member(const sim::RobotState& state, Visit&& visit) {
  const sim::RobotObservation& o = state.obs;
  const sim::ControlObservation& c = state.control;
  visit("control", std::string(sim::to_string(c.mode)));
  visit("current", o.current_A);
  visit("energy", o.energy);
  visit("id", state.id);
  visit("odometry", c.odometry);
  visit("pose", o.pose);
  visit("saturated", c.saturated);
  visit("slip", o.slip_m_s);
  visit("t", state.t_s);
  visit("target", c.target_rad_s);
  visit("velocity", o.velocity);
  visit("wheel_speed", o.wheel_speed_rad_s);
}

nlohmann::json to_json(const sim::RobotState& state);
nlohmann::json to_json(const sim::Trajectory& trajectory);
// {name, t, robots, trajectories?}: scenario.run's result (which may add sim and png) and
// twomr-sim's output.
nlohmann::json to_json(const sim::ScenarioResult& result, bool with_trajectories = true);
nlohmann::json to_json(const sim::RobotParams& params);
// {t, robot, event, index?, with?} (docs/protocol.md "Events"); absent members are left out.
nlohmann::json to_json(const sim::SimEvent& event);
nlohmann::json to_json(const std::vector<sim::SimEvent>& events);

}  // namespace twomr::protocol
