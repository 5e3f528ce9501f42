// bondgraph.simulate over a real socket: the answer equals the library's run byte for byte, errors
// name the field, the limits of simulations hold (max_step_s, max_samples, the memory budget), and
// model.describe shows the TWOMR with separate wheel inertias next to the folded one.
#include <fstream>

#include "server_test_util.hpp"

#include "twomr/scenario/bond_graph_run.hpp"

namespace twomr::server::testing {
namespace {

json Graph(const std::string& name) {
  std::ifstream in(std::string(TWOMR_SOURCE_DIR) + "/bondgraphs/" + name);
  return json::parse(in);
}

class BondGraphSimulate : public ServerFixture {};

TEST_F(BondGraphSimulate, AnswersWithTheLibrarysRun) {
  auto c = connect();
  const json params = {{"graph", Graph("geared-inertias.json")},
                       {"inputs", {{"tau", {{0, 0.8}, {0.25, -0.4}}}}},
                       {"duration", 0.5},
                       {"sample_dt", 0.05}};
  const json result = c->result("bondgraph.simulate", params);
  const json expected = sim::to_json(sim::BondGraphRun(sim::parse_bond_graph_run(params)).run());
  EXPECT_EQ(result.dump(), expected.dump());
  EXPECT_EQ(result.at("path"), "eliminated");
  EXPECT_EQ(result.at("t").size(), 11u);
  // The DAE path: a resistive loop, solved by IDA.
  const json loop = c->result("bondgraph.simulate", {{"graph", Graph("resistor-loop.json")}, {"duration", 0.1}});
  EXPECT_EQ(loop.at("path"), "dae");
  EXPECT_EQ(loop.at("solver"), "ida");
  EXPECT_EQ(loop.at("report").at("algebraic").at(0).at("loop"), json({"R2", "R3"}));
  // Nothing is kept.
  EXPECT_EQ(c->result("server.info").at("simulations"), 0);
  const json methods = c->result("server.info").at("methods");
  EXPECT_NE(std::find(methods.begin(), methods.end(), "bondgraph.simulate"), methods.end());
}

TEST_F(BondGraphSimulate, ErrorsNameTheField) {
  auto c = connect();
  json graph = Graph("geared-inertias.json");
  struct Case {
    json params;
    std::string data;
  };
  json bad_graph = graph;
  bad_graph["elements"][2]["inertance"] = 0;
  json flow_source = graph;
  flow_source["elements"][0] = {{"name", "motor"}, {"kind", "Sf"}, {"flow", 1}};
  const std::vector<Case> cases = {
      {{{"duration", 1}}, "graph"},
      {{{"graph", graph}}, "duration"},
      {{{"graph", bad_graph}, {"duration", 1}}, "graph.elements.J1.inertance"},
      {{{"graph", graph}, {"duration", 1}, {"inputs", {{"tau", {{1, 0}, {0.5, 1}}}}}}, "inputs.tau[1][0]"},
      {{{"graph", graph}, {"duration", 1}, {"outputs", {{{"state", "J9"}}}}}, "outputs[0].state"},
      {{{"graph", graph}, {"duration", 1}, {"solver", {{"method", "rk4"}}}}, "solver.method"},
  };
  for (const Case& k : cases) {
    const json e = c->error("bondgraph.simulate", k.params);
    EXPECT_EQ(e.at("code"), -32602) << e.dump();
    EXPECT_EQ(e.at("data"), k.data) << e.dump();
  }
  // A refused causality: the elements, the junction and the remedy.
  const json e = c->error("bondgraph.simulate", {{"graph", flow_source}, {"duration", 1}});
  EXPECT_EQ(e.at("code"), -32602);
  const std::string message = e.at("message");
  EXPECT_NE(message.find("To make the graph solvable"), std::string::npos) << message;
  EXPECT_NE(message.find("motor"), std::string::npos) << message;
  // The connection is still good.
  EXPECT_TRUE(c->result("server.info").contains("version"));
}

TEST_F(BondGraphSimulate, TheLimitsOfSimulations) {
  ServerConfig config = quiet_config();
  config.limits.max_step_s = 10;
  config.limits.max_samples = 1000;
  start(config);
  auto c = connect();
  const json graph = Graph("geared-inertias.json");
  json e = c->error("bondgraph.simulate", {{"graph", graph}, {"duration", 20}});
  EXPECT_EQ(e.at("code"), -32006);
  EXPECT_EQ(e.at("data"), "max_step_s");
  e = c->error("bondgraph.simulate", {{"graph", graph}, {"duration", 5}, {"sample_dt", 0.001}});
  EXPECT_EQ(e.at("code"), -32006);
  EXPECT_EQ(e.at("data"), "max_samples");
  config.limits.memory_budget_mb = 1;
  config.limits.max_samples = 4000000;
  start(config);
  c = connect();
  // 100001 samples of 14 outputs and the time and energy columns: about 15 MB.
  e = c->error("bondgraph.simulate", {{"graph", graph}, {"duration", 1}, {"sample_dt", 1e-5}});
  EXPECT_EQ(e.at("code"), -32006);
  EXPECT_EQ(e.at("data"), "memory_budget_mb");
  // What it was charged is given back: a small run fits.
  EXPECT_EQ(c->result("bondgraph.simulate", {{"graph", graph}, {"duration", 0.1}}).at("t").size(), 11u);
}

TEST_F(BondGraphSimulate, ModelDescribeShowsTheSeparateInertiasNextToTheFoldedOnes) {
  auto c = connect();
  const json folded = c->result("model.describe", {{"wheel_inertia", "folded"}});
  const json separate = c->result("model.describe", {{"wheel_inertia", "separate"}});
  EXPECT_EQ(folded.at("report").at("path"), "explicit");
  EXPECT_EQ(separate.at("report").at("path"), "eliminated");
  EXPECT_EQ(separate.at("states"), folded.at("states"));
  const json& eliminations = separate.at("report").at("eliminations");
  ASSERT_EQ(eliminations.size(), 3u);
  EXPECT_EQ(eliminations.at(0).at("element"), "Jw1");
  EXPECT_EQ(eliminations.at(0).at("onto"), "Jm1");
  // The total the compiler computes is the inertia the folded graph is given by hand.
  double folded_jm1 = 0;
  for (const json& element : folded.at("elements")) {
    if (element.at("name") == "Jm1") folded_jm1 = element.at("inertance");
  }
  EXPECT_NEAR(eliminations.at(0).at("total").get<double>(), folded_jm1, 1e-15 * folded_jm1);
  // The separate graph loads back, with its causality.
  EXPECT_EQ(sim::bond_graph_from_json(separate).elements().size(), sim::bond_graph_from_json(folded).elements().size() + 3);
  // Without the param, the answer is what it was.
  EXPECT_FALSE(c->result("model.describe").contains("report"));
  EXPECT_EQ(c->error("model.describe", {{"wheel_inertia", "both"}}).at("data"), "wheel_inertia");
}

}  // namespace
}  // namespace twomr::server::testing
