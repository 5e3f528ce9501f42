// Any bond graph run from a spec (twomr/scenario/bond_graph_run.hpp, docs/bondgraph-format.md
// "Running a graph"): the graphs of the issue in the exchange format, on each path, against closed
// forms; the sample clock; the energy audit; and the errors of what stays refused.
//
//   Geared inertias   Se:tau -> 1a: I:J1, TF:n -> 1b: I:J2, R:b. J2 takes derivative causality;
//                     f_a(t) = tau/(n^2 b) (1 - exp(-t/T)), T = J/(n^2 b), J = J1 + n^2 J2
//   Parallel C        Sf:i -> 0: C:C1, C:C2, R:R. C2 takes derivative causality;
//                     e(t) = i R (1 - exp(-t/(R (C1 + C2))))
//   Divider           Se:V -> 1: R1, R2 (linear, then R2 = S tanh(k f)): a resistive loop
//
// Tolerances. The graphs are passive, so the global error of a state after `steps` steps is at
// most steps * (rtol * scale + atol) (tests/sim/bondgraph/test_util.hpp); a flow p/J has that over
// J. Dense output is accurate to the same tolerances as the steps. The divider's algebraic
// variable is solved by Newton's method to one weighted tolerance, rtol |f| + atol.
#include <cmath>
#include <cstdint>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "twomr/core/errors.hpp"
#include "twomr/scenario/bond_graph_run.hpp"

namespace twomr::sim {
namespace {

using nlohmann::json;

const double tau = 0.8, J1 = 2e-3, J2 = 5e-2, n = 0.25, b = 0.3;

json GearedGraph() {
  return json::parse(R"({
    "format": "twomr-bond-graph", "version": 1, "name": "geared",
    "inputs": ["tau"],
    "elements": [
      {"name": "motor", "kind": "MSe", "signal": {"source": "input", "name": "tau"}},
      {"name": "shaft_a", "kind": "1"},
      {"name": "J1", "kind": "I", "inertance": 2e-3},
      {"name": "gear", "kind": "TF", "modulus": 0.25},
      {"name": "shaft_b", "kind": "1"},
      {"name": "J2", "kind": "I", "inertance": 5e-2},
      {"name": "bearing", "kind": "R", "law": {"kind": "linear", "resistance": 0.3}}
    ],
    "bonds": [
      {"name": "b_motor", "from": "motor", "to": "shaft_a"},
      {"name": "b_J1", "from": "shaft_a", "to": "J1"},
      {"name": "b_gin", "from": "shaft_a", "to": "gear"},
      {"name": "b_gout", "from": "gear", "to": "shaft_b"},
      {"name": "b_J2", "from": "shaft_b", "to": "J2"},
      {"name": "b_bearing", "from": "shaft_b", "to": "bearing"}
    ]})");
}

json Spec(json graph, double duration, double sample_dt, const std::string& method) {
  json spec = {{"graph", std::move(graph)}, {"duration", duration}, {"sample_dt", sample_dt}};
  spec["solver"] = {{"rtol", 1e-8}, {"atol", 1e-10}, {"method", method}};
  return spec;
}

const BondGraphRunResult::Series& Output(const BondGraphRunResult& r, const std::string& name) {
  for (const auto& s : r.outputs) {
    if (s.name == name) return s;
  }
  throw std::runtime_error("no output " + name);
}

double Bound(std::int64_t steps, double scale) { return static_cast<double>(std::max<std::int64_t>(steps, 1)) * (1e-8 * scale + 1e-10); }

class GearedInertias : public ::testing::TestWithParam<std::string> {};

TEST_P(GearedInertias, MoveAsOneInertiaJ1PlusNSquaredJ2) {
  json spec = Spec(GearedGraph(), 0.5, 0.01, GetParam());
  spec["inputs"] = {{"tau", tau}};
  BondGraphRun run(parse_bond_graph_run(spec));
  const bool ida = GetParam() == "ida";
  EXPECT_EQ(run.solver(), ida ? BondGraphSolver::ida : BondGraphSolver::cvode);
  ASSERT_EQ(run.report().path, ida ? CompileReport::Path::dae : CompileReport::Path::eliminated) << run.report().reason;
  const BondGraphRunResult r = run.run();
  ASSERT_EQ(r.t.size(), 51u);
  const double J = J1 + n * n * J2, T = J / (n * n * b), f_scale = tau / (n * n * b);
  const auto& f_a = Output(r, "b_J1.flow");
  const auto& f_b = Output(r, "b_J2.flow");
  const auto& e_J2 = Output(r, "b_J2.effort");
  for (std::size_t k = 0; k < r.t.size(); ++k) {
    const double t = r.t[k], expected = f_scale * (1 - std::exp(-t / T));
    // The state is J's momentum (eliminated) or J1's (IDA): either way its error over J or J1.
    const double tol = Bound(r.stats.steps, J * f_scale) / J1;
    EXPECT_NEAR(f_a.values[k], expected, tol) << "t = " << t;
    EXPECT_NEAR(f_b.values[k], n * f_a.values[k], 1e-15 * f_scale + tol * n) << "t = " << t;
    // J2's inertial torque J2 df_b/dt, with df_a/dt = (tau - n^2 b f_a)/J.
    const double expected_effort = J2 * n * (tau - n * n * b * expected) / J;
    EXPECT_NEAR(e_J2.values[k], expected_effort, 1e-6 * std::abs(J2 * n * tau / J)) << "t = " << t;
  }
  // The audit: what the motor supplied is stored in both inertias or dissipated in the bearing.
  for (std::size_t k = 0; k < r.t.size(); ++k) {
    EXPECT_NEAR(r.residual_J[k], 0.0, 3 * Bound(r.stats.steps, r.supplied_J.back())) << "t = " << r.t[k];
  }
  EXPECT_GT(r.dissipated_J.back(), 0.0);
  EXPECT_NEAR(r.stored_J.back(), 0.5 * J * f_a.values.back() * f_a.values.back(), 1e-12 + 1e-6 * r.stored_J.back());
  // The causality assigned: J2's bond takes derivative causality (its effort set by J2 itself).
  bool seen = false;
  for (const auto& c : r.causality) {
    if (c.bond != "b_J2") continue;
    seen = true;
    EXPECT_EQ(c.effort_by, "J2");
    EXPECT_EQ(c.flow_by, "shaft_b");
  }
  EXPECT_TRUE(seen);
  const json j = to_json(r);
  EXPECT_EQ(j.at("path"), ida ? "dae" : "eliminated");
  EXPECT_EQ(j.at("solver"), ida ? "ida" : "cvode");
  EXPECT_EQ(j.at("report").at(ida ? "algebraic" : "eliminations").at(0).at("element"), "J2");
}

TEST_P(GearedInertias, SamplesAreDenseOutputThatNeverMovesAStep) {
  // A piecewise input (0.8 N m, then -0.4 N m from 0.25 s): the steps depend on the change and
  // the end only, so sampling every 0.02 s gives every other sample of 0.01 s, bit for bit.
  json fine = Spec(GearedGraph(), 0.5, 0.01, GetParam()), coarse = Spec(GearedGraph(), 0.5, 0.02, GetParam());
  fine["inputs"] = coarse["inputs"] = {{"tau", {{0, tau}, {0.25, -0.5 * tau}}}};
  const BondGraphRunResult a = BondGraphRun(parse_bond_graph_run(fine)).run();
  const BondGraphRunResult c = BondGraphRun(parse_bond_graph_run(coarse)).run();
  ASSERT_EQ(a.t.size(), 51u);
  ASSERT_EQ(c.t.size(), 26u);
  EXPECT_EQ(a.stats.steps, c.stats.steps);
  for (std::size_t k = 0; k < c.t.size(); ++k) {
    for (std::size_t o = 0; o < a.outputs.size(); ++o) {
      EXPECT_EQ(c.outputs[o].values[k], a.outputs[o].values[2 * k]) << a.outputs[o].name << " at t = " << c.t[k];
    }
  }
  // After the change the motor torque is negative: the sample at 0.25 s already sees it.
  const auto& e = Output(a, "b_motor.effort");
  EXPECT_EQ(e.values[24], tau);
  EXPECT_EQ(e.values[25], -0.5 * tau);
  // And the same spec gives the same bytes.
  EXPECT_EQ(to_json(BondGraphRun(parse_bond_graph_run(fine)).run()).dump(), to_json(a).dump());
}

INSTANTIATE_TEST_SUITE_P(Paths, GearedInertias, ::testing::Values("auto", "ida"),
                         [](const auto& info) { return info.param == "auto" ? std::string("eliminated") : std::string("ida"); });

json ParallelCapacitors() {
  return json::parse(R"({
    "format": "twomr-bond-graph", "version": 1, "name": "parallel_c",
    "elements": [
      {"name": "i", "kind": "Sf", "flow": 0.002},
      {"name": "node", "kind": "0"},
      {"name": "C1", "kind": "C", "capacitance": 1e-4},
      {"name": "C2", "kind": "C", "capacitance": 3e-4},
      {"name": "R", "kind": "R", "law": {"kind": "linear", "resistance": 500}}
    ],
    "bonds": [
      {"name": "b_i", "from": "i", "to": "node"},
      {"name": "b_C1", "from": "node", "to": "C1"},
      {"name": "b_C2", "from": "node", "to": "C2"},
      {"name": "b_R", "from": "node", "to": "R"}
    ]})");
}

TEST(BondGraphRun, CapacitorForcedIntoDerivativeCausalityOnBothPaths) {
  const double i = 0.002, C1 = 1e-4, C2 = 3e-4, R = 500, T = R * (C1 + C2);
  for (const std::string method : {"auto", "ida"}) {
    const BondGraphRunResult r = BondGraphRun(parse_bond_graph_run(Spec(ParallelCapacitors(), 0.5, 0.05, method))).run();
    EXPECT_EQ(r.report.path, method == "ida" ? CompileReport::Path::dae : CompileReport::Path::eliminated);
    const auto& e1 = Output(r, "b_C1.effort");
    const auto& e2 = Output(r, "b_C2.effort");
    const auto& f2 = Output(r, "b_C2.flow");
    for (std::size_t k = 0; k < r.t.size(); ++k) {
      const double expected = i * R * (1 - std::exp(-r.t[k] / T));
      const double tol = Bound(r.stats.steps, (C1 + C2) * i * R) / C1;
      EXPECT_NEAR(e1.values[k], expected, tol) << method << " t = " << r.t[k];
      EXPECT_NEAR(e2.values[k], e1.values[k], 1e-15 * i * R) << method;
      // C2 takes its share of the source's flow, C2 de/dt = C2 (i - e/R)/(C1 + C2): e's error
      // times C2/(R (C1 + C2)).
      EXPECT_NEAR(f2.values[k], C2 * i / (C1 + C2) * std::exp(-r.t[k] / T), C2 / T * tol + 1e-15 * i)
          << method << " t = " << r.t[k];
    }
  }
}

json Divider(const json& r2_law) {
  json g = json::parse(R"({
    "format": "twomr-bond-graph", "version": 1, "name": "divider",
    "elements": [
      {"name": "src", "kind": "Se", "effort": 12},
      {"name": "series", "kind": "1"},
      {"name": "R1", "kind": "R", "law": {"kind": "linear", "resistance": 100}}
    ],
    "bonds": [
      {"name": "b_src", "from": "src", "to": "series"},
      {"name": "b_R1", "from": "series", "to": "R1"},
      {"name": "b_R2", "from": "series", "to": "R2"}
    ]})");
  g["elements"].push_back({{"name", "R2"}, {"kind", "R"}, {"law", r2_law}});
  return g;
}

TEST(BondGraphRun, ResistorLoopsAreSolvedOnTheDaePath) {
  const double V = 12, R1 = 100, R2 = 200;
  {
    const BondGraphRunResult r =
        BondGraphRun(parse_bond_graph_run(Spec(Divider({{"kind", "linear"}, {"resistance", R2}}), 1.0, 0.25, "auto"))).run();
    ASSERT_EQ(r.report.path, CompileReport::Path::dae);
    EXPECT_EQ(r.solver, BondGraphSolver::ida);
    ASSERT_EQ(r.report.algebraic.size(), 1u);
    EXPECT_EQ(r.report.algebraic[0].loop, (std::vector<std::string>{"R1", "R2"}));
    EXPECT_EQ(r.report.algebraic[0].junction, "series");
    const double f = V / (R1 + R2), tol = 1e-8 * f + 1e-10;
    for (std::size_t k = 0; k < r.t.size(); ++k) {
      EXPECT_NEAR(Output(r, "b_R1.flow").values[k], f, tol);
      EXPECT_NEAR(Output(r, "b_R2.flow").values[k], f, tol);
      EXPECT_NEAR(Output(r, "b_R1.effort").values[k], R1 * f, R1 * tol);
      EXPECT_NEAR(Output(r, "b_R2.effort").values[k], R2 * f, R2 * tol);
      // Energy balance: what the source supplies, V f t, the resistors dissipate.
      EXPECT_NEAR(r.supplied_J[k], V * f * r.t[k], V * tol * r.t[k] + Bound(r.stats.steps, V * f) * 1e3);
      EXPECT_NEAR(r.residual_J[k], 0.0, 2 * Bound(r.stats.steps, V * f) * 1e3);
    }
  }
  {
    // R2 = S tanh(k f), V = 12: f solves 100 f + 2 tanh(5 f) = 12, by bisection here.
    const double S = 2, k = 5;
    double lo = 0, hi = V / R1;
    for (int i = 0; i < 200; ++i) {
      const double mid = 0.5 * (lo + hi);
      (R1 * mid + S * std::tanh(k * mid) < V ? lo : hi) = mid;
    }
    const double f = 0.5 * (lo + hi), tol = 1e-8 * f + 1e-10;
    const BondGraphRunResult r = BondGraphRun(parse_bond_graph_run(Spec(
        Divider({{"kind", "tanh"}, {"saturation", S}, {"sharpness", k}}), 1.0, 0.5, "auto"))).run();
    ASSERT_EQ(r.report.algebraic.size(), 1u);
    EXPECT_EQ(r.report.algebraic[0].element, "R2");  // the nonlinear law needs its flow: it tears the loop
    for (std::size_t s = 0; s < r.t.size(); ++s) {
      EXPECT_NEAR(Output(r, "R2.flow").values[s], f, tol);
      EXPECT_NEAR(Output(r, "b_R1.flow").values[s], f, tol);
      EXPECT_NEAR(Output(r, "b_R2.effort").values[s], S * std::tanh(k * f), S * k * tol);
      EXPECT_NEAR(r.residual_J[s], 0.0, 2 * Bound(r.stats.steps, V * f) * 1e3);
    }
  }
}

// ---- What is refused, and how. ----

struct Refusal {
  std::string what;
  json spec;
  std::string field;                   // the InputError's field
  std::vector<std::string> mentioned;  // in the message
};

std::string ErrorOf(const json& spec, std::string* field) {
  try {
    BondGraphRun run(parse_bond_graph_run(spec));
  } catch (const InputError& e) {
    *field = e.field();
    return e.what();
  }
  return "";
}

json WithElements(json graph, const std::vector<json>& extra_elements, const std::vector<json>& extra_bonds) {
  for (const json& e : extra_elements) graph["elements"].push_back(e);
  for (const json& b : extra_bonds) graph["bonds"].push_back(b);
  return graph;
}

TEST(BondGraphRun, StructuralErrorsNameTheElementAndTheRemedy) {
  const json geared = GearedGraph();
  auto spec = [](json graph) { return json{{"graph", std::move(graph)}, {"duration", 1.0}}; };
  json unknown_end = geared;
  unknown_end["bonds"][5]["to"] = "bearings";
  json two_bonds = geared;
  two_bonds["bonds"].push_back({{"name", "b_extra"}, {"from", "shaft_b"}, {"to", "J2"}});
  json gear_backwards = geared;
  gear_backwards["bonds"][2] = {{"name", "b_gin"}, {"from", "gear"}, {"to", "shaft_a"}};
  json zero_modulus = geared;
  zero_modulus["elements"][3]["modulus"] = 0;
  json flow_source = ParallelCapacitors();
  // An inertia on the flow source's junction: its flow is the source's, whose derivative the
  // graph does not have.
  flow_source["elements"][1]["kind"] = "1";
  flow_source["elements"][2] = {{"name", "L"}, {"kind", "I"}, {"inertance", 0.1}};
  flow_source["bonds"][1] = {{"name", "b_L"}, {"from", "node"}, {"to", "L"}};
  json two_sources = ParallelCapacitors();
  two_sources = WithElements(two_sources, {{{"name", "v1"}, {"kind", "Se"}, {"effort", 1}}, {{"name", "v2"}, {"kind", "Se"}, {"effort", 2}}},
                             {{{"name", "b_v1"}, {"from", "v1"}, {"to", "node"}}, {{"name", "b_v2"}, {"from", "v2"}, {"to", "node"}}});
  json two_nonlinear = json::parse(R"({
    "format": "twomr-bond-graph", "version": 1, "name": "two_tanh",
    "elements": [
      {"name": "i", "kind": "Sf", "flow": 1},
      {"name": "node", "kind": "0"},
      {"name": "Ra", "kind": "R", "law": {"kind": "tanh", "saturation": 1, "sharpness": 2}},
      {"name": "Rb", "kind": "R", "law": {"kind": "tanh", "saturation": 3, "sharpness": 1}}
    ],
    "bonds": [
      {"name": "b_i", "from": "i", "to": "node"},
      {"name": "b_a", "from": "node", "to": "Ra"},
      {"name": "b_b", "from": "node", "to": "Rb"}
    ]})");
  json tanh_effort_in = json::parse(R"({
    "format": "twomr-bond-graph", "version": 1, "name": "tanh_on_a_voltage",
    "elements": [
      {"name": "v", "kind": "Se", "effort": 1},
      {"name": "node", "kind": "0"},
      {"name": "Rt", "kind": "R", "law": {"kind": "tanh", "saturation": 1, "sharpness": 2}}
    ],
    "bonds": [
      {"name": "b_v", "from": "v", "to": "node"},
      {"name": "b_t", "from": "node", "to": "Rt"}
    ]})");
  json cvode_on_a_loop = Spec(Divider({{"kind", "linear"}, {"resistance", 200}}), 1.0, 0.1, "cvode");
  const std::vector<Refusal> refusals = {
      {"a bond to a missing element", spec(unknown_end), "graph.bonds.b_bearing.to", {"bearings", "bearing"}},
      {"a one-port with two bonds", spec(two_bonds), "graph.elements.J2.bonds", {"J2", "exactly one"}},
      {"a two-port's bond in the wrong direction", spec(gear_backwards), "graph.elements.gear.bonds",
       {"gear", "one bond pointing in and one pointing out"}},
      {"a transformer of modulus 0", spec(zero_modulus), "graph.elements.gear.modulus", {"gear"}},
      {"storage fixed by a source", spec(flow_source), "", {"'L'", "'i'", "node", "To make the graph solvable"}},
      {"two sources on one junction", spec(two_sources), "", {"v1", "v2", "node", "To make the graph solvable"}},
      {"two nonlinear resistors in parallel", spec(two_nonlinear), "", {"Ra", "Rb", "node", "To make the graph solvable"}},
      {"a nonlinear resistor on an effort source", spec(tanh_effort_in), "", {"Rt", "node", "To make the graph solvable"}},
      {"cvode on the DAE path", cvode_on_a_loop, "solver.method", {"cvode", "ida", "divider"}},
  };
  for (const Refusal& c : refusals) {
    std::string field;
    const std::string message = ErrorOf(c.spec, &field);
    ASSERT_FALSE(message.empty()) << c.what << ": accepted";
    if (!c.field.empty()) {
      EXPECT_EQ(field, c.field) << c.what << ": " << message;
    } else {
      EXPECT_EQ(field.rfind("graph", 0), 0u) << c.what << ": field " << field << ": " << message;
    }
    for (const std::string& word : c.mentioned) {
      EXPECT_NE(message.find(word), std::string::npos) << c.what << ": '" << word << "' missing from: " << message;
    }
  }
}

TEST(BondGraphRun, SpecErrorsNameTheField) {
  struct Case {
    json spec;
    std::string field, mentioned;
  };
  auto with = [](const char* key, json value) {
    json s = Spec(GearedGraph(), 1.0, 0.1, "auto");
    s[key] = std::move(value);
    return s;
  };
  json no_duration = Spec(GearedGraph(), 1.0, 0.1, "auto");
  no_duration.erase("duration");
  json bad_method = Spec(GearedGraph(), 1.0, 0.1, "auto");
  bad_method["solver"]["method"] = "rk4";
  json bad_rtol = Spec(GearedGraph(), 1.0, 0.1, "auto");
  bad_rtol["solver"]["rtol"] = -1;
  const std::vector<Case> cases = {
      {no_duration, "duration", "duration"},
      {with("duration", 0), "duration", "> 0"},
      {with("sample_dt", -0.1), "sample_dt", "> 0"},
      {with("durration", 1), "durration", "duration"},
      {with("inputs", {{"tua", 1}}), "inputs.tua", "tau"},
      {with("inputs", {{"tau", {{0, 1}, {0, 2}}}}), "inputs.tau[1][0]", "increase"},
      {with("inputs", {{"tau", {{-1, 1}}}}), "inputs.tau[0][0]", ">= 0"},
      {with("inputs", {{"tau", "high"}}), "inputs.tau", "[t, value]"},
      {with("outputs", {{{"state", "J3"}}}), "outputs[0].state", "J1"},
      {with("outputs", {{{"state", "J2"}}}), "outputs[0].state", "eliminated onto 'J1'"},
      {with("outputs", {{{"flow", "b_J3"}}}), "outputs[0].flow", "b_J2"},
      {with("outputs", {{{"flow", "b_J1"}, {"effort", "b_J1"}}}), "outputs[0]", "exactly one"},
      {with("outputs", json::array()), "outputs", "at least one"},
      {bad_method, "solver.method", "ida"},
      {bad_rtol, "solver.rtol", "rtol"},
  };
  for (const Case& c : cases) {
    std::string field;
    const std::string message = ErrorOf(c.spec, &field);
    EXPECT_EQ(field, c.field) << c.spec.dump() << ": " << message;
    EXPECT_NE(message.find(c.mentioned), std::string::npos) << c.field << ": " << message;
  }
}

TEST(BondGraphRun, SampleTimes) {
  EXPECT_EQ(bond_graph_sample_times(0.3, 0.1).size(), 4u);  // 0.3 / 0.1 is 2.9999999999999996
  const std::vector<double> t = bond_graph_sample_times(0.25, 0.1);
  EXPECT_EQ(t, (std::vector<double>{0.0, 0.1, 0.2, 0.25}));
}

}  // namespace
}  // namespace twomr::sim
