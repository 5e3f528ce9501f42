// twomr-sim replay LOG.json [--verify] [--out RESULT.json]: re-runs a simulation's log (a
// snapshot, or a log file of a server's state directory) from its start and writes the result in
// the shape of `twomr-sim run` ({name, t, robots, trajectories}). With --verify every hash and
// checkpoint the log recorded is checked, and the first divergence is reported with its line,
// time and robot (docs/protocol.md "Durability").
//
// Exit status: 0 replayed (and verified), 1 the replay diverges or fails, 2 bad command line or a
// file that is not a log.
#include "replay.hpp"

#include <fstream>
#include <iostream>
#include <iterator>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "result_output.hpp"
#include "twomr/protocol/shapes.hpp"
#include "twomr/scenario/sim_log.hpp"

namespace twomr::cli {
namespace {

constexpr int kExitFailed = 1;
constexpr int kExitUsage = 2;

constexpr const char* kReplayUsage =
    "usage: twomr-sim replay LOG.json [--verify] [--out RESULT.json]\n"
    "\n"
    "Re-runs a simulation's log (a snapshot from sim.snapshot, or a log file of twomr-server's\n"
    "--state-dir) and writes the result JSON (default: standard output).\n"
    "  --verify       check every state hash and checkpoint the log recorded; report the first\n"
    "                 divergence (line, time, robot) and exit with status 1\n"
    "  --out FILE     where to write the result\n";

int usage(const std::string& message) {
  std::cerr << "twomr-sim: " << message << "\n" << kReplayUsage;
  return kExitUsage;
}

// The log's lines: a snapshot's entries, or the lines of a log file (a torn last one dropped).
std::optional<sim::SimLog> read_log(const std::string& path, std::string& problem) {
  std::ifstream in(path, std::ios::binary);
  if (!in) {
    problem = "cannot read " + path;
    return std::nullopt;
  }
  const std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  try {
    const nlohmann::json whole = nlohmann::json::parse(text);
    if (whole.is_object() && whole.contains("format")) return sim::parse_snapshot(whole, "").log;
  } catch (const nlohmann::json::exception&) {
    // Not one JSON value: JSON Lines.
  } catch (const sim::InputError& e) {
    problem = path + ": " + e.what();
    return std::nullopt;
  }
  sim::LogText lines = sim::split_log_text(text);
  if (lines.torn_bytes > 0) {
    std::cerr << "twomr-sim: " << path << ":" << lines.lines.size() + 1 << ": a torn last record ("
              << lines.torn_bytes << " bytes) is left out\n";
  }
  try {
    return sim::SimLog::from_lines(std::move(lines.lines));
  } catch (const sim::LogError& e) {
    problem = path + ": " + e.what();
    return std::nullopt;
  }
}

}  // namespace

int replay_command(const std::vector<std::string>& args) {
  std::optional<std::string> log_path, out_path;
  bool verify = false;
  for (std::size_t i = 0; i < args.size(); ++i) {
    const std::string& arg = args[i];
    if (arg == "--verify") {
      verify = true;
    } else if (arg == "--out") {
      if (i + 1 >= args.size() || args[i + 1].empty()) return usage("--out needs a file name");
      out_path = args[++i];
    } else if (arg == "-h" || arg == "--help") {
      std::cout << kReplayUsage;
      return 0;
    } else if (!arg.empty() && arg[0] == '-') {
      return usage("unknown option '" + arg + "'");
    } else if (!log_path) {
      log_path = arg;
    } else {
      return usage("unexpected argument '" + arg + "'");
    }
  }
  if (!log_path) return usage("missing LOG.json");

  std::string problem;
  std::optional<sim::SimLog> log = read_log(*log_path, problem);
  if (!log) {
    std::cerr << "twomr-sim: " << problem << "\n";
    return kExitUsage;
  }
  sim::Replay replay;
  std::size_t checked = 0;
  try {
    replay = sim::replay_log(*log, sim::ReplayFrom::start, std::numeric_limits<double>::infinity(), nullptr, verify,
                             &checked);
  } catch (const sim::Divergence& e) {
    std::cerr << "twomr-sim: " << *log_path << ":" << e.line() << ": first divergence at t = "
              << sim::format_number(e.t_s()) << " s" << (e.robot().empty() ? "" : ", robot '" + e.robot() + "'")
              << ": " << std::string(e.what()).substr(std::string(e.what()).find(':') + 2) << "\n";
    return kExitFailed;
  } catch (const sim::LogError& e) {
    std::cerr << "twomr-sim: " << *log_path << ":" << e.line() << ": "
              << std::string(e.what()).substr(std::string(e.what()).find(':') + 2) << "\n";
    return kExitFailed;
  } catch (const std::exception& e) {
    std::cerr << "twomr-sim: " << *log_path << ": " << e.what() << "\n";
    return kExitFailed;
  }
  const sim::Simulation& simulation = *replay.simulation;
  if (verify) {
    std::cerr << "twomr-sim: " << *log_path << ": verified " << checked
              << " recorded hashes and checkpoints up to t = " << sim::format_number(simulation.t())
              << " s: every one reproduces\n";
  }
  sim::ScenarioResult result;
  result.name = simulation.name();
  result.t_s = simulation.t();
  result.final_states = simulation.states();
  result.trajectories = simulation.trajectories();
  if (!write_result_text(out_path, protocol::to_json(result).dump() + "\n")) return kExitFailed;
  return 0;
}

}  // namespace twomr::cli
