// twomr-sim bondgraph run: reads the graph (and the inputs) file, checks everything before the
// run (flags, files, the graph, its inputs and outputs, the solver, the causality), runs it with
// BondGraphRun and writes the result JSON.
#include "bondgraph_command.hpp"

#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstring>
#include <fstream>
#include <iostream>
#include <optional>
#include <string>
#include <system_error>

#include <nlohmann/json.hpp>

#include "twomr/core/format.hpp"
#include "result_output.hpp"
#include "twomr/scenario/bond_graph_run.hpp"

namespace twomr::cli {

const char* const kBondGraphUsage =
    "usage: twomr-sim bondgraph run GRAPH.json [--inputs INPUTS.json] --duration T [--sample-dt DT] [--out RESULT.json]\n"
    "\n"
    "Runs any bond graph in twomr's exchange format (docs/bondgraph-format.md) and writes the result JSON\n"
    "(every state and every bond's effort and flow sampled, the energy audit, the causality, the path taken).\n"
    "  --inputs FILE  the inputs, piecewise constant: {\"u\": 1.5, \"tau\": [[0, 0.8], [0.5, -0.8]]} (default: all 0)\n"
    "  --duration T   simulated time (s), > 0\n"
    "  --sample-dt DT the sample interval (s), > 0 (default 0.01)\n"
    "  --out FILE     where to write the result (default: standard output)\n";

namespace {

constexpr int kExitFailed = 1;
constexpr int kExitUsage = 2;

struct Usage {
  std::string message;
  bool show_usage = true;
};

double positive_seconds(const std::string& flag, const std::string& text) {
  double value = 0;
  const auto [end, error] = std::from_chars(text.data(), text.data() + text.size(), value);
  if (error != std::errc{} || end != text.data() + text.size() || !std::isfinite(value) || !(value > 0)) {
    throw Usage{flag + " takes a finite number of seconds > 0, not '" + text + "'", false};
  }
  return value;
}

nlohmann::json read_json(const std::string& what, const std::string& path) {
  struct stat info {};
  if (stat(path.c_str(), &info) != 0) throw Usage{"cannot read " + what + " '" + path + "': " + std::strerror(errno), false};
  if (S_ISDIR(info.st_mode)) throw Usage{what + " '" + path + "' is a directory, not a file", false};
  std::ifstream in(path);
  if (!in) throw Usage{"cannot read " + what + " '" + path + "'", false};
  try {
    return nlohmann::json::parse(in);
  } catch (const nlohmann::json::exception& e) {
    throw Usage{path + ": not valid JSON: " + e.what(), false};
  }
}

// The output file can be written, without creating it (a refused run leaves no file behind).
void check_output_file(const std::string& path) {
  struct stat info {};
  if (stat(path.c_str(), &info) == 0) {
    if (S_ISDIR(info.st_mode)) throw Usage{"--out '" + path + "' is a directory, not a file", false};
    if (access(path.c_str(), W_OK) != 0) throw Usage{"--out: cannot write '" + path + "': " + std::strerror(errno), false};
    return;
  }
  const std::size_t slash = path.find_last_of('/');
  const std::string directory = slash == std::string::npos ? "." : (slash == 0 ? "/" : path.substr(0, slash));
  if (stat(directory.c_str(), &info) != 0 || !S_ISDIR(info.st_mode) || access(directory.c_str(), W_OK | X_OK) != 0) {
    throw Usage{"--out: cannot create '" + path + "' in '" + directory + "'", false};
  }
}

int run(const std::vector<std::string>& args) {
  if (args.empty()) throw Usage{"bondgraph: missing command (run)"};
  if (args[0] == "-h" || args[0] == "--help") {
    std::cout << kBondGraphUsage;
    return 0;
  }
  if (args[0] != "run") throw Usage{"bondgraph: unknown command '" + args[0] + "'"};
  std::string graph_path;
  std::optional<std::string> inputs_path, out_path;
  std::optional<double> duration_s;
  double sample_dt_s = 0.01;
  for (std::size_t i = 1; i < args.size(); ++i) {
    const std::string& arg = args[i];
    auto value = [&]() -> const std::string& {
      if (i + 1 >= args.size()) throw Usage{arg + " needs a value"};
      const std::string& v = args[++i];
      if (v.empty()) throw Usage{arg + " needs a value, not ''", false};
      return v;
    };
    if (arg == "--inputs") {
      inputs_path = value();
    } else if (arg == "--duration") {
      duration_s = positive_seconds(arg, value());
    } else if (arg == "--sample-dt") {
      sample_dt_s = positive_seconds(arg, value());
    } else if (arg == "--out") {
      out_path = value();
    } else if (arg == "-h" || arg == "--help") {
      std::cout << kBondGraphUsage;
      return 0;
    } else if (!arg.empty() && arg[0] == '-') {
      throw Usage{"unknown option '" + arg + "'"};
    } else if (graph_path.empty()) {
      graph_path = arg;
    } else {
      throw Usage{"unexpected argument '" + arg + "'"};
    }
  }
  if (graph_path.empty()) throw Usage{"missing GRAPH.json"};
  if (!duration_s) throw Usage{"missing --duration T (the simulated time in s)"};
  if (out_path) check_output_file(*out_path);

  const nlohmann::json graph = read_json("GRAPH.json", graph_path);
  std::optional<nlohmann::json> inputs;
  if (inputs_path) inputs = read_json("INPUTS.json", *inputs_path);
  std::optional<sim::BondGraphRun> run;
  const std::string* at_fault = &graph_path;
  try {
    sim::BondGraphRunSpec spec;
    spec.graph = sim::bond_graph_from_json(graph);
    if (inputs) {
      at_fault = &*inputs_path;
      spec.inputs = sim::parse_bond_graph_inputs(*inputs, spec.graph, "");
      at_fault = &graph_path;
    }
    spec.duration_s = *duration_s;
    spec.sample_dt_s = sample_dt_s;
    run.emplace(std::move(spec));
  } catch (const sim::InputError& e) {
    std::cerr << "twomr-sim: " << *at_fault << ": " << (e.field().empty() ? "" : e.field() + ": ") << e.what() << "\n";
    return kExitUsage;
  }
  sim::BondGraphRunResult result;
  try {
    result = run->run();
  } catch (const sim::SolverError& e) {
    std::cerr << "twomr-sim: solver failure: " << e.what() << "\n";
    return kExitFailed;
  }
  if (!write_result_text(out_path, sim::to_json(result).dump() + "\n")) return kExitFailed;
  return 0;
}

}  // namespace

int bondgraph_main(const std::vector<std::string>& args) {
  try {
    return run(args);
  } catch (const Usage& e) {
    std::cerr << "twomr-sim: " << e.message << "\n";
    if (e.show_usage) std::cerr << kBondGraphUsage;
    return kExitUsage;
  }
}

}  // namespace twomr::cli
