// Durability (docs/protocol.md "Durability"): checkpoints re-initialise without changing a run
// that is restored from them, the state hash tells bit-identical states apart from others, and a
// log replays (from the start or from its last checkpoint) to the same bits, reporting the first
// record that diverges.
#include <gtest/gtest.h>

#include <algorithm>
#include <bit>
#include <cmath>
#include <cstdint>
#include <string>
#include <vector>

#include "twomr/scenario/sim_log.hpp"
#include "twomr/scenario/simulation.hpp"

namespace twomr::sim {
namespace {

RobotSpec robot(const std::string& id, ModelKind model, Drive drive, std::vector<Command> commands) {
  RobotSpec spec;
  spec.id = id;
  spec.model = model;
  spec.drive = drive;
  spec.commands = std::move(commands);
  return spec;
}

// Four robots covering both models and both drives; checkpoints every 0.5 s of sim time, so a
// few seconds of simulation pass several of them.
SimulationConfig mixed_config(double checkpoint_interval_s = 0.5) {
  SimulationConfig config;
  config.sample_dt_s = 0.01;
  config.checkpoint_interval_s = checkpoint_interval_s;
  config.robots = {robot("bg-t", ModelKind::bond_graph, Drive::torque, {{0.0, {0, 1, 1}}, {0.73, {0.5, -1, 0.2}}}),
                   robot("ne-t", ModelKind::newton_euler, Drive::torque, {{0.0, {0, 1, -1}}}),
                   robot("bg-v", ModelKind::bond_graph, Drive::voltage, {{0.0, {3, 6, -2}}}),
                   robot("ne-v", ModelKind::newton_euler, Drive::voltage, {{0.25, {6, 0, 6}}})};
  return config;
}

// Every number of every state and trajectory sample since since_s, as bits.
std::vector<std::uint64_t> bits_of(const Simulation& sim, double since_s) {
  std::vector<std::uint64_t> out;
  auto put = [&](double v) { out.push_back(std::bit_cast<std::uint64_t>(v)); };
  put(sim.t());
  for (const RobotState& s : sim.states()) {
    for (double v : s.obs.pose) put(v);
    for (double v : s.obs.velocity) put(v);
    for (double v : s.obs.wheel_speed_rad_s) put(v);
    for (double v : s.obs.current_A) put(v);
    put(s.obs.energy.stored_J);
    put(s.obs.energy.supplied_J);
    put(s.obs.energy.dissipated_J);
  }
  for (const Trajectory& tr : sim.trajectories(since_s)) {
    for (const auto* column : {&tr.t_s, &tr.x_m, &tr.y_m, &tr.theta_rad, &tr.vx_m_s, &tr.vy_m_s, &tr.omega_rad_s}) {
      for (double v : *column) put(v);
    }
    for (const auto& column : tr.wheel_speed_rad_s) {
      for (double v : column) put(v);
    }
  }
  return out;
}

// The same inputs as a live client would give them: steps of uneven length, commands now and ahead.
void drive_through(Simulation& sim, SimLog* log) {
  auto advance = [&](double t) {
    sim.advance_to(t);
    if (log) log->advanced(sim, t, false);
  };
  auto command = [&](const std::string& id, double at, const Vec3& value) {
    if (log) log->flush(sim);
    sim.command(id, at, value);
    if (log) log->command(sim, id, at, value);
  };
  advance(0.337);
  command("ne-t", 0.337, {1, 0, -1});
  advance(0.5);  // exactly a checkpoint
  command("bg-t", 0.5, {0, -1, 1});
  command("bg-v", 1.234, {-6, 3, 3});
  advance(1.1);
  advance(1.61);
  command("ne-v", 1.7, {1, 2, 3});
  advance(2.345);
  if (log) log->flush(sim);
}

TEST(Checkpoints, OffOrNotYetReachedTheyChangeNoBit) {
  // A run shorter than the interval never re-initialises: the same bits as with checkpoints off.
  Simulation off(mixed_config(0.0)), long_interval(mixed_config(60.0));
  drive_through(off, nullptr);
  drive_through(long_interval, nullptr);
  EXPECT_EQ(bits_of(off, 0), bits_of(long_interval, 0));
  EXPECT_EQ(off.checkpoint_every(), 0);
  EXPECT_EQ(long_interval.checkpoint_every(), 6000);
}

TEST(Checkpoints, ARestoreFromACheckpointContinuesBitForBit) {
  Simulation original(mixed_config());
  std::vector<SimulationCheckpoint> taken;
  original.on_checkpoint([&](const Simulation& s) { taken.push_back(s.checkpoint()); });
  drive_through(original, nullptr);
  ASSERT_EQ(taken.size(), 4u);  // 0.5, 1.0, 1.5, 2.0
  for (const SimulationCheckpoint& checkpoint : taken) {
    EXPECT_EQ(checkpoint.t_s, static_cast<double>(checkpoint.sample) * 0.01);
    EXPECT_EQ(checkpoint.sample % 50, 0);
  }

  // From the checkpoint at 1.5 s: the commands given after it, then the same advance.
  Simulation restored(mixed_config());
  restored.restore(taken[2]);
  EXPECT_EQ(restored.t(), 1.5);
  restored.advance_to(1.61);
  restored.command("ne-v", 1.7, {1, 2, 3});
  restored.advance_to(2.345);
  EXPECT_EQ(bits_of(restored, 1.5), bits_of(original, 1.5));
  EXPECT_EQ(state_hash(restored), state_hash(original));
}

TEST(StateHash, EqualExactlyForBitIdenticalStates) {
  Simulation a(mixed_config()), b(mixed_config());
  EXPECT_EQ(state_hash(a), state_hash(b));
  EXPECT_EQ(state_hash(a).size(), 64u);
  a.advance_to(0.2);
  EXPECT_NE(state_hash(a), state_hash(b));
  // Cut differently, the same run: the same hash.
  b.advance_to(0.05);
  b.advance_to(0.2);
  EXPECT_EQ(state_hash(a), state_hash(b));
  // A pending command is part of the state.
  b.command("ne-t", 0.9, {1, 1, 1});
  EXPECT_NE(state_hash(a), state_hash(b));
  a.command("ne-t", 0.9, {1, 1, 1});
  EXPECT_EQ(state_hash(a), state_hash(b));
  const StateHash h = hash_state(a);
  ASSERT_EQ(h.robots.size(), 4u);
  EXPECT_EQ(h.robots[0].size(), 16u);
}

TEST(SimLogReplay, FromTheStartAndFromTheLastCheckpointGiveTheOriginalBits) {
  Simulation original(mixed_config());
  SimLog log(original, 1);
  log.attach(original);
  drive_through(original, &log);
  ASSERT_EQ(log.checkpoint_lines().size(), 4u);

  const SimLog read = SimLog::from_lines(log.lines());
  for (ReplayFrom from : {ReplayFrom::start, ReplayFrom::last_checkpoint}) {
    Replay replay = replay_log(read, from);
    EXPECT_EQ(replay.simulation->t(), original.t());
    EXPECT_EQ(state_hash(*replay.simulation), state_hash(original));
    EXPECT_EQ(bits_of(*replay.simulation, 2.0), bits_of(original, 2.0));
    EXPECT_EQ(replay.lines_used, read.lines().size());
  }
  // From the start the whole trajectory comes back.
  EXPECT_EQ(bits_of(*replay_log(read, ReplayFrom::start).simulation, 0), bits_of(original, 0));
}

TEST(SimLogReplay, AReplayUpToAPastTimeIsTheSimulationAsItWasThen) {
  Simulation original(mixed_config());
  SimLog log(original, 1);
  log.attach(original);
  drive_through(original, &log);

  Simulation then(mixed_config());
  then.advance_to(0.337);
  then.command("ne-t", 0.337, {1, 0, -1});
  then.advance_to(0.5);
  then.command("bg-t", 0.5, {0, -1, 1});
  then.command("bg-v", 1.234, {-6, 3, 3});
  then.advance_to(1.3);
  Replay replay = replay_log(log, ReplayFrom::last_checkpoint, 1.3);
  EXPECT_TRUE(replay.cut);
  EXPECT_EQ(replay.simulation->t(), 1.3);
  EXPECT_EQ(state_hash(*replay.simulation), state_hash(then));
  // ... and both go on alike.
  replay.simulation->advance_to(2.0);
  then.advance_to(2.0);
  EXPECT_EQ(bits_of(*replay.simulation, 1.0), bits_of(then, 1.0));
}

TEST(SimLogReplay, AnAlteredHashIsReportedWithItsLineTimeAndRobot) {
  Simulation original(mixed_config());
  SimLog log(original, 1);
  log.attach(original);
  drive_through(original, &log);
  std::vector<std::string> lines = log.lines();
  // The advance to 1.61 s: change the third robot's hash.
  std::size_t target = 0;
  for (std::size_t i = 1; i < lines.size(); ++i) {
    if (lines[i].rfind("{\"advance\":1.61", 0) == 0) target = i;
  }
  ASSERT_GT(target, 0u);
  nlohmann::json record = nlohmann::json::parse(lines[target]);
  std::string hash = record["robots"][2];
  hash[0] = hash[0] == '0' ? '1' : '0';
  record["robots"][2] = hash;
  record["hash"] = std::string(64, '0');
  lines[target] = record.dump();
  const SimLog edited = SimLog::from_lines(lines);
  try {
    replay_log(edited, ReplayFrom::start);
    FAIL() << "an edited hash must not replay";
  } catch (const Divergence& e) {
    EXPECT_EQ(e.line(), target + 1);
    EXPECT_EQ(e.t_s(), 1.61);
    EXPECT_EQ(e.robot(), "bg-v");
  }
}

TEST(SimLogReplay, TornLinesForeignProgramsAndBrokenRecordsAreRefusedByLine) {
  Simulation original(mixed_config());
  SimLog log(original, 1);
  log.attach(original);
  drive_through(original, &log);
  std::string text;
  for (const std::string& line : log.lines()) text += line + "\n";

  const LogText whole = split_log_text(text);
  EXPECT_EQ(whole.lines, log.lines());
  EXPECT_EQ(whole.torn_bytes, 0u);
  const std::string half_record = "{\"advance\":3,\"t\"";
  const LogText torn = split_log_text(text + half_record);
  EXPECT_EQ(torn.lines.size(), log.lines().size());
  EXPECT_EQ(torn.good_bytes, text.size());
  EXPECT_EQ(torn.torn_bytes, half_record.size());

  std::vector<std::string> foreign = log.lines();
  nlohmann::json header = nlohmann::json::parse(foreign[0]);
  header["program"] = "0.0.1-other";
  foreign[0] = header.dump();
  try {
    SimLog::from_lines(foreign);
    FAIL();
  } catch (const LogError& e) {
    EXPECT_EQ(e.line(), 1u);
    EXPECT_NE(std::string(e.what()).find("0.0.1-other"), std::string::npos) << e.what();
  }

  std::vector<std::string> broken = log.lines();
  broken[3] = "{\"advance\": oops";
  try {
    SimLog::from_lines(broken);
    FAIL();
  } catch (const LogError& e) {
    EXPECT_EQ(e.line(), 4u);
  }
}

TEST(SimLogReplay, ClosedLoopCommandsAndTheControllerStateReplayBitForBit) {
  SimulationConfig config = mixed_config();
  Command path;
  path.kind = CommandKind::waypoints;
  path.t_s = 0.1;
  path.waypoints = {Waypoint{0.3, 0.1, 0, 0}, Waypoint{0.5, 0.4, 1.0, 1}};
  config.robots[1].commands.push_back(path);
  Simulation original(config);
  SimLog log(original, 1);
  log.attach(original);
  original.advance_to(0.61);
  Command velocity;
  velocity.kind = CommandKind::velocity;
  velocity.value = {0.2, -0.1, 0.3};
  velocity.frame = VelocityFrame::world;
  log.flush(original);
  original.send_command("bg-t", 0.61, velocity);
  log.command(original, "bg-t", 0.61, velocity);
  original.advance_to(1.77);
  log.advanced(original, 1.77, false);
  log.flush(original);
  ASSERT_EQ(log.checkpoint_lines().size(), 3u);
  EXPECT_NE(original.control_state("ne-t").mode, ControlMode::open_loop);  // the path drives it

  const SimLog read = SimLog::from_lines(log.lines());
  for (ReplayFrom from : {ReplayFrom::start, ReplayFrom::last_checkpoint}) {
    Replay replay = replay_log(read, from);
    EXPECT_EQ(state_hash(*replay.simulation), state_hash(original));
  }
  // Both go on alike after a restore from the last checkpoint.
  Replay replay = replay_log(read, ReplayFrom::last_checkpoint);
  replay.simulation->advance_to(2.5);
  original.advance_to(2.5);
  EXPECT_EQ(bits_of(*replay.simulation, 1.5), bits_of(original, 1.5));
  EXPECT_EQ(state_hash(*replay.simulation), state_hash(original));
}

TEST(Snapshot, HoldsTheLastCheckpointOnAndReplaysToTheSameHash) {
  Simulation original(mixed_config());
  SimLog log(original, 1);
  log.attach(original);
  drive_through(original, &log);
  const nlohmann::json snapshot = log.snapshot(original);
  EXPECT_EQ(snapshot.at("state_hash"), state_hash(original));
  // The header, the checkpoint at 2.0 s and the advance after it.
  ASSERT_EQ(snapshot.at("log").size(), 3u);
  const Snapshot read = parse_snapshot(nlohmann::json::parse(snapshot.dump()));
  EXPECT_EQ(read.log.earliest_t(), 2.0);
  Replay replay = replay_log(read.log, ReplayFrom::last_checkpoint);
  EXPECT_EQ(state_hash(*replay.simulation), read.state_hash);
  EXPECT_EQ(bits_of(*replay.simulation, 2.0), bits_of(original, 2.0));

  nlohmann::json bad = snapshot;
  bad["log"][0]["twomr_log"] = 99;
  try {
    parse_snapshot(bad);
    FAIL();
  } catch (const InputError& e) {
    EXPECT_EQ(e.field(), "snapshot.log[0]");
  }
}

// Two robots driven at each other across an arena with walls and obstacles (none of which they
// reach), checkpoints every 0.5 s: they start far apart (regrouped every kQuietSamples = 32
// samples, so a checkpoint at 50 samples falls inside a skip), then meet at t = 2.8 s and push
// each other across the checkpoints after it.
SimulationConfig world_config() {
  SimulationConfig config;
  config.sample_dt_s = 0.01;
  config.checkpoint_interval_s = 0.5;
  World world;
  world.arena = {-4, -3, 4, 3};
  world.walls.push_back({"north", {-3, 2.2}, {3, 2.2}});
  world.obstacles.push_back({"rock", {3, -2}, 0.3, {}});
  world.obstacles.push_back({"crate", {}, 0, {{-3.2, -2.2}, {-2.8, -2.2}, {-2.8, -1.8}, {-3.2, -1.8}}});
  world.contact.damping_s_m = 5;  // bounces die out within a few, so the pusher comes to rest on the wall
  config.world = world;
  RobotSpec left = robot("left", ModelKind::bond_graph, Drive::torque, {{0.0, {0, 1, -1}}});
  left.pose = {-1.2, 0, 1.5707963267948966};
  RobotSpec right = robot("right", ModelKind::newton_euler, Drive::torque, {{0.0, {0, 1, -1}}});
  right.pose = {1.2, 0, -1.5707963267948966};
  RobotSpec pusher = robot("pusher", ModelKind::bond_graph, Drive::torque, {{0.0, {0, 1, -1}}});
  pusher.pose = {0, 1.2, 3.141592653589793};  // drives up into the north wall and stays against it
  config.robots = {left, right, pusher};
  return config;
}

void drive_world(Simulation& sim, SimLog* log) {
  auto advance = [&](double t) {
    sim.advance_to(t);
    if (log) log->advanced(sim, t, false);
  };
  advance(0.73);
  advance(1.5);
  advance(2.2);
  if (log) log->flush(sim);
  sim.command("right", 2.2, {0, 0.5, -0.5});
  if (log) log->command(sim, "right", 2.2, Vec3{0, 0.5, -0.5});
  advance(2.61);
  advance(3.0);
  advance(3.77);
  advance(4.3);
  if (log) log->flush(sim);
}

TEST(WorldCheckpoints, IslandsAreInTheCheckpointAndARestoreGoesOnBitForBit) {
  Simulation original(world_config());
  SimLog log(original, 1);
  log.attach(original);
  drive_world(original, &log);
  ASSERT_EQ(log.checkpoint_lines().size(), 8u);  // 0.5, 1.0, ..., 4.0
  // The checkpoints cover every kind of moment: a regrouping skipped (nothing near), a robot
  // pressed against a wall, and the two robots in one island, pushing each other.
  bool in_skip = false, pressed = false, pushing = false;
  double pair_island_at = -1;
  for (std::size_t index : log.checkpoint_lines()) {
    const nlohmann::json record = nlohmann::json::parse(log.lines()[index]);
    const nlohmann::json& contact = record.at("checkpoint").at("contact");
    in_skip = in_skip || (contact.at("regroup_after") == 32 && contact.at("grouped_at") != record.at("checkpoint").at("sample"));
    pressed = pressed || contact.at("touching_elements")[2] == nlohmann::json::array({"north"});
    for (const nlohmann::json& island : contact.at("islands")) {
      if (island.at("members") == nlohmann::json::array({0, 1})) {
        pair_island_at = record.at("t");
        pushing = pushing || contact.at("touching_robots")[0] == nlohmann::json::array({1});
      }
    }
  }
  EXPECT_TRUE(in_skip);
  EXPECT_TRUE(pressed);
  EXPECT_TRUE(pushing);
  ASSERT_GT(pair_island_at, 0);

  // Replayed from its last checkpoint (4.0 s) and from the start: the original's bits.
  const SimLog read = SimLog::from_lines(log.lines());
  ASSERT_TRUE(read.config().world.has_value());
  Replay from_checkpoint = replay_log(read, ReplayFrom::last_checkpoint);
  EXPECT_EQ(from_checkpoint.simulation->first_sample_time(), 4.0);  // not replayed from 0
  EXPECT_EQ(state_hash(*from_checkpoint.simulation), state_hash(original));
  EXPECT_EQ(bits_of(*from_checkpoint.simulation, 4.0), bits_of(original, 4.0));
  Replay from_start = replay_log(read, ReplayFrom::start);
  EXPECT_EQ(bits_of(*from_start.simulation, 0), bits_of(original, 0));

  // Every checkpoint, restored, goes on as the original went on from it.
  for (std::size_t c = 0; c < log.checkpoint_lines().size(); ++c) {
    const std::size_t index = log.checkpoint_lines()[c];
    Replay replay = replay_log(log.prefix(index + 1), ReplayFrom::last_checkpoint);
    Simulation& restored = *replay.simulation;
    EXPECT_EQ(restored.t(), 0.5 * static_cast<double>(c + 1));
    if (restored.t() < 2.2) {
      restored.advance_to(2.2);
      restored.command("right", 2.2, {0, 0.5, -0.5});
    }
    restored.advance_to(4.3);
    EXPECT_EQ(bits_of(restored, restored.first_sample_time()), bits_of(original, restored.first_sample_time()))
        << "from the checkpoint at " << 0.5 * static_cast<double>(c + 1) << " s";
    EXPECT_EQ(state_hash(restored), state_hash(original));
  }
}

TEST(WorldCheckpoints, AForkInThePastAndASnapshotOfAWorldAreTheOriginalsBits) {
  Simulation original(world_config());
  SimLog log(original, 1);
  log.attach(original);
  drive_world(original, &log);

  // A fork at 3.13 s (while the robots push, after the command at 2.2 s) starts from the
  // checkpoint at 3.0 s and continues as the original did.
  Replay fork = replay_log(log, ReplayFrom::last_checkpoint, 3.13);
  EXPECT_EQ(fork.simulation->t(), 3.13);
  EXPECT_EQ(fork.simulation->first_sample_time(), 3.0);
  fork.simulation->advance_to(4.3);
  EXPECT_EQ(bits_of(*fork.simulation, 3.0), bits_of(original, 3.0));
  EXPECT_EQ(state_hash(*fork.simulation), state_hash(original));

  // A snapshot (its log holds the header, the checkpoint at 4.0 s and what follows), read back.
  const Snapshot read = parse_snapshot(nlohmann::json::parse(log.snapshot(original).dump()));
  EXPECT_EQ(read.log.earliest_t(), 4.0);
  Replay replay = replay_log(read.log, ReplayFrom::last_checkpoint);
  EXPECT_EQ(state_hash(*replay.simulation), read.state_hash);
  // Both go on alike, commands and contacts included.
  for (Simulation* sim : {replay.simulation.get(), &original}) {
    sim->command("left", 4.3, {0, -1, 1});
    sim->advance_to(4.9);
  }
  EXPECT_EQ(bits_of(*replay.simulation, 4.0), bits_of(original, 4.0));
  EXPECT_EQ(state_hash(*replay.simulation), state_hash(original));
}

TEST(WorldCheckpoints, ACheckpointThatDoesNotFitTheWorldIsRefused) {
  Simulation original(world_config());
  original.advance_to(0.5);
  SimulationCheckpoint checkpoint = original.checkpoint();
  ASSERT_TRUE(checkpoint.contact.has_value());
  Simulation other(world_config());
  SimulationCheckpoint shared = checkpoint;
  shared.contact->islands = {{{0, 1}, {0.0}, {}, 0.001}, {{1, 2}, {0.0}, {}, 0.001}};
  EXPECT_THROW(other.restore(shared), std::invalid_argument);
  SimulationCheckpoint unknown = checkpoint;
  unknown.contact->touching_elements[2] = {"boulder"};
  EXPECT_THROW(other.restore(unknown), std::invalid_argument);
  SimulationCheckpoint none = checkpoint;
  none.contact.reset();
  EXPECT_THROW(other.restore(none), std::invalid_argument);
  EXPECT_EQ(other.t(), 0.0);  // nothing restored
  other.restore(checkpoint);
  EXPECT_EQ(state_hash(other), state_hash(original));
}

// A client stepping sample by sample (an RL loop): 300 advances of 0.01 s, a command every 50,
// checkpoints every 0.1 s; each advance recorded at once, as the server does before answering.
// An unbounded log and a bounded one hear the same records; a writer appends what the bounded
// one marks unwritten to its "file" after every record, as the server's state directory does.
struct TwoLogs {
  Simulation sim{mixed_config(0.1)};
  SimLog full{sim, 1}, bounded{sim, 1};
  std::vector<std::string> file;
  std::size_t bounded_peak_bytes = 0;
  TwoLogs() {
    bounded.bound_memory(4);
    sim.on_checkpoint([this](const Simulation& s) {
      full.checkpoint(s);
      bounded.checkpoint(s);
    });
  }
  void write() {
    file.insert(file.end(), bounded.lines().begin() + static_cast<std::ptrdiff_t>(bounded.unwritten_from()),
                bounded.lines().end());
    bounded.mark_written();
    bounded_peak_bytes = std::max(bounded_peak_bytes, bounded.memory_bytes());
  }
  void run() {
    write();
    for (int k = 1; k <= 300; ++k) {
      const double t = 0.01 * k;
      sim.advance_to(t);
      for (SimLog* log : {&full, &bounded}) {
        log->advanced(sim, t, false);
        log->flush(sim);
      }
      write();
      if (k % 50 == 0) {
        const Vec3 torque{0.1 * k / 50.0, -1, 1};
        sim.command("bg-t", t, torque);
        for (SimLog* log : {&full, &bounded}) log->command(sim, "bg-t", t, torque);
        write();
      }
    }
  }
};

TEST(SimLogMemory, ABoundedLogKeepsTheLastAdvanceOfARunAndFewCheckpointsAndReplaysToTheSameBits) {
  TwoLogs logs;
  logs.run();
  EXPECT_EQ(logs.full.checkpoint_lines().size(), 30u);
  // The newest 4 (2.7 to 3.0 s) and, older, the even ones of ages 4-7, multiples of 4 of ages
  // 8-15, of 8 of ages 16-31: 3.0 s is checkpoint 30, so 2.6, 2.4, 2.0, 1.6, 0.8.
  std::vector<long long> kept;
  for (std::size_t index : logs.bounded.checkpoint_lines()) kept.push_back(std::llround(logs.bounded.record_time(index) / 0.1));
  EXPECT_EQ(kept, (std::vector<long long>{8, 16, 20, 24, 26, 27, 28, 29, 30}));
  // The header, the commands and the checkpoints kept (the last record is the command at 3.0 s,
  // which names its time): the log grows with the commands only.
  EXPECT_EQ(logs.bounded.lines().size(), 1 + 6 + logs.bounded.checkpoint_lines().size());
  EXPECT_LT(logs.bounded.memory_bytes() * 5, logs.full.memory_bytes());
  EXPECT_LE(logs.bounded_peak_bytes, logs.bounded.memory_bytes() + 2 * logs.bounded.checkpoint_record_bytes());
  // The newest checkpoint is always there.
  EXPECT_EQ(logs.bounded.lines()[logs.bounded.checkpoint_lines().back()],
            logs.full.lines()[logs.full.checkpoint_lines().back()]);

  // From the start, from its last checkpoint, and back in the past: the same as the full log.
  for (ReplayFrom from : {ReplayFrom::start, ReplayFrom::last_checkpoint}) {
    Replay replay = replay_log(logs.bounded, from);
    EXPECT_EQ(state_hash(*replay.simulation), state_hash(logs.sim));
    EXPECT_EQ(bits_of(*replay.simulation, 3.0), bits_of(logs.sim, 3.0));
  }
  for (double t : {0.05, 1.234, 2.95}) {
    EXPECT_EQ(state_hash(*replay_log(logs.bounded, ReplayFrom::last_checkpoint, t).simulation),
              state_hash(*replay_log(logs.full, ReplayFrom::last_checkpoint, t).simulation));
  }
  // The file got every record, in order, exactly once: what the full log holds (a compacted
  // advance was written before the next replaced it in memory).
  EXPECT_EQ(logs.file, logs.full.lines());
  // Loaded back (a restart) and bounded, it compacts alike.
  SimLog loaded = SimLog::from_lines(logs.file);
  loaded.bound_memory(4);
  EXPECT_EQ(loaded.lines(), logs.bounded.lines());
  EXPECT_EQ(loaded.unwritten_from(), loaded.lines().size());  // all on disk already
  EXPECT_EQ(state_hash(*replay_log(loaded, ReplayFrom::last_checkpoint).simulation), state_hash(logs.sim));
}

TEST(SimLogMemory, AFirstAdvancePastACheckpointStillReplaysFromZero) {
  // The first record is a checkpoint the simulation reached in its first advance, not the start
  // of a snapshot's log: the log goes back to t = 0.
  Simulation sim(mixed_config());
  SimLog log(sim, 1);
  log.attach(sim);
  sim.advance_to(0.7);
  log.advanced(sim, 0.7, false);
  log.flush(sim);
  ASSERT_EQ(log.checkpoint_lines().front(), 1u);
  EXPECT_EQ(log.earliest_t(), 0.0);
  Replay replay = replay_log(log, ReplayFrom::start, 0.2);
  EXPECT_EQ(replay.simulation->first_sample_time(), 0.0);
  Simulation then(mixed_config());
  then.advance_to(0.2);
  EXPECT_EQ(state_hash(*replay.simulation), state_hash(then));
}

// Path followers report each waypoint: with a window of 0.5 s of samples, the events older than
// the oldest sample held go with the samples, and the ones held are the unwindowed run's latest.
TEST(EventWindow, EventsOlderThanTheSampleWindowAreDroppedWithIt) {
  auto config = [] {
    SimulationConfig c;
    c.sample_dt_s = 0.01;
    Command path;
    path.kind = CommandKind::waypoints;
    for (int i = 1; i <= 12; ++i) path.waypoints.push_back({0.05 * i, 0.0, 0.0, 0});
    path.speed_m_s = 0.3;
    path.tolerance_m = 0.01;
    c.robots = {robot("r", ModelKind::newton_euler, Drive::torque, {path})};
    return c;
  };
  Simulation whole(config()), windowed(config());
  windowed.keep_latest_samples(50);
  for (double t = 0.37; t < 3.0; t += 0.37) {
    whole.advance_to(t);
    windowed.advance_to(t);
  }
  ASSERT_GT(whole.events().size(), 6u);
  EXPECT_EQ(windowed.events_from(), windowed.first_sample_time());
  EXPECT_GT(windowed.events_from(), 2.0);
  EXPECT_EQ(windowed.events_dropped() + windowed.events().size(), whole.events().size());
  const std::vector<SimEvent> expected = whole.events(windowed.events_from());
  ASSERT_EQ(windowed.events().size(), expected.size());
  for (std::size_t i = 0; i < expected.size(); ++i) {
    EXPECT_EQ(windowed.events()[i].t_s, expected[i].t_s);
    EXPECT_EQ(windowed.events()[i].index, expected[i].index);
  }
  EXPECT_LT(windowed.events().size(), whole.events().size());
  EXPECT_EQ(whole.events_from(), 0.0);
}

}  // namespace
}  // namespace twomr::sim
