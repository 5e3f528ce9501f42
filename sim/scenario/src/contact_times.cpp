// The times at which an island's contacts begin and end (contact_times.hpp).
#include "contact_times.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

namespace twomr::sim {

ContactCrossings::ContactCrossings(const World& world, const ContactIsland& island, const SolverOptions& solver)
    : world_(world),
      island_(island),
      rtol_(solver.rtol),
      atol_(solver.atol),
      x_(island.state_size()),
      centres_(island.member_count()) {
  for (std::size_t m = 0; m < island.member_count(); ++m) radii_m_.push_back(island.member(m).params().body_radius);
  const std::size_t elements = world_element_count(world);
  for (std::size_t e = 0; e < elements; ++e) {
    const std::string& name = world_element_name(world, e);
    auto group = std::find_if(groups_.begin(), groups_.end(), [&](const Group& g) { return g.name == name; });
    if (group == groups_.end()) group = groups_.insert(groups_.end(), Group{name, {}});
    group->elements.push_back(e);
  }
  const std::size_t members = island.member_count();
  for (std::size_t a = 0; a < members; ++a) {
    for (std::size_t b = a + 1; b < members; ++b) functions_.push_back({a, b, 0});
  }
  for (std::size_t m = 0; m < members; ++m) {
    for (std::size_t g = 0; g < groups_.size(); ++g) functions_.push_back({m, std::nullopt, g});
  }
  touching_.assign(functions_.size(), 0);
}

std::size_t ContactCrossings::pair_function(std::size_t member_a, std::size_t member_b) const {
  const std::size_t a = std::min(member_a, member_b), b = std::max(member_a, member_b);
  const std::size_t n = island_.member_count();
  // Pairs are listed row by row: (0,1) .. (0,n-1), (1,2) ..
  return a * n - a * (a + 1) / 2 + (b - a - 1);
}

std::optional<std::size_t> ContactCrossings::element_function(std::size_t member, const std::string& name) const {
  const std::size_t n = island_.member_count();
  for (std::size_t g = 0; g < groups_.size(); ++g) {
    if (groups_[g].name == name) return n * (n - 1) / 2 + member * groups_.size() + g;
  }
  return std::nullopt;
}

void ContactCrossings::centres(std::span<const double> x) {
  for (std::size_t m = 0; m < island_.member_count(); ++m) {
    const Pose p = island_.member(m).body_motion(island_.member_state(x, m)).pose;
    centres_[m] = {p[0], p[1]};
  }
}

double ContactCrossings::overlap(const Function& f) const {
  const Point2& a = centres_[f.member];
  if (f.other) {
    const Point2& b = centres_[*f.other];
    return radii_m_[f.member] + radii_m_[*f.other] - std::hypot(b[0] - a[0], b[1] - a[1]);
  }
  double deepest = -std::numeric_limits<double>::infinity();
  for (std::size_t e : groups_[f.group].elements) {
    deepest = std::max(deepest, radii_m_[f.member] - world_proximity(world_, e, a).distance_m);
  }
  return deepest;
}

bool ContactCrossings::touches(const Function& f) const {
  if (!f.other) return overlap(f) > 0;
  // Every step asks this of every pair: without the square root, unless so near the boundary that
  // round-off could make the two forms disagree (then as ContactIsland::touches computes it).
  const Point2& a = centres_[f.member];
  const Point2& b = centres_[*f.other];
  const double reach = radii_m_[f.member] + radii_m_[*f.other];
  const double dx = b[0] - a[0], dy = b[1] - a[1];
  const double d2 = dx * dx + dy * dy, r2 = reach * reach;
  if (std::abs(d2 - r2) > 1e-9 * r2) return d2 < r2;
  return overlap(f) > 0;
}

double ContactCrossings::overlap_tolerance(const Function& f) const {
  auto centre_error = [&](std::size_t member) {
    const Point2& c = centres_[member];
    return std::hypot(rtol_ * std::abs(c[0]) + atol_, rtol_ * std::abs(c[1]) + atol_);
  };
  return centre_error(f.member) + (f.other ? centre_error(*f.other) : 0.0);
}

double ContactCrossings::zero_in_step(const Integrator& integrator, const Function& f, bool touching, double t_begin_s,
                                      double t_end_s) {
  auto overlap_at = [&](double t_s) {
    integrator.dense_state(t_s, x_);
    centres(x_);
    return overlap(f);
  };
  double b = t_end_s, g_b = overlap_at(t_end_s);
  const double tolerance = overlap_tolerance(f);
  double a = t_begin_s, g_a = overlap_at(t_begin_s);
  // The step's own polynomial already has the new sign at its start (the previous step's end had
  // the old one, within round-off of the same point): the change is at the step boundary.
  if ((g_a > 0) == touching) return a;
  // Each halving costs one polynomial evaluation; 60 take any step below a double's resolution.
  for (int i = 0; i < 60; ++i) {
    const double width = b - a;
    const double slope = std::abs(g_b - g_a) / width;
    if (width * slope <= tolerance || width <= 4 * std::numeric_limits<double>::epsilon() * std::abs(b)) break;
    const double mid = a + 0.5 * width;
    const double g_mid = overlap_at(mid);
    if ((g_mid > 0) == touching) {
      b = mid;
      g_b = g_mid;
    } else {
      a = mid;
      g_a = g_mid;
    }
  }
  return b;
}

void ContactCrossings::on_step(const Integrator& integrator, double t_begin_s, double t_end_s,
                               std::span<const double> x_end) {
  centres(x_end);
  changed_.clear();
  for (std::size_t i = 0; i < functions_.size(); ++i) {
    if (touches(functions_[i]) != (touching_[i] != 0)) changed_.push_back(i);
  }
  // zero_in_step reuses the workspaces, so the changes are listed first.
  for (std::size_t i : changed_) {
    touching_[i] ^= 1;
    crossings_.push_back({i, touching_[i] != 0, zero_in_step(integrator, functions_[i], touching_[i] != 0, t_begin_s, t_end_s)});
  }
}

void ContactCrossings::on_restart(double t_s, std::span<const double> x) {
  std::erase_if(crossings_, [&](const Crossing& c) { return c.t_s > t_s; });
  centres(x);
  for (std::size_t i = 0; i < functions_.size(); ++i) touching_[i] = touches(functions_[i]) ? 1 : 0;
}

double ContactCrossings::crossing_time(std::size_t f, bool touching, double t_from_s, double t_to_s) const {
  std::optional<double> within;
  for (const Crossing& c : crossings_) {
    if (c.function == f && c.touching == touching && c.t_s > t_from_s && c.t_s <= t_to_s) within = c.t_s;
  }
  return within.value_or(t_to_s);
}

void ContactCrossings::forget_until(double t_s) {
  std::erase_if(crossings_, [&](const Crossing& c) { return c.t_s <= t_s; });
}

}  // namespace twomr::sim
