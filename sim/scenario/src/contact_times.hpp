#pragma once
// When an island's contacts begin and end between its samples (docs/model.md "Events").
//
// Every pair of members, and every member with every named element of the world (the arena's four
// sides are one element, "arena"), has an overlap function of the island's state:
//   g = r_i + r_j - |c_i - c_j|   (two robots),   g = r_i - distance(c_i, element)   (an element,
// the largest over its parts), touching when g > 0, as ContactIsland::touches has it. After every
// step of the island's integrator each g is evaluated at the step's end; where its sign changed
// since the previous step's end, its zero inside the step is found on CVODE's interpolating
// polynomial of that step by bisection. The bracket is narrowed until it is shorter than the time
// g takes to change by what the solver lets the centres be wrong by:
//   eps_g = sum over the bodies of hypot(rtol |X| + atol, rtol |Y| + atol)
// (the local error CVODE allows in a centre's coordinates; positions have atol scale 1 in both
// models), i.e. width <= eps_g / |dg/dt| with the slope taken across the bracket. The crossing's
// time is the bracket's end where the new sign holds. A restart at t drops the crossings found
// after t: the steps beyond it are taken again.
//
// Nothing here changes a number of the integration: only CVODE's polynomial is read.
#include <cstddef>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "twomr/ode/integrator.hpp"
#include "twomr/robot/contact.hpp"
#include "twomr/robot/world.hpp"

namespace twomr::sim {

class ContactCrossings final : public StepObserver {
 public:
  // The island and world must outlive this; the solver's rtol and atol set eps_g.
  ContactCrossings(const World& world, const ContactIsland& island, const SolverOptions& solver);

  // The overlap functions: pairs (a < b, members) first, then each member with each element name.
  std::size_t pair_function(std::size_t member_a, std::size_t member_b) const;
  std::optional<std::size_t> element_function(std::size_t member, const std::string& name) const;

  // The time the overlap function f crossed into `touching` between two samples: the last such
  // crossing in (t_from_s, t_to_s]; t_to_s if none was seen there (the sample's state, which
  // comes from the polynomial of the step straddling t_to_s, and the step ends disagree only
  // within the bracket tolerance of a boundary).
  double crossing_time(std::size_t f, bool touching, double t_from_s, double t_to_s) const;
  // Drops the crossings at or before t_s (the sample just taken).
  void forget_until(double t_s);

  void on_step(const Integrator& integrator, double t_begin_s, double t_end_s, std::span<const double> x_end) override;
  void on_restart(double t_s, std::span<const double> x) override;

 private:
  struct Function {
    std::size_t member = 0;
    std::optional<std::size_t> other;  // the other member, or none for an element group
    std::size_t group = 0;             // index into groups_, if no other member
  };
  struct Crossing {
    std::size_t function = 0;
    bool touching = false;  // the sign after the zero
    double t_s = 0;
  };
  struct Group {
    std::string name;
    std::vector<std::size_t> elements;  // world element indices (world_element_name)
  };
  // Every member's centre at the island state x, into centres_; overlap and its tolerance read them.
  void centres(std::span<const double> x);
  double overlap(const Function& f) const;
  bool touches(const Function& f) const;  // overlap(f) > 0
  double overlap_tolerance(const Function& f) const;
  // The zero of f inside the step [t_begin_s, t_end_s] whose end has sign `touching`.
  double zero_in_step(const Integrator& integrator, const Function& f, bool touching, double t_begin_s,
                      double t_end_s);

  const World& world_;
  const ContactIsland& island_;
  double rtol_ = 0, atol_ = 0;
  std::vector<Group> groups_;
  std::vector<Function> functions_;
  std::vector<char> touching_;    // per function, at the last step's end (or the restart)
  std::vector<Crossing> crossings_;  // in the order found, i.e. of time
  std::vector<double> x_;            // workspace: a dense-output state
  std::vector<std::size_t> changed_;  // workspace: the functions whose sign changed in a step
  std::vector<Point2> centres_;       // workspace: the members' centres at one state (m)
  std::vector<double> radii_m_;       // the members' body radii
};

}  // namespace twomr::sim
