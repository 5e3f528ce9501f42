#pragma once
// The log of a simulation, its source of truth (docs/protocol.md "Durability"): how it was made
// (robots, parameters, solver, sample_dt, checkpoint interval, program and protocol versions),
// then one record per line: every command with the sim time it was given at, every advance with
// the time it reached and the state hash there, and the exact state at every checkpoint. Replaying
// it (replay_log) rebuilds the simulation bit for bit and checks every recorded hash on the way;
// from the last checkpoint, a replay costs at most one checkpoint interval of simulated time,
// whatever the simulation's age.
//
// Format, version kLogFormat: JSON Lines. Line 1 is the header
//   {"twomr_log": 1, "program": "0.1.0", "protocol": 1, "checkpoint_interval": 60, "config": {sim.create's params},
//    "from_checkpoint"?: true}
// ("from_checkpoint": the log of a snapshot, or of a simulation made from one, whose line 2 is the
// checkpoint it starts at, not t = 0)
// and every later line one record, with "t" the sim time it applies at:
//   {"command": {"robot", "at", "torque" | "voltage" | "velocity", "frame" | "waypoints", ...}, "t"}
//   {"advance": target, "t": reached, "failed"?: true, "hash", "robots": [robot hash]}
//   {"checkpoint": {"sample", "robots": [{"x", "commands", "commands_done", "control"}]}, "t"}
// Numbers are written so that they read back bit for bit. A new kind of command (one more
// Simulation method that changes inputs) is one more member of "command" written by
// SimLog::command and read by replay_log's apply_command.
#include <cstddef>
#include <cstdint>
#include <limits>
#include <memory>
#include <optional>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

#include <nlohmann/json.hpp>

#include "twomr/scenario/simulation.hpp"

namespace twomr::sim {

class ThreadPool;

inline constexpr int kLogFormat = 1;
inline constexpr int kSnapshotFormat = 1;

// This build's version ("0.1.0"): a log from another one is refused.
std::string program_version();

// The state hash of docs/protocol.md "Durability": SHA-256 over t, the last sample, and for every
// robot its id, its state vector, the input in force and the commands scheduled after t (their
// bits). `robots` holds each robot's own digest, shortened to 16 hex digits, for replay's report.
struct StateHash {
  std::string state;                // 64 hex digits
  std::vector<std::string> robots;  // 16 hex digits each, in robot_ids() order
};
StateHash hash_state(const Simulation& sim);
std::string state_hash(const Simulation& sim);

// A log that cannot be read or replayed, naming its line (1-based: the header is line 1).
class LogError : public std::runtime_error {
 public:
  LogError(std::size_t line, const std::string& what);
  std::size_t line() const { return line_; }

 private:
  std::size_t line_;
};

// Where a replay first gives other bits than the log recorded: the line, the time and the robot
// (empty when it is not one robot's state that differs, e.g. the time reached).
class Divergence : public LogError {
 public:
  Divergence(std::size_t line, double t_s, std::string robot, const std::string& what);
  double t_s() const { return t_s_; }
  const std::string& robot() const { return robot_; }

 private:
  double t_s_;
  std::string robot_;
};

class SimLog {
 public:
  // A new log for a simulation just made (at t = 0) from the config it was made from.
  SimLog(const Simulation& sim, int protocol_version);
  SimLog() = default;  // empty, to be assigned
  // Reads a log from its lines (a state directory's file, a snapshot's entries): the header is
  // checked (format, program version, config), the records only for their framing here (objects
  // of a known kind, with a time), and fully by replay_log. Throws LogError.
  static SimLog from_lines(std::vector<std::string> lines);

  // ---- Records; the simulation as it is just after the change. ----
  // Call flush() before changing the simulation, so that an advance not yet recorded comes first.
  void command(const Simulation& sim, const std::string& robot, double at_s, const Vec3& value);
  // Any command (Simulation::send_command), in the shape of a robot spec's.
  void command(const Simulation& sim, const std::string& robot, double at_s, const Command& command);
  // One Simulation::advance_to(target_s) call. A successful one is coalesced with the following
  // ones until flush(); a failed one (SolverError) is recorded at once.
  void advanced(const Simulation& sim, double target_s, bool failed);
  void checkpoint(const Simulation& sim);  // from Simulation::on_checkpoint
  // Records the coalesced advance, if any (with the hash now); false if there was none.
  bool flush(const Simulation& sim);
  // Listens to the simulation's checkpoints (the log must outlive it, or be detached by another).
  void attach(Simulation& sim);

  // ---- Memory (docs/protocol.md "Durability", "Memory of the log"). ----
  // From now on (and over the lines held now) the log is kept bounded for a long-lived
  // simulation: a successful advance followed by another record (an advance, a command or a
  // checkpoint, each of which names its own time) goes, since a run cut anywhere gives the same
  // bits (its hash is all a replay loses: the state directory's file keeps it); the newest
  // `recent_checkpoints` checkpoints stay, and older ones thin out with their age, their spacing
  // doubling every time their age doubles (a fork far back replays from the checkpoint before it,
  // at most about 2 / recent_checkpoints of the way back). What grows is the commands, one record
  // each, and the checkpoints as the logarithm of the age. A log read for verification
  // (twomr-sim replay) is never bounded.
  void bound_memory(std::size_t recent_checkpoints);
  // The bytes the log's lines hold (their text, the strings and the index), for the memory budget.
  std::size_t memory_bytes() const { return memory_bytes_; }
  // The bytes the largest checkpoint record held so far takes (0 before the first).
  std::size_t checkpoint_record_bytes() const { return checkpoint_bytes_; }
  // For a writer that appends the log to a file: lines from this index on are new or changed since
  // mark_written() (a changed line is a compacted advance: appending it again is a valid log).
  std::size_t unwritten_from() const { return unwritten_from_; }
  void mark_written() { unwritten_from_ = lines_.size(); }
  void mark_unwritten() { unwritten_from_ = 0; }  // a new file: all of it

  const std::vector<std::string>& lines() const { return lines_; }
  const nlohmann::json& header() const { return header_; }
  // The config the simulation was made from (validated, as sim.create would).
  SimulationConfig config() const;
  // Lines of the checkpoints (0-based indices into lines()), in order.
  const std::vector<std::size_t>& checkpoint_lines() const { return checkpoints_; }
  // The time of a line's record (line index 0-based, not the header).
  double record_time(std::size_t index) const;
  // The earliest time a replay can start from: 0, or the first record's when the log starts at a
  // checkpoint (a snapshot's log, or one made from a snapshot: its header says "from_checkpoint").
  double earliest_t() const;
  bool starts_at_checkpoint() const;

  // The first `count` lines (the header included): the log of a fork up to a point.
  SimLog prefix(std::size_t count) const;

  // {"format": "twomr-snapshot", "version", "t", "state_hash", "log": [the header, the last
  // checkpoint, the records after it]}: self-contained, bounded by one checkpoint interval.
  nlohmann::json snapshot(const Simulation& sim) const;

 private:
  void append(const nlohmann::json& record);
  void index_line(std::size_t index);
  // The bounds of bound_memory over every line (after it is turned on or a log is loaded).
  void compact();
  void thin_checkpoints();
  static std::size_t line_bytes(const std::string& line);

  nlohmann::json header_;
  std::vector<std::string> lines_;
  std::vector<std::size_t> checkpoints_;
  std::optional<double> pending_target_s_;
  std::size_t max_checkpoints_ = 0;  // the newest kept whole (bound_memory); 0: unbounded
  std::size_t memory_bytes_ = 0;
  std::size_t checkpoint_bytes_ = 0;
  std::size_t unwritten_from_ = 0;
};

// A snapshot read and checked at the boundary (sim.create {snapshot}): field errors are
// InputErrors naming "snapshot...." paths.
struct Snapshot {
  SimLog log;
  double t_s = 0;
  std::string state_hash;
};
Snapshot parse_snapshot(const nlohmann::json& j, const std::string& path = "snapshot");

struct Replay {
  std::unique_ptr<Simulation> simulation;
  std::size_t lines_used = 0;  // lines of the log replayed (the header included)
  bool cut = false;            // the last advance replayed was cut short at until_s
};

enum class ReplayFrom { start, last_checkpoint };

// Rebuilds the simulation from its log up to until_s (default: its end), from the last checkpoint
// at or before until_s or from the start, checking every hash and checkpoint on the way (unless
// `verify` is false). Throws Divergence at the first record that gives other bits, LogError for a
// record that cannot be applied, std::invalid_argument for an until_s before earliest_t().
// `checked`, if given, counts the hashes and checkpoints compared.
Replay replay_log(const SimLog& log, ReplayFrom from, double until_s = std::numeric_limits<double>::infinity(),
                  ThreadPool* pool = nullptr, bool verify = true, std::size_t* checked = nullptr);

// A log file's text split into lines. A last line without its newline is a torn write (the
// process died in it): it is left out and counted in torn_bytes; good_bytes is where the file
// should be cut to go on appending.
struct LogText {
  std::vector<std::string> lines;
  std::size_t good_bytes = 0;
  std::size_t torn_bytes = 0;
};
LogText split_log_text(std::string_view text);

}  // namespace twomr::sim
