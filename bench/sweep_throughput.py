#!/usr/bin/env python3
"""twomr.sweep throughput on a real Dask cluster on loopback (docs/performance.md, "Python: in
process and sweeps").

Starts a `dask scheduler` and then 1, then 2 single-threaded `dask worker` processes (no nanny), and
on each cluster: measures Dask's per-task overhead (empty tasks, pipelined), then runs a Monte
Carlo sweep of --runs runs of the paper's circle (one bond-graph robot, 2 s at sample_dt 0.01,
mass and wheel friction drawn at random) with the task size twomr.sweep chooses. Also times the
same sweep serially in this process. Prints one JSON object: runs per second of each (wall), runs
per CPU second of the workers (steadier on a shared machine), the CPU time of the scheduler and
this client, the overhead, the task size, and whether the tables equal the serial one.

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


def cpu_seconds(pid):
    # utime + stime of a process, from /proc (the workers are other processes).
    fields = open(f"/proc/{pid}/stat").read().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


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
    # Workers first, then the scheduler; a worker still closing after 20 s is killed.
    for process in reversed(processes):
        process.terminate()
        try:
            process.wait(timeout=20)
        except subprocess.TimeoutExpired:
            process.kill()
            process.wait()


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("--runs", type=int, default=10000)
    parser.add_argument("--serial-runs", type=int, default=1000, help="runs of the serial reference")
    args = parser.parse_args()
    from distributed import Client

    report = {"runs": args.runs}
    start, cpu = time.perf_counter(), time.process_time()
    serial = sweep.run(spec(args.serial_runs), scheduler="serial")
    report["serial_runs_per_s"] = args.serial_runs / (time.perf_counter() - start)
    report["serial_runs_per_cpu_s"] = args.serial_runs / (time.process_time() - cpu)
    print(json.dumps({"serial_runs_per_s": report["serial_runs_per_s"]}), file=sys.stderr, flush=True)
    with tempfile.TemporaryDirectory() as folder:
        for workers in (1, 2):
            address, processes = start_cluster(folder, workers)
            try:
                with Client(address) as client:
                    client.wait_for_workers(workers)
                    overhead = min(sweep.measure_task_overhead(client, 1000) for _ in range(3))
                    stats = {}
                    cpu_before = [cpu_seconds(p.pid) for p in processes]
                    here_before = time.process_time()
                    start = time.perf_counter()
                    frame = sweep.run(spec(args.runs), scheduler=client, stats=stats)
                    elapsed = time.perf_counter() - start
                    here = time.process_time() - here_before
                    cpu = [cpu_seconds(p.pid) - b for p, b in zip(processes, cpu_before)]
                report[f"workers_{workers}"] = {
                    "runs_per_s": args.runs / elapsed, "seconds": elapsed, "task_overhead_s": overhead,
                    "run_task_overhead_s": stats["task_overhead_s"],
                    "runs_per_task": stats["runs_per_task"], "tasks": stats["tasks"],
                    "one_run_s": stats["run_s"],
                    "cpu_s": {"scheduler": cpu[0], "workers": cpu[1:], "client": here},
                    "runs_per_worker_cpu_s": args.runs / sum(cpu[1:]),
                    "first_runs_equal_serial": bool(frame.iloc[:len(serial)].reset_index(drop=True).equals(serial)),
                }
                print(json.dumps({f"workers_{workers}": report[f"workers_{workers}"]}), file=sys.stderr, flush=True)
            finally:
                stop(processes)
    report["speed_up_2_over_1"] = report["workers_2"]["runs_per_s"] / report["workers_1"]["runs_per_s"]
    json.dump(report, sys.stdout, indent=2)
    print()


if __name__ == "__main__":
    main()
