"""run_scenario's trajectories carry the rest of the state at every sample (currents, slips,
energies): checked against the final state, against a Simulation read sample by sample, and
against energy conservation."""

import numpy as np
import pytest

import twomr
from conftest import SCENARIOS, assert_same_bits, load_scenario

VECTORS = ("current", "slip")
ENERGIES = ("stored", "supplied", "dissipated")


@pytest.mark.parametrize("path", SCENARIOS, ids=lambda p: p.stem)
def test_the_last_sample_is_the_final_state_and_every_sample_a_state(path):
    scenario = load_scenario(path)
    result = twomr.run_scenario(scenario)
    sample_dt = scenario.get("sample_dt", 0.01)
    sim = twomr.Simulation(scenario["robots"], sample_dt=sample_dt, solver=scenario.get("solver"))
    for robot, traj in result.trajectories.items():
        n = len(traj)
        for name in VECTORS:
            assert getattr(traj, name).shape == (n, 3) and getattr(traj, name).dtype == np.float64
        for name in ENERGIES:
            assert getattr(traj, f"energy_{name}").shape == (n,)
        if traj.t[-1] == result.t:  # the shipped durations are sample times
            final = result.final[robot]
            for name in VECTORS:
                assert_same_bits(getattr(traj, name)[-1], final[name], f"{robot} {name}")
            for name in ENERGIES:
                assert_same_bits(getattr(traj, f"energy_{name}")[-1], final["energy"][name], f"{robot} {name}")
    # The same samples read one step at a time from a Simulation, bit for bit (a few of them).
    for k in range(1, 31):
        sim.step(sample_dt)
        for robot, traj in result.trajectories.items():
            state = sim.state(robot)
            assert_same_bits(traj.t[k], state["t"], f"{robot} t[{k}]")
            for name in VECTORS:
                assert_same_bits(getattr(traj, name)[k], state[name], f"{robot} {name}[{k}]")
            for name in ENERGIES:
                assert_same_bits(getattr(traj, f"energy_{name}")[k], state["energy"][name], f"{robot} {name}[{k}]")


@pytest.mark.parametrize("path", SCENARIOS, ids=lambda p: p.stem)
def test_energy_is_conserved_at_every_sample(path):
    # Every robot starts at rest (nothing stored): what was supplied and not dissipated is stored.
    # The accumulators are integrated with the state, so the balance holds to the solver's
    # tolerance relative to the energy that went through.
    scenario = load_scenario(path)
    if "world" in scenario:
        # Contact moves energy between robots and into the contact's own dissipation, which a
        # robot's accumulators do not see; the balance with the contact's terms is checked in
        # tests/sim/robot/contact_test.cpp.
        pytest.skip("robots in contact exchange energy: the per-robot balance does not apply")
    rtol = scenario.get("solver", {}).get("rtol", 1e-6)
    for robot, traj in twomr.run_scenario(scenario).trajectories.items():
        imbalance = traj.energy_supplied - traj.energy_dissipated - traj.energy_stored
        scale = np.maximum(traj.energy_supplied, 1e-12)
        assert traj.energy_stored[0] == 0 and traj.energy_supplied[0] == 0
        assert np.all(np.abs(imbalance) <= 1e3 * rtol * scale + 1e-9), f"{robot}: {np.abs(imbalance).max()}"
        assert np.all(np.diff(traj.energy_dissipated) >= 0), f"{robot}: dissipation is never negative"


def test_torque_drive_draws_no_current_and_voltage_drive_does():
    result = twomr.run_scenario({"duration": 0.2, "robots": [
        {"id": "t", "commands": [{"t": 0, "torque": [0, 1, -1]}]},
        {"id": "v", "drive": "voltage", "commands": [{"t": 0, "voltage": [0, 6, -6]}]}]})
    assert np.all(result.trajectories["t"].current == 0)
    assert np.abs(result.trajectories["v"].current[1:, 1:]).min() > 0


def test_dataframe_columns_and_a_simulation_s_trajectory():
    result = twomr.run_scenario(load_scenario(SCENARIOS[0]))
    traj = next(iter(result.trajectories.values()))
    frame = traj.to_dataframe()
    assert list(frame.columns)[-9:] == ["current_1", "current_2", "current_3", "slip_1", "slip_2", "slip_3",
                                        "energy_stored", "energy_supplied", "energy_dissipated"]
    assert_same_bits(frame["slip_2"].to_numpy(), traj.slip[:, 1], "slip_2")
    # A Simulation records the motion only.
    sim = twomr.Simulation([{"id": "r"}])
    sim.step(0.05)
    recorded = sim.trajectory("r")
    assert recorded.current is None and recorded.energy_supplied is None
    assert "slip_1" not in recorded.to_dataframe().columns


@pytest.mark.parametrize("threads", [1, 2])
def test_a_solver_failure_is_the_one_a_simulation_of_all_the_robots_reports(threads):
    # From rest with no input the solver takes long steps; a command restarts it from a tiny step,
    # which the step budget does not allow: the robot commanded at 0.3 s fails there, before the
    # one commanded at 0.5 s (listed earlier), and every robot is back at 0.3 s.
    robots = [{"id": "a"}, {"id": "late", "commands": [{"t": 0.5, "torque": [0, 1, 1]}]},
              {"id": "early", "commands": [{"t": 0.3, "torque": [0, 1, 1]}]}]
    solver = {"max_num_steps": 20}
    with pytest.raises(twomr.SolverError) as from_run:
        twomr.run_scenario({"duration": 1.0, "robots": robots, "solver": solver}, threads=threads)
    simulation = twomr.Simulation(robots, solver=solver)
    with pytest.raises(twomr.SolverError) as from_step:
        simulation.step(1.0)
    assert str(from_run.value) == str(from_step.value)
    assert str(from_run.value).startswith("robot 'early'")
    assert from_run.value.t == from_step.value.t == simulation.t == pytest.approx(0.3, abs=1e-12)
    assert from_run.value.cvode_flag == from_step.value.cvode_flag


def test_closed_loop_robots_give_the_bits_of_twomr_sim(twomr_sim, tmp_path):
    # Velocity and waypoint commands (the wheel-speed controller ticking at its own period): each
    # robot observed on its own still gives the bits of the whole simulation.
    import json
    import subprocess
    scenario = {"name": "closed-loop", "duration": 1.5, "sample_dt": 0.01, "robots": [
        {"id": "v", "drive": "voltage", "commands": [{"t": 0, "velocity": [0.2, 0, 0.5]},
                                                     {"t": 0.8, "velocity": [0, 0.1, 0], "frame": "world"}]},
        {"id": "w", "drive": "voltage", "pose": [1, 0, 0],
         "commands": [{"t": 0.1, "waypoints": [[1.1, 0.0], [1.1, 0.1]], "speed": 0.2}]},
        {"id": "t", "commands": [{"t": 0, "torque": [0, 1, -1]}]}]}
    path = tmp_path / "scenario.json"
    path.write_text(json.dumps(scenario))
    out = tmp_path / "result.json"
    subprocess.run([twomr_sim, "run", str(path), "--out", str(out)], check=True)
    expected = json.loads(out.read_text())
    result = twomr.run_scenario(scenario, threads=2)
    for robot in expected["robots"]:
        for key in ("pose", "velocity", "wheel_speed", "current", "slip"):
            assert_same_bits(result.final[robot["id"]][key], robot[key], f"{robot['id']} {key}")
    for columns in expected["trajectories"]:
        traj = result.trajectories[columns["id"]]
        assert_same_bits(traj.pose, np.column_stack([columns["x"], columns["y"], columns["theta"]]), "pose")
        assert_same_bits(traj.wheel_speed, np.column_stack(columns["wheel_speed"]), "wheel_speed")  # one list per wheel
        assert_same_bits(traj.slip[-1], result.final[columns["id"]]["slip"], "last slip")
