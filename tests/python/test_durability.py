"""Simulation.snapshot(), Simulation.from_snapshot() and Simulation.fork(t): the server's
sim.snapshot, sim.create {snapshot} and sim.fork (docs/protocol.md "Durability") in the process.

What must hold is determinism, not closeness: a fork or a restored snapshot goes on with the same
bits as the simulation it came from (trajectories, states and state hashes compared bit for bit),
"at t" holds exactly the commands given at a sim time <= t, and a snapshot is the server's: its
log replays under `twomr-sim replay --verify` to the same final states.
"""

import copy
import json
import subprocess

import pytest

import twomr
from conftest import assert_same_bits, assert_same_state, assert_same_trajectory

ROBOTS = [
    {"id": "bg", "model": "bond-graph", "commands": [{"t": 0, "torque": [0, 1, 1]}]},
    {"id": "ne", "model": "newton-euler", "drive": "voltage", "pose": [1, 0, 0.5],
     "commands": [{"t": 0, "voltage": [6, -6, 0]}]},
]
# A checkpoint every 0.25 s of sim time, so that forks and snapshots start from a checkpoint's state
# (and not only from t = 0) within a short run.
CHECKPOINTS = {"checkpoint_interval": 0.25}


def simulation(**config):
    return twomr.Simulation(copy.deepcopy(ROBOTS), sample_dt=0.01, **config)


def drive(sim, plan):
    """Steps and commands in order: ("step", dt) or (robot, {keyword: value})."""
    for what, value in plan:
        if what == "step":
            sim.step(value)
        else:
            sim.command(what, **value)
    return sim


def assert_same_simulation(a, b):
    assert a.t == b.t
    assert a.state_hash() == b.state_hash()
    for robot in a.robots:
        assert_same_state(a.state(robot), b.state(robot), robot)


def assert_same_samples(rebuilt, other):
    """The samples a rebuilt simulation has (from the checkpoint it was replayed from on) are the
    other's, bit for bit; returns the time they start at."""
    since = rebuilt.trajectory(rebuilt.robots[0]).t[0]
    for robot in rebuilt.robots:
        assert_same_trajectory(rebuilt.trajectory(robot), other.trajectory(robot, since=since), robot)
    return since


PLAN = [("step", 0.3), ("bg", {"torque": [0.5, -1, 1]}), ("step", 0.37),
        ("ne", {"velocity": [0.1, 0, 0.3]}), ("step", 0.2), ("bg", {"torque": [0, 0, 0], "at": 1.1}), ("step", 0.33)]


def test_a_fork_now_goes_on_as_the_original_and_apart_from_it():
    original = drive(simulation(), PLAN)
    fork = original.fork()
    assert_same_simulation(fork, original)
    assert assert_same_samples(fork, original) == 0.0  # no checkpoint yet: replayed from the start
    # The same calls give the same bits in both...
    for sim in (original, fork):
        drive(sim, [("ne", {"voltage": [1, 2, 3]}), ("step", 0.25)])
    assert_same_simulation(fork, original)
    # ...and a command to one does not reach the other.
    fork.command("bg", torque=[1, 1, 1])
    alone = drive(simulation(), PLAN + [("ne", {"voltage": [1, 2, 3]}), ("step", 0.25)])
    for sim in (original, fork):
        sim.step(0.1)
    alone.step(0.1)
    assert_same_simulation(original, alone)
    assert fork.state_hash() != original.state_hash()


@pytest.mark.parametrize("config", [{}, CHECKPOINTS], ids=["from-t0", "from-checkpoint"])
def test_a_fork_back_in_time_holds_the_commands_given_until_then(config):
    original = drive(simulation(**config), PLAN)
    assert original.t == pytest.approx(1.2)
    # 0.5 is inside the second step (0.3 to 0.67); the command at 0.3 is held, the later ones not.
    fork = original.fork(0.5)
    assert fork.t == 0.5
    expected = drive(simulation(**config), PLAN[:2] + [("step", 0.2)])
    assert_same_simulation(fork, expected)
    # Replayed from the last checkpoint at or before 0.5 (every 0.25 s), or from the start.
    assert assert_same_samples(fork, expected) == (0.5 if config else 0.0)
    # Gone on alone with the original's later calls, it is the original again, bit for bit.
    drive(fork, [("step", 0.17)] + PLAN[3:])
    assert_same_simulation(fork, original)
    assert_same_samples(fork, original)


def test_a_snapshot_rebuilds_the_simulation_and_is_the_servers():
    original = drive(simulation(**CHECKPOINTS), PLAN)
    snapshot = original.snapshot()
    assert snapshot["format"] == "twomr-snapshot" and snapshot["t"] == original.t
    assert snapshot["state_hash"] == original.state_hash()
    # Plain JSON values: written and read back as text, it rebuilds the same state.
    restored = twomr.Simulation.from_snapshot(json.loads(json.dumps(snapshot)), threads=2)
    assert_same_simulation(restored, original)
    for sim in (original, restored):
        drive(sim, [("bg", {"torque": [0, -1, 1]}), ("step", 0.41)])
    assert_same_simulation(restored, original)
    assert assert_same_samples(restored, original) == 1.0  # the snapshot's checkpoint
    # A snapshot of the restored one is a snapshot too (its log goes on from the checkpoint).
    again = twomr.Simulation.from_snapshot(restored.snapshot())
    assert_same_simulation(again, original)


def test_twomr_sim_replays_a_snapshot_to_the_same_states(twomr_sim, tmp_path):
    original = drive(simulation(), PLAN)
    path = tmp_path / "snapshot.json"
    path.write_text(json.dumps(original.snapshot()))
    out = tmp_path / "replayed.json"
    replay = subprocess.run([twomr_sim, "replay", str(path), "--verify", "--out", str(out)],
                            capture_output=True, text=True, timeout=60)
    assert replay.returncode == 0, replay.stderr
    result = json.loads(out.read_text())
    for robot in result["robots"]:
        state = original.state(robot["id"])
        for key in ("pose", "velocity", "wheel_speed", "current", "slip"):
            assert_same_bits(robot[key], state[key], f"{robot['id']} {key}")


def field_of(call):
    with pytest.raises(twomr.InputError) as error:
        call()
    assert str(error.value).startswith(error.value.field)
    return error.value.field


def test_bad_forks_and_snapshots_name_the_field():
    sim = drive(simulation(), PLAN[:1])
    assert field_of(lambda: sim.fork(0.31)) == "t"   # after now
    assert field_of(lambda: sim.fork(-0.1)) == "t"   # before the log's start
    assert field_of(lambda: sim.fork("0.1")) == "t"
    snapshot = sim.snapshot()
    assert field_of(lambda: twomr.Simulation.from_snapshot(dict(snapshot, version=7))) == "snapshot.version"
    assert field_of(lambda: twomr.Simulation.from_snapshot(dict(snapshot, log=[]))) == "snapshot.log[0]"
    # An edited log does not reproduce its recorded hashes: refused, naming the snapshot.
    edited = copy.deepcopy(snapshot)
    edited["log"][0]["config"]["robots"][0]["commands"][0]["torque"] = [0, 1, 1.001]
    assert field_of(lambda: twomr.Simulation.from_snapshot(edited)) == "snapshot"
    # A refused call changes nothing.
    assert sim.t == 0.3 and sim.snapshot() == snapshot


def test_a_simulation_with_a_world_forks_and_restores_too():
    # Robots that may touch run together; at the default interval (60 s) half a second has no
    # checkpoint yet, so a fork or a snapshot replays from t = 0 and still gives the original's
    # bits (world checkpoints themselves: tests/sim/scenario/sim_log_test.cpp WorldCheckpoints).
    from conftest import SOURCE_DIR, load_scenario
    scenario = load_scenario(SOURCE_DIR / "scenarios" / "head-on.json")
    def make():
        return twomr.Simulation(scenario["robots"], sample_dt=scenario.get("sample_dt", 0.01),
                                world=scenario["world"])
    original = make()
    original.step(0.5)
    fork = original.fork(0.25)
    fork.step(0.25)
    assert_same_simulation(fork, original)
    assert assert_same_samples(fork, original) == 0.0
    assert_same_simulation(twomr.Simulation.from_snapshot(original.snapshot()), original)
