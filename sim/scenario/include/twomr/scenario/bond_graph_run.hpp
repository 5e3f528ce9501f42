#pragma once
// Any bond graph, run from a file or a request (docs/bondgraph-format.md "Running a graph"):
// `twomr-sim bondgraph run`, the server's bondgraph.simulate and the Python module's
// bondgraph_simulate all read a BondGraphRunSpec here and run it with a BondGraphRun.
//
//   spec   {graph, inputs?, duration, sample_dt?, solver?, outputs?}: the graph in the exchange
//          format, inputs piecewise constant in time, the outputs to sample (states, bond efforts
//          and flows)
//   run    compiles the graph (explicit, eliminated or DAE path), integrates it with CVODE
//          (explicit ODE) or IDA (DAE), and samples every output at k * sample_dt (and at the end)
//          from the integrator's dense output; inputs change only at their own times, where the
//          integrator stops and restarts
//   result every output sampled, the energy audit (supplied, dissipated, stored, and what is left
//          of their balance), the causality assigned, the path taken and why
//
// Input is validated once: parse_bond_graph_run checks everything the JSON alone can say (the
// graph itself, input names and times, output bonds, the solver), BondGraphRun's constructor what
// needs the compiled plan (which states exist, whether CVODE can run it). Every error is an
// InputError naming the field ("graph.elements.J1.inertance", "inputs.tau[1][0]",
// "outputs[2].state", "solver.method"). The same spec gives the same bytes on every run.
#include <cstddef>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include <nlohmann/json.hpp>

#include "twomr/bondgraph/bond_graph.hpp"
#include "twomr/ode/integrator.hpp"

namespace twomr::sim {

// Which integrator runs the graph.
enum class BondGraphSolver {
  automatic,  // CVODE on the explicit and eliminated paths, IDA on the DAE path
  cvode,      // CVODE; a graph on the DAE path is refused (solver.method)
  ida,        // IDA on any graph, without elimination (storage in derivative causality stays algebraic)
};
std::string to_string(BondGraphSolver solver);  // "auto", "cvode", "ida"

// An input, piecewise constant: 0 until the first change, each value from its time (s) on.
struct BondGraphInput {
  std::string name;
  std::vector<std::pair<double, double>> changes;  // (t_s, value), t_s >= 0, strictly increasing
};

struct BondGraphOutput {
  enum class Kind { state, effort, flow };
  Kind kind = Kind::state;
  std::string name;   // a state name, or a bond name for an effort or a flow
  std::string label;  // in the result: the state's name, "<bond>.effort" or "<bond>.flow"
};

struct BondGraphRunSpec {
  BondGraph graph;
  std::vector<BondGraphInput> inputs;  // graph inputs not named here stay 0
  double duration_s = 0;               // finite, > 0
  double sample_dt_s = 0.01;           // finite, > 0
  SolverOptions solver;
  BondGraphSolver method = BondGraphSolver::automatic;
  // Empty: every state of the integrated system, then every bond's effort and flow.
  std::vector<BondGraphOutput> outputs;
  bool outputs_given = false;
};

// {graph, inputs?, duration, sample_dt?, solver?, outputs?}; `path` prefixes every field.
BondGraphRunSpec parse_bond_graph_run(const nlohmann::json& j, const std::string& path = "");
// The inputs object alone ({"u": 1.5, "tau": [[0, 0.8], [0.5, -0.8]]}), checked against `graph`:
// what `twomr-sim bondgraph run --inputs` reads.
std::vector<BondGraphInput> parse_bond_graph_inputs(const nlohmann::json& j, const BondGraph& graph,
                                                    const std::string& path = "inputs");

// The sample times of a run: k * sample_dt for k * sample_dt <= duration (within round-off), and
// the duration itself when it is not one of them.
std::vector<double> bond_graph_sample_times(double duration_s, double sample_dt_s);

struct BondGraphRunResult {
  struct Causality {
    std::string bond, effort_by, flow_by;
  };
  struct Series {
    std::string name;
    std::vector<double> values;
  };
  std::string name;
  CompileReport report;
  BondGraphSolver solver = BondGraphSolver::cvode;  // the integrator that ran it (cvode or ida)
  std::vector<std::string> states;                  // of the integrated system
  std::vector<Causality> causality;                 // per bond, in the graph's order
  std::vector<double> t;                            // s
  std::vector<Series> outputs;
  // The energy audit at every sample (J): supplied by the sources and dissipated by the resistors
  // since t = 0, stored in every storage element, and residual = stored(0) + supplied - dissipated
  // - stored, which is 0 for an exact solution.
  std::vector<double> supplied_J, dissipated_J, stored_J, residual_J;
  IntegratorStats stats;
};
nlohmann::json to_json(const BondGraphRunResult& result);

class BondGraphRun {
 public:
  // Compiles the graph for the spec's solver and resolves the outputs; throws InputError
  // (outputs[i].state, solver.method) and CausalityError (graph refused, naming the elements,
  // the junction and the remedy, within "graph").
  explicit BondGraphRun(BondGraphRunSpec spec);
  ~BondGraphRun();
  BondGraphRun(const BondGraphRun&) = delete;
  BondGraphRun& operator=(const BondGraphRun&) = delete;

  const CompileReport& report() const;
  BondGraphSolver solver() const;  // cvode or ida
  std::size_t sample_count() const;
  std::size_t output_count() const;
  // Runs from t = 0 to the duration. Throws SolverError (with the time reached).
  BondGraphRunResult run();

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace twomr::sim
