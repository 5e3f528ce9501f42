// The engine's bookkeeping as the header documents it: element kind names, state layout and
// initial values, energy states, inputs, and lookups that fail with an InputError naming the
// missing thing.
#include <optional>
#include <span>
#include <string>
#include <utility>
#include <vector>

#include <gtest/gtest.h>

#include "twomr/bondgraph/bond_graph.hpp"

namespace twomr::sim {
namespace {

::testing::AssertionResult Mentions(const std::string& field, const std::string& part) {
  if (field.find(part) != std::string::npos) return ::testing::AssertionSuccess();
  return ::testing::AssertionFailure() << "field '" << field << "' does not mention '" << part << "'";
}

template <class F>
void ExpectInputErrorNaming(F&& f, const std::string& part) {
  try {
    f();
    ADD_FAILURE() << "no InputError";
  } catch (const InputError& e) {
    EXPECT_TRUE(Mentions(e.field(), part)) << e.what();
  }
}

TEST(BondGraphApi, ElementKindNamesRoundTrip) {
  const std::vector<std::pair<ElementKind, std::string>> kinds = {
      {ElementKind::Se, "Se"}, {ElementKind::Sf, "Sf"}, {ElementKind::MSe, "MSe"}, {ElementKind::MSf, "MSf"},
      {ElementKind::R, "R"},   {ElementKind::C, "C"},   {ElementKind::I, "I"},     {ElementKind::TF, "TF"},
      {ElementKind::GY, "GY"}, {ElementKind::MTF, "MTF"}, {ElementKind::MGY, "MGY"}, {ElementKind::Zero, "0"},
      {ElementKind::One, "1"}, {ElementKind::FI, "FI"}};
  for (const auto& [kind, name] : kinds) {
    EXPECT_EQ(to_string(kind), name);
    EXPECT_EQ(parse_element_kind(name), kind) << name;
  }
  EXPECT_EQ(parse_element_kind("Zero"), std::nullopt);
  EXPECT_EQ(parse_element_kind("se"), std::nullopt);
  EXPECT_EQ(parse_element_kind(""), std::nullopt);
}

// Se -> 1 "j": C c1, I i1, FI f1, GY -> 1 "k": I i2, R. Element order puts the states in the
// order c1, i1, f1, i2.
BondGraph Layout() {
  BondGraph g("layout");
  g.add_input("spare");
  g.se("s", 1.0).one("j").c("c1", 0.5, 0.3).i("i1", 2.0, 0.2).fi("f1", 0.7).gy("gy", 1.5).one("k")
      .i("i2", 0.4, -0.4).r("r", 1.0);
  g.bond("b_s", "s", "j").bond("b_c1", "j", "c1").bond("b_i1", "j", "i1").bond("b_f1", "j", "f1")
      .bond("b_gy_in", "j", "gy").bond("b_gy_out", "gy", "k").bond("b_i2", "k", "i2").bond("b_r", "k", "r");
  return g;
}

TEST(BondGraphApi, StatesFollowElementOrderThenEnergy) {
  CompiledBondGraph sys(Layout());
  ASSERT_EQ(sys.state_size(), 6u);
  EXPECT_EQ(sys.state_index("c1"), 0u);
  EXPECT_EQ(sys.state_index("i1"), 1u);
  EXPECT_EQ(sys.state_index("f1"), 2u);
  EXPECT_EQ(sys.state_index("i2"), 3u);
  EXPECT_EQ(sys.supplied_energy_index(), 4u);
  EXPECT_EQ(sys.dissipated_energy_index(), 5u);
  EXPECT_EQ(sys.initial_state(), (std::vector<double>{0.3, 0.2, 0.7, -0.4, 0.0, 0.0}));
  const std::vector<std::string> names = sys.state_names();
  ASSERT_EQ(names.size(), 6u);
  EXPECT_EQ(names[4], "energy.supplied");
  EXPECT_EQ(names[5], "energy.dissipated");
  // Stored energy counts I and C only: 0.3^2/(2*0.5) + 0.2^2/(2*2) + 0.4^2/(2*0.4).
  EXPECT_DOUBLE_EQ(sys.stored_energy(sys.initial_state()), 0.09 + 0.01 + 0.2);
}

TEST(BondGraphApi, EnergyTrackingCanBeSwitchedOff) {
  CompiledBondGraph sys(Layout(), CompileOptions{.track_energy = false});
  EXPECT_EQ(sys.state_size(), 4u);
  EXPECT_EQ(sys.state_names().size(), 4u);
  EXPECT_EQ(sys.supplied_energy_index(), std::nullopt);
  EXPECT_EQ(sys.dissipated_energy_index(), std::nullopt);
  // The dynamics do not depend on the bookkeeping.
  CompiledBondGraph tracked(Layout());
  std::vector<double> x = tracked.initial_state(), xdot(6), xdot_untracked(4);
  tracked.rhs(0.0, x, xdot);
  sys.rhs(0.0, std::span<const double>(x).first(4), xdot_untracked);
  for (std::size_t i = 0; i < 4; ++i) EXPECT_EQ(xdot[i], xdot_untracked[i]) << tracked.state_names()[i];
}

TEST(BondGraphApi, InputsAreSetAndReadBack) {
  BondGraph g("inputs");
  g.add_input("u").add_input("w");
  g.mse("src", Signal::input("w")).one("j").i("m", 1.0);
  g.bond("b_src", "src", "j").bond("b_m", "j", "m");
  CompiledBondGraph sys(g);
  const std::size_t w = sys.input_index("w");
  EXPECT_NE(sys.input_index("u"), w);
  sys.set_input(w, 2.5);
  EXPECT_EQ(sys.input(w), 2.5);
  // The mass feels exactly the input it is given.
  std::vector<double> x = sys.initial_state(), xdot(sys.state_size());
  sys.rhs(0.0, x, xdot);
  EXPECT_EQ(xdot[sys.state_index("m")], 2.5);
}

TEST(BondGraphApi, LookupsOfMissingNamesAreInputErrors) {
  const BondGraph g = Layout();
  CompiledBondGraph sys(g);
  ExpectInputErrorNaming([&] { (void)g.element("nowhere"); }, "nowhere");
  ExpectInputErrorNaming([&] { (void)sys.state_index("nowhere"); }, "nowhere");
  ExpectInputErrorNaming([&] { (void)sys.state_index("gy"); }, "gy");  // exists, but has no state
  ExpectInputErrorNaming([&] { (void)sys.input_index("nowhere"); }, "nowhere");
  ExpectInputErrorNaming([&] { (void)sys.bond_index("nowhere"); }, "nowhere");
  EXPECT_EQ(g.element_index("nowhere"), std::nullopt);
  EXPECT_EQ(g.bond_index("nowhere"), std::nullopt);
  EXPECT_EQ(g.element_index("k"), 6u);
  EXPECT_EQ(g.bond_index("b_r"), 7u);
}

TEST(BondGraphApi, BondsOfListAttachmentsInOrder) {
  const BondGraph g = Layout();
  const std::vector<std::size_t>& j = g.bonds_of(g.element_index("j").value());
  ASSERT_EQ(j.size(), 5u);
  for (std::size_t k = 0; k < 5; ++k) EXPECT_EQ(j[k], k) << "b_s, b_c1, b_i1, b_f1, b_gy_in";
  const std::vector<std::size_t>& gy = g.bonds_of(g.element_index("gy").value());
  EXPECT_EQ(gy, (std::vector<std::size_t>{4, 5}));
}

TEST(BondGraphApi, CompiledGraphKeepsItsGraph) {
  const BondGraph g = Layout();
  CompiledBondGraph sys(g);
  EXPECT_EQ(to_json(sys.graph()), to_json(g));
  EXPECT_EQ(sys.causality().size(), g.bonds().size());
  EXPECT_GT(sys.operation_count(), 0u);
}

}  // namespace
}  // namespace twomr::sim
