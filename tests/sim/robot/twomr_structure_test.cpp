// The TWOMR's bond graph as a structure (docs/model.md "Bond graph"):
// - describe_twomr_bond_graph lists the elements, the bonds with their causality and the states:
//   9 dynamic states in torque drive (6 momenta: m_x, m_y, Iz, 3 motor shafts; 3 pose integrals),
//   12 in voltage drive (+ 3 flux linkages of La), then the 2 energy states; every I in integral
//   causality, every nonlinear friction R fed its flow by its 0-junction;
// - that JSON loads back with bond_graph_from_json, and the loaded graph simulates identically
//   (bit for bit) to the built one;
// - the analytic (forward-mode) Jacobian of the robot matches central differences.
//
// Jacobian tolerance. A central difference with step h has truncation error h^2/6 |f'''| and
// rounding error ~eps |f| / h. The stiffest nonlinearity is the arctan friction, whose slip scale
// is 1/k = 1 mm/s: its third derivative in the slip is ~2 k^2 times the first. We take each column's
// step h_j = 1e-6 of that state's natural size (so the slip moves by well under 1e-6 m/s) and
// compare entry by entry against kJacobianRelTol = 1e-5 of the largest magnitude in the row (the
// scale of that equation's rates), which is ~10^3 above the rounding error of the difference and
// ~10^2 above its truncation error for slips near the steep part of the law, yet a wrong entry
// (a missing chain-rule factor, a sign) is off by O(1) of that scale.
#include <algorithm>
#include <cmath>
#include <map>
#include <set>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "twomr/bondgraph/bond_graph.hpp"
#include "twomr/ode/integrator.hpp"
#include "twomr/robot/robot.hpp"
#include "twomr/robot/twomr_bond_graph.hpp"

namespace twomr::sim {
namespace {

using nlohmann::json;

constexpr double kJacobianRelTol = 1e-5;

SolverOptions TightSolver() {
  SolverOptions options;
  options.rtol = 1e-8;
  options.atol = 1e-10;
  return options;
}

std::string DriveName(const testing::TestParamInfo<Drive>& info) { return to_string(info.param); }

class TwomrBondGraphStructure : public testing::TestWithParam<Drive> {};

TEST_P(TwomrBondGraphStructure, DescribeListsElementsCausalityAndStates) {
  const Drive drive = GetParam();
  const RobotParams params;
  const json j = describe_twomr_bond_graph(drive, params);
  EXPECT_EQ(j.at("format"), "twomr-bond-graph");
  EXPECT_EQ(j.at("version"), 1);
  EXPECT_EQ(j.at("drive"), to_string(drive));

  // Inputs: one source per wheel, a torque or a voltage.
  const std::string input = drive == Drive::torque ? "tau" : "V";
  EXPECT_EQ(j.at("inputs"), json::array({input + "1", input + "2", input + "3"}));

  std::map<std::string, std::string> kind_of;      // element name -> kind
  std::map<std::string, json> element_of;
  std::map<std::string, int> count;                // kind -> number of elements
  for (const json& e : j.at("elements")) {
    kind_of[e.at("name")] = e.at("kind");
    element_of[e.at("name")] = e;
    ++count[e.at("kind")];
  }
  const bool voltage = drive == Drive::voltage;
  // docs/model.md "Bond graph": per wheel a shaft inertia (+ La), B_m, the gear TF, TF:r_w, the two
  // friction resistors, (+ R_a, GY:k_t); the body's two I:m with their R:beta and the MGY; the yaw
  // I:Iz with R:beta_w; the pose's four MTFs and three flow integrators.
  EXPECT_EQ(count["I"], voltage ? 9 : 6);
  EXPECT_EQ(count["R"], voltage ? 15 : 12);
  EXPECT_EQ(count["GY"], voltage ? 3 : 0);
  EXPECT_EQ(count["MGY"], 1);
  EXPECT_EQ(count["MTF"], 4);
  EXPECT_EQ(count["FI"], 3);
  EXPECT_EQ(count["MSe"] + count["Se"], 3);
  EXPECT_EQ(count["C"], 0);
  int friction_resistors = 0;
  for (const auto& [name, e] : element_of) {
    if (e.at("kind") == "R" && e.at("law").at("kind") == "atan") {
      ++friction_resistors;
      EXPECT_EQ(e.at("law").at("sharpness"), params.k_slip) << name;
      const double weight_share_N = params.m * params.g / 3.0;
      const double saturation = e.at("law").at("saturation");
      EXPECT_TRUE(std::abs(saturation - params.mu_w * weight_share_N) < 1e-12 ||
                  std::abs(saturation - params.mu_r * weight_share_N) < 1e-12)
          << name << ": saturation " << saturation << " is neither mu_w N nor mu_r N";
    }
  }
  EXPECT_EQ(friction_resistors, 6);  // wheel and roller direction of each of the three wheels
  // The moving frame's gyrator is modulated by the yaw rate with modulus magnitude m.
  for (const auto& [name, e] : element_of) {
    if (e.at("kind") != "MGY") continue;
    EXPECT_EQ(e.at("modulus").at("source"), "flow") << name;
    EXPECT_DOUBLE_EQ(std::abs(e.at("modulus").at("gain").get<double>()), params.m) << name;
  }

  // Bonds: every one carries a causality naming its two ends.
  std::map<std::string, std::vector<json>> bonds_of;  // element -> its bonds
  for (const json& b : j.at("bonds")) {
    ASSERT_TRUE(b.contains("causality")) << b.dump();
    const json& c = b.at("causality");
    const std::set<std::string> ends = {b.at("from"), b.at("to")};
    EXPECT_EQ((std::set<std::string>{c.at("effort_by"), c.at("flow_by")}), ends) << b.dump();
    bonds_of[b.at("from")].push_back(b);
    bonds_of[b.at("to")].push_back(b);
  }
  for (const auto& [name, kind] : kind_of) {
    if (kind == "I") {
      // Integral causality: the I receives its effort (the junction sets it) and sets the flow.
      ASSERT_EQ(bonds_of[name].size(), 1u) << name;
      const json& c = bonds_of[name][0].at("causality");
      EXPECT_NE(c.at("effort_by"), name) << name << " is in derivative causality";
      EXPECT_EQ(c.at("flow_by"), name) << name;
      EXPECT_EQ(kind_of[c.at("effort_by")], "1") << name << " should sit on a 1-junction";
    }
    if (kind == "R" && element_of[name].at("law").at("kind") == "atan") {
      // The friction laws are e = phi(f): they must be given their flow (the slip) by a 0-junction.
      const json& c = bonds_of[name][0].at("causality");
      EXPECT_EQ(c.at("effort_by"), name) << name;
      EXPECT_EQ(kind_of[c.at("flow_by")], "0") << name << " should take its slip from a 0-junction";
    }
  }

  // States: the momenta of the I elements, the three pose integrals, then the two energy states.
  const json& states = j.at("states");
  int momenta = 0, integrals = 0, energies = 0;
  std::set<std::string> integral_names;
  for (std::size_t n = 0; n < states.size(); ++n) {
    const std::string kind = states[n].at("kind");
    if (kind == "momentum") {
      ++momenta;
      EXPECT_EQ(kind_of[states[n].at("element")], "I");
    } else if (kind == "integral") {
      ++integrals;
      integral_names.insert(states[n].at("element").get<std::string>());
    } else {
      EXPECT_EQ(kind, "energy");
      EXPECT_GE(n, states.size() - 2) << "energy states come last";
      ++energies;
    }
  }
  EXPECT_EQ(momenta + integrals, voltage ? 12 : 9);
  EXPECT_EQ(momenta, voltage ? 9 : 6);
  EXPECT_EQ(integral_names, (std::set<std::string>{"X", "Y", "theta"}));
  EXPECT_EQ(energies, 2);
  EXPECT_EQ(states.size(), make_bond_graph_robot(drive, params)->state_size());
  EXPECT_EQ(states.size(), make_robot_model(ModelKind::bond_graph, drive, params)->state_size());
}

// Integrates a compiled graph through the same piecewise-constant inputs, sample by sample.
std::vector<std::vector<double>> Trajectory(CompiledBondGraph& plan, const std::string& input,
                                            const std::vector<std::pair<double, Vec3>>& steps, double duration_s) {
  const double dt = 0.01;
  std::size_t index[3];
  for (int w = 0; w < 3; ++w) index[w] = plan.input_index(input + std::to_string(w + 1));
  auto apply = [&](const Vec3& v) {
    for (int w = 0; w < 3; ++w) plan.set_input(index[w], v[w]);
  };
  apply(steps.front().second);
  Integrator integrator(plan, 0.0, plan.initial_state(), TightSolver());
  std::vector<std::vector<double>> out;
  std::size_t next = 1;
  for (int k = 1; k <= static_cast<int>(std::llround(duration_s / dt)); ++k) {
    const double t = k * dt;
    while (next < steps.size() && steps[next].first <= t) {
      integrator.advance_to(steps[next].first);
      apply(steps[next++].second);
      integrator.reinit();
    }
    integrator.advance_to(t);
    out.emplace_back(integrator.x().begin(), integrator.x().end());
  }
  return out;
}

TEST_P(TwomrBondGraphStructure, DescribedJsonLoadsBackAndSimulatesIdentically) {
  const Drive drive = GetParam();
  const RobotParams params;
  // Through text, as a client would receive it from model.describe.
  const json described = json::parse(describe_twomr_bond_graph(drive, params).dump());
  EXPECT_NO_THROW(bond_graph_from_json(described))
      << "model.describe's document, as returned, must load back (docs/bondgraph-format.md)";
  // The graph proper (format, elements, bonds with causality, states) must load and simulate as
  // built, whatever is decided about describe's extra top-level fields.
  json graph_only = described;
  graph_only.erase("drive");
  graph_only.erase("operations");
  BondGraph loaded("");
  ASSERT_NO_THROW(loaded = bond_graph_from_json(graph_only));

  const BondGraph built = build_twomr_bond_graph(drive, params);
  // The same graph: saving the loaded one reproduces the built one's document.
  EXPECT_EQ(to_json(loaded), to_json(built));

  CompiledBondGraph from_json(std::move(loaded));
  CompiledBondGraph from_builder(build_twomr_bond_graph(drive, params));
  EXPECT_EQ(from_json.state_names(), from_builder.state_names());
  EXPECT_EQ(from_json.causality(), from_builder.causality());

  const double u = drive == Drive::torque ? 1.0 : 12.0;
  const std::vector<std::pair<double, Vec3>> steps = {{0.0, {0.3 * u, 0.9 * u, -0.4 * u}},
                                                      {0.3071, {-0.5 * u, 0.2 * u, 0.6 * u}}};
  const std::string input = drive == Drive::torque ? "tau" : "V";
  const auto a = Trajectory(from_json, input, steps, 0.6);
  const auto b = Trajectory(from_builder, input, steps, 0.6);
  ASSERT_EQ(a.size(), b.size());
  for (std::size_t k = 0; k < a.size(); ++k) ASSERT_EQ(a[k], b[k]) << "sample " << k + 1;
  // ... and the run did something.
  EXPECT_GT(std::abs(a.back()[from_json.state_index("theta")]), 0.01);
}

// Central differences of the robot's right-hand side, column by column.
std::vector<double> CentralDifferences(RobotModel& robot, std::span<const double> x,
                                       const std::vector<double>& step) {
  const std::size_t n = x.size();
  std::vector<double> jac(n * n), xp(x.begin(), x.end()), fp(n), fm(n);
  for (std::size_t c = 0; c < n; ++c) {
    const double h = step[c];
    xp[c] = x[c] + h;
    robot.rhs(0.0, xp, fp);
    xp[c] = x[c] - h;
    robot.rhs(0.0, xp, fm);
    xp[c] = x[c];
    for (std::size_t r = 0; r < n; ++r) jac[c * n + r] = (fp[r] - fm[r]) / (2 * h);
  }
  return jac;
}

TEST_P(TwomrBondGraphStructure, AnalyticJacobianMatchesCentralDifferences) {
  const Drive drive = GetParam();
  const RobotParams params;
  auto robot = make_robot_model(ModelKind::bond_graph, drive, params);
  ASSERT_TRUE(robot->has_jacobian());
  const std::size_t n = robot->state_size();
  const std::vector<std::string> names = robot->state_names();

  // Non-trivial states: taken from a run (slipping wheels, turning body, theta far from 0), one
  // early in a transient where the slips sit in the steep part of the arctan, and one late.
  const double u = drive == Drive::torque ? 1.0 : 12.0;
  robot->set_input({0.4 * u, -0.9 * u, 0.6 * u});
  std::vector<std::vector<double>> states;
  {
    Integrator integrator(*robot, 0.0, robot->initial_state(Pose{0.2, -0.1, 2.0}), TightSolver());
    for (double t : {0.004, 0.25, 0.8}) {
      integrator.advance_to(t);
      states.emplace_back(integrator.x().begin(), integrator.x().end());
    }
  }

  // Natural sizes: each state's own magnitude, floored so that a state near zero still gets a
  // step that moves the slips by a resolvable but small amount.
  for (const std::vector<double>& x : states) {
    std::vector<double> step(n);
    for (std::size_t c = 0; c < n; ++c) step[c] = 1e-6 * std::max(std::abs(x[c]), 1e-3);
    std::vector<double> analytic(n * n);
    robot->jacobian(0.0, x, analytic);
    const std::vector<double> numeric = CentralDifferences(*robot, x, step);
    for (std::size_t r = 0; r < n; ++r) {
      double row_scale = 0;
      for (std::size_t c = 0; c < n; ++c) row_scale = std::max(row_scale, std::abs(numeric[c * n + r]));
      for (std::size_t c = 0; c < n; ++c) {
        EXPECT_NEAR(analytic[c * n + r], numeric[c * n + r], kJacobianRelTol * row_scale + 1e-12)
            << "d(" << names[r] << ")/d(" << names[c] << ")";
      }
    }
  }
}

INSTANTIATE_TEST_SUITE_P(Twomr, TwomrBondGraphStructure, testing::Values(Drive::torque, Drive::voltage),
                         DriveName);

}  // namespace
}  // namespace twomr::sim
