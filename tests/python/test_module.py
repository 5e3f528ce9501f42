"""twomr.run_scenario against `twomr-sim run` bit for bit on the shipped scenarios, and the
Simulation API (commands, steps, states, trajectories, pictures) against run_scenario."""

import json
import subprocess
import sys
import struct
import zlib

import numpy as np
import pytest

import twomr
from conftest import (SCENARIOS, SOURCE_DIR, assert_same_bits, assert_same_state, assert_same_trajectory,
                      load_scenario)

sys.path.insert(0, str(SOURCE_DIR / "tests" / "render"))
from world_pixels import check_world_picture  # noqa: E402  (the render tests' pixel reader)

STATE_VECTORS = ("pose", "velocity", "wheel_speed", "current", "slip", "odometry", "target")


def run_twomr_sim(twomr_sim, path, tmp_path):
    out = tmp_path / "result.json"
    subprocess.run([twomr_sim, "run", str(path), "--out", str(out)], check=True)
    with open(out, encoding="utf-8") as handle:
        return json.load(handle)


def test_the_shipped_scenarios_are_found():
    assert {p.name for p in SCENARIOS} >= {"paper-straight.json", "paper-circle.json",
                                           "multi-robot.json", "voltage-drive.json", "square-path.json",
                                           "slip-drift.json", "formation.json", "arena-swarm.json",
                                           "head-on.json"}


@pytest.mark.parametrize("path", SCENARIOS, ids=lambda p: p.stem)
def test_run_scenario_equals_twomr_sim_bit_for_bit(path, twomr_sim, tmp_path):
    expected = run_twomr_sim(twomr_sim, path, tmp_path)
    result = twomr.run_scenario(load_scenario(path))

    assert result.name == expected["name"]
    assert_same_bits(result.t, expected["t"], "t")
    assert list(result.final) == [robot["id"] for robot in expected["robots"]]
    for robot in expected["robots"]:
        state = result.final[robot["id"]]
        assert state.keys() == robot.keys()
        assert state["id"] == robot["id"]
        assert_same_bits(state["t"], robot["t"], f"{robot['id']} t")
        for key in STATE_VECTORS:
            assert state[key].shape == (3,)
            assert_same_bits(state[key], robot[key], f"{robot['id']} {key}")
        for key, joules in robot["energy"].items():
            assert_same_bits(state["energy"][key], joules, f"{robot['id']} energy.{key}")
        assert state["control"] == robot["control"] and state["saturated"] == robot["saturated"]

    assert list(result.trajectories) == [t["id"] for t in expected["trajectories"]]
    for columns in expected["trajectories"]:
        trajectory = result.trajectories[columns["id"]]
        n = len(columns["t"])
        assert len(trajectory) == n and n > 1
        assert trajectory.t.shape == (n,)
        for field in ("pose", "velocity", "wheel_speed"):
            assert getattr(trajectory, field).shape == (n, 3)
            assert getattr(trajectory, field).dtype == np.float64
        assert_same_bits(trajectory.t, columns["t"], "t")
        assert_same_bits(trajectory.pose, np.column_stack([columns["x"], columns["y"], columns["theta"]]), "pose")
        assert_same_bits(trajectory.velocity, np.column_stack([columns["vx"], columns["vy"], columns["omega"]]),
                         "velocity")
        assert_same_bits(trajectory.wheel_speed, np.column_stack(columns["wheel_speed"]), "wheel_speed")
        assert_same_bits(trajectory.odometry,
                         np.column_stack([columns["odometry_x"], columns["odometry_y"], columns["odometry_theta"]]),
                         "odometry")
    assert result.events == expected["events"]


@pytest.mark.parametrize("path", SCENARIOS, ids=lambda p: p.stem)
def test_run_scenario_does_not_depend_on_the_thread_count(path):
    scenario = load_scenario(path)
    one, three = twomr.run_scenario(scenario), twomr.run_scenario(scenario, threads=3)
    for robot_id in one.trajectories:
        assert_same_trajectory(three.trajectories[robot_id], one.trajectories[robot_id], robot_id)
        assert_same_state(three.final[robot_id], one.final[robot_id], robot_id)


def simulation_of(scenario, **extra):
    config = {key: scenario[key] for key in ("robots", "sample_dt", "solver", "name", "world") if key in scenario}
    return twomr.Simulation(**config, **extra)


@pytest.mark.parametrize("path", SCENARIOS, ids=lambda p: p.stem)
def test_simulation_steps_give_the_scenario_bits_wherever_the_run_is_cut(path):
    scenario = load_scenario(path)
    expected = twomr.run_scenario(scenario)
    duration = scenario["duration"]
    # One step, and steps that end between samples as well as on them.
    for cuts in ([duration], [0.255, duration / 2 - 0.255, 0.37, duration / 2 - 0.37]):
        simulation = simulation_of(scenario)
        for dt in cuts:
            simulation.step(dt)
        assert simulation.t == duration
        for robot_id, trajectory in expected.trajectories.items():
            assert_same_trajectory(simulation.trajectory(robot_id), trajectory, f"{robot_id} cut {cuts}")
            assert_same_state(simulation.state(robot_id), expected.final[robot_id], robot_id)


def test_commands_sent_as_calls_equal_commands_in_the_spec():
    scenario = load_scenario(next(p for p in SCENARIOS if p.name == "multi-robot.json"))
    expected = twomr.run_scenario(scenario)
    robots = [{k: v for k, v in robot.items() if k != "commands"} for robot in scenario["robots"]]
    simulation = twomr.Simulation(robots, sample_dt=scenario["sample_dt"], solver=scenario["solver"])
    for robot in scenario["robots"]:
        drive = robot.get("drive", "torque")
        for command in robot["commands"]:
            held_from = simulation.command(robot["id"], **{drive: command[drive]}, at=command["t"])
            assert held_from == command["t"]
    simulation.step(scenario["duration"])
    for robot_id, trajectory in expected.trajectories.items():
        assert_same_trajectory(simulation.trajectory(robot_id), trajectory, robot_id)


def test_a_command_now_after_a_step_equals_the_same_command_scheduled():
    robot = {"id": "r1", "model": "newton-euler"}
    scheduled = twomr.Simulation([dict(robot, commands=[{"t": 0, "torque": [0, 1, -1]},
                                                        {"t": 0.5, "torque": [0.2, 0, 0]}])])
    scheduled.step(1.0)
    live = twomr.Simulation([robot])
    assert live.command("r1", torque=np.array([0.0, 1.0, -1.0])) == 0.0
    live.step(0.5)
    assert live.command("r1", torque=(0.2, 0, 0)) == 0.5
    live.step(0.5)
    assert_same_trajectory(live.trajectory("r1"), scheduled.trajectory("r1"), "r1")


def test_straight_line_physics_through_the_module():
    # docs/model.md "Experiments": torques [0, 1, -1] move the robot along body -y, theta stays 0
    # and the unpowered wheel 1 does not turn; the two models agree.
    simulation = twomr.Simulation([{"id": "bg", "model": "bond-graph"}, {"id": "ne", "model": "newton-euler"}],
                                  sample_dt=0.01)
    for robot_id in simulation.robots:
        simulation.command(robot_id, torque=[0, 1, -1])
    assert simulation.step(2.0) == 2.0
    states = simulation.state()
    assert list(states) == ["bg", "ne"]
    for state in states.values():
        x, y, theta = state["pose"]
        assert y < -1.0 and abs(x) < 1e-9 and abs(theta) < 1e-9
        assert abs(state["wheel_speed"][0]) < 1e-9
        assert state["energy"]["supplied"] > 0
    assert np.allclose(states["bg"]["pose"], states["ne"]["pose"], rtol=1e-4, atol=1e-6)
    trajectory = simulation.trajectory("bg")
    assert len(trajectory) == 201
    assert_same_bits(trajectory.t, np.arange(201) * 0.01, "t")
    assert np.all(np.diff(trajectory.y) < 0)  # keeps going along -y from the first sample on
    assert trajectory.y.base is not None and np.shares_memory(trajectory.y, trajectory.pose)


def test_trajectory_since_and_stride_pick_samples():
    simulation = twomr.Simulation([{"id": "r1", "commands": [{"t": 0, "torque": [0, 1, 1]}]}], sample_dt=0.1)
    simulation.step(1.0)
    whole = simulation.trajectory("r1")
    part = simulation.trajectory("r1", since=0.5, stride=2)
    assert_same_bits(part.t, whole.t[5::2], "t")
    assert_same_bits(part.pose, whole.pose[5::2], "pose")
    assert list(simulation.trajectories()) == ["r1"]


def test_trajectory_to_dataframe():
    simulation = twomr.Simulation([{"id": "r1", "commands": [{"t": 0, "torque": [0, 1, 1]}]}], sample_dt=0.1)
    simulation.step(0.5)
    trajectory = simulation.trajectory("r1")
    frame = trajectory.to_dataframe()
    assert list(frame.columns) == ["t", "x", "y", "theta", "vx", "vy", "omega",
                                   "wheel_speed_1", "wheel_speed_2", "wheel_speed_3"]
    assert_same_bits(frame["omega"].to_numpy(), trajectory.velocity[:, 2], "omega")
    assert_same_bits(frame["wheel_speed_3"].to_numpy(), trajectory.wheel_speed[:, 2], "wheel_speed_3")


def png_size(data):
    assert data[:8] == b"\x89PNG\r\n\x1a\n"
    length, kind = struct.unpack(">I4s", data[8:16])
    assert kind == b"IHDR" and length == 13
    width, height = struct.unpack(">II", data[16:24])
    assert zlib.crc32(data[12:29]) == struct.unpack(">I", data[29:33])[0]
    return width, height


def test_render_draws_pngs_like_twomr_sim(twomr_sim, tmp_path):
    path = next(p for p in SCENARIOS if p.name == "paper-circle.json")
    out = tmp_path / "circle.png"
    subprocess.run([twomr_sim, "run", str(path), "--out", str(tmp_path / "r.json"), "--png", str(out),
                    "--width", "320", "--height", "240"], check=True)
    result = twomr.run_scenario(load_scenario(path))
    picture = result.render(320, 240)
    assert png_size(picture) == (320, 240)
    assert picture == out.read_bytes()  # same tracks, same request: the same picture

    simulation = simulation_of(load_scenario(path))
    simulation.step(2.0)
    assert simulation.render(320, 240) == picture
    assert png_size(simulation.render(64, 48, robots=["newton-euler"], window=[-1, -1, 1, 1], title="")) == (64, 48)


@pytest.mark.parametrize("name", ["arena-swarm", "head-on"])
def test_pictures_draw_the_world(name, twomr_sim, tmp_path):
    """Simulation.render and Result.render show the arena's sides, the walls and the obstacles
    where they are (tests/render/world_pixels.py), the same picture as twomr-sim's."""
    scenario = load_scenario(next(p for p in SCENARIOS if p.stem == name))
    scenario["duration"] = 1.0
    result_picture = twomr.run_scenario(scenario).render(400, 400)
    check_world_picture(result_picture, scenario["world"])
    simulation = simulation_of(scenario)
    simulation.step(1.0)
    assert simulation.render(400, 400) == result_picture
    path = tmp_path / "scenario.json"
    path.write_text(json.dumps(scenario))
    out = tmp_path / "picture.png"
    subprocess.run([twomr_sim, "run", str(path), "--out", str(tmp_path / "r.json"), "--png", str(out),
                    "--width", "400", "--height", "400"], check=True)
    assert out.read_bytes() == result_picture


def test_help_shows_the_docstrings():
    text = __import__("pydoc").render_doc(twomr, renderer=__import__("pydoc").plaintext)
    for name in ("run_scenario", "Simulation", "Result", "Trajectory", "InputError", "SolverError",
                 "step(dt)", "command(robot", "GIL", "snapshot()", "fork(t=None)", "from_snapshot(snapshot"):
        assert name in text
    # Every public member says what it is; a method's text starts with its signature in Python
    # terms (the C++ one pybind11 would write names handles).
    for cls in (twomr.Simulation, twomr.Result, twomr.Trajectory):
        for name in (n for n in dir(cls) if not n.startswith("_")):
            member = getattr(cls, name)
            doc = member.__doc__ or ""
            assert len(doc) > 10, f"{cls.__name__}.{name} has no docstring"
            if callable(member) and not isinstance(member, property):
                assert doc.startswith(("Simulation." if name == "from_snapshot" else "") + name + "("), (cls, name, doc)
    assert twomr.Simulation.__module__ == "twomr"
    assert twomr.__version__.count(".") == 2


def test_velocity_and_waypoint_commands_through_the_module():
    sim = twomr.Simulation([{"id": "r", "drive": "voltage", "params": {"mu_w": 50}}])
    sim.command("r", velocity=[0.1, 0, 0], frame="world")
    sim.step(2.0)
    state = sim.state("r")
    assert state["control"] == "velocity"
    assert abs(state["velocity"][0] - 0.1) < 1e-3
    sim.command("r", waypoints=[[0.4, 0.1]], speed=0.3, tolerance=0.02)
    sim.step(3.0)
    assert [e["event"] for e in sim.events()] == ["waypoint", "arrived"]
    assert np.hypot(*(sim.state("r")["odometry"][:2] - [0.4, 0.1])) < 0.02
    with pytest.raises(twomr.InputError) as caught:
        sim.command("r", waypoints=[[0, 0]], speed=-1)
    assert caught.value.field == "speed"
