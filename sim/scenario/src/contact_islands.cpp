// Contact islands: the grouping rule and the regrouping at sample boundaries (contact_islands.hpp).
#include "contact_islands.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>
#include <optional>
#include <stdexcept>
#include <string>
#include <utility>

#include "twomr/core/errors.hpp"
#include "twomr/core/format.hpp"

namespace twomr::sim {
namespace {

// Union-find whose root is always the lowest index, so that the groups do not depend on the order
// in which pairs are found.
struct Groups {
  std::vector<std::size_t> parent;
  explicit Groups(std::size_t n) : parent(n) { std::iota(parent.begin(), parent.end(), 0); }
  std::size_t root(std::size_t i) {
    while (parent[i] != i) i = parent[i] = parent[parent[i]];
    return i;
  }
  void join(std::size_t a, std::size_t b) {
    a = root(a);
    b = root(b);
    if (a != b) parent[std::max(a, b)] = std::min(a, b);
  }
};

// The largest step an island's integrator may take: a body at the island's top speed (plus the
// slack) covers a twentieth of the smallest radius, far less than any overlap the law allows.
constexpr double kStepPerRadius = 0.05;

// The rule's reach over span_s (contact_islands.hpp).
double reach_m(const RobotModel& model, const BodyMotion& m, double span_s) {
  const RobotParams& p = model.params();
  const double speed = std::hypot(m.vX_m_s, m.vY_m_s);
  const double accel = (p.mu_w + p.mu_r) * p.g;
  return p.body_radius + (2 * speed + kSlackSpeed_m_s) * span_s + 0.5 * accel * span_s * span_s;
}

// The pairs of an island's members (member indices) that the rule lets touch within span_s.
std::vector<ContactPair> reachable_pairs(const World& world, std::span<RobotModel* const> models,
                                         std::span<const std::span<const double>> states,
                                         const std::vector<std::size_t>& members, double span_s) {
  std::vector<BodyMotion> motion;
  std::vector<double> reach;
  for (std::size_t i : members) {
    motion.push_back(models[i]->body_motion(states[i]));
    reach.push_back(reach_m(*models[i], motion.back(), span_s));
  }
  const std::size_t elements = world_element_count(world);
  std::vector<ContactPair> pairs;
  for (std::size_t a = 0; a < members.size(); ++a) {
    for (std::size_t b = a + 1; b < members.size(); ++b) {
      const double d = std::hypot(motion[b].pose[0] - motion[a].pose[0], motion[b].pose[1] - motion[a].pose[1]);
      if (d < reach[a] + reach[b]) pairs.push_back({a, b, 0});
    }
    for (std::size_t e = 0; e < elements; ++e) {
      if (world_proximity(world, e, {motion[a].pose[0], motion[a].pose[1]}).distance_m < reach[a]) {
        pairs.push_back({a, std::nullopt, e});
      }
    }
  }
  return pairs;
}

}  // namespace

void check_start_poses(const World& world, std::span<const Pose> poses, std::span<const double> radii_m,
                       std::span<const std::string> ids) {
  const std::size_t n = poses.size();
  auto field = [](std::size_t i) { return "robots[" + std::to_string(i) + "].pose"; };
  std::vector<std::size_t> order(n);
  std::iota(order.begin(), order.end(), 0);
  std::sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) {
    const double ka = poses[a][0] - radii_m[a], kb = poses[b][0] - radii_m[b];
    return ka < kb || (ka == kb && a < b);
  });
  // The pair reported is the one whose later robot comes first in the list, for a stable message.
  std::optional<std::pair<std::size_t, std::size_t>> worst;
  for (std::size_t u = 0; u < n; ++u) {
    const std::size_t a = order[u];
    for (std::size_t w = u + 1; w < n; ++w) {
      const std::size_t b = order[w];
      if (poses[b][0] - radii_m[b] >= poses[a][0] + radii_m[a]) break;
      if (std::hypot(poses[b][0] - poses[a][0], poses[b][1] - poses[a][1]) < radii_m[a] + radii_m[b]) {
        const auto pair = std::minmax(a, b);
        const std::pair<std::size_t, std::size_t> key{pair.second, pair.first};
        if (!worst || key < *worst) worst = key;
      }
    }
  }
  if (worst) {
    const auto [later, earlier] = *worst;
    const double d = std::hypot(poses[later][0] - poses[earlier][0], poses[later][1] - poses[earlier][1]);
    throw InputError(field(later), field(later) + ": robot '" + ids[later] + "' starts overlapping robot '" + ids[earlier] +
                                       "' (centres " + format_number(d) + " m apart, body radii " +
                                       format_number(radii_m[earlier]) + " + " + format_number(radii_m[later]) + " m)");
  }
  const std::size_t elements = world_element_count(world);
  for (std::size_t i = 0; i < n; ++i) {
    for (std::size_t e = 0; e < elements; ++e) {
      const WorldProximity p = world_proximity(world, e, {poses[i][0], poses[i][1]});
      if (p.distance_m < radii_m[i]) {
        const std::string& name = world_element_name(world, e);
        const std::string where = name == "arena" ? "is not inside the arena" :
                                  p.distance_m < 0 ? "starts inside world element '" + name + "'" :
                                                     "starts touching world element '" + name + "'";
        throw InputError(field(i), field(i) + ": robot '" + ids[i] + "' " + where + " (body radius " +
                                       format_number(radii_m[i]) + " m)");
      }
    }
  }
}

void check_world(World& world, const std::vector<RobotSpec>& robots, const std::vector<ValidRobotParams>& params) {
  validate_world(world, "world");
  std::vector<Pose> poses;
  std::vector<double> radii;
  std::vector<std::string> ids;
  for (std::size_t i = 0; i < robots.size(); ++i) {
    poses.push_back(robots[i].pose);
    radii.push_back(params[i]->body_radius);
    ids.push_back(robots[i].id);
  }
  check_start_poses(world, poses, radii, ids);
}

std::vector<std::vector<std::size_t>> contact_groups(const World& world, std::span<RobotModel* const> models,
                                                     std::span<const std::span<const double>> states,
                                                     double sample_dt_s, std::int64_t horizon_samples) {
  const double span_s = sample_dt_s * static_cast<double>(horizon_samples);
  const std::size_t n = models.size();
  struct Body {
    double x, y, reach;
  };
  std::vector<Body> bodies(n);
  for (std::size_t i = 0; i < n; ++i) {
    const BodyMotion m = models[i]->body_motion(states[i]);
    bodies[i] = {m.pose[0], m.pose[1], reach_m(*models[i], m, span_s)};
  }
  Groups groups(n);
  std::vector<bool> grouped(n, false);
  // Sweep along x: pairs whose x-intervals [x - reach, x + reach] overlap are checked.
  std::vector<std::size_t> order(n);
  std::iota(order.begin(), order.end(), 0);
  std::sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) {
    const double ka = bodies[a].x - bodies[a].reach, kb = bodies[b].x - bodies[b].reach;
    return ka < kb || (ka == kb && a < b);
  });
  for (std::size_t u = 0; u < n; ++u) {
    const Body& a = bodies[order[u]];
    for (std::size_t w = u + 1; w < n; ++w) {
      const Body& b = bodies[order[w]];
      if (b.x - b.reach > a.x + a.reach) break;
      if (std::hypot(b.x - a.x, b.y - a.y) < a.reach + b.reach) {
        groups.join(order[u], order[w]);
        grouped[order[u]] = grouped[order[w]] = true;
      }
    }
  }
  const std::size_t elements = world_element_count(world);
  for (std::size_t i = 0; i < n; ++i) {
    if (grouped[i]) continue;
    for (std::size_t e = 0; e < elements; ++e) {
      if (world_proximity(world, e, {bodies[i].x, bodies[i].y}).distance_m < bodies[i].reach) {
        grouped[i] = true;
        break;
      }
    }
  }
  std::vector<std::vector<std::size_t>> result;
  std::vector<std::ptrdiff_t> slot(n, -1);
  for (std::size_t i = 0; i < n; ++i) {
    if (!grouped[i]) continue;
    const std::size_t r = groups.root(i);
    if (slot[r] < 0) {
      slot[r] = static_cast<std::ptrdiff_t>(result.size());
      result.emplace_back();
    }
    result[static_cast<std::size_t>(slot[r])].push_back(i);
  }
  return result;
}

void regroup(ContactIslands& contact, std::span<RobotModel* const> models, std::span<Integrator* const> own, double t_s,
             double sample_dt_s, const ValidSolverOptions& solver) {
  const std::size_t n = models.size();
  std::vector<std::span<const double>> states(n);
  // An island member's own integrator holds the island's state at t_s (hand_back_states).
  for (std::size_t i = 0; i < n; ++i) states[i] = own[i]->x();
  // Nothing within reach for kQuietSamples samples: no island until then. Otherwise the groups of
  // the next sample, and the next regrouping after it.
  std::vector<std::vector<std::size_t>> groups = contact_groups(contact.world, models, states, sample_dt_s, kQuietSamples);
  contact.regroup_after = groups.empty() ? kQuietSamples : 1;
  if (!groups.empty()) groups = contact_groups(contact.world, models, states, sample_dt_s, 1);

  std::vector<Island> next;
  next.reserve(groups.size());
  std::vector<bool> kept(contact.islands.size(), false);
  for (std::vector<std::size_t>& members : groups) {
    const std::ptrdiff_t before = contact.island_of[members.front()];
    if (before >= 0 && contact.islands[static_cast<std::size_t>(before)].members == members &&
        contact.islands[static_cast<std::size_t>(before)].system->watches(
            reachable_pairs(contact.world, models, states, members, sample_dt_s))) {
      kept[static_cast<std::size_t>(before)] = true;
      next.push_back(std::move(contact.islands[static_cast<std::size_t>(before)]));
      continue;
    }
    Island island;
    std::vector<RobotModel*> member_models;
    std::vector<std::span<const double>> member_states;
    double top_speed = 0, smallest_radius = std::numeric_limits<double>::infinity();
    for (std::size_t i : members) {
      member_models.push_back(models[i]);
      member_states.push_back(states[i]);
      const BodyMotion m = models[i]->body_motion(states[i]);
      top_speed = std::max(top_speed, std::hypot(m.vX_m_s, m.vY_m_s));
      smallest_radius = std::min(smallest_radius, models[i]->params().body_radius);
    }
    std::vector<ContactPair> watched =
        reachable_pairs(contact.world, models, states, members, sample_dt_s * static_cast<double>(kWatchSamples));
    island.members = std::move(members);
    island.system = std::make_unique<ContactIsland>(contact.world, member_models, std::move(watched));
    SolverOptions options = solver;
    const double step = kStepPerRadius * smallest_radius / (2 * top_speed + kSlackSpeed_m_s);
    options.max_step_s = options.max_step_s > 0 ? std::min(options.max_step_s, step) : step;
    island.max_step_s = options.max_step_s;
    island.integrator = std::make_unique<Integrator>(*island.system, t_s, island.system->join(member_states, 0.0),
                                                     ValidSolverOptions::check(options));
    island.crossings = std::make_unique<ContactCrossings>(contact.world, *island.system, solver.get());
    island.integrator->set_step_observer(island.crossings.get());
    next.push_back(std::move(island));
  }
  // Islands not kept are gone: their members' own integrators hold their states at t_s already,
  // restarted there (hand_back_states); what they dissipated is kept.
  for (std::size_t k = 0; k < contact.islands.size(); ++k) {
    if (kept[k]) continue;
    const Island& gone = contact.islands[k];
    contact.retired_dissipated_J += gone.integrator->x()[gone.system->dissipated_index()];
  }
  contact.islands = std::move(next);
  std::fill(contact.island_of.begin(), contact.island_of.end(), -1);
  for (std::size_t k = 0; k < contact.islands.size(); ++k) {
    for (std::size_t i : contact.islands[k].members) contact.island_of[i] = static_cast<std::ptrdiff_t>(k);
  }
}

std::vector<ContactChange> contact_changes(ContactIslands& contact, const Island& island, std::span<const double> x,
                                           const std::vector<std::string>& ids, double t_before_s, double t_s) {
  const std::size_t members = island.members.size();
  std::vector<std::vector<std::size_t>> robots(members);
  std::vector<std::vector<std::string>> elements(members);
  for (const Touch& touch : island.system->touches(x)) {
    if (touch.other_robot) {
      robots[touch.robot].push_back(island.members[*touch.other_robot]);
      robots[*touch.other_robot].push_back(island.members[touch.robot]);
    } else {
      elements[touch.robot].push_back(world_element_name(contact.world, touch.element));
    }
  }
  std::vector<ContactChange> changes;
  // `when(key, touching)`: the time of the change, from the overlap function of the member and key.
  auto compare = [&](std::size_t robot, auto& before, auto& now, auto&& name, auto&& when) {
    std::sort(now.begin(), now.end());
    now.erase(std::unique(now.begin(), now.end()), now.end());
    std::size_t a = 0, b = 0;
    while (a < before.size() || b < now.size()) {
      if (b == now.size() || (a < before.size() && before[a] < now[b])) {
        changes.push_back({robot, "separated", name(before[a]), when(before[a], false)});
        ++a;
      } else if (a == before.size() || now[b] < before[a]) {
        changes.push_back({robot, "contact", name(now[b]), when(now[b], true)});
        ++b;
      } else {
        ++a;
        ++b;
      }
    }
    before = std::move(now);
  };
  const ContactCrossings& crossings = *island.crossings;
  for (std::size_t m = 0; m < members; ++m) {
    const std::size_t robot = island.members[m];
    // A robot it touched at the last sample may have been in another island then, but not now:
    // they were apart by the grouping rule's reach, so never touched since. Members only here.
    auto robot_time = [&](std::size_t other, bool touching) {
      const auto it = std::lower_bound(island.members.begin(), island.members.end(), other);
      if (it == island.members.end() || *it != other) return t_s;
      const auto other_member = static_cast<std::size_t>(it - island.members.begin());
      return crossings.crossing_time(crossings.pair_function(m, other_member), touching, t_before_s, t_s);
    };
    auto element_time = [&](const std::string& name, bool touching) {
      const std::optional<std::size_t> f = crossings.element_function(m, name);
      return f ? crossings.crossing_time(*f, touching, t_before_s, t_s) : t_s;
    };
    compare(robot, contact.touching_robots[robot], robots[m], [&](std::size_t other) { return ids[other]; }, robot_time);
    compare(robot, contact.touching_elements[robot], elements[m], [](const std::string& name) { return name; },
            element_time);
  }
  island.crossings->forget_until(t_s);
  return changes;
}

void hand_back_states(ContactIslands& contact, std::span<Integrator* const> own) {
  for (const Island& island : contact.islands) {
    const auto x = island.integrator->x();
    for (std::size_t m = 0; m < island.members.size(); ++m) {
      own[island.members[m]]->reset(island.integrator->t(), island.system->member_state(x, m));
    }
  }
}

void dissolve_all(ContactIslands& contact) {
  for (const Island& island : contact.islands) {
    contact.retired_dissipated_J += island.integrator->x()[island.system->dissipated_index()];
  }
  contact.islands.clear();
  std::fill(contact.island_of.begin(), contact.island_of.end(), -1);
}

ContactCheckpoint save_contact(const ContactIslands& contact) {
  ContactCheckpoint out;
  out.grouped_at = contact.grouped_at;
  out.regroup_after = contact.regroup_after;
  out.retired_dissipated_J = contact.retired_dissipated_J;
  for (const Island& island : contact.islands) {
    const auto x = island.integrator->x();
    out.islands.push_back({island.members,
                           std::vector<double>(x.begin() + static_cast<std::ptrdiff_t>(island.system->contact_offset()), x.end()),
                           island.system->watched_pairs(), island.max_step_s});
  }
  out.touching_robots = contact.touching_robots;
  out.touching_elements = contact.touching_elements;
  return out;
}

void check_contact_checkpoint(const ContactIslands& contact, const ContactCheckpoint& saved) {
  const std::size_t n = contact.island_of.size();
  if (saved.touching_robots.size() != n || saved.touching_elements.size() != n) {
    throw std::invalid_argument("the checkpoint's touching sets are for " + std::to_string(saved.touching_robots.size()) +
                                " robots, the simulation has " + std::to_string(n));
  }
  if (saved.grouped_at < -1 || saved.regroup_after < 1 || saved.regroup_after > kQuietSamples ||
      !std::isfinite(saved.retired_dissipated_J)) {
    throw std::invalid_argument("the checkpoint's regrouping schedule or dissipation is out of range");
  }
  std::vector<std::ptrdiff_t> island_of(n, -1);
  for (std::size_t k = 0; k < saved.islands.size(); ++k) {
    const IslandCheckpoint& island = saved.islands[k];
    const bool finite = std::all_of(island.contact_state.begin(), island.contact_state.end(),
                                    [](double v) { return std::isfinite(v); });
    if (island.members.empty() || island.contact_state.empty() || !finite ||
        !(std::isfinite(island.max_step_s) && island.max_step_s > 0)) {
      throw std::invalid_argument("the checkpoint's island " + std::to_string(k) + " is empty or not finite");
    }
    const std::size_t members = island.members.size(), elements = world_element_count(contact.world);
    for (const ContactPair& p : island.pairs) {
      const bool bad_robot = p.robot >= members || (p.other_robot && (*p.other_robot <= p.robot || *p.other_robot >= members));
      if (bad_robot || (!p.other_robot && p.element >= elements)) {
        throw std::invalid_argument("the checkpoint's island " + std::to_string(k) + " watches a pair it has not");
      }
    }
    for (std::size_t m = 0; m < island.members.size(); ++m) {
      const std::size_t i = island.members[m];
      if (i >= n || island_of[i] >= 0 || (m > 0 && i <= island.members[m - 1])) {
        throw std::invalid_argument("the checkpoint's island " + std::to_string(k) +
                                    " has a member out of range, out of order or in another island");
      }
      island_of[i] = static_cast<std::ptrdiff_t>(k);
    }
  }
  std::vector<std::string> names;
  for (std::size_t e = 0; e < world_element_count(contact.world); ++e) names.push_back(world_element_name(contact.world, e));
  for (std::size_t i = 0; i < n; ++i) {
    for (std::size_t other : saved.touching_robots[i]) {
      if (other >= n || other == i) throw std::invalid_argument("the checkpoint's touching set of robot " + std::to_string(i) + " is out of range");
    }
    for (const std::string& name : saved.touching_elements[i]) {
      if (std::find(names.begin(), names.end(), name) == names.end()) {
        throw std::invalid_argument("the checkpoint names world element '" + name + "', which the world has not");
      }
    }
  }
}

void restore_contact(ContactIslands& contact, const ContactCheckpoint& saved, std::span<RobotModel* const> models,
                     std::span<const std::span<const double>> states, double t_s, const ValidSolverOptions& solver) {
  check_contact_checkpoint(contact, saved);
  contact.islands.clear();
  std::fill(contact.island_of.begin(), contact.island_of.end(), -1);
  for (const IslandCheckpoint& kept : saved.islands) {
    for (std::size_t i : kept.members) contact.island_of[i] = static_cast<std::ptrdiff_t>(contact.islands.size());
    Island island;
    std::vector<RobotModel*> member_models;
    std::vector<std::span<const double>> member_states;
    for (std::size_t i : kept.members) {
      member_models.push_back(models[i]);
      member_states.push_back(states[i]);
    }
    island.members = kept.members;
    island.system = std::make_unique<ContactIsland>(contact.world, member_models, kept.pairs);
    std::vector<double> x = island.system->join(member_states, 0.0);
    const std::size_t offset = island.system->contact_offset();
    if (x.size() - offset != kept.contact_state.size()) {
      throw std::invalid_argument("the checkpoint's island has " + std::to_string(kept.contact_state.size()) +
                                  " contact states, its law " + std::to_string(x.size() - offset));
    }
    std::copy(kept.contact_state.begin(), kept.contact_state.end(), x.begin() + static_cast<std::ptrdiff_t>(offset));
    SolverOptions options = solver;
    options.max_step_s = kept.max_step_s;
    island.max_step_s = kept.max_step_s;
    island.integrator = std::make_unique<Integrator>(*island.system, t_s, x, ValidSolverOptions::check(options));
    // At a sample its crossings are all forgotten, and a restart starts them again from the state
    // (on_restart): a new watcher is the re-initialised one's equal.
    island.crossings = std::make_unique<ContactCrossings>(contact.world, *island.system, solver.get());
    island.integrator->set_step_observer(island.crossings.get());
    contact.islands.push_back(std::move(island));
  }
  contact.grouped_at = saved.grouped_at;
  contact.regroup_after = saved.regroup_after;
  contact.retired_dissipated_J = saved.retired_dissipated_J;
  contact.touching_robots = saved.touching_robots;
  contact.touching_elements = saved.touching_elements;
}

}  // namespace twomr::sim
