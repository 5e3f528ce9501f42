// docs/model.md "Contact between bodies": the contact law on robots of both models, integrated as a
// ContactIsland.
//
// - Head-on, ground friction and drag off: the bodies are free, so momentum is conserved through
//   the contact, and the coefficient of restitution is the Hunt-Crossley closed form. With
//   m_eff delta'' = -k delta^n (1 + c delta'), dividing by (1 + c v) and integrating over the
//   contact gives g(v_out) = g(v_in) for g(v) = v - ln(1 + c v)/c, whatever m_eff, k and n: e =
//   -v_out / v_in solves it.
// - Into a wall: the overlap never passes the energy bound (contact_penetration_bound_m) for the
//   largest speed reached and the largest push the wheels' friction can give, (mu_w + mu_r) m g, and
//   the robot stops there. A glancing contact with friction slides all along (the slip keeps its
//   sign), so the tangential impulse is mu times the normal one and the yaw impulse is the lever arm
//   (the radius, within the overlap) times it: Iz d(omega) = r m d(v_t).
// - Energy: sum over the robots of (stored - supplied + dissipated), plus the contacts' stored and
//   dissipated energy, stays at zero to the solver tolerance at every sample. For bond-graph robots
//   the contact's energies are the engine's audit of the contact graph (the C's stored energy, the
//   energy states): its own balance (stored - supplied + dissipated) closes too, and what the
//   bodies supplied it is what the robots' balances miss (the work through the body ports). For
//   Newton-Euler robots they come from the overlaps and the contact's own accumulator.
// - Bond graph and Newton-Euler agree through a collision (commanded robots, friction on), with the
//   bound of twomr_agreement_test (kAgreementFactor (rtol scale + atol)), and the difference
//   shrinks when the tolerance is tightened. The two run the law in two implementations (the
//   engine's contact graph, newton_euler_contact.cpp), so this compares them.
// - An island watches the pairs it is given: its contact graph has one overlap state per pair.
#include <algorithm>
#include <cmath>
#include <memory>
#include <numbers>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "../hunt_crossley_closed_form.hpp"
#include "test_util.hpp"
#include "twomr/bondgraph/bond_graph.hpp"
#include "twomr/robot/contact.hpp"

namespace twomr::sim {
namespace {

using test::kSampleDt;
using test::TightSolver;
using test::RestitutionClosedForm;

constexpr double kHalfPi = std::numbers::pi / 2;

std::size_t StateIndex(const RobotModel& model, const std::string& name) {
  const auto names = model.state_names();
  return static_cast<std::size_t>(std::find(names.begin(), names.end(), name) - names.begin());
}

// A body at pose `pose` moving at world velocity (vX, vY), wheels still.
std::vector<double> MovingState(const RobotModel& model, const Pose& pose, double vX, double vY) {
  std::vector<double> x = model.initial_state(pose);
  const double c = std::cos(pose[2]), s = std::sin(pose[2]);
  if (model.kind() == ModelKind::newton_euler) {
    x[StateIndex(model, "Xdot")] = vX;
    x[StateIndex(model, "Ydot")] = vY;
  } else {
    const double m = model.params().m;
    x[StateIndex(model, "m_x")] = m * (c * vX + s * vY);
    x[StateIndex(model, "m_y")] = m * (-s * vX + c * vY);
  }
  return x;
}

RobotParams FreeBody() {
  RobotParams p;
  p.mu_w = p.mu_r = 1e-12;  // ground friction off (the rules want it positive)
  p.beta_x = p.beta_y = p.beta_w = 0;
  return p;
}

// The island's integrator never steps over a contact: a step covers a small part of a radius.
SolverOptions IslandSolver(SolverOptions options = TightSolver()) {
  options.max_step_s = 1e-3;
  return options;
}

struct Pair {
  World world;
  std::unique_ptr<RobotModel> a, b;
  std::unique_ptr<ContactIsland> island;
  std::unique_ptr<Integrator> integrator;
};

class HeadOn : public testing::TestWithParam<ModelKind> {};

TEST_P(HeadOn, ConservesMomentumAndRestitutionIsHuntCrossleys) {
  Pair p;
  const RobotParams params = FreeBody();
  p.a = make_robot_model(GetParam(), Drive::torque, params);
  p.b = make_robot_model(GetParam(), Drive::torque, params);
  p.island = std::make_unique<ContactIsland>(p.world, std::vector<RobotModel*>{p.a.get(), p.b.get()});
  const double v = 1.0;  // each towards the other (m/s)
  const std::vector<double> xa = MovingState(*p.a, {-0.15, 0, 0}, v, 0);
  const std::vector<double> xb = MovingState(*p.b, {0.15, 0, 0}, -v, 0);
  p.integrator = std::make_unique<Integrator>(*p.island, 0.0, p.island->join({xa, xb}, 0.0), IslandSolver());

  for (int k = 1; k <= 20; ++k) p.integrator->advance_to(k * kSampleDt);
  const auto x = p.integrator->x();
  ASSERT_TRUE(p.island->touches(x).empty()) << "still in contact at the end";
  const BodyMotion ma = p.a->body_motion(p.island->member_state(x, 0));
  const BodyMotion mb = p.b->body_motion(p.island->member_state(x, 1));
  // Momentum: zero before; the ground's 1e-12 friction and the solver are all that can move it.
  EXPECT_NEAR(params.m * (ma.vX_m_s + mb.vX_m_s), 0.0, 1e-6);
  EXPECT_NEAR(ma.vY_m_s, 0.0, 1e-9);
  EXPECT_NEAR(mb.vY_m_s, 0.0, 1e-9);
  const double e = (mb.vX_m_s - ma.vX_m_s) / (2 * v);
  ASSERT_GT(e, 0.0) << "they never met";
  const double expected = RestitutionClosedForm(p.world.contact.damping_s_m, 2 * v);
  EXPECT_GT(expected, 0.5);
  EXPECT_LT(expected, 0.95);
  EXPECT_NEAR(e, expected, 1e-5 * expected) << "closed form " << expected;
}

INSTANTIATE_TEST_SUITE_P(Models, HeadOn, testing::Values(ModelKind::bond_graph, ModelKind::newton_euler),
                         [](const testing::TestParamInfo<ModelKind>& info) {
                           return info.param == ModelKind::bond_graph ? std::string("bond_graph")
                                                                      : std::string("newton_euler");
                         });

class Wall : public testing::TestWithParam<ModelKind> {};

// Driven straight at a wall (torque [0, 1, -1] moves the body along its -y): it sinks in no more
// than the bound and stops against it.
TEST_P(Wall, DrivenRobotStopsWithinThePenetrationBound) {
  World world;
  world.walls.push_back({"south", {-1.0, -0.25}, {1.0, -0.25}});
  const RobotParams params;
  auto robot = make_robot_model(GetParam(), Drive::torque, params);
  ContactIsland island(world, {robot.get()});
  robot->set_input({0, 1, -1});
  Integrator integrator(island, 0.0, island.join({robot->initial_state({0, 0, 0})}, 0.0), IslandSolver());
  double deepest = 0, fastest = 0, y_at_2s = 0;
  for (int k = 1; k <= 300; ++k) {
    integrator.advance_to(k * kSampleDt);
    const BodyMotion m = robot->body_motion(island.member_state(integrator.x(), 0));
    if (k == 200) y_at_2s = m.pose[1];
    fastest = std::max(fastest, std::hypot(m.vX_m_s, m.vY_m_s));
    deepest = std::max(deepest, params.body_radius - (m.pose[1] + 0.25));
  }
  const double push_N = (params.mu_w + params.mu_r) * params.m * params.g;
  const double bound = contact_penetration_bound_m(world.contact, params.m, fastest, push_N);
  EXPECT_GT(deepest, 0.0) << "never reached the wall";
  EXPECT_LE(deepest, bound);
  const BodyMotion end = robot->body_motion(island.member_state(integrator.x(), 0));
  // It rests against the wall: only the contact's lightly damped vibration (a fraction of a
  // millimetre) is left of the motion, however long the wheels push.
  EXPECT_NEAR(end.pose[1], y_at_2s, 5e-4) << "still moving";
  EXPECT_NEAR(end.pose[0], 0.0, 1e-6);
}

// A free body glancing off a wall with friction: Coulomb's impulse ratio and the lever arm.
TEST_P(Wall, GlancingContactTurnsTheRobotAsTheLawSays) {
  World world;
  world.walls.push_back({"south", {-2.0, -0.2}, {2.0, -0.2}});
  const RobotParams params = FreeBody();
  auto robot = make_robot_model(GetParam(), Drive::torque, params);
  ContactIsland island(world, {robot.get()});
  const double vX = 1.0, vY = -0.5;
  Integrator integrator(island, 0.0, island.join({MovingState(*robot, {0, 0, 0}, vX, vY)}, 0.0), IslandSolver());
  for (int k = 1; k <= 40; ++k) integrator.advance_to(k * kSampleDt);
  ASSERT_TRUE(island.touches(integrator.x()).empty());
  const BodyMotion m = robot->body_motion(island.member_state(integrator.x(), 0));
  const double normal_impulse = params.m * (m.vY_m_s - vY), tangential_impulse = params.m * (m.vX_m_s - vX);
  ASSERT_GT(normal_impulse, 0.0);
  EXPECT_LT(tangential_impulse, 0.0);  // friction opposes the sliding
  EXPECT_LT(m.omega_rad_s, 0.0);       // and spins it clockwise, as a ball rolling along +X over a floor
  const double mu = world.contact.friction;
  // atan(k s) with k s >= ~500 all along: within 0.2 % of the Coulomb force.
  EXPECT_NEAR(-tangential_impulse / normal_impulse, mu, 2e-3 * mu);
  // The lever arm is r - overlap/2, the overlap a few millimetres at most.
  const double lever = params.Iz * m.omega_rad_s / tangential_impulse;
  EXPECT_LT(lever, params.body_radius);
  EXPECT_GT(lever, params.body_radius - 0.005);
}

INSTANTIATE_TEST_SUITE_P(Models, Wall, testing::Values(ModelKind::bond_graph, ModelKind::newton_euler),
                         [](const testing::TestParamInfo<ModelKind>& info) {
                           return info.param == ModelKind::bond_graph ? std::string("bond_graph")
                                                                      : std::string("newton_euler");
                         });

// Two robots driven at each other (straight-line torque, each facing the other with its -y), with
// ground friction on, bumping repeatedly, and a wall besides.
struct Collision {
  World world;
  std::unique_ptr<RobotModel> a, b;
  std::unique_ptr<ContactIsland> island;
  std::unique_ptr<Integrator> integrator;

  Collision(ModelKind kind, const SolverOptions& solver) : Collision(kind, kind, solver) {}
  Collision(ModelKind kind_a, ModelKind kind_b, const SolverOptions& solver) {
    world.walls.push_back({"north", {-1, 0.13}, {1, 0.13}});
    a = make_robot_model(kind_a, Drive::torque, RobotParams{});
    b = make_robot_model(kind_b, Drive::torque, RobotParams{});
    a->set_input({0.2, 1, -1});
    b->set_input({0, 1, -0.8});
    island = std::make_unique<ContactIsland>(world, std::vector<RobotModel*>{a.get(), b.get()});
    const std::vector<double> xa = a->initial_state({-0.3, 0, kHalfPi});
    const std::vector<double> xb = b->initial_state({0.3, 0.02, -kHalfPi});
    integrator = std::make_unique<Integrator>(*island, 0.0, island->join({xa, xb}, 0.0), IslandSolver(solver));
  }

  // sum (stored - supplied + dissipated) of the robots, plus the contact's stored and dissipated.
  double EnergyResidual() { return RobotsResidual() + ContactStoredAndDissipated(); }
  double RobotsResidual() {
    const auto x = integrator->x();
    double residual = 0;
    for (std::size_t i = 0; i < 2; ++i) {
      const EnergyState e = island->member(i).observe(integrator->t(), island->member_state(x, i)).energy;
      residual += e.stored_J - e.supplied_J + e.dissipated_J;
    }
    return residual;
  }
  double ContactStoredAndDissipated() {
    const EnergyState c = island->contact_energy(integrator->x());
    return c.stored_J + c.dissipated_J;
  }
};

class ContactEnergy : public testing::TestWithParam<ModelKind> {};

TEST_P(ContactEnergy, BalanceClosesWithTheContactsDissipation) {
  Collision run(GetParam(), TightSolver());
  const bool bond_graph = GetParam() == ModelKind::bond_graph;
  // Bond-graph robots' contact is a graph the engine compiled; Newton-Euler robots' is their own code.
  const CompiledBondGraph* graph = run.island->contact_bond_graph();
  ASSERT_EQ(graph != nullptr, bond_graph);
  if (bond_graph) {
    EXPECT_EQ(run.island->state_names()[run.island->dissipated_index()], "contact.energy.dissipated");
  }
  double scale = 0, worst = 0, worst_contact = 0, worst_ports = 0, contact_dissipated = 0;
  int touching_samples = 0;
  for (int k = 1; k <= 300; ++k) {
    run.integrator->advance_to(k * kSampleDt);
    const auto x = run.integrator->x();
    touching_samples += run.island->touches(x).empty() ? 0 : 1;
    for (std::size_t i = 0; i < 2; ++i) {
      scale = std::max(scale, run.island->member(i).observe(0, run.island->member_state(x, i)).energy.supplied_J);
    }
    const EnergyState contact = run.island->contact_energy(x);
    contact_dissipated = contact.dissipated_J;
    worst = std::max(worst, std::abs(run.EnergyResidual()));
    if (bond_graph) {
      // The engine's audit of the contact graph, and the work through the ports.
      EXPECT_EQ(contact.stored_J, graph->stored_energy(x.subspan(run.island->contact_offset())));
      worst_contact = std::max(worst_contact, std::abs(contact.stored_J - contact.supplied_J + contact.dissipated_J));
      worst_ports = std::max(worst_ports, std::abs(run.RobotsResidual() + contact.supplied_J));
    }
  }
  ASSERT_GT(touching_samples, 10);
  EXPECT_GT(contact_dissipated, 1e-3) << "the contact dissipated nothing: the test would not see the term";
  const SolverOptions solver = TightSolver();
  // As twomr_energy_test: a multiple of the accumulators' tolerance over the run.
  const double bound = 200 * (solver.rtol * scale + 1e3 * solver.atol);
  EXPECT_LT(worst, bound) << "scale " << scale;
  EXPECT_LT(worst_contact, bound);
  EXPECT_LT(worst_ports, bound);
}

INSTANTIATE_TEST_SUITE_P(Models, ContactEnergy, testing::Values(ModelKind::bond_graph, ModelKind::newton_euler),
                         [](const testing::TestParamInfo<ModelKind>& info) {
                           return info.param == ModelKind::bond_graph ? std::string("bond_graph")
                                                                      : std::string("newton_euler");
                         });

// A bond-graph robot meeting a Newton-Euler one: the island runs the contact graph (the engine's
// audit), and the balance over both robots closes as it does for two of a kind.
TEST(ContactEnergyMixed, BalanceClosesWithTheContactGraphsAudit) {
  Collision run(ModelKind::bond_graph, ModelKind::newton_euler, TightSolver());
  ASSERT_NE(run.island->contact_bond_graph(), nullptr);
  double scale = 0, worst = 0, dissipated = 0;
  for (int k = 1; k <= 300; ++k) {
    run.integrator->advance_to(k * kSampleDt);
    const auto x = run.integrator->x();
    for (std::size_t i = 0; i < 2; ++i) {
      scale = std::max(scale, run.island->member(i).observe(0, run.island->member_state(x, i)).energy.supplied_J);
    }
    worst = std::max(worst, std::abs(run.EnergyResidual()));
    dissipated = run.island->contact_energy(x).dissipated_J;
  }
  EXPECT_GT(dissipated, 1e-3);
  const SolverOptions solver = TightSolver();
  EXPECT_LT(worst, 200 * (solver.rtol * scale + 1e3 * solver.atol)) << "scale " << scale;
}

// Largest |BG - NE| of the poses over the run, relative to the agreement bound.
double WorstPoseDisagreement(const SolverOptions& solver, double* scale_out = nullptr) {
  Collision bg(ModelKind::bond_graph, solver), ne(ModelKind::newton_euler, solver);
  double worst = 0, scale = 0;
  for (int k = 1; k <= 300; ++k) {
    bg.integrator->advance_to(k * kSampleDt);
    ne.integrator->advance_to(k * kSampleDt);
    for (std::size_t i = 0; i < 2; ++i) {
      const BodyMotion mb = bg.island->member(i).body_motion(bg.island->member_state(bg.integrator->x(), i));
      const BodyMotion mn = ne.island->member(i).body_motion(ne.island->member_state(ne.integrator->x(), i));
      for (std::size_t q = 0; q < 3; ++q) {
        worst = std::max(worst, std::abs(mb.pose[q] - mn.pose[q]));
        scale = std::max(scale, std::abs(mb.pose[q]));
      }
    }
  }
  if (scale_out) *scale_out = scale;
  return worst;
}

TEST(ContactAgreement, BondGraphAndNewtonEulerAgreeThroughCollisions) {
  const SolverOptions solver = TightSolver();
  double scale = 0;
  const double worst = WorstPoseDisagreement(solver, &scale);
  EXPECT_LT(worst, 200 * (solver.rtol * scale + solver.atol)) << "scale " << scale;
  SolverOptions loose = solver;
  loose.rtol = 1e-6;
  loose.atol = 1e-8;
  const double loose_worst = WorstPoseDisagreement(loose);
  EXPECT_GT(loose_worst, 10 * worst) << "the difference does not shrink with the tolerance: a model differs";
}

TEST(ContactIslandPairs, TheContactGraphHasAStatePerPairWatched) {
  World world;
  world.walls.push_back({"south", {-1.0, -0.25}, {1.0, -0.25}});
  std::vector<std::unique_ptr<RobotModel>> robots;
  std::vector<RobotModel*> members;
  for (int i = 0; i < 3; ++i) {
    robots.push_back(make_robot_model(ModelKind::bond_graph, Drive::torque, RobotParams{}));
    members.push_back(robots.back().get());
  }
  const std::vector<ContactPair> watched = {{0, 1, 0}, {0, std::nullopt, 0}};
  const ContactIsland island(world, members, watched);
  const CompiledBondGraph& graph = *island.contact_bond_graph();
  EXPECT_EQ(graph.state_size(), 2 + 2);  // two overlaps, then the supplied and dissipated energies
  EXPECT_EQ(island.state_size(), 3 * robots[0]->state_size() + 4);
  EXPECT_TRUE(island.watches(watched));
  const std::vector<ContactPair> other = {{1, 2, 0}};
  EXPECT_FALSE(island.watches(other));
  // Every pair of 3 members and every member with the wall: 3 + 3.
  EXPECT_EQ(ContactIsland(world, members).contact_bond_graph()->state_size(), 6 + 2);
  EXPECT_THROW(ContactIsland(world, members, {{0, 3, 0}}), std::invalid_argument);
  EXPECT_THROW(ContactIsland(world, members, {{1, std::nullopt, 1}}), std::invalid_argument);
  // Newton-Euler robots' contact sees every pair, whatever it is told.
  auto a = make_robot_model(ModelKind::newton_euler, Drive::torque, RobotParams{});
  auto b = make_robot_model(ModelKind::newton_euler, Drive::torque, RobotParams{});
  const ContactIsland ne(world, {a.get(), b.get()}, {});
  EXPECT_EQ(ne.contact_bond_graph(), nullptr);
  const std::vector<ContactPair> pair_and_wall = {{0, 1, 0}, {1, std::nullopt, 0}};
  EXPECT_TRUE(ne.watches(pair_and_wall));
}

TEST(ContactLaw, NeverPullsAndDissipates) {
  const ContactLaw law;
  EXPECT_EQ(contact_force(law, 0.0, 1.0, 1.0).normal_N, 0.0);
  EXPECT_EQ(contact_force(law, -1e-3, 1.0, 1.0).normal_N, 0.0);
  for (double rate : {-20.0, -5.0, -1.0, 0.0, 1.0, 5.0}) {
    for (double slip : {-1.0, 0.0, 0.3}) {
      const ContactForce f = contact_force(law, 2e-3, rate, slip);
      EXPECT_GE(f.normal_N, 0.0);
      EXPECT_GE(f.dissipated_W, 0.0) << rate << " " << slip;
      EXPECT_LE(std::abs(f.tangential_N), law.friction * f.normal_N);
    }
  }
  // Stored energy is the integral of the spring part: k delta^(n+1)/(n+1).
  const double d = 3e-3, h = 1e-7;
  EXPECT_NEAR((contact_stored_energy_J(law, d + h) - contact_stored_energy_J(law, d - h)) / (2 * h),
              law.stiffness * std::pow(d, law.exponent), 1e-6 * law.stiffness * std::pow(d, law.exponent));
}

}  // namespace
}  // namespace twomr::sim
