// The log of a simulation: records, state hashes, snapshots and replay (sim_log.hpp).
#include "twomr/scenario/sim_log.hpp"

#include <algorithm>
#include <array>
#include <bit>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <initializer_list>

#include "sha256.hpp"
#include "twomr/core/errors.hpp"
#include "twomr/core/format.hpp"
#include "twomr/core/json_reader.hpp"
#include "twomr/scenario/json.hpp"

#ifndef TWOMR_VERSION
#define TWOMR_VERSION "0.0.0"
#endif

namespace twomr::sim {
namespace {

using nlohmann::json;
using detail::Sha256;

std::string line_text(std::size_t line) { return "line " + std::to_string(line); }

// A command in the shape of a robot spec's (docs/protocol.md "Command"), without its time.
json command_json(const Command& command, Drive drive) {
  switch (command.kind) {
    case CommandKind::input:
      return json{{to_string(drive), command.value}};
    case CommandKind::velocity:
      return json{{"velocity", command.value}, {"frame", to_string(command.frame)}};
    case CommandKind::waypoints: {
      json points = json::array();
      for (const Waypoint& w : command.waypoints) {
        points.push_back(w.has_theta != 0 ? json{w.x_m, w.y_m, w.theta_rad} : json{w.x_m, w.y_m});
      }
      return json{{"waypoints", points}, {"speed", command.speed_m_s}, {"tolerance", command.tolerance_m}};
    }
  }
  return json::object();
}

json timed_command_json(const Command& command, Drive drive) {
  json j = command_json(command, drive);
  j["t"] = command.t_s;
  return j;
}

// Reads what command_json wrote (with "t", or "at", or neither in `skip`).
Command command_from_json(const json& j, Drive drive, std::initializer_list<const char*> skip) {
  JsonReader reader(j, "command");
  for (const char* key : skip) reader.known(key);
  reader.known("t");
  reader.known("at");
  reader.known("robot");
  if (std::optional<Command> closed = parse_closed_loop_command(reader)) {
    reader.finish();
    return *closed;
  }
  Command command;
  command.value = reader.required(drive == Drive::torque ? "torque" : "voltage").numbers<3>();
  reader.finish();
  return command;
}

json control_json(const ControlState& c) {
  json path = json::array();
  for (const Waypoint& w : c.path) path.push_back(json{w.x_m, w.y_m, w.theta_rad, w.has_theta});
  return json{{"next_tick", c.next_tick},
              {"mode", static_cast<std::int32_t>(c.mode)},
              {"loop_closed", c.loop_closed},
              {"input", c.input},
              {"saturated", c.saturated},
              {"integral", c.integral},
              {"target", c.target_rad_s},
              {"setpoint", c.setpoint},
              {"setpoint_frame", static_cast<std::int32_t>(c.setpoint_frame)},
              {"velocity_command", c.velocity_command},
              {"frame", static_cast<std::int32_t>(c.frame)},
              {"command_t", c.command_t_s},
              {"timed_out", c.timed_out},
              {"path", path},
              {"path_speed", c.path_speed_m_s},
              {"path_tolerance", c.path_tolerance_m},
              {"path_index", c.path_index},
              {"hold_heading", c.hold_heading_rad},
              {"path_start", std::array<double, 2>{c.path_start_x_m, c.path_start_y_m}},
              {"odometry", c.odometry},
              {"odometry_wheel", c.odometry_wheel_rad_s},
              {"odometry_started", c.odometry_started}};
}

ControlState control_from_json(const json& j) {
  ControlState c;
  c.next_tick = j.at("next_tick").get<std::int64_t>();
  c.mode = static_cast<ControlMode>(j.at("mode").get<std::int32_t>());
  c.loop_closed = j.at("loop_closed").get<std::int32_t>();
  c.input = j.at("input").get<Vec3>();
  c.saturated = j.at("saturated").get<std::int32_t>();
  c.integral = j.at("integral").get<Vec3>();
  c.target_rad_s = j.at("target").get<Vec3>();
  c.setpoint = j.at("setpoint").get<Vec3>();
  c.setpoint_frame = static_cast<VelocityFrame>(j.at("setpoint_frame").get<std::int32_t>());
  c.velocity_command = j.at("velocity_command").get<Vec3>();
  c.frame = static_cast<VelocityFrame>(j.at("frame").get<std::int32_t>());
  c.command_t_s = j.at("command_t").get<double>();
  c.timed_out = j.at("timed_out").get<std::int32_t>();
  for (const json& w : j.at("path")) {
    c.path.push_back(Waypoint{w.at(0).get<double>(), w.at(1).get<double>(), w.at(2).get<double>(), w.at(3).get<std::int32_t>()});
  }
  c.path_speed_m_s = j.at("path_speed").get<double>();
  c.path_tolerance_m = j.at("path_tolerance").get<double>();
  c.path_index = j.at("path_index").get<std::int64_t>();
  c.hold_heading_rad = j.at("hold_heading").get<double>();
  const auto path_start = j.at("path_start").get<std::array<double, 2>>();
  c.path_start_x_m = path_start[0];
  c.path_start_y_m = path_start[1];
  c.odometry = j.at("odometry").get<Pose>();
  c.odometry_wheel_rad_s = j.at("odometry_wheel").get<Vec3>();
  c.odometry_started = j.at("odometry_started").get<std::int32_t>();
  return c;
}

json controller_json(const ControllerConfig& c) {
  json j{{"control_period_s", c.control_period_s},
         {"bandwidth_rad_s", c.bandwidth_rad_s},
         {"damping", c.damping},
         {"max_accel_m_s2", c.max_accel_m_s2},
         {"max_angular_accel_rad_s2", c.max_angular_accel_rad_s2},
         {"timeout_s", c.timeout_s},
         {"heading_gain_1_s", c.heading_gain_1_s},
         {"max_omega_rad_s", c.max_omega_rad_s},
         {"approach_gain_1_s", c.approach_gain_1_s},
         {"heading_tolerance_rad", c.heading_tolerance_rad}};
  if (c.kp) j["kp"] = *c.kp;
  if (c.ki) j["ki"] = *c.ki;
  return j;
}

// The world in the shape parse_world reads (docs/protocol.md "World").
json world_json(const World& world) {
  json walls = json::array();
  for (const Wall& w : world.walls) walls.push_back(json{{"name", w.name}, {"from", w.from}, {"to", w.to}});
  json obstacles = json::array();
  for (const Obstacle& o : world.obstacles) {
    if (o.is_disc()) {
      obstacles.push_back(json{{"name", o.name}, {"disc", json{{"center", o.center}, {"radius", o.radius_m}}}});
    } else {
      obstacles.push_back(json{{"name", o.name}, {"polygon", o.polygon}});
    }
  }
  const ContactLaw& c = world.contact;
  json out{{"contact", json{{"stiffness", c.stiffness},
                            {"exponent", c.exponent},
                            {"damping", c.damping_s_m},
                            {"friction", c.friction},
                            {"k_slip", c.k_slip_s_m}}}};
  if (world.arena) out["arena"] = *world.arena;
  if (!walls.empty()) out["walls"] = std::move(walls);
  if (!obstacles.empty()) out["obstacles"] = std::move(obstacles);
  return out;
}

// sim.create's params for the simulation as it was made, so that parse_simulation_config reads
// them back into the same config.
json config_json(const Simulation& sim) {
  json robots = json::array();
  for (const std::string& id : sim.robot_ids()) {
    const RobotSpec& spec = sim.robot_spec(id);
    json params = json::object();
    for (const auto& [name, value] : spec.params) params[name] = value;
    json commands = json::array();
    const std::string key = to_string(spec.drive);
    for (const Command& command : spec.commands) commands.push_back(timed_command_json(command, spec.drive));
    robots.push_back(json{{"id", spec.id},
                          {"controller", controller_json(spec.controller)},
                          {"preset", spec.preset},
                          {"params", params},
                          {"pose", spec.pose},
                          {"drive", key},
                          {"model", to_string(spec.model)},
                          {"commands", commands}});
  }
  const SolverOptions& solver = sim.solver();
  json solver_json{{"rtol", solver.rtol},
                   {"atol", solver.atol},
                   {"max_num_steps", solver.max_num_steps},
                   {"analytic_jacobian", solver.analytic_jacobian}};
  solver_json["max_step"] = solver.max_step_s > 0 ? json(solver.max_step_s) : json(nullptr);
  json out{{"name", sim.name()}, {"sample_dt", sim.sample_dt()}, {"solver", solver_json}, {"robots", robots}};
  if (sim.world()) out["world"] = world_json(*sim.world());
  return out;
}

json robot_checkpoint_json(const RobotCheckpoint& robot, Drive drive) {
  json commands = json::array();
  for (const Command& command : robot.commands) commands.push_back(timed_command_json(command, drive));
  return json{{"x", robot.x}, {"commands", commands}, {"commands_done", robot.commands_done_s},
              {"control", control_json(robot.control)}};
}

json contact_checkpoint_json(const ContactCheckpoint& contact) {
  json islands = json::array();
  for (const IslandCheckpoint& island : contact.islands) {
    json pairs = json::array();
    for (const ContactPair& p : island.pairs) {
      pairs.push_back(json{p.robot, p.other_robot ? json(*p.other_robot) : json(nullptr), p.element});
    }
    islands.push_back(json{{"members", island.members},
                           {"contact_state", island.contact_state},
                           {"pairs", pairs},
                           {"max_step", island.max_step_s}});
  }
  return json{{"grouped_at", contact.grouped_at},
              {"regroup_after", contact.regroup_after},
              {"retired_dissipated", contact.retired_dissipated_J},
              {"islands", islands},
              {"touching_robots", contact.touching_robots},
              {"touching_elements", contact.touching_elements}};
}

ContactCheckpoint contact_checkpoint_from_json(const json& j) {
  ContactCheckpoint out;
  out.grouped_at = j.at("grouped_at").get<std::int64_t>();
  out.regroup_after = j.at("regroup_after").get<std::int64_t>();
  out.retired_dissipated_J = j.at("retired_dissipated").get<double>();
  for (const json& island : j.at("islands")) {
    IslandCheckpoint one;
    one.members = island.at("members").get<std::vector<std::size_t>>();
    one.contact_state = island.at("contact_state").get<std::vector<double>>();
    for (const json& p : island.at("pairs")) {
      ContactPair pair;
      pair.robot = p.at(0).get<std::size_t>();
      if (!p.at(1).is_null()) pair.other_robot = p.at(1).get<std::size_t>();
      pair.element = p.at(2).get<std::size_t>();
      one.pairs.push_back(pair);
    }
    one.max_step_s = island.at("max_step").get<double>();
    out.islands.push_back(std::move(one));
  }
  out.touching_robots = j.at("touching_robots").get<std::vector<std::vector<std::size_t>>>();
  out.touching_elements = j.at("touching_elements").get<std::vector<std::vector<std::string>>>();
  return out;
}

json checkpoint_json(const Simulation& sim, const SimulationCheckpoint& checkpoint) {
  json robots = json::array();
  for (std::size_t i = 0; i < checkpoint.robots.size(); ++i) {
    robots.push_back(robot_checkpoint_json(checkpoint.robots[i], sim.drive(sim.robot_ids()[i])));
  }
  json out{{"sample", checkpoint.sample}, {"robots", robots}};
  if (checkpoint.contact) out["contact"] = contact_checkpoint_json(*checkpoint.contact);
  return out;
}

SimulationCheckpoint parse_checkpoint(const Simulation& sim, const json& record, std::size_t line) {
  try {
    SimulationCheckpoint out;
    out.t_s = record.at("t").get<double>();
    const json& body = record.at("checkpoint");
    out.sample = body.at("sample").get<std::int64_t>();
    const json& robots = body.at("robots");
    if (robots.size() != sim.robot_ids().size()) throw LogError(line, "a checkpoint of another number of robots");
    for (std::size_t i = 0; i < robots.size(); ++i) {
      const json& robot = robots[i];
      const Drive drive = sim.drive(sim.robot_ids()[i]);
      RobotCheckpoint r;
      r.x = robot.at("x").get<std::vector<double>>();
      for (const json& command : robot.at("commands")) {
        Command c = command_from_json(command, drive, {});
        c.t_s = command.at("t").get<double>();
        r.commands.push_back(std::move(c));
      }
      r.commands_done_s = robot.at("commands_done").get<double>();
      r.control = control_from_json(robot.at("control"));
      out.robots.push_back(std::move(r));
    }
    if (body.contains("contact")) out.contact = contact_checkpoint_from_json(body.at("contact"));
    return out;
  } catch (const json::exception& e) {
    throw LogError(line, "a checkpoint that cannot be read: " + std::string(e.what()));
  } catch (const InputError& e) {
    throw LogError(line, "a checkpoint that cannot be read: " + std::string(e.what()));
  }
}

bool same_bits(double a, double b) { return std::bit_cast<std::uint64_t>(a) == std::bit_cast<std::uint64_t>(b); }

// Doubles are written so that they read back bit for bit: equal texts are equal bits.
bool same_robot(const RobotCheckpoint& a, const RobotCheckpoint& b, Drive drive) {
  return robot_checkpoint_json(a, drive).dump() == robot_checkpoint_json(b, drive).dump();
}

// The time at the end of a record's line: every record is written with its keys sorted, and
// "t" sorts last ({"advance": ..., "t": T}), so the time is read without parsing the line.
std::optional<double> tail_time(const std::string& line) {
  const auto key = line.rfind("\"t\":");
  if (key == std::string::npos || line.empty() || line.back() != '}') return std::nullopt;
  const char* begin = line.c_str() + key + 4;
  char* end = nullptr;
  const double t = std::strtod(begin, &end);
  if (end == begin || *end != '}' || end + 1 != line.c_str() + line.size() || !std::isfinite(t)) return std::nullopt;
  return t;
}

bool is_successful_advance(const std::string& line) {
  return line.rfind("{\"advance\":", 0) == 0 && line.find("\"failed\":") == std::string::npos;
}

// A successful advance is needed in a replay only to reach its time: a later advance, command or
// checkpoint record names its own time, which the replay advances to first (a run cut anywhere
// gives the same bits). Before a failed advance it stays, so that the failure is replayed from
// where it was met.
bool replaces_an_advance(const std::string& next) {
  return is_successful_advance(next) || next.rfind("{\"command\":", 0) == 0 || next.rfind("{\"checkpoint\":", 0) == 0;
}

json parse_line(const std::string& text, std::size_t line) {
  try {
    json record = json::parse(text);
    if (!record.is_object()) throw LogError(line, "a record must be a JSON object");
    return record;
  } catch (const json::exception& e) {
    throw LogError(line, "not JSON: " + std::string(e.what()));
  }
}

}  // namespace

std::string program_version() { return TWOMR_VERSION; }

LogError::LogError(std::size_t line, const std::string& what) : std::runtime_error(line_text(line) + ": " + what), line_(line) {}

Divergence::Divergence(std::size_t line, double t_s, std::string robot, const std::string& what)
    : LogError(line, what), t_s_(t_s), robot_(std::move(robot)) {}

StateHash hash_state(const Simulation& sim) {
  const SimulationCheckpoint now = sim.checkpoint();
  StateHash out;
  Sha256 all;
  all.update("twomr-state-1");
  all.update_double(now.t_s);
  all.update_u64(static_cast<std::uint64_t>(now.sample));
  all.update_u64(now.robots.size());
  for (std::size_t i = 0; i < now.robots.size(); ++i) {
    const RobotCheckpoint& robot = now.robots[i];
    const std::string& id = sim.robot_ids()[i];
    Sha256 one;
    one.update_u64(id.size());
    one.update(id);
    one.update_double(now.t_s);
    one.update_u64(robot.x.size());
    for (double v : robot.x) one.update_double(v);
    // What acts from t on: the firmware's state (with the input in force, not when it was
    // given), and the commands scheduled after t.
    one.update(control_json(robot.control).dump());
    one.update_double(robot.commands_done_s);
    const Drive drive = sim.drive(id);
    for (const Command& command : robot.commands) {
      if (command.t_s > now.t_s) one.update(timed_command_json(command, drive).dump());
    }
    const auto digest = one.finish();
    all.update(digest.data(), digest.size());
    out.robots.push_back(detail::to_hex(digest.data(), 8));
  }
  // With a world, the islands (who integrates with whom, their dissipation and step limit) and
  // the regrouping schedule act from t on too.
  if (now.contact) all.update(contact_checkpoint_json(*now.contact).dump());
  const auto digest = all.finish();
  out.state = detail::to_hex(digest.data(), digest.size());
  return out;
}

std::string state_hash(const Simulation& sim) { return hash_state(sim).state; }

// ---- SimLog ----

SimLog::SimLog(const Simulation& sim, int protocol_version) {
  header_ = json{{"twomr_log", kLogFormat},
                 {"program", program_version()},
                 {"protocol", protocol_version},
                 {"checkpoint_interval", sim.checkpoint_interval()},
                 {"config", config_json(sim)}};
  lines_.push_back(header_.dump());
  memory_bytes_ = line_bytes(lines_.back());
}

std::size_t SimLog::line_bytes(const std::string& line) { return sizeof(std::string) + line.capacity() + 1; }

SimLog SimLog::from_lines(std::vector<std::string> lines) {
  if (lines.empty()) throw LogError(1, "the log is empty (no header)");
  SimLog log;
  log.header_ = parse_line(lines[0], 1);
  const json& h = log.header_;
  if (!h.contains("twomr_log") || !h["twomr_log"].is_number_integer()) {
    throw LogError(1, "not a twomr log (the header has no \"twomr_log\" format number)");
  }
  if (h["twomr_log"].get<long long>() != kLogFormat) {
    throw LogError(1, "log format " + h["twomr_log"].dump() + ", this build reads format " + std::to_string(kLogFormat));
  }
  if (!h.contains("program") || !h["program"].is_string()) throw LogError(1, "the header names no program version");
  if (h["program"].get<std::string>() != program_version()) {
    throw LogError(1, "written by twomr " + h["program"].get<std::string>() + ", this is twomr " + program_version() +
                          ": replay it with the build that wrote it");
  }
  if (!h.contains("checkpoint_interval") || !h["checkpoint_interval"].is_number() || !h.contains("config")) {
    throw LogError(1, "the header lacks checkpoint_interval or config");
  }
  log.lines_ = std::move(lines);
  try {
    (void)log.config();
  } catch (const std::exception& e) {
    throw LogError(1, std::string("config: ") + e.what());
  }
  log.memory_bytes_ = 0;
  for (std::size_t i = 0; i < log.lines_.size(); ++i) {
    if (i > 0) log.index_line(i);
    log.memory_bytes_ += line_bytes(log.lines_[i]);
  }
  log.unwritten_from_ = log.lines_.size();
  return log;
}

void SimLog::index_line(std::size_t index) {
  const std::string& line = lines_[index];
  const bool known = line.rfind("{\"advance\":", 0) == 0 || line.rfind("{\"command\":", 0) == 0 ||
                     line.rfind("{\"checkpoint\":", 0) == 0;
  if (!known || !tail_time(line)) {
    throw LogError(index + 1, "not a log record (an advance, a command or a checkpoint ending with its time t)");
  }
  if (line.rfind("{\"checkpoint\":", 0) == 0) {
    checkpoints_.push_back(index);
    checkpoint_bytes_ = std::max(checkpoint_bytes_, line_bytes(line));
  }
}

void SimLog::bound_memory(std::size_t recent_checkpoints) {
  max_checkpoints_ = std::max<std::size_t>(2, recent_checkpoints);
  compact();
}

void SimLog::compact() {
  // A successful advance followed by another record goes (replaces_an_advance).
  std::vector<std::string> kept;
  kept.reserve(lines_.size());
  std::size_t unwritten = unwritten_from_;
  for (std::size_t i = 0; i < lines_.size(); ++i) {
    if (i > 0 && i + 1 < lines_.size() && is_successful_advance(lines_[i]) && replaces_an_advance(lines_[i + 1])) {
      if (i < unwritten_from_) --unwritten;
      continue;
    }
    kept.push_back(std::move(lines_[i]));
  }
  lines_ = std::move(kept);
  unwritten_from_ = std::min(unwritten, lines_.size());
  checkpoints_.clear();
  memory_bytes_ = 0;
  for (std::size_t i = 0; i < lines_.size(); ++i) {
    if (i > 0) index_line(i);
    memory_bytes_ += line_bytes(lines_[i]);
  }
  thin_checkpoints();
}

void SimLog::thin_checkpoints() {
  if (max_checkpoints_ == 0 || checkpoints_.size() <= max_checkpoints_) return;
  // Checkpoint n (the n-th multiple of the interval) at age a = newest - n (in intervals) stays
  // while a < B (= max_checkpoints_), then while n is a multiple of 2^(floor(log2(a / B)) + 1):
  // the spacing of old checkpoints doubles with their age, a checkpoint once dropped is never
  // wanted again, and B / 2 checkpoints are kept per doubling of age (about 70 for a day at the
  // default, 120 for a year). A fork a intervals back replays at most about 2 a / B of them.
  // A snapshot's own first checkpoint (where its log starts) always stays.
  const double interval = header_.at("checkpoint_interval").get<double>();
  if (!(interval > 0)) return;
  auto number = [&](std::size_t index) { return std::llround(record_time(index) / interval); };
  const long long newest = number(checkpoints_.back());
  const auto band = static_cast<long long>(max_checkpoints_);
  std::vector<bool> drop(lines_.size(), false);
  bool any = false;
  for (std::size_t index : checkpoints_) {
    const long long n = number(index), age = newest - n;
    if (age < band || (index == 1 && starts_at_checkpoint())) continue;
    long long step = 2;
    while (step <= age / band) step *= 2;  // 2^(floor(log2(age / band)) + 1)
    if (n % step != 0) drop[index] = any = true;
  }
  if (!any) return;
  std::vector<std::string> kept;
  kept.reserve(lines_.size());
  std::size_t unwritten = unwritten_from_;
  for (std::size_t i = 0; i < lines_.size(); ++i) {
    if (drop[i]) {
      memory_bytes_ -= line_bytes(lines_[i]);
      if (i < unwritten_from_) --unwritten;
      continue;
    }
    kept.push_back(std::move(lines_[i]));
  }
  lines_ = std::move(kept);
  unwritten_from_ = unwritten;
  checkpoints_.clear();
  for (std::size_t i = 1; i < lines_.size(); ++i) {
    if (lines_[i].rfind("{\"checkpoint\":", 0) == 0) checkpoints_.push_back(i);
  }
}

SimulationConfig SimLog::config() const {
  SimulationConfig config = parse_simulation_config(header_.at("config"), "config");
  config.checkpoint_interval_s = header_.at("checkpoint_interval").get<double>();
  return config;
}

double SimLog::record_time(std::size_t index) const { return *tail_time(lines_.at(index)); }

bool SimLog::starts_at_checkpoint() const {
  return header_.value("from_checkpoint", false) && !checkpoints_.empty() && checkpoints_.front() == 1;
}

double SimLog::earliest_t() const { return starts_at_checkpoint() ? record_time(1) : 0.0; }

void SimLog::append(const json& record) {
  std::string line = record.dump();
  if (max_checkpoints_ > 0 && lines_.size() > 1 && is_successful_advance(lines_.back()) && replaces_an_advance(line)) {
    // The advance goes from memory (a file that has it keeps it: a valid log either way).
    memory_bytes_ -= line_bytes(lines_.back());
    lines_.pop_back();
    unwritten_from_ = std::min(unwritten_from_, lines_.size());
  }
  lines_.push_back(std::move(line));
  memory_bytes_ += line_bytes(lines_.back());
  index_line(lines_.size() - 1);
  thin_checkpoints();
}

void SimLog::command(const Simulation& sim, const std::string& robot, double at_s, const Vec3& value) {
  Command input;
  input.value = value;
  command(sim, robot, at_s, input);
}

void SimLog::command(const Simulation& sim, const std::string& robot, double at_s, const Command& given) {
  json body = command_json(given, sim.drive(robot));
  body["robot"] = robot;
  body["at"] = at_s;
  append(json{{"command", body}, {"t", sim.t()}});
}

void SimLog::advanced(const Simulation& sim, double target_s, bool failed) {
  if (!failed) {
    pending_target_s_ = target_s;
    return;
  }
  pending_target_s_.reset();
  const StateHash hash = hash_state(sim);
  append(json{{"advance", target_s}, {"t", sim.t()}, {"failed", true}, {"hash", hash.state}, {"robots", hash.robots}});
}

bool SimLog::flush(const Simulation& sim) {
  if (!pending_target_s_) return false;
  const double target = *pending_target_s_;
  pending_target_s_.reset();
  const StateHash hash = hash_state(sim);
  append(json{{"advance", target}, {"t", sim.t()}, {"hash", hash.state}, {"robots", hash.robots}});
  return true;
}

void SimLog::checkpoint(const Simulation& sim) {
  const SimulationCheckpoint state = sim.checkpoint();
  append(json{{"checkpoint", checkpoint_json(sim, state)}, {"t", state.t_s}});
}

void SimLog::attach(Simulation& sim) {
  sim.on_checkpoint([this](const Simulation& s) { checkpoint(s); });
}

SimLog SimLog::prefix(std::size_t count) const {
  SimLog out;
  out.header_ = header_;
  out.lines_.assign(lines_.begin(), lines_.begin() + static_cast<std::ptrdiff_t>(std::min(count, lines_.size())));
  for (std::size_t index : checkpoints_) {
    if (index < out.lines_.size()) out.checkpoints_.push_back(index);
  }
  for (const std::string& line : out.lines_) out.memory_bytes_ += line_bytes(line);
  out.checkpoint_bytes_ = checkpoint_bytes_;
  return out;
}

json SimLog::snapshot(const Simulation& sim) const {
  json entries = json::array();
  json header = header_;
  header["from_checkpoint"] = true;
  entries.push_back(std::move(header));
  const std::size_t from = checkpoints_.empty() ? 1 : checkpoints_.back();
  for (std::size_t i = from; i < lines_.size(); ++i) entries.push_back(parse_line(lines_[i], i + 1));
  return json{{"format", "twomr-snapshot"},
              {"version", kSnapshotFormat},
              {"t", sim.t()},
              {"state_hash", state_hash(sim)},
              {"log", std::move(entries)}};
}

Snapshot parse_snapshot(const json& j, const std::string& path) {
  JsonReader reader(j, path, "snapshot");
  const JsonValue format = reader.required("format");
  if (format.string() != "twomr-snapshot") format.fail("must be \"twomr-snapshot\"");
  const JsonValue version = reader.required("version");
  if (version.integer() != kSnapshotFormat) {
    version.fail("is " + version.json().dump() + "; this build reads snapshot version " + std::to_string(kSnapshotFormat));
  }
  Snapshot out{SimLog(), 0.0, ""};
  out.t_s = reader.required("t").at_least(0);
  out.state_hash = reader.required("state_hash").nonempty_string();
  std::vector<std::string> lines;
  const JsonValue log = reader.required("log");
  for (const JsonValue& entry : log.elements("log records")) {
    if (!entry.json().is_object()) entry.fail("must be an object (a log record)");
    lines.push_back(entry.json().dump());
  }
  reader.finish();
  try {
    // A snapshot's log starts at its checkpoint whatever its header says (its first record is
    // not a checkpoint the simulation happened to reach in its first advance).
    if (!lines.empty()) {
      json header = parse_line(lines[0], 1);
      header["from_checkpoint"] = true;
      lines[0] = header.dump();
    }
    out.log = SimLog::from_lines(std::move(lines));
  } catch (const LogError& e) {
    const std::string where = log.path() + "[" + std::to_string(e.line() - 1) + "]";
    std::string message = e.what();
    message = where + message.substr(message.find(':'));
    throw InputError(where, message);
  }
  return out;
}

// ---- Replay ----

namespace {

void apply_command(Simulation& sim, const json& record, std::size_t line) {
  const json& command = record.at("command");
  const std::string robot = command.at("robot").get<std::string>();
  if (!sim.has_robot(robot)) throw LogError(line, "a command for robot '" + robot + "', which the simulation has not");
  try {
    sim.send_command(robot, command.at("at").get<double>(), command_from_json(command, sim.drive(robot), {}));
  } catch (const InputError& e) {
    throw LogError(line, "a command that cannot be applied: " + std::string(e.what()));
  }
}

void check_hash(const Simulation& sim, const json& record, std::size_t line) {
  const double t = record.at("t").get<double>();
  if (!same_bits(sim.t(), t)) {
    throw Divergence(line, sim.t(), "", "the replay reached t = " + format_number(sim.t()) + " s, the log t = " +
                                            format_number(t) + " s");
  }
  const StateHash hash = hash_state(sim);
  if (hash.state == record.at("hash").get<std::string>()) return;
  const auto robots = record.at("robots").get<std::vector<std::string>>();
  for (std::size_t i = 0; i < hash.robots.size(); ++i) {
    if (i >= robots.size() || robots[i] != hash.robots[i]) {
      throw Divergence(line, t, sim.robot_ids()[i],
                       "the state diverges at t = " + format_number(t) + " s, robot '" + sim.robot_ids()[i] +
                           "': replayed hash " + hash.robots[i] + ", logged " +
                           (i < robots.size() ? robots[i] : std::string("none")));
    }
  }
  throw Divergence(line, t, "", "the state hash at t = " + format_number(t) + " s differs from the log's");
}

}  // namespace

Replay replay_log(const SimLog& log, ReplayFrom from, double until_s, ThreadPool* pool, bool verify,
                  std::size_t* checked) {
  if (std::isnan(until_s) || until_s < log.earliest_t()) {
    throw std::invalid_argument("t = " + format_number(until_s) + " s is before the earliest time the log holds (" +
                                format_number(log.earliest_t()) + " s)");
  }
  Replay out;
  out.simulation = std::make_unique<Simulation>(log.config());
  Simulation& sim = *out.simulation;
  const std::vector<std::string>& lines = log.lines();
  std::size_t i = 1;
  std::optional<std::size_t> start;
  for (std::size_t index : log.checkpoint_lines()) {
    if (log.record_time(index) > until_s) break;
    if (from == ReplayFrom::last_checkpoint || (index == 1 && log.starts_at_checkpoint())) start = index;
  }
  if (start) {
    const json record = parse_line(lines[*start], *start + 1);
    try {
      sim.restore(parse_checkpoint(sim, record, *start + 1));
    } catch (const std::invalid_argument& e) {
      throw LogError(*start + 1, std::string("a checkpoint that does not fit the simulation: ") + e.what());
    }
    i = *start + 1;
  }
  auto advance = [&](double t_s, std::size_t line) {
    try {
      sim.advance_to(t_s, pool);
    } catch (const SolverError& e) {
      throw Divergence(line, sim.t(), "", std::string("the replay failed where the log did not: ") + e.what());
    }
  };
  out.lines_used = i;
  for (; i < lines.size(); ++i) {
    const std::size_t line = i + 1;
    if (log.record_time(i) > until_s) break;
    const json record = parse_line(lines[i], line);
    try {
      if (record.contains("advance")) {
        const double target = record.at("advance").get<double>();
        const double reached = record.at("t").get<double>();
        const bool failed = record.value("failed", false);
        if (until_s < std::max(target, reached) && !failed) {
          advance(until_s, line);
          out.cut = true;
          break;
        }
        if (failed) {
          bool threw = false;
          try {
            sim.advance_to(target, pool);
          } catch (const SolverError&) {
            threw = true;
          }
          if (!threw && verify) throw Divergence(line, sim.t(), "", "the log's solver failure did not happen in the replay");
        } else {
          advance(target, line);
        }
        if (verify) {
          check_hash(sim, record, line);
          if (checked) ++*checked;
        }
      } else if (record.contains("command")) {
        const double t = record.at("t").get<double>();
        if (sim.t() < t) advance(t, line);
        if (!same_bits(sim.t(), t)) {
          throw Divergence(line, sim.t(), "", "a command at t = " + format_number(t) + " s, the replay is at " +
                                                  format_number(sim.t()) + " s");
        }
        apply_command(sim, record, line);
      } else if (verify) {
        if (checked) ++*checked;
        const SimulationCheckpoint logged = parse_checkpoint(sim, record, line);
        if (sim.t() < logged.t_s) advance(logged.t_s, line);
        const SimulationCheckpoint replayed = sim.checkpoint();
        if (!same_bits(replayed.t_s, logged.t_s) || replayed.sample != logged.sample ||
            replayed.robots.size() != logged.robots.size()) {
          throw Divergence(line, sim.t(), "", "the checkpoint at t = " + format_number(logged.t_s) +
                                                  " s does not match the replay's time or robots");
        }
        for (std::size_t r = 0; r < logged.robots.size(); ++r) {
          if (!same_robot(replayed.robots[r], logged.robots[r], sim.drive(sim.robot_ids()[r]))) {
            throw Divergence(line, logged.t_s, sim.robot_ids()[r],
                             "the state diverges at the checkpoint at t = " + format_number(logged.t_s) +
                                 " s, robot '" + sim.robot_ids()[r] + "'");
          }
        }
        const auto contact_text = [](const std::optional<ContactCheckpoint>& c) {
          return c ? contact_checkpoint_json(*c).dump() : std::string();
        };
        if (contact_text(replayed.contact) != contact_text(logged.contact)) {
          throw Divergence(line, logged.t_s, "", "the contact islands diverge at the checkpoint at t = " +
                                                     format_number(logged.t_s) + " s");
        }
      }
    } catch (const LogError&) {
      throw;
    } catch (const json::exception& e) {
      throw LogError(line, std::string("a record that cannot be read: ") + e.what());
    } catch (const std::exception& e) {
      throw LogError(line, std::string("a record that cannot be applied: ") + e.what());
    }
    out.lines_used = i + 1;
  }
  if (std::isfinite(until_s) && sim.t() < until_s && !out.cut) {
    if (i < lines.size()) {
      advance(until_s, i + 1);
      out.cut = true;
    } else {
      throw std::invalid_argument("t = " + format_number(until_s) + " s is after the end of the log (" +
                                  format_number(sim.t()) + " s)");
    }
  }
  return out;
}

LogText split_log_text(std::string_view text) {
  LogText out;
  std::size_t begin = 0;
  while (begin < text.size()) {
    const auto newline = text.find('\n', begin);
    if (newline == std::string_view::npos) {
      out.torn_bytes = text.size() - begin;
      break;
    }
    out.lines.emplace_back(text.substr(begin, newline - begin));
    begin = newline + 1;
    out.good_bytes = begin;
  }
  return out;
}

}  // namespace twomr::sim
