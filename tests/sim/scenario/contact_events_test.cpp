// docs/model.md "Events": a contact or separated event carries the time the overlap crossed zero,
// found between two samples on the island integrator's dense output.
//
// - Two free bodies (ground friction and drag off) coasting at each other at v each meet when
//   their centres are 2 r apart: t* = (d0 - 2 r) / (2 v), and one coasting into a wall touches it
//   at t* = (x_w - r - x0) / v. The event is within 2 eps_g / |dg/dt| of t*: eps_g (the sum over
//   the bodies of hypot(rtol |X| + atol, rtol |Y| + atol), what CVODE lets a centre be wrong by)
//   once for the dense output and once for the bisection's bracket (contact_times.hpp).
// - After the bounce the bodies coast again, so the gap grows linearly: extrapolating it from a
//   later sample back to zero gives the separation time, within the same bound.
// - Events are in time order, the same bytes on 1 and 2 threads and however the run is cut (cuts
//   between a contact's time and the sample that finds it included), and the list only ever grows
//   at its end, so the events seen after any advance are a prefix of the final list.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "twomr/robot/robot.hpp"
#include "twomr/scenario/simulation.hpp"
#include "twomr/scenario/thread_pool.hpp"

namespace twomr::sim {
namespace {

constexpr double kSampleDt = 0.01;

std::map<std::string, double> free_body() {
  // Ground friction off (the rules want it positive) and no drag: nothing but contact acts.
  return {{"mu_w", 1e-12}, {"mu_r", 1e-12}, {"beta_x", 0.0}, {"beta_y", 0.0}, {"beta_w", 0.0}};
}

RobotSpec coasting_robot(const std::string& id, double x_m, ModelKind model) {
  RobotSpec spec;
  spec.id = id;
  spec.pose = {x_m, 0, 0};
  spec.model = model;
  spec.params = free_body();
  return spec;
}

// Gives each robot (heading 0, wheels still) the world velocity (vX, 0) at t = 0, through a
// checkpoint restored before the first advance.
void set_speeds(Simulation& sim, const std::vector<double>& vX_m_s) {
  SimulationCheckpoint start = sim.checkpoint();
  for (std::size_t i = 0; i < vX_m_s.size(); ++i) {
    const RobotSpec& spec = sim.robot_spec(sim.robot_ids()[i]);
    const auto model = make_robot_model(spec.model, spec.drive, resolve_params(spec));
    const std::vector<std::string> names = model->state_names();
    auto index = [&](const std::string& name) {
      const auto it = std::find(names.begin(), names.end(), name);
      EXPECT_NE(it, names.end()) << name;
      return static_cast<std::size_t>(it - names.begin());
    };
    std::vector<double>& x = start.robots[i].x;
    if (spec.model == ModelKind::newton_euler) {
      x[index("Xdot")] = vX_m_s[i];
    } else {
      x[index("m_x")] = model->params().m * vX_m_s[i];  // heading 0: body x is world X
    }
  }
  sim.restore(start);
}

double centre_error(const SolverOptions& solver, double X_m, double Y_m) {
  return std::hypot(solver.rtol * std::abs(X_m) + solver.atol, solver.rtol * std::abs(Y_m) + solver.atol);
}

std::vector<SimEvent> events_of(const Simulation& sim, const std::string& robot) {
  std::vector<SimEvent> out;
  for (const SimEvent& e : sim.events()) {
    if (e.robot == robot) out.push_back(e);
  }
  return out;
}

// Exact bytes of the events and the trajectories.
std::string dump(const Simulation& sim) {
  std::string out;
  char buffer[64];
  for (const SimEvent& e : sim.events()) {
    std::snprintf(buffer, sizeof buffer, "%a ", e.t_s);
    out += buffer + e.robot + " " + e.event + " " + e.with.value_or("") + "\n";
  }
  for (const Trajectory& t : sim.trajectories()) {
    for (std::size_t k = 0; k < t.size(); ++k) {
      std::snprintf(buffer, sizeof buffer, "%a %a %a\n", t.x_m[k], t.y_m[k], t.vx_m_s[k]);
      out += buffer;
    }
  }
  return out;
}

SimulationConfig head_on(ModelKind model, double d0_m) {
  SimulationConfig config;
  config.sample_dt_s = kSampleDt;
  config.world = World{};  // no elements: the law between the robots only
  config.robots = {coasting_robot("a", -d0_m / 2, model), coasting_robot("b", d0_m / 2, model)};
  return config;
}

class ContactEvents : public testing::TestWithParam<ModelKind> {};

TEST_P(ContactEvents, HeadOnContactAndSeparationAtTheOverlapsZero) {
  const double d0 = 0.5234, v = 1.0;  // contact at 0.16170 s, well inside a sample interval
  Simulation sim(head_on(GetParam(), d0));
  set_speeds(sim, {v, -v});
  sim.advance_to(0.6);
  const RobotParams params;
  const double r = params.body_radius;
  const SolverOptions& solver = sim.solver();

  const std::vector<SimEvent> a = events_of(sim, "a"), b = events_of(sim, "b");
  ASSERT_EQ(a.size(), 2u);
  ASSERT_EQ(b.size(), 2u);
  EXPECT_EQ(a[0].event, "contact");
  EXPECT_EQ(a[1].event, "separated");
  EXPECT_EQ(a[0].with, std::optional<std::string>("b"));
  EXPECT_EQ(a[0].t_s, b[0].t_s);
  EXPECT_EQ(a[1].t_s, b[1].t_s);

  // Contact: the centres are at -r and +r.
  const double t_contact = (d0 - 2 * r) / (2 * v);
  const double bound_contact = 2 * (2 * centre_error(solver, r, 0)) / (2 * v);
  EXPECT_NEAR(a[0].t_s, t_contact, bound_contact);
  const double k_contact = std::ceil(t_contact / kSampleDt) * kSampleDt;
  EXPECT_GT(k_contact - a[0].t_s, 100 * bound_contact) << "not the sample's time";

  // Separation: from a sample after it, coasting back to a gap of zero.
  const Trajectory ta = sim.trajectory("a"), tb = sim.trajectory("b");
  const std::size_t k = ta.size() - 1;
  const double gap = (tb.x_m[k] - ta.x_m[k]) - 2 * r;
  const double speed_apart = tb.vx_m_s[k] - ta.vx_m_s[k];
  ASSERT_GT(speed_apart, 0.5 * v) << "a restitution near Hunt-Crossley's, not a stop";
  const double t_apart = ta.t_s[k] - gap / speed_apart;
  const double bound_apart = 2 * (2 * centre_error(solver, r, 0)) / speed_apart;
  EXPECT_NEAR(a[1].t_s, t_apart, bound_apart);
  EXPECT_GT(a[1].t_s, a[0].t_s);
  // The samples around each event agree with it.
  auto overlap_at = [&](double t) {
    const auto j = static_cast<std::size_t>(std::llround(t / kSampleDt));
    return 2 * r - (tb.x_m[j] - ta.x_m[j]);
  };
  EXPECT_LE(overlap_at(std::floor(a[0].t_s / kSampleDt) * kSampleDt), 0.0);
  EXPECT_GT(overlap_at(std::ceil(a[0].t_s / kSampleDt) * kSampleDt), 0.0);
  EXPECT_GT(overlap_at(std::floor(a[1].t_s / kSampleDt) * kSampleDt), 0.0);
  EXPECT_LE(overlap_at(std::ceil(a[1].t_s / kSampleDt) * kSampleDt), 0.0);
}

TEST_P(ContactEvents, CoastingIntoAWallTouchesItWhenTheGapCloses) {
  const double x0 = 0.0, x_wall = 0.4567, v = 0.8;
  SimulationConfig config;
  config.sample_dt_s = kSampleDt;
  World world;
  world.walls.push_back({"east", {x_wall, -1}, {x_wall, 1}});
  config.world = world;
  config.robots = {coasting_robot("a", x0, GetParam())};
  Simulation sim(config);
  set_speeds(sim, {v});
  sim.advance_to(0.6);
  const RobotParams params;
  const std::vector<SimEvent> events = events_of(sim, "a");
  ASSERT_GE(events.size(), 1u);
  EXPECT_EQ(events[0].event, "contact");
  EXPECT_EQ(events[0].with, std::optional<std::string>("east"));
  const double t_contact = (x_wall - params.body_radius - x0) / v;
  const double bound = 2 * centre_error(sim.solver(), x_wall - params.body_radius, 0) / v;
  EXPECT_NEAR(events[0].t_s, t_contact, bound);
  EXPECT_GT(std::ceil(t_contact / kSampleDt) * kSampleDt - events[0].t_s, 100 * bound) << "not the sample's time";
}

INSTANTIATE_TEST_SUITE_P(Models, ContactEvents, testing::Values(ModelKind::bond_graph, ModelKind::newton_euler),
                         [](const testing::TestParamInfo<ModelKind>& info) {
                           return info.param == ModelKind::bond_graph ? std::string("bond_graph")
                                                                      : std::string("newton_euler");
                         });

TEST(ContactEventOrder, SameBytesOnAnyThreadsAndCutAndTheListOnlyGrows) {
  const double d0 = 0.5234, v = 1.0;
  // Several bounces: a third robot behind b, and walls that send them back.
  SimulationConfig config = head_on(ModelKind::bond_graph, d0);
  config.robots.push_back(coasting_robot("c", d0 / 2 + 0.35, ModelKind::newton_euler));
  config.world->walls.push_back({"west", {-0.9, -1}, {-0.9, 1}});
  config.world->walls.push_back({"east", {1.2, -1}, {1.2, 1}});
  const double end_s = 1.5;

  Simulation whole(config);
  set_speeds(whole, {v, -v, -0.3});
  whole.advance_to(end_s);
  const std::vector<SimEvent>& all = whole.events();
  ASSERT_GE(all.size(), 8u) << "too few contacts to test the order";
  EXPECT_TRUE(std::is_sorted(all.begin(), all.end(), [](const SimEvent& x, const SimEvent& y) { return x.t_s < y.t_s; }));

  // Cuts that fall between the first contact's time (0.1617 s) and the sample that finds it,
  // others on samples, others anywhere; on two threads.
  ThreadPool pool(2);
  Simulation cut(config);
  set_speeds(cut, {v, -v, -0.3});
  std::vector<double> cuts = {0.1605, 0.1617, 0.1619, 0.165, 0.17, 0.2437};
  for (double t = 0.3; t < end_s; t += 0.0731) cuts.push_back(t);
  cuts.push_back(end_s);
  for (double t : cuts) {
    cut.advance_to(t, &pool);
    const std::vector<SimEvent>& so_far = cut.events();
    ASSERT_LE(so_far.size(), all.size());
    for (std::size_t i = 0; i < so_far.size(); ++i) {
      ASSERT_EQ(so_far[i].t_s, all[i].t_s) << "after the advance to " << t << ", event " << i;
      ASSERT_EQ(so_far[i].robot, all[i].robot);
      ASSERT_EQ(so_far[i].event, all[i].event);
    }
  }
  EXPECT_EQ(dump(whole), dump(cut));
}

}  // namespace
}  // namespace twomr::sim
