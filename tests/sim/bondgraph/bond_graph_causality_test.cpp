// Sequential causality assignment (docs/bondgraph-format.md "Causality"): sources first, storage in
// integral causality (I receives effort, C receives flow), propagated through junctions and
// two-ports; what remains is reported as derivative causality, an algebraic loop or a conflict,
// naming the elements and a junction.
#include <algorithm>
#include <optional>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "twomr/bondgraph/bond_graph.hpp"

namespace twomr::sim {
namespace {

// Who sets the effort of a bond, by element name.
std::string EffortSetterName(const BondGraph& g, const std::vector<EffortSetter>& causality,
                             const std::string& bond) {
  const std::size_t b = g.bond_index(bond).value();
  return causality.at(b) == EffortSetter::from ? g.bonds()[b].from : g.bonds()[b].to;
}

// Runs the assignment expecting a CausalityError; the compiled graph must refuse the same way
// unless the compiler takes the path `compiles` (storage it eliminates,
// bond_graph_elimination_test.cpp; a DAE, bond_graph_dae_test.cpp).
CausalityError ExpectCausalityError(const BondGraph& g, std::optional<CompileReport::Path> compiles = std::nullopt) {
  try {
    assign_causality(g);
  } catch (const CausalityError& e) {
    if (compiles == CompileReport::Path::eliminated) {
      EXPECT_EQ(CompiledBondGraph{g}.report().path, CompileReport::Path::eliminated);
    } else if (compiles == CompileReport::Path::dae) {
      EXPECT_EQ(BondGraphDae{g}.report().path, CompileReport::Path::dae);
      EXPECT_THROW(CompiledBondGraph{g}, InputError);
    } else {
      EXPECT_THROW(CompiledBondGraph{g}, CausalityError);
    }
    return e;
  }
  ADD_FAILURE() << "no CausalityError for " << g.name();
  return CausalityError(CausalityError::Kind::conflict, {}, "", "none");
}

bool Names(const CausalityError& e, const std::string& element) {
  return std::find(e.elements().begin(), e.elements().end(), element) != e.elements().end();
}

std::string Describe(const CausalityError& e) {
  std::string s = std::string(e.what()) + " [junction '" + e.junction() + "'; elements";
  for (const std::string& n : e.elements()) s += " '" + n + "'";
  return s + "]";
}

TEST(BondGraphCausality, SeriesRlcGetsIntegralCausality) {
  BondGraph g("rlc");
  g.se("src", 1).one("loop").i("coil", 1).r("res", 1).c("cap", 1);
  g.bond("b_src", "src", "loop").bond("b_coil", "loop", "coil").bond("b_res", "loop", "res")
      .bond("b_cap", "loop", "cap");
  const std::vector<EffortSetter> c = assign_causality(g);
  ASSERT_EQ(c.size(), g.bonds().size());
  EXPECT_EQ(EffortSetterName(g, c, "b_src"), "src");    // the source imposes its effort
  EXPECT_EQ(EffortSetterName(g, c, "b_coil"), "loop");  // I receives effort (integral)
  EXPECT_EQ(EffortSetterName(g, c, "b_cap"), "cap");    // C gives effort (receives flow)
  EXPECT_EQ(EffortSetterName(g, c, "b_res"), "res");    // the coil's flow reaches R: flow in
}

TEST(BondGraphCausality, ParallelRcAndFlowSource) {
  BondGraph g("sf_rc");
  g.sf("pump", 1).zero("node").c("cap", 1).r("res", 1);
  g.bond("b_pump", "pump", "node").bond("b_cap", "node", "cap").bond("b_res", "node", "res");
  const std::vector<EffortSetter> c = assign_causality(g);
  EXPECT_EQ(EffortSetterName(g, c, "b_pump"), "node");  // Sf sets the flow, so receives effort
  EXPECT_EQ(EffortSetterName(g, c, "b_cap"), "cap");
  EXPECT_EQ(EffortSetterName(g, c, "b_res"), "node");  // the capacitor's effort reaches R
}

TEST(BondGraphCausality, GyratorBetweenInertiasAndTransformerOnEffortSide) {
  // Se -> 1a: I1, GY -> 1b: I2 (both inertias integral: the GY takes both flows and sets both
  // efforts); 1b -> TF -> 0c: C (C sets the effort at 0c, which the TF carries back to 1b).
  BondGraph g("two_ports");
  g.se("src", 1).one("j1a").i("I1", 1).gy("gy", 2).one("j1b").i("I2", 1).tf("tf", 3).zero("j0c").c("cap", 1);
  g.bond("b_src", "src", "j1a").bond("b_I1", "j1a", "I1").bond("b_gy_in", "j1a", "gy")
      .bond("b_gy_out", "gy", "j1b").bond("b_I2", "j1b", "I2").bond("b_tf_in", "j1b", "tf")
      .bond("b_tf_out", "tf", "j0c").bond("b_cap", "j0c", "cap");
  const std::vector<EffortSetter> c = assign_causality(g);
  EXPECT_EQ(EffortSetterName(g, c, "b_I1"), "j1a");
  EXPECT_EQ(EffortSetterName(g, c, "b_I2"), "j1b");
  EXPECT_EQ(EffortSetterName(g, c, "b_gy_in"), "gy");
  EXPECT_EQ(EffortSetterName(g, c, "b_gy_out"), "gy");
  EXPECT_EQ(EffortSetterName(g, c, "b_cap"), "cap");
  EXPECT_EQ(EffortSetterName(g, c, "b_tf_out"), "j0c");
  EXPECT_EQ(EffortSetterName(g, c, "b_tf_in"), "tf");
  // Compiling keeps the same assignment.
  CompiledBondGraph compiled(g);
  EXPECT_EQ(compiled.causality(), c);
}

TEST(BondGraphCausality, TwoInertiasJoinedByTransformerAreDerivative) {
  // Once I1 sets the flow of 1a, the TF fixes the flow of 1b, leaving I2 no integral causality
  // (the compiler then eliminates it).
  BondGraph g("rigid_gear");
  g.se("motor", 1).one("shaft_a").i("inertia_a", 1).tf("gear", 3).one("shaft_b").i("inertia_b", 2);
  g.bond("b_motor", "motor", "shaft_a").bond("b_a", "shaft_a", "inertia_a").bond("b_gin", "shaft_a", "gear")
      .bond("b_gout", "gear", "shaft_b").bond("b_b", "shaft_b", "inertia_b");
  const CausalityError e = ExpectCausalityError(g, CompileReport::Path::eliminated);
  EXPECT_EQ(e.kind(), CausalityError::Kind::derivative) << Describe(e);
  EXPECT_TRUE(Names(e, "inertia_a")) << Describe(e);
  EXPECT_TRUE(Names(e, "inertia_b")) << Describe(e);
  EXPECT_TRUE(e.junction() == "shaft_a" || e.junction() == "shaft_b") << Describe(e);
}

TEST(BondGraphCausality, TwoCapacitorsOnOneZeroJunctionAreDerivative) {
  BondGraph g("parallel_caps");
  g.sf("pump", 1).zero("node").c("cap_a", 1).c("cap_b", 2);
  g.bond("b_pump", "pump", "node").bond("b_a", "node", "cap_a").bond("b_b", "node", "cap_b");
  const CausalityError e = ExpectCausalityError(g, CompileReport::Path::eliminated);
  EXPECT_EQ(e.kind(), CausalityError::Kind::derivative) << Describe(e);
  EXPECT_TRUE(Names(e, "cap_a")) << Describe(e);
  EXPECT_TRUE(Names(e, "cap_b")) << Describe(e);
  EXPECT_EQ(e.junction(), "node") << Describe(e);
}

TEST(BondGraphCausality, InertiaDrivenByFlowSourceIsDerivative) {
  BondGraph g("forced_mass");
  g.sf("conveyor", 1).one("velocity").i("mass", 1);
  g.bond("b_conveyor", "conveyor", "velocity").bond("b_mass", "velocity", "mass");
  const CausalityError e = ExpectCausalityError(g);
  EXPECT_EQ(e.kind(), CausalityError::Kind::derivative) << Describe(e);
  EXPECT_TRUE(Names(e, "mass")) << Describe(e);
  EXPECT_EQ(e.junction(), "velocity") << Describe(e);
}

TEST(BondGraphCausality, ResistorsWithoutStorageAreAnAlgebraicLoop) {
  // Se -> 1: R1, R2. The source fixes one effort; nothing fixes the common flow, which depends on
  // both resistors at once.
  BondGraph g("divider");
  g.se("src", 1).one("series").r("R1", 1).r("R2", 2);
  g.bond("b_src", "src", "series").bond("b_R1", "series", "R1").bond("b_R2", "series", "R2");
  const CausalityError e = ExpectCausalityError(g, CompileReport::Path::dae);
  EXPECT_EQ(e.kind(), CausalityError::Kind::algebraic_loop) << Describe(e);
  EXPECT_TRUE(Names(e, "R1")) << Describe(e);
  EXPECT_TRUE(Names(e, "R2")) << Describe(e);
  EXPECT_EQ(e.junction(), "series") << Describe(e);
}

TEST(BondGraphCausality, ResistorLadderThroughZeroAndOneJunctionsIsAnAlgebraicLoop) {
  // Se -> 1a: R1, (1a -> 0b: R2, R3). No storage: every resistor bond is left without causality.
  BondGraph g("ladder");
  g.se("src", 1).one("j1a").r("R1", 1).zero("j0b").r("R2", 2).r("R3", 3);
  g.bond("b_src", "src", "j1a").bond("b_R1", "j1a", "R1").bond("b_ab", "j1a", "j0b")
      .bond("b_R2", "j0b", "R2").bond("b_R3", "j0b", "R3");
  const CausalityError e = ExpectCausalityError(g, CompileReport::Path::dae);
  EXPECT_EQ(e.kind(), CausalityError::Kind::algebraic_loop) << Describe(e);
  for (const char* r : {"R1", "R2", "R3"}) EXPECT_TRUE(Names(e, r)) << r << ": " << Describe(e);
  for (const std::string& n : e.elements()) {
    EXPECT_EQ(g.element(n).kind, ElementKind::R) << "only resistors are in the loop: " << Describe(e);
  }
  EXPECT_TRUE(e.junction() == "j1a" || e.junction() == "j0b") << Describe(e);
}

TEST(BondGraphCausality, TwoEffortSourcesOnOneZeroJunctionConflict) {
  BondGraph g("two_batteries");
  g.se("battery_a", 1).se("battery_b", 2).zero("rail").r("load", 1);
  g.bond("b_a", "battery_a", "rail").bond("b_b", "battery_b", "rail").bond("b_load", "rail", "load");
  const CausalityError e = ExpectCausalityError(g);
  EXPECT_EQ(e.kind(), CausalityError::Kind::conflict) << Describe(e);
  EXPECT_TRUE(Names(e, "battery_a") || Names(e, "battery_b")) << Describe(e);
  EXPECT_EQ(e.junction(), "rail") << Describe(e);
}

TEST(BondGraphCausality, TwoFlowSourcesOnOneOneJunctionConflict) {
  BondGraph g("two_pumps");
  g.sf("pump_a", 1).sf("pump_b", 2).one("pipe").r("valve", 1);
  g.bond("b_a", "pump_a", "pipe").bond("b_b", "pump_b", "pipe").bond("b_valve", "pipe", "valve");
  const CausalityError e = ExpectCausalityError(g);
  EXPECT_EQ(e.kind(), CausalityError::Kind::conflict) << Describe(e);
  EXPECT_TRUE(Names(e, "pump_a") || Names(e, "pump_b")) << Describe(e);
  EXPECT_EQ(e.junction(), "pipe") << Describe(e);
}

TEST(BondGraphCausality, NonlinearResistorForcedToEffortInConflicts) {
  // Se on a 0-junction imposes the effort on the atan friction, which needs its flow.
  BondGraph g("forced_friction");
  g.se("src", 1).zero("node").r("friction", ResistorLaw::atan(2, 10));
  g.bond("b_src", "src", "node").bond("b_friction", "node", "friction");
  const CausalityError e = ExpectCausalityError(g);
  EXPECT_EQ(e.kind(), CausalityError::Kind::conflict) << Describe(e);
  EXPECT_TRUE(Names(e, "friction")) << Describe(e);
  // A linear resistor in the same place is fine: it can take either causality.
  BondGraph linear("forced_linear");
  linear.se("src", 1).zero("node").r("res", 2);
  linear.bond("b_src", "src", "node").bond("b_res", "node", "res");
  EXPECT_EQ(EffortSetterName(linear, assign_causality(linear), "b_res"), "node");
}

TEST(BondGraphCausality, EveryRefusalNamesTheElementsAndWhatWouldMakeItSolvable) {
  struct Case {
    const char* what;
    BondGraph graph;
    std::vector<std::string> named;
    std::string remedy;
  };
  std::vector<Case> cases;
  {
    BondGraph g("two_batteries");
    g.se("battery_a", 1).se("battery_b", 2).zero("rail").r("load", 1);
    g.bond("b_a", "battery_a", "rail").bond("b_b", "battery_b", "rail").bond("b_load", "rail", "load");
    cases.push_back({"two effort sources on a 0-junction", g, {"battery_a", "battery_b"}, "remove one of them"});
  }
  {
    BondGraph g("pumps_on_node");
    g.sf("pump_a", 1).sf("pump_b", 2).zero("node");
    g.bond("b_a", "pump_a", "node").bond("b_b", "pump_b", "node");
    cases.push_back({"two flow sources on a 0-junction with nothing else", g, {"pump_a", "pump_b"},
                     "remove one of them"});
  }
  {
    BondGraph g("gear_between_sources");
    g.se("left", 1).tf("gear", 2).se("right", 1);
    g.bond("b_l", "left", "gear").bond("b_r", "gear", "right");
    cases.push_back({"a transformer between two effort sources", g, {"left", "right"}, "remove one of them"});
  }
  {
    BondGraph g("forced_friction");
    g.se("src", 1).zero("node").r("friction", ResistorLaw::atan(2, 10));
    g.bond("b_src", "src", "node").bond("b_friction", "node", "friction");
    cases.push_back({"a nonlinear resistor in effort-in causality", g, {"friction", "src"}, "give it its flow"});
  }
  {
    BondGraph g("forced_mass");
    g.sf("conveyor", 1).one("velocity").i("mass", 1);
    g.bond("b_conveyor", "conveyor", "velocity").bond("b_mass", "velocity", "mass");
    cases.push_back({"an inertia driven by a flow source", g, {"mass", "conveyor"},
                     "change Sf 'conveyor' into an effort source, or add a compliance (C)"});
  }
  for (const Case& c : cases) {
    SCOPED_TRACE(c.what);
    const CausalityError e = ExpectCausalityError(c.graph);
    for (const std::string& n : c.named) EXPECT_TRUE(Names(e, n)) << n << ": " << Describe(e);
    EXPECT_EQ(e.field(), "elements." + e.elements().front());
    EXPECT_NE(std::string(e.what()).find("To make the graph solvable: " + c.remedy), std::string::npos)
        << Describe(e);
  }
}

TEST(BondGraphCausality, CausalityErrorIsAnInputError) {
  BondGraph g("divider");
  g.se("src", 1).one("series").r("R1", 1).r("R2", 2);
  g.bond("b_src", "src", "series").bond("b_R1", "series", "R1").bond("b_R2", "series", "R2");
  // The server turns every InputError into JSON-RPC -32602; causality errors must be among them.
  EXPECT_THROW(CompiledBondGraph{g}, InputError);
}

}  // namespace
}  // namespace twomr::sim
