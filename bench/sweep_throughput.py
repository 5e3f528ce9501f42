#!/usr/bin/env python3
"""twomr.sweep throughput on a real Dask cluster on loopback (docs/performance.md, "Python: in
process and sweeps").

Starts a `dask scheduler` and then 1, then 2 single-threaded `dask worker` processes (no nanny), and
on each cluster: measures Dask's per-task overhead (empty tasks, pipelined), then runs a Monte
Carlo sweep of --runs runs of the paper's circle (one bond-graph robot, 2 s at sample_dt 0.01,
mass and wheel friction drawn at random) with the task size twomr.sweep chooses. Also times the
same sweep serially in this process. Prints one JSON object: runs per second of each, the
overhead, the task size, and whether every table equals the serial one.

    PYTHONPATH=build/python /usr/bin/python3 bench/sweep_throughput.py --runs 10000
"""
import argparse
import json
import os
import subprocess
import sys
import tempfile
import time

import pandas as pd

import twomr.sweep as sweep


def spec(runs):
    return {"scenario": {"name": "circle", "duration": 2.0, "sample_dt": 0.01,
                         "solver": {"rtol": 1e-6, "atol": 1e-9},
                         "robots": [{"id": "bond-graph", "params": {},
                                     "commands": [{"t": 0, "torque": [0, 1, 1]}]}]},
            "samples": runs, "seed": 1,
            "random": {"/robots/0/params/m": {"uniform": [9, 10]},
                       "/robots/0/params/mu_w": {"normal": [0.26, 0.02]}}}


def dask(*args):
    return [sys.executable, "-m", "distributed.cli.dask_" + args[0], *args[1:]]


def start_cluster(folder, workers):
    file = os.path.join(folder, f"scheduler-{workers}.json")
    processes = [subprocess.Popen(dask("scheduler", "--host", "127.0.0.1", "--port", "0", "--no-dashboard",
                                       "--scheduler-file", file),
                                  stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)]
    while not os.path.exists(file) or not open(file).read().strip():
        time.sleep(0.05)
    address = json.load(open(file))["address"]
    processes += [subprocess.Popen(dask("worker", address, "--nthreads", "1", "--no-nanny", "--no-dashboard",
                                        "--host", "127.0.0.1"),
                                   stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
                  for _ in range(workers)]
    return address, processes


def stop(processes):
    for process in reversed(processes):
        process.terminate()
    for process in processes:
        process.wait(timeout=30)


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("--runs", type=int, default=10000)
    parser.add_argument("--serial-runs", type=int, default=1000, help="runs of the serial reference")
    args = parser.parse_args()
    from distributed import Client

    report = {"runs": args.runs}
    start = time.perf_counter()
    serial = sweep.run(spec(args.serial_runs), scheduler="serial")
    report["serial_runs_per_s"] = args.serial_runs / (time.perf_counter() - start)
    with tempfile.TemporaryDirectory() as folder:
        for workers in (1, 2):
            address, processes = start_cluster(folder, workers)
            try:
                with Client(address) as client:
                    client.wait_for_workers(workers)
                    overhead = min(sweep.measure_task_overhead(client, 1000) for _ in range(3))
                    stats = {}
                    start = time.perf_counter()
                    frame = sweep.run(spec(args.runs), scheduler=client, stats=stats)
                    elapsed = time.perf_counter() - start
                report[f"workers_{workers}"] = {
                    "runs_per_s": args.runs / elapsed, "seconds": elapsed, "task_overhead_s": overhead,
                    "runs_per_task": stats["runs_per_task"], "tasks": stats["tasks"],
                    "one_run_s": stats["run_s"],
                    "first_runs_equal_serial": bool(frame.iloc[:len(serial)].reset_index(drop=True).equals(serial)),
                }
            finally:
                stop(processes)
    report["speed_up_2_over_1"] = report["workers_2"]["runs_per_s"] / report["workers_1"]["runs_per_s"]
    json.dump(report, sys.stdout, indent=2)
    print()


if __name__ == "__main__":
    main()
