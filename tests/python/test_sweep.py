"""twomr.sweep: grid and Monte Carlo semantics, the summary measures against the whole trajectory,
bad specs, failed runs as rows, the command line, and sweeps on a real Dask cluster (a `dask
scheduler` and two `dask worker` processes on loopback) equal to the serial sweep, also when one
worker is killed part way."""

import json
import math
import os
import signal
import subprocess
import sys
import time

import numpy as np
import pandas as pd
import pytest

import twomr
import twomr.sweep as sweep
from conftest import assert_same_bits

SCENARIO = {
    "name": "sweep-base", "duration": 0.5, "sample_dt": 0.01,
    "solver": {"rtol": 1e-6, "atol": 1e-9},
    "robots": [
        {"id": "bg", "model": "bond-graph", "pose": [0, 0, 0], "params": {},
         "commands": [{"t": 0, "torque": [0, 1, 1]}]},
        {"id": "ne", "model": "newton-euler", "pose": [1, 0, 0],
         "commands": [{"t": 0, "torque": [0, 1, -1]}]},
    ],
}
GRID = {"scenario": SCENARIO,
        "grid": {"/robots/0/params/mu_w": [0.2, 0.3, 0.4], "/robots/0/commands/0/torque/1": [0.5, 1.0]}}
MONTE_CARLO = {"scenario": SCENARIO, "samples": 12, "seed": 2026,
               "random": {"/robots/0/params/m": {"uniform": [9, 10]},
                          "/robots/1/pose/2": {"normal": [0, 0.1]},
                          "/robots/1/commands/0/torque": {"choice": [[0, 1, -1], [0, -1, 1], [1, 1, 1]]}}}


def test_grid_is_the_full_factorial_first_pointer_slowest():
    frame = sweep.run(GRID, scheduler="serial")
    assert list(frame.columns) == ["run", "/robots/0/params/mu_w", "/robots/0/commands/0/torque/1", "robot",
                                   *sweep.RESULT_COLUMNS, "error"]
    assert len(frame) == 6 * 2 and frame["error"].isna().all()
    runs = frame.drop_duplicates("run")
    assert list(runs["run"]) == list(range(6))
    assert list(zip(runs["/robots/0/params/mu_w"], runs["/robots/0/commands/0/torque/1"])) == [
        (0.2, 0.5), (0.2, 1.0), (0.3, 0.5), (0.3, 1.0), (0.4, 0.5), (0.4, 1.0)]
    assert list(frame["robot"]) == ["bg", "ne"] * 6
    # Run 3 is the base scenario with mu_w 0.3 and wheel 2's torque 1.0, and nothing else changed.
    expected = json.loads(json.dumps(SCENARIO))
    expected["robots"][0]["params"]["mu_w"] = 0.3
    expected["robots"][0]["commands"][0]["torque"][1] = 1.0
    assert sweep.parse(GRID).scenario_of(3) == expected
    # The Newton-Euler robot does not vary: its rows are the same in every run.
    ne = frame[frame["robot"] == "ne"][list(sweep.RESULT_COLUMNS)].to_numpy()
    assert_same_bits(ne, np.repeat(ne[:1], 6, axis=0), "the unvaried robot")


def test_the_summary_measures_are_those_of_the_whole_trajectory():
    frame = sweep.run(GRID, scheduler="serial")
    parsed = sweep.parse(GRID)
    for i in (0, 5):
        result = twomr.run_scenario(parsed.scenario_of(i))
        for robot in ("bg", "ne"):
            row = frame[(frame["run"] == i) & (frame["robot"] == robot)].iloc[0]
            final, traj = result.final[robot], result.trajectories[robot]
            # The final state, bit for bit: the same run, cut at every sample.
            for column, value in zip(("X", "Y", "theta"), final["pose"]):
                assert_same_bits(row[column], value, column)
            assert_same_bits(row["t"], result.t, "t")
            assert_same_bits(row["energy_supplied_J"], final["energy"]["supplied"], "supplied")
            assert_same_bits(row["energy_dissipated_J"], final["energy"]["dissipated"], "dissipated")
            # The running measures over the samples (the duration is a sample time here).
            steps = np.hypot(np.diff(traj.pose[:, 0]), np.diff(traj.pose[:, 1]))
            assert row["path_length_m"] == pytest.approx(steps.sum(), rel=1e-12)
            assert row["max_slip_m_s"] == np.abs(traj.slip).max()
            # The path is at least as long as the chord, and energy is conserved: what was supplied
            # and not dissipated is stored (it started at rest).
            chord = math.hypot(final["pose"][0] - traj.pose[0, 0], final["pose"][1] - traj.pose[0, 1])
            assert row["path_length_m"] >= chord * (1 - 1e-12)
            stored = final["energy"]["stored"]
            assert row["energy_supplied_J"] - row["energy_dissipated_J"] == pytest.approx(stored, rel=1e-3, abs=1e-6)


def test_monte_carlo_draws_from_the_documented_generator_keyed_by_run_index():
    frame = sweep.run(MONTE_CARLO, scheduler="serial")
    runs = frame.drop_duplicates("run").reset_index(drop=True)
    assert len(runs) == 12 and len(frame) == 24
    choices = [[0, 1, -1], [0, -1, 1], [1, 1, 1]]
    for i, row in runs.iterrows():
        generator = np.random.Generator(np.random.PCG64(np.random.SeedSequence(2026, spawn_key=(i,))))
        assert row["/robots/0/params/m"] == generator.uniform(9, 10)
        assert row["/robots/1/pose/2"] == generator.normal(0, 0.1)
        assert row["/robots/1/commands/0/torque"] == choices[generator.integers(3)]
        assert 9 <= row["/robots/0/params/m"] < 10
    # Every run is its own: another sweep size or task grouping gives the same first runs.
    bigger = dict(MONTE_CARLO, samples=20)
    again = sweep.run(bigger, scheduler="serial")
    pd.testing.assert_frame_equal(again[again["run"] < 12].reset_index(drop=True), frame)
    other = sweep.run(dict(MONTE_CARLO, seed=2027), scheduler="serial")
    assert not other["/robots/0/params/m"].equals(frame["/robots/0/params/m"])


def test_pointers_escape_as_rfc_6901_says_and_may_add_members():
    assert sweep._tokens("/x~0~1y/a~1b/~01", "f") == ["x~/y", "a/b", "~1"]
    spec = {"scenario": {"duration": 0.1, "robots": [{"id": "a/b~c"}]},
            "grid": {"/robots/0/id": ["x/y~z"], "/robots/0/params/m": [9.5]}}
    # robots[0] has no params: the pointer adds the override, as the base could have given it.
    assert sweep.parse(spec).scenario_of(0)["robots"][0] == {"id": "x/y~z", "params": {"m": 9.5}}
    frame = sweep.run(spec, scheduler="serial")
    assert frame["robot"].tolist() == ["x/y~z"] and frame["error"].isna().all()


@pytest.mark.parametrize("spec, field, words", [
    ({"scenario": SCENARIO, "grid": {"/robots/5/params/m": [9]}}, "grid./robots/5/params/m", "not in the scenario"),
    ({"scenario": SCENARIO, "grid": {"/robots/0/id/x": [9]}}, "grid./robots/0/id/x", "not an object or array"),
    ({"scenario": SCENARIO, "grid": {"/robots/0/params/mu_x": [0.1]}}, "grid./robots/0/params/mu_x", "unknown"),
    ({"scenario": SCENARIO, "grid": {"/robots/0/colour": ["red"]}}, "grid./robots/0/colour", "unknown field"),
    ({"scenario": SCENARIO, "grid": {"robots/0/params/m": [9]}}, "grid.robots/0/params/m", "starts with '/'"),
    ({"scenario": SCENARIO, "grid": {"/robots/0/params/m": []}}, "grid./robots/0/params/m", "non-empty"),
    ({"scenario": SCENARIO, "grid": {"/robots/-/params/m": [9]}}, "grid./robots/-/params/m", "not an index"),
    ({"scenario": SCENARIO, "samples": 3, "seed": 1, "random": {"/robots/0/params/m": {"gamma": [1, 2]}}},
     "random./robots/0/params/m", "unknown distribution"),
    ({"scenario": SCENARIO, "samples": 3, "seed": 1, "random": {"/robots/0/params/m": {"uniform": [10, 9]}}},
     "random./robots/0/params/m.uniform", "less than"),
    ({"scenario": SCENARIO, "samples": 3, "seed": 1, "random": {"/robots/0/params/m": {"normal": [10, -1]}}},
     "random./robots/0/params/m.normal[1]", "standard deviation"),
    ({"scenario": SCENARIO, "samples": 3, "seed": 1, "random": {"/robots/0/params/m": {"uniform": [9, "x"]}}},
     "random./robots/0/params/m.uniform[1]", "finite number"),
    ({"scenario": SCENARIO, "samples": 3, "seed": 1, "random": {"/robots/0/params/m": {"choice": []}}},
     "random./robots/0/params/m.choice", "non-empty"),
    ({"scenario": SCENARIO, "samples": 0, "seed": 1, "random": {"/robots/0/params/m": {"choice": [9]}}},
     "samples", ">= 1"),
    ({"scenario": SCENARIO, "samples": 3, "random": {"/robots/0/params/m": {"choice": [9]}}}, "seed", "seed"),
    ({"scenario": SCENARIO, "grid": {"/robots/0/params/m": [9]}, "samples": 3}, "grid", "either"),
    ({"scenario": dict(SCENARIO, duration="long"), "grid": {"/robots/0/params/m": [9]}}, "scenario.duration", None),
    ({"grid": {"/robots/0/params/m": [9]}}, "scenario", "needs"),
    ({"scenario": SCENARIO, "grid": {"/robots/0/params/m": [9]}, "grids": 1}, "grids", "unknown field"),
])
def test_bad_specs_are_refused_naming_the_field(spec, field, words):
    with pytest.raises(sweep.SweepSpecError) as caught:
        sweep.run(spec, scheduler="serial")
    assert caught.value.field == field
    assert str(caught.value).startswith(field)
    if words:
        assert words in str(caught.value)
    assert isinstance(caught.value, ValueError)


def test_failed_runs_are_rows_with_their_error():
    spec = {"scenario": SCENARIO, "grid": {"/robots/0/params/mu_w": [0.3, -1.0],
                                           "/solver/max_num_steps": [500, 1]}}
    frame = sweep.run(spec, scheduler="serial")
    assert len(frame) == 8
    ok = frame[frame["run"] == 0]
    assert ok["error"].isna().all() and ok["X"].notna().all()
    bad_mu = frame[frame["run"] == 2]
    assert bad_mu["error"].str.startswith("InputError: robots[0].params.mu_w").all()
    assert bad_mu["X"].isna().all() and list(bad_mu["robot"]) == ["bg", "ne"]
    solver = frame[frame["run"] == 1]
    assert solver["error"].str.startswith("SolverError").all()
    assert solver[list(sweep.RESULT_COLUMNS)].isna().all().all()


def test_the_example_sweep_is_valid():
    from conftest import SOURCE_DIR
    with open(SOURCE_DIR / "python" / "examples" / "friction-sweep.json", encoding="utf-8") as handle:
        parsed = sweep.parse(json.load(handle))
    assert parsed.size == 200 and parsed.pointers == ["/robots/0/params/mu_w", "/robots/0/params/m"]
    assert 0.2 <= parsed.scenario_of(199)["robots"][0]["params"]["mu_w"] < 0.3


def test_help_shows_the_sweep_docs():
    import pydoc
    text = pydoc.render_doc(sweep, renderer=pydoc.plaintext)
    for words in ("JSON Pointer", "grid", "uniform", "normal", "choice", "SeedSequence", "LocalCluster",
                  "tcp://host:8786", "max_slip_m_s", "path_length_m", "python3 -m twomr.sweep", "run(spec"):
        assert words in text
    assert "twomr.sweep" in pydoc.render_doc(twomr, renderer=pydoc.plaintext)


def test_task_size_follows_the_measured_overhead():
    # 20 times the overhead per task, capped so that each worker gets several tasks.
    assert sweep.task_size(10_000, 2, overhead_s=0.002, run_s=0.001) == 40
    assert sweep.task_size(10_000, 2, overhead_s=0.002, run_s=0.1) == 1
    assert sweep.task_size(40, 2, overhead_s=0.002, run_s=0.0001) == 5
    assert sweep.task_size(1, 8, overhead_s=1.0, run_s=0.001) == 1


def test_the_command_line_writes_the_table_from_a_local_cluster(tmp_path):
    # Without --scheduler: a LocalCluster of worker processes on this machine, the default of run().
    path = tmp_path / "sweep.json"
    path.write_text(json.dumps(GRID))
    out = tmp_path / "results.csv"
    done = subprocess.run([sys.executable, "-m", "twomr.sweep", str(path), "--out", str(out)],
                          capture_output=True, text=True, check=True)
    assert "6/6 runs" in done.stderr
    assert f"6 runs, {math.ceil(6 / int(done.stderr.split(' tasks of ')[1].split()[0]))} tasks" in done.stderr
    assert f"on {os.cpu_count() or 1} workers, 0 failed" in done.stderr
    table = pd.read_csv(out, float_precision="round_trip")
    expected = sweep.run(GRID, scheduler="serial")
    pd.testing.assert_frame_equal(table.drop(columns="error"), expected.drop(columns="error"))
    assert table["error"].isna().all()

    path.write_text(json.dumps({"scenario": SCENARIO, "grid": {"/robots/0/params/mu_x": [1]}}))
    refused = subprocess.run([sys.executable, "-m", "twomr.sweep", str(path), "--scheduler", "serial"],
                             capture_output=True, text=True)
    assert refused.returncode == 2 and "grid./robots/0/params/mu_x" in refused.stderr


# ---- a real cluster on loopback ----------------------------------------------------------------

def _dask(*args):
    # Debian's `dask scheduler` / `dask worker`, the commands docs/python.md gives for a cluster,
    # installed beside this interpreter; the same entry points through it where they are not.
    command = os.path.join(os.path.dirname(sys.executable), "dask")
    if os.access(command, os.X_OK):
        return [command, *args]
    return [sys.executable, "-m", "distributed.cli.dask_" + args[0], *args[1:]]


def _wait_for_file(path, process, what):
    # Bounded by the test's timeout; a process that died is reported at once.
    while not path.exists() or not path.read_text().strip():
        if process.poll() is not None:
            pytest.fail(f"{what} exited with status {process.returncode}")
        time.sleep(0.05)


@pytest.fixture(scope="module")
def cluster(tmp_path_factory):
    """A `dask scheduler` on a free loopback port and two single-threaded `dask worker`s, no nanny
    (so that killing one kills the worker itself). Yields (address, [worker processes])."""
    env = dict(os.environ)
    file = tmp_path_factory.mktemp("dask") / "scheduler.json"
    processes = []
    try:
        scheduler = subprocess.Popen(_dask("scheduler", "--host", "127.0.0.1", "--port", "0", "--no-dashboard",
                                           "--scheduler-file", str(file)),
                                     env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        processes.append(scheduler)
        _wait_for_file(file, scheduler, "dask scheduler")
        address = json.loads(file.read_text())["address"]
        workers = [subprocess.Popen(_dask("worker", address, "--nthreads", "1", "--no-nanny", "--no-dashboard",
                                          "--host", "127.0.0.1", "--name", f"w{k}"),
                                    env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
                   for k in range(2)]
        processes.extend(workers)
        from distributed import Client
        with Client(address) as client:
            client.wait_for_workers(2)
        yield address, workers
    finally:
        for process in reversed(processes):
            if process.poll() is None:
                process.terminate()
        for process in processes:
            try:
                process.wait(timeout=20)
            except subprocess.TimeoutExpired:
                process.kill()
                process.wait()


def test_a_sweep_on_a_scheduler_and_two_workers_equals_the_serial_one(cluster):
    address, _ = cluster
    stats = {}
    on_cluster = sweep.run(MONTE_CARLO, scheduler=address, stats=stats)
    assert stats["workers"] == 2 and stats["task_overhead_s"] > 0 and stats["tasks"] >= 2
    pd.testing.assert_frame_equal(on_cluster, sweep.run(MONTE_CARLO, scheduler="serial"))
    # The task grouping changes nothing either.
    pd.testing.assert_frame_equal(sweep.run(GRID, scheduler=address, runs_per_task=4),
                                  sweep.run(GRID, scheduler="serial"))


def test_killing_a_worker_part_way_still_gives_every_row_identical(cluster):
    # The last test on this cluster: it leaves one worker.
    address, workers = cluster
    spec = dict(MONTE_CARLO, samples=40)
    killed_at = []

    def kill_one_worker(done, total):
        if not killed_at:
            killed_at.append(done)
            os.kill(workers[0].pid, signal.SIGKILL)

    frame = sweep.run(spec, scheduler=address, runs_per_task=1, progress=kill_one_worker)
    assert killed_at and killed_at[0] < 40, "the worker was killed before the sweep was done"
    workers[0].wait(timeout=20)
    assert workers[0].returncode == -signal.SIGKILL
    pd.testing.assert_frame_equal(frame, sweep.run(spec, scheduler="serial"))
