// The bond-graph exchange format (docs/bondgraph-format.md): load/save round trips that keep both
// the graph and its simulation bit for bit, saved causality and states, and the rejection of
// malformed models with an InputError naming the element or field at fault.
#include <cstring>
#include <fstream>
#include <functional>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "twomr/bondgraph/bond_graph.hpp"
#include "twomr/ode/integrator.hpp"

namespace twomr::sim {
namespace {

using nlohmann::json;

::testing::AssertionResult Mentions(const std::string& field, const std::string& part) {
  if (field.find(part) != std::string::npos) return ::testing::AssertionSuccess();
  return ::testing::AssertionFailure() << "field '" << field << "' does not mention '" << part << "'";
}

json ReadFixture(const std::string& name) {
  const std::string path = std::string(TWOMR_SOURCE_DIR) + "/tests/sim/bondgraph/data/" + name;
  std::ifstream in(path);
  EXPECT_TRUE(in.good()) << path;
  return json::parse(in);
}

// The fixture tests/sim/bondgraph/data/bond_graph_all_kinds.json, built with the C++ API.
BondGraph BuildAllKinds() {
  BondGraph g("all_kinds");
  g.add_input("u");
  Signal gy_modulus = Signal::flow("b_L", 0.3);
  gy_modulus.offset = 0.9;
  Signal leak = Signal::time(0.2);
  leak.function = Signal::Function::sin;
  g.mse("drive", Signal::input("u")).one("j_i").i("L", 0.8, 0.1).r("Ra", 0.5).mgy("motor", gy_modulus)
      .one("j_w").i("J", 1.2).r("fric", ResistorLaw::atan(0.6, 4.0)).fi("angle", 0.3)
      .mtf("crank", Signal::state("angle", Signal::Function::cos, 1.5)).zero("j_x").c("spring", 0.7, -0.2)
      .r("damp", 2.0);
  g.sf("pump", 0.4).msf("leak", leak).zero("j_p").c("tank", 1.1, 0.5).tf("valve_tf", 2.0).one("j_q")
      .i("pipe", 0.6).r("valve", ResistorLaw::tanh(0.8, 1.5)).gy("pipe_gy", 0.5).one("j_r")
      .i("rotor", 0.9, -0.4).se("bias", 0.25);
  g.bond("b_drive", "drive", "j_i").bond("b_L", "j_i", "L").bond("b_Ra", "j_i", "Ra")
      .bond("b_motor_in", "j_i", "motor").bond("b_motor_out", "motor", "j_w").bond("b_J", "j_w", "J")
      .bond("b_fric", "j_w", "fric").bond("b_angle", "j_w", "angle").bond("b_crank_in", "j_w", "crank")
      .bond("b_crank_out", "crank", "j_x").bond("b_spring", "j_x", "spring").bond("b_damp", "j_x", "damp");
  g.bond("b_pump", "pump", "j_p").bond("b_leak", "leak", "j_p").bond("b_tank", "j_p", "tank")
      .bond("b_valve_in", "j_p", "valve_tf").bond("b_valve_out", "valve_tf", "j_q")
      .bond("b_pipe", "j_q", "pipe").bond("b_valve", "j_q", "valve").bond("b_pipe_gy_in", "j_q", "pipe_gy")
      .bond("b_pipe_gy_out", "pipe_gy", "j_r").bond("b_rotor", "j_r", "rotor").bond("b_bias", "bias", "j_r");
  return g;
}

// Simulates a graph for 3 s with u = 1 and returns the state at each of 30 samples.
std::vector<std::vector<double>> Simulate(const BondGraph& g) {
  CompiledBondGraph sys(g);
  sys.set_input(sys.input_index("u"), 1.0);
  SolverOptions options;
  options.rtol = 1e-8;
  options.atol = 1e-10;
  Integrator integrator(sys, 0.0, sys.initial_state(), options);
  std::vector<std::vector<double>> samples;
  for (int k = 1; k <= 30; ++k) {
    integrator.advance_to(0.1 * k);
    samples.emplace_back(integrator.x().begin(), integrator.x().end());
  }
  return samples;
}

bool BitIdentical(const std::vector<double>& a, const std::vector<double>& b) {
  return a.size() == b.size() && std::memcmp(a.data(), b.data(), a.size() * sizeof(double)) == 0;
}

TEST(BondGraphJson, LoadsEveryElementKind) {
  const BondGraph g = bond_graph_from_json(ReadFixture("bond_graph_all_kinds.json"));
  EXPECT_EQ(g.name(), "all_kinds");
  EXPECT_EQ(g.inputs(), std::vector<std::string>{"u"});
  std::set<ElementKind> kinds;
  for (const Element& e : g.elements()) kinds.insert(e.kind);
  EXPECT_EQ(kinds.size(), 14u) << "the fixture covers every kind";
  EXPECT_EQ(g.element("tank").kind, ElementKind::C);
  EXPECT_EQ(g.element("tank").value, 1.1);
  EXPECT_EQ(g.element("tank").initial, 0.5);
  EXPECT_EQ(g.element("pump").value, 0.4);
  EXPECT_EQ(g.element("valve_tf").value, 2.0);
  EXPECT_EQ(g.element("fric").law.kind, ResistorLaw::Kind::atan);
  EXPECT_EQ(g.element("fric").law.saturation, 0.6);
  EXPECT_EQ(g.element("fric").law.sharpness, 4.0);
  const Signal& modulus = g.element("motor").signal;
  EXPECT_EQ(modulus.source, Signal::Source::flow);
  EXPECT_EQ(modulus.name, "b_L");
  EXPECT_EQ(modulus.function, Signal::Function::linear);  // the default
  EXPECT_EQ(modulus.gain, 0.3);
  EXPECT_EQ(modulus.offset, 0.9);
  EXPECT_EQ(g.element("crank").signal.function, Signal::Function::cos);
  EXPECT_EQ(g.element("leak").signal.source, Signal::Source::time);
  const std::size_t tank = g.element_index("tank").value();
  ASSERT_EQ(g.bonds_of(tank).size(), 1u);
  EXPECT_EQ(g.bonds()[g.bonds_of(tank)[0]].name, "b_tank");
  EXPECT_NO_THROW(g.validate());
}

TEST(BondGraphJson, SavedGraphLoadsBackToTheSameGraph) {
  const BondGraph g1 = bond_graph_from_json(ReadFixture("bond_graph_all_kinds.json"));
  const json j1 = to_json(g1);
  const BondGraph g2 = bond_graph_from_json(j1);
  const json j2 = to_json(g2);
  EXPECT_EQ(j1, j2);
  // Through text, as a file would go: doubles must survive printing.
  const json j3 = to_json(bond_graph_from_json(json::parse(j1.dump())));
  EXPECT_EQ(j1, j3);
  // The file means what the C++ API means.
  EXPECT_EQ(to_json(BuildAllKinds()), j1);
  EXPECT_EQ(j1.at("format"), "twomr-bond-graph");
  EXPECT_EQ(j1.at("version"), 1);
}

TEST(BondGraphJson, SavedGraphSimulatesBitIdentically) {
  const BondGraph g1 = bond_graph_from_json(ReadFixture("bond_graph_all_kinds.json"));
  const BondGraph g2 = bond_graph_from_json(json::parse(to_json(g1).dump()));
  const auto a = Simulate(g1), b = Simulate(g2), c = Simulate(BuildAllKinds());
  ASSERT_EQ(a.size(), b.size());
  for (std::size_t k = 0; k < a.size(); ++k) {
    EXPECT_TRUE(BitIdentical(a[k], b[k])) << "sample " << k;
    EXPECT_TRUE(BitIdentical(a[k], c[k])) << "sample " << k;
  }
  // The run went somewhere: identical results are not identical initial states.
  EXPECT_FALSE(BitIdentical(a.front(), a.back()));
}

TEST(BondGraphJson, CompiledGraphSavesCausalityAndStates) {
  const CompiledBondGraph compiled(BuildAllKinds());
  const json j = to_json(compiled);
  const BondGraph& g = compiled.graph();
  // Every bond carries who computes its effort and who its flow: the two ends, as assigned.
  ASSERT_EQ(j.at("bonds").size(), g.bonds().size());
  for (std::size_t b = 0; b < g.bonds().size(); ++b) {
    const json& bond = j.at("bonds").at(b);
    const Bond& expected = g.bonds()[b];
    ASSERT_EQ(bond.at("name"), expected.name);
    const bool from_sets_effort = compiled.causality()[b] == EffortSetter::from;
    EXPECT_EQ(bond.at("causality").at("effort_by"), from_sets_effort ? expected.from : expected.to) << expected.name;
    EXPECT_EQ(bond.at("causality").at("flow_by"), from_sets_effort ? expected.to : expected.from) << expected.name;
  }
  // The states, in the compiled order, with their kinds.
  const std::vector<std::string> names = compiled.state_names();
  ASSERT_EQ(j.at("states").size(), compiled.state_size());
  for (std::size_t k = 0; k < compiled.state_size(); ++k) {
    const json& state = j.at("states").at(k);
    EXPECT_EQ(state.at("name"), names[k]);
    if (k == compiled.supplied_energy_index() || k == compiled.dissipated_energy_index()) {
      EXPECT_EQ(state.at("kind"), "energy") << names[k];
      continue;
    }
    const std::string element = state.at("element");
    EXPECT_EQ(compiled.state_index(element), k);
    const ElementKind kind = g.element(element).kind;
    const char* expected_kind = kind == ElementKind::I ? "momentum" : kind == ElementKind::C ? "displacement" : "integral";
    EXPECT_EQ(state.at("kind"), expected_kind) << element;
  }
  EXPECT_EQ(names[compiled.supplied_energy_index().value()], "energy.supplied");
  EXPECT_EQ(names[compiled.dissipated_energy_index().value()], "energy.dissipated");
  // A saved compiled graph loads back, its causality agreeing with the analysis.
  const BondGraph reloaded = bond_graph_from_json(j);
  EXPECT_EQ(to_json(CompiledBondGraph(reloaded)), j);
  EXPECT_EQ(to_json(reloaded), to_json(g));
}

TEST(BondGraphJson, FileCausalityDisagreeingWithAnalysisIsRejected) {
  json j = to_json(CompiledBondGraph(BuildAllKinds()));
  json& bond = j.at("bonds").at(1);  // b_L: the coil receives its effort from j_i
  ASSERT_EQ(bond.at("name"), "b_L");
  std::swap(bond.at("causality").at("effort_by"), bond.at("causality").at("flow_by"));
  try {
    bond_graph_from_json(j);
    ADD_FAILURE() << "a file must not silently disagree with how it is simulated";
  } catch (const InputError& e) {
    EXPECT_TRUE(Mentions(e.field(), "b_L")) << e.what();
  }
}

// --- Malformed models ------------------------------------------------------------------------

// A small valid model (the doc's example plus a coil and a transformer stage).
json ValidModel() {
  return json::parse(R"({
    "format": "twomr-bond-graph", "version": 1, "name": "rlc", "inputs": ["u"],
    "elements": [
      {"name": "src",  "kind": "MSe", "signal": {"source": "input", "name": "u"}},
      {"name": "loop", "kind": "1"},
      {"name": "res",  "kind": "R", "law": {"kind": "linear", "resistance": 1000}},
      {"name": "cap",  "kind": "C", "capacitance": 1e-6, "initial": 1e-6},
      {"name": "coil", "kind": "I", "inertance": 0.5, "initial": 0},
      {"name": "ratio", "kind": "TF", "modulus": 2},
      {"name": "out",  "kind": "0"},
      {"name": "load", "kind": "R", "law": {"kind": "linear", "resistance": 10}}
    ],
    "bonds": [
      {"name": "b_src",  "from": "src",   "to": "loop"},
      {"name": "b_res",  "from": "loop",  "to": "res"},
      {"name": "b_cap",  "from": "loop",  "to": "cap"},
      {"name": "b_coil", "from": "loop",  "to": "coil"},
      {"name": "b_in",   "from": "loop",  "to": "ratio"},
      {"name": "b_out",  "from": "ratio", "to": "out"},
      {"name": "b_load", "from": "out",   "to": "load"}
    ]
  })");
}

json& ElementNamed(json& j, const std::string& name) {
  for (json& e : j.at("elements")) {
    if (e.at("name") == name) return e;
  }
  throw std::logic_error("fixture has no element " + name);
}

struct MalformedCase {
  const char* what;
  std::function<void(json&)> mutate;
  // The InputError's field must contain each entry; an entry "a|b" is satisfied by either.
  std::vector<std::string> field_mentions;
};

std::vector<MalformedCase> MalformedCases() {
  return {
      // The element is named by its name or its place in the list (its kind is what is unknown).
      {"unknown element kind", [](json& j) { ElementNamed(j, "coil")["kind"] = "Q"; }, {"coil|elements[4]", "kind"}},
      {"dangling bond",
       [](json& j) { j["bonds"].push_back({{"name", "b_ghost"}, {"from", "loop"}, {"to", "ghost"}}); }, {"b_ghost"}},
      {"dangling bond source",
       [](json& j) { j["bonds"].push_back({{"name", "b_ghost"}, {"from", "ghost"}, {"to", "out"}}); }, {"b_ghost"}},
      {"missing inertance", [](json& j) { ElementNamed(j, "coil").erase("inertance"); }, {"coil", "inertance"}},
      {"negative inertance", [](json& j) { ElementNamed(j, "coil")["inertance"] = -0.5; }, {"coil", "inertance"}},
      {"zero capacitance", [](json& j) { ElementNamed(j, "cap")["capacitance"] = 0.0; }, {"cap", "capacitance"}},
      {"negative resistance", [](json& j) { ElementNamed(j, "res")["law"]["resistance"] = -1.0; }, {"res"}},
      {"inertance of the wrong type", [](json& j) { ElementNamed(j, "coil")["inertance"] = "0.5"; }, {"coil", "inertance"}},
      {"zero TF modulus", [](json& j) { ElementNamed(j, "ratio")["modulus"] = 0.0; }, {"ratio", "modulus"}},
      {"duplicate element name",
       [](json& j) { j["elements"].push_back({{"name", "res"}, {"kind", "R"}, {"law", {{"kind", "linear"}, {"resistance", 1}}}}); },
       {"res"}},
      {"duplicate bond name",
       [](json& j) { j["bonds"].push_back({{"name", "b_in"}, {"from", "out"}, {"to", "loop"}}); }, {"b_in"}},
      {"one-port with two bonds",
       [](json& j) { j["bonds"].push_back({{"name", "b_extra"}, {"from", "loop"}, {"to", "cap"}}); }, {"cap"}},
      {"two-port with two bonds in",
       [](json& j) { j["bonds"][5] = {{"name", "b_out"}, {"from", "out"}, {"to", "ratio"}}; }, {"ratio"}},
      {"unknown signal input", [](json& j) { ElementNamed(j, "src")["signal"]["name"] = "v"; }, {"src"}},
      {"unknown signal source", [](json& j) { ElementNamed(j, "src")["signal"]["source"] = "voltage"; }, {"src"}},
      {"signal naming a missing bond",
       [](json& j) { ElementNamed(j, "src")["signal"] = {{"source", "flow"}, {"name", "b_nowhere"}}; }, {"src"}},
      {"signal state of a non-storage element",
       [](json& j) { ElementNamed(j, "src")["signal"] = {{"source", "state"}, {"name", "res"}}; }, {"src"}},
      {"unknown resistor law", [](json& j) { ElementNamed(j, "res")["law"] = {{"kind", "quadratic"}}; }, {"res"}},
      {"unregistered custom law",
       [](json& j) { ElementNamed(j, "res")["law"] = {{"kind", "custom"}, {"name", "never_registered"}}; }, {"res"}},
      {"unknown element key", [](json& j) { ElementNamed(j, "coil")["inertence"] = 0.5; }, {"inertence"}},
      {"unknown bond key", [](json& j) { j["bonds"][2]["weight"] = 1; }, {"weight"}},
      {"unknown signal key", [](json& j) { ElementNamed(j, "src")["signal"]["gian"] = 2; }, {"gian"}},
      {"wrong format", [](json& j) { j["format"] = "some-other-format"; }, {"format"}},
      {"unsupported version", [](json& j) { j["version"] = 2; }, {"version"}},
      {"missing bonds", [](json& j) { j.erase("bonds"); }, {"bonds"}},
  };
}

TEST(BondGraphJson, ValidModelLoads) {
  const BondGraph g = bond_graph_from_json(ValidModel());
  EXPECT_EQ(g.elements().size(), 8u);
  EXPECT_NO_THROW(CompiledBondGraph{g});
}

TEST(BondGraphJson, MalformedModelsAreRejectedNamingTheField) {
  for (const MalformedCase& c : MalformedCases()) {
    SCOPED_TRACE(c.what);
    json j = ValidModel();
    c.mutate(j);
    try {
      bond_graph_from_json(j);
      ADD_FAILURE() << "accepted";
    } catch (const InputError& e) {
      for (const std::string& mention : c.field_mentions) {
        const std::size_t bar = mention.find('|');
        if (bar == std::string::npos) {
          EXPECT_TRUE(Mentions(e.field(), mention)) << "message: " << e.what();
        } else {
          EXPECT_TRUE(Mentions(e.field(), mention.substr(0, bar)) || Mentions(e.field(), mention.substr(bar + 1)))
              << "field '" << e.field() << "' names neither of " << mention << "; message: " << e.what();
        }
      }
    } catch (const std::exception& e) {
      ADD_FAILURE() << "not an InputError: " << e.what();
    }
  }
}

// "Unknown keys are errors (a typo must not be silently ignored)": elements, bonds and signals
// refuse them (above), and so must the top level, where a typo such as "nmae" or "input" would
// otherwise silently drop the graph's name or its inputs.
TEST(BondGraphJson, UnknownTopLevelKeyIsRejected) {
  for (const char* key : {"nmae", "input", "bond"}) {
    SCOPED_TRACE(key);
    json j = ValidModel();
    j[key] = "x";
    try {
      bond_graph_from_json(j);
      ADD_FAILURE() << "top-level key '" << key << "' silently ignored";
    } catch (const InputError& e) {
      EXPECT_TRUE(Mentions(e.field(), key)) << e.what();
    }
  }
}

// Typos get the name that was meant, and unknown kinds the list of valid ones.
TEST(BondGraphJson, ErrorsSayHowToFixTheMistake) {
  struct Case {
    const char* what;
    std::function<void(json&)> mutate;
    std::string field, message;
  };
  const std::vector<Case> cases = {
      {"element key", [](json& j) { ElementNamed(j, "coil")["inertence"] = 0.5; }, "elements.coil.inertence",
       "unknown field 'inertence' (did you mean 'inertance'? valid: comment, inertance, initial, kind, name)"},
      {"element kind", [](json& j) { ElementNamed(j, "coil")["kind"] = "i"; }, "elements.coil.kind",
       "unknown element kind 'i' (did you mean 'I'? valid: 0, 1, C, FI, GY, I, MGY, MSe, MSf, "
       "MTF, R, Se, Sf, TF)"},
      {"signal source", [](json& j) { ElementNamed(j, "src")["signal"]["source"] = "voltage"; },
       "elements.src.signal.source",
       "unknown signal source 'voltage' (valid: effort, flow, input, state, time)"},
      {"top-level key", [](json& j) { j["nmae"] = "x"; }, "nmae", "unknown field 'nmae' (did you mean 'name'? valid:"},
      {"version", [](json& j) { j["version"] = 2; }, "version", "version must be 1, the only version understood (got 2)"},
  };
  for (const Case& c : cases) {
    SCOPED_TRACE(c.what);
    json j = ValidModel();
    c.mutate(j);
    try {
      bond_graph_from_json(j);
      ADD_FAILURE() << "accepted";
    } catch (const InputError& e) {
      EXPECT_EQ(e.field(), c.field);
      EXPECT_EQ(std::string(e.what()).rfind(c.message, 0), 0u) << e.what();
    }
  }
}

TEST(BondGraphJson, BuilderRejectsDuplicateNamesAtOnce) {
  BondGraph g("dup");
  g.i("mass", 1.0);
  try {
    g.c("mass", 1.0);
    ADD_FAILURE() << "duplicate element accepted";
  } catch (const InputError& e) {
    EXPECT_TRUE(Mentions(e.field(), "mass"));
  }
  g.one("j").bond("b", "j", "mass");
  EXPECT_THROW(g.bond("b", "j", "mass"), InputError);
}

TEST(BondGraphJson, BuilderGraphWithBadParameterIsRejectedOnCompile) {
  BondGraph g("bad");
  g.one("velocity").i("mass", -2.0).r("damper", 1.0);
  g.bond("b_mass", "velocity", "mass").bond("b_damper", "velocity", "damper");
  try {
    CompiledBondGraph compiled(g);
    ADD_FAILURE() << "negative inertance compiled";
  } catch (const InputError& e) {
    EXPECT_TRUE(Mentions(e.field(), "mass"));
    EXPECT_TRUE(Mentions(e.field(), "inertance"));
  }
  // And a graph with a bond to nowhere (refused when the bond is added or at validation).
  try {
    BondGraph dangling("dangling");
    dangling.one("velocity").i("mass", 2.0).bond("b_mass", "velocity", "mass").bond("b_lost", "velocity", "nobody");
    dangling.validate();
    ADD_FAILURE() << "dangling bond validated";
  } catch (const InputError& e) {
    EXPECT_TRUE(Mentions(e.field(), "b_lost"));
  }
}

}  // namespace
}  // namespace twomr::sim
