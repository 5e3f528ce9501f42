// Durability (docs/protocol.md "Durability"): checkpoints re-initialise without changing a run
// that is restored from them, the state hash tells bit-identical states apart from others, and a
// log replays (from the start or from its last checkpoint) to the same bits, reporting the first
// record that diverges.
#include <gtest/gtest.h>

#include <bit>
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
  shared.contact->islands = {{{0, 1}, 0.0, 0.001}, {{1, 2}, 0.0, 0.001}};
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

}  // namespace
}  // namespace twomr::sim
