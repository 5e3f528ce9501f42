#!/usr/bin/env python3
"""In-process batch from Python against twomr-sim on the same scenario (docs/performance.md,
"Python: in process and sweeps").

Writes a scenario of --robots bond-graph robots (each its own torques, 2 s at sample_dt 0.01,
the paper's solver settings), then alternates, --repeats times each:
  - `twomr-sim run SCENARIO --out RESULT.json` (a subprocess: start, parse, run, write the JSON);
  - `twomr.run_scenario(scenario)` in this process (dict in, NumPy arrays of every state field out);
  - `twomr.Simulation(...).step(duration)` then `trajectories()` (the motion columns only, the
    simulation advanced in one call): what observing every state field at each sample costs.
Prints one JSON object: the median wall and CPU time of each and their ratio. CPU time (user + sys
of the child, process time here) is the steadier figure on a shared machine.

    PYTHONPATH=build/python /usr/bin/python3 bench/python_batch.py --sim build/sim/cli/twomr-sim
"""
import argparse
import json
import os
import resource
import statistics
import subprocess
import sys
import tempfile
import time

import twomr


def scenario(robots, duration):
    return {"name": f"batch-{robots}", "duration": duration, "sample_dt": 0.01,
            "solver": {"rtol": 1e-6, "atol": 1e-9},
            "robots": [{"id": f"r{i}", "pose": [0.01 * i, 0, 0],
                        "commands": [{"t": 0, "torque": [0.1 * (i % 7), 1.0, -0.5 + 0.01 * (i % 100)]}]}
                       for i in range(robots)]}


def children_cpu():
    usage = resource.getrusage(resource.RUSAGE_CHILDREN)
    return usage.ru_utime + usage.ru_stime


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("--sim", required=True, help="the twomr-sim binary")
    parser.add_argument("--robots", type=int, default=500)
    parser.add_argument("--duration", type=float, default=2.0)
    parser.add_argument("--repeats", type=int, default=5)
    args = parser.parse_args()
    spec = scenario(args.robots, args.duration)
    times = {"twomr-sim": [], "run_scenario": [], "simulation_step": []}
    with tempfile.TemporaryDirectory() as folder:
        path = os.path.join(folder, "scenario.json")
        with open(path, "w", encoding="utf-8") as f:
            json.dump(spec, f)
        out = os.path.join(folder, "result.json")
        for _ in range(args.repeats):
            cpu, wall = children_cpu(), time.perf_counter()
            subprocess.run([args.sim, "run", path, "--out", out], check=True)
            times["twomr-sim"].append((time.perf_counter() - wall, children_cpu() - cpu))
            cpu, wall = time.process_time(), time.perf_counter()
            result = twomr.run_scenario(spec)
            times["run_scenario"].append((time.perf_counter() - wall, time.process_time() - cpu))
            del result
            cpu, wall = time.process_time(), time.perf_counter()
            sim = twomr.Simulation(spec["robots"], sample_dt=spec["sample_dt"], solver=spec["solver"])
            sim.step(args.duration)
            trajectories = sim.trajectories()
            times["simulation_step"].append((time.perf_counter() - wall, time.process_time() - cpu))
            del sim, trajectories
    report = {"robots": args.robots, "duration_s": args.duration, "samples_per_robot": round(args.duration / 0.01) + 1,
              "repeats": args.repeats}
    for name, pairs in times.items():
        report[name] = {"wall_s": statistics.median(p[0] for p in pairs), "cpu_s": statistics.median(p[1] for p in pairs)}
    report["ratio_wall"] = report["run_scenario"]["wall_s"] / report["twomr-sim"]["wall_s"]
    report["ratio_cpu"] = report["run_scenario"]["cpu_s"] / report["twomr-sim"]["cpu_s"]
    report["observing_cpu_ratio"] = report["run_scenario"]["cpu_s"] / report["simulation_step"]["cpu_s"]
    json.dump(report, sys.stdout, indent=2)
    print()


if __name__ == "__main__":
    main()
