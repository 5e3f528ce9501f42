// Simulation: sample clock, command timing, determinism (splits, threads), roll-back on solver
// failure, validation naming the field, and the scenario files (including bond graph vs
// Newton-Euler agreement, docs/model.md "Properties", property 1).
#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <limits>
#include <optional>
#include <stdexcept>

#include "twomr/scenario/json.hpp"
#include "twomr/scenario/simulation.hpp"
#include "twomr/scenario/thread_pool.hpp"

namespace twomr::sim {
namespace {

Scenario load_scenario(const std::string& name) {
  const std::string path = std::string(TWOMR_SOURCE_DIR) + "/scenarios/" + name + ".json";
  std::ifstream in(path);
  if (!in) throw std::runtime_error("cannot open " + path);
  return parse_scenario(nlohmann::json::parse(in));
}

Scenario with_model(Scenario scenario, ModelKind kind) {
  for (RobotSpec& robot : scenario.config.robots) robot.model = kind;
  return scenario;
}

// Every number of a state or a trajectory (dump() writes doubles so that they read back bit for
// bit, so equal texts are bit-identical results).
nlohmann::json numbers_of(const RobotState& state) {
  const RobotObservation& o = state.obs;
  return nlohmann::json{state.id, state.t_s, o.pose, o.velocity, o.wheel_speed_rad_s, o.current_A, o.slip_m_s,
                        o.energy.stored_J, o.energy.supplied_J, o.energy.dissipated_J};
}

nlohmann::json numbers_of(const Trajectory& t) {
  return nlohmann::json{t.id, t.t_s, t.x_m, t.y_m, t.theta_rad, t.vx_m_s, t.vy_m_s, t.omega_rad_s, t.wheel_speed_rad_s};
}

std::string dump(double t_s, const std::vector<RobotState>& states, const std::vector<Trajectory>& trajectories) {
  nlohmann::json j = nlohmann::json::object();
  j["t"] = t_s;
  for (const RobotState& state : states) j["states"].push_back(numbers_of(state));
  for (const Trajectory& trajectory : trajectories) j["trajectories"].push_back(numbers_of(trajectory));
  return j.dump();
}

std::string dump(const Simulation& sim) { return dump(sim.t(), sim.states(), sim.trajectories()); }

std::string dump(const ScenarioResult& result) {
  return result.name + " " + dump(result.t_s, result.final_states, result.trajectories);
}

RobotSpec ne_robot(const std::string& id, Drive drive = Drive::torque, std::vector<Command> commands = {}) {
  RobotSpec robot;
  robot.id = id;
  robot.model = ModelKind::newton_euler;
  robot.drive = drive;
  robot.commands = std::move(commands);
  return robot;
}

SimulationConfig config_of(std::vector<RobotSpec> robots, double sample_dt = 0.01) {
  SimulationConfig config;
  config.sample_dt_s = sample_dt;
  config.robots = std::move(robots);
  return config;
}

TEST(Simulation, SampleTimesAreExactMultiplesWhateverTheStepSizes) {
  for (double sample_dt : {0.01, 0.003}) {
    Simulation sim(config_of({ne_robot("r", Drive::torque, {{0.0, {0, 1, 1}}})}, sample_dt));
    for (int i = 0; i < 60; ++i) {
      const double before = sim.t();
      const double dt = 0.0137;
      sim.step(dt);
      const double target = before + dt;
      const double boundary = std::round(target / sample_dt) * sample_dt;
      if (std::abs(target - boundary) > 1e-9 * sample_dt) {
        EXPECT_EQ(sim.t(), target) << "a step off the sample grid ends exactly at t + dt";
      } else {
        EXPECT_EQ(sim.t(), boundary) << "t + dt within round-off of a boundary is that boundary";
      }
    }
    const Trajectory tr = sim.trajectory("r");
    ASSERT_EQ(tr.size(), static_cast<std::size_t>(std::floor(sim.t() / sample_dt + 1e-9)) + 1);
    for (std::size_t k = 0; k < tr.size(); ++k) {
      EXPECT_EQ(tr.t_s[k], static_cast<double>(k) * sample_dt) << "sample " << k;
    }
    EXPECT_EQ(sim.next_sample_time(0.0), sample_dt);
    EXPECT_EQ(sim.next_sample_time(7 * sample_dt), 8 * sample_dt);
  }
}

TEST(Simulation, CommandsTakeEffectExactlyAtTheirTimes) {
  const Vec3 push{0, 1, 1};
  Simulation delayed(config_of({ne_robot("r", Drive::torque, {{0.505, push}})}));
  delayed.advance_to(0.505);
  // Zero input from rest is an exact equilibrium: nothing may move before the command.
  const RobotState at_command = delayed.state("r");
  for (std::size_t k = 0; k < 3; ++k) {
    EXPECT_EQ(at_command.obs.pose[k], 0.0);
    EXPECT_EQ(at_command.obs.wheel_speed_rad_s[k], 0.0);
  }
  delayed.advance_to(1.505);
  const Trajectory tr = delayed.trajectory("r");
  EXPECT_EQ(tr.wheel_speed_rad_s[1][50], 0.0);   // t = 0.50
  EXPECT_GT(tr.wheel_speed_rad_s[1][51], 0.1);   // t = 0.51: 5 ms of 1 N m

  // The robot is autonomous, so starting the same push at 0 gives the same motion 0.505 s earlier:
  // two integrations with different step sequences, each accurate to a small multiple of rtol, so
  // they agree to 100 rtol of each quantity's scale over the run (as in the Scenarios tests).
  Simulation immediate(config_of({ne_robot("r", Drive::torque, {{0.0, push}})}));
  immediate.advance_to(1.0);
  const RobotObservation a = delayed.state("r").obs, b = immediate.state("r").obs;
  const Trajectory run = immediate.trajectory("r");
  auto tol = [&](const std::vector<double>& values) {
    double scale = 1;
    for (double v : values) scale = std::max(scale, std::abs(v));
    return 100 * immediate.solver().rtol * scale;
  };
  const std::vector<double>* pose[] = {&run.x_m, &run.y_m, &run.theta_rad};
  const std::vector<double>* velocity[] = {&run.vx_m_s, &run.vy_m_s, &run.omega_rad_s};
  for (std::size_t k = 0; k < 3; ++k) {
    EXPECT_NEAR(a.pose[k], b.pose[k], tol(*pose[k]));
    EXPECT_NEAR(a.velocity[k], b.velocity[k], tol(*velocity[k]));
    EXPECT_NEAR(a.wheel_speed_rad_s[k], b.wheel_speed_rad_s[k], tol(run.wheel_speed_rad_s[k]));
  }
}

TEST(Simulation, CommandCallsAreBitIdenticalToScheduledCommands) {
  const Vec3 u1{0, 1, -1}, u2{0.5, 1, 1}, u3{-1, 0, 0.25};
  Simulation scheduled(config_of({ne_robot("r", Drive::torque, {{0.0, u1}, {0.505, u2}, {1.2, u3}})}));
  scheduled.advance_to(2.0);

  // The same commands given ahead of time through command().
  Simulation ahead(config_of({ne_robot("r", Drive::torque, {{0.0, u1}})}));
  ahead.command("r", 0.505, u2);
  ahead.command("r", 1.2, u3);
  ahead.advance_to(2.0);
  EXPECT_EQ(dump(ahead), dump(scheduled));

  // ... and given at the moment they apply.
  Simulation live(config_of({ne_robot("r")}));
  live.command("r", 0.0, u1);
  live.advance_to(0.505);
  live.command("r", 0.505, u2);
  live.advance_to(1.2);
  live.command("r", live.t(), u3);
  live.advance_to(2.0);
  EXPECT_EQ(dump(live), dump(scheduled));

  // A later command at the same time replaces the earlier one.
  Simulation replaced(config_of({ne_robot("r", Drive::torque, {{0.0, u1}})}));
  replaced.command("r", 0.505, u3);
  replaced.command("r", 0.505, u2);
  replaced.command("r", 1.2, u3);
  replaced.advance_to(2.0);
  EXPECT_EQ(dump(replaced), dump(scheduled));
}

class PerModel : public ::testing::TestWithParam<ModelKind> {};
INSTANTIATE_TEST_SUITE_P(Models, PerModel, ::testing::Values(ModelKind::newton_euler, ModelKind::bond_graph),
                         [](const auto& info) { return info.param == ModelKind::bond_graph ? "bond_graph" : "newton_euler"; });

TEST_P(PerModel, SplittingARunAtSampleBoundariesGivesIdenticalBytes) {
  const Scenario scenario = with_model(load_scenario("multi-robot"), GetParam());
  Simulation whole(scenario.config);
  whole.advance_to(scenario.duration_s);
  const std::string expected = dump(whole);

  Simulation irregular(scenario.config);
  for (int k : {1, 2, 7, 50, 51, 76, 120, 123, 299}) irregular.advance_to(k * 0.01);
  irregular.advance_to(scenario.duration_s);
  EXPECT_EQ(dump(irregular), expected);

  // sim.step(dt) sums t + dt; landing within round-off of a boundary still counts as the boundary.
  Simulation stepped(scenario.config);
  while (stepped.t() < scenario.duration_s - 1e-9) stepped.step(0.01);
  EXPECT_EQ(dump(stepped), expected);
  EXPECT_EQ(stepped.t(), scenario.duration_s);
}

TEST_P(PerModel, SplittingARunAnywhereGivesIdenticalBytes) {
  // Ends of advances are dense output, like the samples: cuts off the sample grid (and long
  // advances spanning many chunks) change nothing either.
  const Scenario scenario = with_model(load_scenario("multi-robot"), GetParam());
  Simulation whole(scenario.config);
  whole.advance_to(scenario.duration_s);
  const std::string expected = dump(whole);

  Simulation irregular(scenario.config);
  for (double t : {0.0031, 0.0032, 0.25, 0.2549, 1.0001, 1.337, 2.9999}) irregular.advance_to(t);
  irregular.advance_to(scenario.duration_s);
  EXPECT_EQ(dump(irregular), expected);

  Simulation small_steps(scenario.config);
  while (small_steps.t() + 0.0037 < scenario.duration_s) small_steps.step(0.0037);
  small_steps.advance_to(scenario.duration_s);
  EXPECT_EQ(dump(small_steps), expected);
}

TEST(Simulation, StepBudgetIsPerSampleIntervalWhateverTheCuts) {
  // solver.max_num_steps counts steps between samples: a run that exceeds it must fail the same
  // way whether it is one advance or many small steps off the sample grid, and one within it
  // must give the same bytes both ways.
  auto config = [](long budget) {
    SimulationConfig c = config_of({ne_robot("r", Drive::voltage, {{0.0, {0, 12, -12}}, {0.255, {12, 0, -12}}})});
    c.solver.max_num_steps = budget;
    return c;
  };
  for (long budget : {3L, 80L, 100L, 500L}) {
    std::string whole_result, cut_result;
    Simulation whole(config(budget));
    try {
      whole.advance_to(0.5);
      whole_result = dump(whole);
    } catch (const SolverError& e) {
      whole_result = "failed at " + std::to_string(e.t_reached_s());
    }
    Simulation cut(config(budget));
    try {
      while (cut.t() + 0.0007 < 0.5) cut.step(0.0007);
      cut.advance_to(0.5);
      cut_result = dump(cut);
    } catch (const SolverError& e) {
      cut_result = "failed at " + std::to_string(e.t_reached_s());
    }
    EXPECT_EQ(cut_result, whole_result) << "max_num_steps " << budget;
    if (budget == 3) {
      EXPECT_EQ(whole_result.rfind("failed", 0), 0u) << "3 steps per 10 ms cannot follow 12 V";
    }
    if (budget == 500) {
      EXPECT_NE(whole_result.rfind("failed", 0), 0u);
    }
  }
}

TEST_P(PerModel, ResultsAreBitIdenticalForAnyThreadCount) {
  const Scenario scenario = with_model(load_scenario("multi-robot"), GetParam());
  ASSERT_GE(scenario.config.robots.size(), 8u);
  const std::string serial = dump(run_scenario(scenario));
  ThreadPool one(1), four(4);
  EXPECT_EQ(dump(run_scenario(scenario, &one)), serial);
  EXPECT_EQ(dump(run_scenario(scenario, &four)), serial);
  // Progress reporting stops the run at sample boundaries only: still the same bytes.
  int calls = 0;
  EXPECT_EQ(dump(run_scenario(scenario, &four, [&](double) { ++calls; })), serial);
  EXPECT_GT(calls, 2);
}

// A robot whose motor driver passes any input (no actuator limit), to reach the solver's failures.
RobotSpec unlimited(RobotSpec robot) {
  robot.params["V_max"] = 1e305;
  robot.params["I_max"] = 1e305;
  return robot;
}

// A voltage of 1e200 V is finite (so accepted) but drives the currents beyond double range within
// the first step: CVODE cannot integrate it.
SimulationConfig failing_config() {
  SimulationConfig config = config_of({ne_robot("calm", Drive::torque, {{0.0, {0, 0.1, -0.1}}}),
                                       unlimited(ne_robot("wild", Drive::voltage, {{0.35, {0, 1e200, 1e200}}}))},
                                      0.1);
  return config;
}

TEST(Simulation, SolverFailureRollsEveryRobotBackToTheLastSample) {
  Simulation sim(failing_config());
  sim.advance_to(0.2);
  const double last_sample = 3 * 0.1;
  try {
    sim.advance_to(1.0);
    FAIL() << "the wild robot cannot be integrated past 0.35 s";
  } catch (const SolverError& e) {
    EXPECT_EQ(e.t_reached_s(), last_sample);
    EXPECT_NE(std::string(e.what()).find("robot 'wild'"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("CV_"), std::string::npos) << e.what();
  }
  EXPECT_EQ(sim.t(), last_sample);
  for (const char* id : {"calm", "wild"}) {
    const Trajectory tr = sim.trajectory(id);
    ASSERT_EQ(tr.size(), 4u) << id;
    EXPECT_EQ(tr.t_s.back(), last_sample);
  }
  // Both robots, the one that failed and the one that did not, are exactly where they were at 0.3.
  Simulation reference(failing_config());
  reference.advance_to(last_sample);
  EXPECT_EQ(dump(sim), dump(reference));

  // Still usable: the same advance fails the same way, and with the bad command replaced it runs.
  EXPECT_THROW(sim.advance_to(1.0), SolverError);
  EXPECT_EQ(dump(sim), dump(reference));
  sim.command("wild", 0.35, {0, 12, 12});
  sim.advance_to(1.0);
  EXPECT_EQ(sim.t(), 1.0);
  EXPECT_EQ(sim.trajectory("wild").size(), 11u);
  EXPECT_GT(std::abs(sim.state("wild").obs.wheel_speed_rad_s[1]), 1.0);
}

TEST(Simulation, SolverFailureManyChunksIntoAnAdvanceRollsBackToTheLastSample) {
  // 35 samples before the failure: several chunks of robot-major integration are complete before
  // the one in which "wild" fails, and every robot must come back to the sample at 0.35 s
  // whatever the number of threads.
  auto config = [] {
    return config_of({ne_robot("calm", Drive::torque, {{0.0, {0, 0.1, -0.1}}}),
                      unlimited(ne_robot("wild", Drive::voltage, {{0.355, {0, 1e200, 1e200}}})),
                      ne_robot("busy", Drive::torque, {{0.1, {1, -1, 0.5}}, {0.9, {0, 0, 0}}})},
                     0.01);
  };
  Simulation reference(config());
  reference.advance_to(0.35);
  for (std::size_t threads : {0u, 1u, 3u}) {
    std::optional<ThreadPool> pool;
    if (threads > 0) pool.emplace(threads);
    Simulation sim(config());
    try {
      sim.advance_to(1.0, pool ? &*pool : nullptr);
      FAIL() << "the wild robot cannot be integrated past 0.355 s";
    } catch (const SolverError& e) {
      EXPECT_EQ(e.t_reached_s(), 35 * 0.01);
      EXPECT_NE(std::string(e.what()).find("robot 'wild'"), std::string::npos) << e.what();
    }
    EXPECT_EQ(sim.t(), 35 * 0.01);
    EXPECT_EQ(sim.trajectory("busy").size(), 36u);
    EXPECT_EQ(dump(sim), dump(reference)) << threads << " threads";
    // Usable afterwards, from the restored states.
    sim.command("wild", 0.355, {0, 1, 1});
    sim.advance_to(0.5, pool ? &*pool : nullptr);
    EXPECT_EQ(sim.t(), 0.5);
    EXPECT_EQ(sim.trajectory("calm").size(), 51u);
  }
}

TEST(Simulation, InputsNearTheDoubleRangeNeverPassSilently) {
  // At 1e300 V the error norm overflows; CVODE may then claim success without taking a step.
  Simulation sim(config_of({unlimited(ne_robot("wild", Drive::voltage, {{0.05, {1e300, 1e300, 1e300}}}))}, 0.1));
  EXPECT_THROW(sim.advance_to(0.5), SolverError);
  EXPECT_EQ(sim.t(), 0.0);
}

void expect_input_error(const SimulationConfig& config, const std::string& field, const std::string& words = "") {
  try {
    Simulation sim(config);
    ADD_FAILURE() << "accepted; expected an error at " << field;
  } catch (const InputError& e) {
    EXPECT_EQ(e.field(), field) << e.what();
    if (!words.empty()) {
      EXPECT_NE(std::string(e.what()).find(words), std::string::npos) << e.what();
    }
  }
}

TEST(Simulation, ValidationNamesTheField) {
  const double nan = std::numeric_limits<double>::quiet_NaN();
  expect_input_error(config_of({ne_robot("r1"), ne_robot("r2"), ne_robot("r1")}), "robots[2].id",
                     "duplicate robot id 'r1'");
  expect_input_error(config_of({ne_robot("")}), "robots[0].id");
  {
    SimulationConfig c = config_of({ne_robot("a"), ne_robot("b")});
    c.robots[1].params["m"] = -9.5;
    expect_input_error(c, "robots[1].params.m", "m");
  }
  {
    SimulationConfig c = config_of({ne_robot("a")});
    c.robots[0].params["mass"] = 9.5;
    expect_input_error(c, "robots[0].params.mass", "unknown robot parameter 'mass' (valid: Bm, I_max, Iz,");
  }
  {
    SimulationConfig c = config_of({ne_robot("a")});
    c.robots[0].preset = "moon";
    expect_input_error(c, "robots[0].preset", "unknown preset 'moon' (valid: paper)");
  }
  expect_input_error(config_of({ne_robot("a", Drive::torque, {{0.0, {0, 1, 1}}, {-0.5, {0, 0, 0}}})}),
                     "robots[0].commands[1].t");
  expect_input_error(config_of({ne_robot("a", Drive::voltage, {{0.0, {0, nan, 1}}})}),
                     "robots[0].commands[0].voltage");
  {
    SimulationConfig c = config_of({ne_robot("a")});
    c.robots[0].pose = {0, nan, 0};
    expect_input_error(c, "robots[0].pose");
  }
  expect_input_error(config_of({ne_robot("a")}, 0.0), "sample_dt", "sample_dt must be finite and > 0 (got 0)");
  expect_input_error(config_of({ne_robot("a")}, -0.01), "sample_dt");
  {
    SimulationConfig c = config_of({ne_robot("a")});
    c.solver.rtol = 0;
    expect_input_error(c, "solver.rtol", "solver.rtol must be finite and > 0 (got 0)");
  }
  {
    SimulationConfig c = config_of({ne_robot("a")});
    c.solver.atol = std::numeric_limits<double>::infinity();
    expect_input_error(c, "solver.atol");
  }
  {
    SimulationConfig c = config_of({ne_robot("a")});
    c.solver.max_step_s = -1;
    expect_input_error(c, "solver.max_step");
  }
}

TEST(Simulation, CommandAndQueryErrors) {
  Simulation sim(config_of({ne_robot("a"), ne_robot("v", Drive::voltage)}));
  sim.advance_to(0.5);
  try {
    sim.command("a", 0.25, {0, 1, 1});
    FAIL();
  } catch (const InputError& e) {
    EXPECT_EQ(e.field(), "at");
    EXPECT_EQ(std::string(e.what()), "command time 0.25 s is before the simulation time 0.5 s");
  }
  try {
    sim.command("v", 0.6, {0, std::nan(""), 1});
    FAIL();
  } catch (const InputError& e) {
    EXPECT_EQ(e.field(), "voltage");
  }
  try {
    sim.command("ghost", 1.0, {0, 0, 0});
    FAIL();
  } catch (const UnknownRobot& e) {
    EXPECT_EQ(e.id(), "ghost");
    EXPECT_EQ(std::string(e.what()), "unknown robot 'ghost' (valid: a, v)");
  }
  try {
    sim.state("A");
    FAIL();
  } catch (const UnknownRobot& e) {
    EXPECT_EQ(std::string(e.what()), "unknown robot 'A' (did you mean 'a'? valid: a, v)");
  }
  EXPECT_THROW(sim.state("ghost"), UnknownRobot);
  EXPECT_THROW(sim.trajectory("ghost"), UnknownRobot);
  EXPECT_THROW(sim.trajectory("a", 0, 0), InputError);
  EXPECT_THROW(sim.advance_to(0.25), InputError);
  EXPECT_EQ(sim.drive("v"), Drive::voltage);
  EXPECT_TRUE(sim.has_robot("a"));
  EXPECT_FALSE(sim.has_robot("ghost"));
  EXPECT_EQ(sim.robot_ids(), (std::vector<std::string>{"a", "v"}));
}

TEST(Simulation, TrajectorySinceAndStride) {
  Simulation sim(config_of({ne_robot("r", Drive::torque, {{0.0, {0, 1, 1}}})}));
  sim.advance_to(1.0);
  const Trajectory all = sim.trajectory("r");
  ASSERT_EQ(all.size(), 101u);
  const Trajectory part = sim.trajectory("r", 0.5, 10);
  ASSERT_EQ(part.size(), 6u);  // 0.5, 0.6, ..., 1.0
  for (std::size_t i = 0; i < part.size(); ++i) {
    EXPECT_EQ(part.t_s[i], all.t_s[50 + 10 * i]);
    EXPECT_EQ(part.x_m[i], all.x_m[50 + 10 * i]);
    EXPECT_EQ(part.wheel_speed_rad_s[2][i], all.wheel_speed_rad_s[2][50 + 10 * i]);
  }
  SimulationConfig lean = config_of({ne_robot("r")});
  lean.record_trajectory = false;
  Simulation no_trajectory(lean);
  no_trajectory.advance_to(0.2);
  EXPECT_EQ(no_trajectory.trajectory("r").size(), 0u);
  EXPECT_EQ(no_trajectory.state("r").t_s, 0.2);
}

// take_trajectories hands over exactly what trajectories() copies, and the simulation records on
// from empty trajectories afterwards, sample times unchanged.
TEST(Simulation, TakenTrajectoriesAreTheRecordedOnes) {
  Simulation sim(config_of({ne_robot("a", Drive::torque, {{0.0, {0, 1, 1}}}), ne_robot("b")}));
  sim.advance_to(0.5);
  sim.advance_to(1.0);
  const std::vector<Trajectory> copied = sim.trajectories();
  const std::vector<Trajectory> taken = sim.take_trajectories();
  ASSERT_EQ(taken.size(), 2u);
  EXPECT_EQ(dump(1.0, {}, taken), dump(1.0, {}, copied));
  EXPECT_EQ(sim.trajectory("a").size(), 0u);
  EXPECT_EQ(sim.trajectory("b").id, "b");
  sim.advance_to(1.1);
  const Trajectory after = sim.trajectory("a");
  ASSERT_EQ(after.size(), 10u);  // 1.01, ..., 1.1
  EXPECT_EQ(after.t_s.front(), 101 * 0.01);
  EXPECT_EQ(after.t_s.back(), 110 * 0.01);
}

// Taken from a window of the latest samples (a ring, copied out rather than moved): the same
// samples trajectories() gives, and the window records on from empty.
TEST(Simulation, TakenTrajectoriesOfAWindowAreItsLatestSamples) {
  Simulation sim(config_of({ne_robot("a", Drive::torque, {{0.0, {0, 1, 1}}}), ne_robot("b")}));
  sim.keep_latest_samples(30);
  sim.advance_to(1.0);
  const std::vector<Trajectory> copied = sim.trajectories();
  ASSERT_EQ(copied[0].size(), 30u);
  const std::vector<Trajectory> taken = sim.take_trajectories();
  EXPECT_EQ(dump(1.0, {}, taken), dump(1.0, {}, copied));
  EXPECT_EQ(sim.trajectory("a").size(), 0u);
  sim.advance_to(1.05);
  const Trajectory after = sim.trajectory("a");
  ASSERT_EQ(after.size(), 5u);  // 1.01, ..., 1.05
  EXPECT_EQ(after.t_s.front(), 101 * 0.01);
}

// docs/model.md "Properties", property 1, on the scenario files that run both models side by side.
TEST(Scenarios, BondGraphAndNewtonEulerAgreeOverTheWholeRun) {
  for (const std::string name : {"paper-straight", "paper-circle", "voltage-drive"}) {
    const Scenario scenario = load_scenario(name);
    const ScenarioResult result = run_scenario(scenario);
    ASSERT_EQ(result.trajectories.size(), 2u);
    const Trajectory& bg = result.trajectories[0];
    const Trajectory& ne = result.trajectories[1];
    ASSERT_EQ(bg.id, "bond-graph");
    ASSERT_EQ(ne.id, "newton-euler");
    ASSERT_EQ(bg.size(), ne.size());
    // Two independent integrations of the same equations, each accurate to a small multiple of
    // rtol: they agree to 100 rtol relative to each quantity's scale over the run.
    const double rtol = scenario.config.solver.rtol;
    auto scale = [](const std::vector<double>& v) {
      double m = 1;
      for (double x : v) m = std::max(m, std::abs(x));
      return m;
    };
    auto check = [&](const std::vector<double>& a, const std::vector<double>& b, const char* what) {
      const double tol = 100 * rtol * scale(a);
      for (std::size_t i = 0; i < a.size(); ++i) {
        ASSERT_NEAR(a[i], b[i], tol) << name << " " << what << " at t = " << bg.t_s[i];
      }
    };
    check(bg.x_m, ne.x_m, "x");
    check(bg.y_m, ne.y_m, "y");
    check(bg.theta_rad, ne.theta_rad, "theta");
    check(bg.vx_m_s, ne.vx_m_s, "vx");
    check(bg.vy_m_s, ne.vy_m_s, "vy");
    check(bg.omega_rad_s, ne.omega_rad_s, "omega");
    for (std::size_t k = 0; k < 3; ++k) check(bg.wheel_speed_rad_s[k], ne.wheel_speed_rad_s[k], "wheel speed");
  }
}

TEST(Scenarios, EveryScenarioFileParsesAndRuns) {
  for (const std::string name : {"paper-straight", "paper-circle", "voltage-drive", "multi-robot"}) {
    const Scenario scenario = load_scenario(name);
    const ScenarioResult result = run_scenario(scenario);
    EXPECT_EQ(result.name, name);
    EXPECT_EQ(result.t_s, scenario.duration_s);
    EXPECT_EQ(result.final_states.size(), scenario.config.robots.size());
    for (const Trajectory& tr : result.trajectories) {
      EXPECT_EQ(tr.size(), static_cast<std::size_t>(std::llround(scenario.duration_s / scenario.config.sample_dt_s)) + 1);
    }
  }
}

// A robot that starts in open loop keeps only the open-loop part of its firmware state per sample
// until its first velocity command; when that command comes in the chunk where another robot fails
// (after the sample the roll-back goes to), the roll-back still finds its whole firmware state at
// that sample, bit for bit.
TEST(Simulation, SolverFailureRollsBackTheFirmwareOfARobotThatJustClosedItsLoop) {
  auto config = [] {
    RobotSpec turn = ne_robot("turn", Drive::voltage, {{0.0, {0, 3, -3}}});
    Command velocity;
    velocity.t_s = 0.345;
    velocity.kind = CommandKind::velocity;
    velocity.value = {0.1, 0, 0.5};
    turn.commands.push_back(velocity);
    return config_of({turn, unlimited(ne_robot("wild", Drive::voltage, {{0.335, {0, 1e200, 1e200}}}))}, 0.01);
  };
  auto firmware = [](const Simulation& sim) {
    const ControlState& c = sim.control_state("turn");
    const Trajectory t = sim.trajectory("turn");
    return nlohmann::json{dump(sim), c.mode == ControlMode::open_loop, c.odometry, c.odometry_wheel_rad_s, c.input,
                          c.target_rad_s, c.next_tick, t.odometry_x_m, t.odometry_y_m, t.odometry_theta_rad}
        .dump();
  };
  Simulation sim(config());
  EXPECT_THROW(sim.advance_to(1.0), SolverError);
  EXPECT_EQ(sim.t(), 33 * 0.01);
  Simulation reference(config());
  reference.advance_to(0.33);
  EXPECT_EQ(firmware(sim), firmware(reference));
  EXPECT_TRUE(sim.control_state("turn").mode == ControlMode::open_loop);

  // Usable afterwards: the velocity command, given after the sample it went back to, is applied
  // again. (The continuation restarts CVODE at 0.33 s, so it is not bit-identical to a run that
  // never failed.)
  sim.command("wild", 0.335, {0, 1, 1});
  sim.advance_to(0.6);
  EXPECT_TRUE(sim.control_state("turn").mode == ControlMode::velocity);
}

// ---- A window of the latest samples (simulations that run for days in bounded memory). ----

std::string dump_trajectories(const std::vector<Trajectory>& trajectories) { return dump(0, {}, trajectories); }

SimulationConfig windowed_config() {
  return config_of({ne_robot("a", Drive::torque, {{0.0, {0, 1, -1}}, {0.237, {1, 0, 0}}}),
                    ne_robot("b", Drive::voltage, {{0.1, {1, 2, 3}}})},
                   0.01);
}

TEST(Simulation, AWindowHoldsTheLatestSamplesBitForBitWhateverTheCuts) {
  Simulation whole(windowed_config());
  whole.advance_to(2.0);
  const std::vector<double> all_t = whole.trajectory("a").t_s;
  ASSERT_EQ(all_t.size(), 201u);
  const std::vector<std::vector<double>> cuts = {{2.0}, {0.013, 0.5, 0.77, 1.3331, 2.0}, {0.3, 0.31, 0.32, 1.999, 2.0}};
  for (const std::size_t window : {1u, 7u, 32u, 50u, 150u, 1000u}) {
    for (const auto& ends : cuts) {
      Simulation sim(windowed_config());
      sim.keep_latest_samples(window);
      for (const double end : ends) {
        sim.advance_to(end);
        // After every advance: at most the window, the latest samples, each as the whole run has it.
        const std::size_t held = sim.trajectory("a").size();
        EXPECT_LE(held, window);
        EXPECT_LE(held, sim.max_samples_held());
        const Trajectory whole_so_far = [&] {
          Simulation reference(windowed_config());
          reference.advance_to(end);
          return reference.trajectory("a");
        }();
        EXPECT_EQ(held, std::min(window, whole_so_far.size())) << window << " at " << end;
        EXPECT_EQ(sim.first_sample_time(), whole_so_far.t_s[whole_so_far.size() - held]);
      }
      const std::size_t held = std::min<std::size_t>(window, all_t.size());
      const double from = all_t[all_t.size() - held];
      EXPECT_EQ(sim.first_sample_time(), from) << window;
      EXPECT_EQ(dump(sim), dump(whole.t(), whole.states(), whole.trajectories(from))) << window;
      // since and stride act on what is held; a since before the window gives it all.
      EXPECT_EQ(dump_trajectories(sim.trajectories(0.0, 3)), dump_trajectories(whole.trajectories(from, 3)));
      EXPECT_EQ(dump_trajectories(sim.trajectories(1.905)), dump_trajectories(whole.trajectories(std::max(from, 1.905))));
    }
  }
}

TEST(Simulation, AWindowChangesNoStateAndGrowsAndShrinks) {
  Simulation whole(windowed_config());
  Simulation sim(windowed_config());
  sim.keep_latest_samples(10);
  EXPECT_EQ(sim.max_samples_held(), 10u + 32u);  // the window and one chunk in flight
  for (int k = 1; k <= 40; ++k) {
    whole.advance_to(0.05 * k);
    sim.advance_to(0.05 * k);
    EXPECT_EQ(dump(sim.t(), sim.states(), {}), dump(whole.t(), whole.states(), {})) << k;
  }
  EXPECT_EQ(sim.trajectory("b").size(), 10u);
  // A larger window keeps what is held and fills up as time goes; a smaller one drops at once.
  sim.keep_latest_samples(25);
  EXPECT_EQ(sim.trajectory("b").size(), 10u);
  sim.advance_to(2.2);
  whole.advance_to(2.2);
  EXPECT_EQ(sim.trajectory("b").size(), 25u);
  sim.keep_latest_samples(4);
  EXPECT_EQ(sim.trajectory("b").size(), 4u);
  EXPECT_EQ(sim.first_sample_time(), whole.trajectory("b").t_s[221 - 4]);
  // Keeping everything again: nothing dropped comes back, nothing new is dropped.
  sim.keep_latest_samples(std::numeric_limits<std::size_t>::max());
  EXPECT_EQ(sim.max_samples_held(), std::numeric_limits<std::size_t>::max());
  sim.advance_to(3.0);
  whole.advance_to(3.0);
  EXPECT_EQ(sim.trajectory("b").size(), 4u + 80u);
  EXPECT_EQ(dump(sim), dump(whole.t(), whole.states(), whole.trajectories(whole.trajectory("b").t_s[221 - 4])));
}

TEST(Simulation, ARollBackInsideAWindowHoldsTheLatestSamplesBeforeTheFailure) {
  // "wild" fails at 0.355 s, inside the chunk after 0.32: the others went on to the chunk's end,
  // past samples that a window of 5 would have dropped, and all come back to the latest 5.
  auto config = [] {
    return config_of({ne_robot("calm", Drive::torque, {{0.0, {0, 0.1, -0.1}}}),
                      unlimited(ne_robot("wild", Drive::voltage, {{0.355, {0, 1e200, 1e200}}})),
                      ne_robot("busy", Drive::torque, {{0.1, {1, -1, 0.5}}, {0.9, {0, 0, 0}}})},
                     0.01);
  };
  Simulation reference(config());
  reference.advance_to(0.35);
  for (std::size_t threads : {0u, 3u}) {
    for (const std::size_t window : {1u, 5u, 40u}) {
      std::optional<ThreadPool> pool;
      if (threads > 0) pool.emplace(threads);
      Simulation sim(config());
      sim.keep_latest_samples(window);
      EXPECT_THROW(sim.advance_to(1.0, pool ? &*pool : nullptr), SolverError);
      EXPECT_EQ(sim.t(), 35 * 0.01);
      const double from = reference.trajectory("busy").t_s[36 - std::min<std::size_t>(window, 36)];
      EXPECT_EQ(sim.first_sample_time(), from);
      EXPECT_EQ(dump(sim), dump(reference.t(), reference.states(), reference.trajectories(from)))
          << threads << " threads, window " << window;
    }
  }
}

}  // namespace
}  // namespace twomr::sim
