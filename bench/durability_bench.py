"""Durability figures for docs/performance.md ("Durability").

    python3 bench/durability_bench.py interval  [--sim build/sim/cli/twomr-sim] [--duration 600]
    python3 bench/durability_bench.py server    [--server build/server/twomr-server] [--hours 1]
    python3 bench/durability_bench.py fsync     [--server build/server/twomr-server] [--commands 400]

interval: CPU time of twomr-sim on the 10 robots of scenarios/multi-robot.json for --duration s
  with checkpoints every 1, 10, 60, 600 s and off (the extra cost of the re-inits), and the CPU
  time per simulated second (what a restore replays, at most one interval).
server: a simulation of the 10 robots run for --hours of sim time (24: a day-old one) on a server
  with a state directory (--keep-state DIR keeps it, to profile a restart) (sim.step of 60 s each, then one of --extra s: 59 puts the simulation just before its
  next checkpoint, a restore's worst case); then the time of sim.snapshot, sim.fork (now, and 30 min
  back), sim.create {snapshot}, and a restart (server start to ready line, the log replayed from
  its last checkpoint); log bytes per simulated second and snapshot bytes.
fsync: sim.command round trips with and without --state-dir, same run, alternating.
CPU times are the children's (resource.getrusage), wall times time.perf_counter: the machine is
shared, so compare figures of one run.
"""

import argparse
import json
import os
import resource
import shutil
import signal
import statistics
import subprocess
import sys
import tempfile
import time

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.join(HERE, "..")
sys.path.insert(0, os.path.join(ROOT, "clients", "python"))
from twomr_client import Client  # noqa: E402


def scenario(duration, interval):
    with open(os.path.join(ROOT, "scenarios", "multi-robot.json")) as f:
        s = json.load(f)
    s["duration"] = duration
    s["checkpoint_interval"] = interval
    return s


def child_cpu():
    r = resource.getrusage(resource.RUSAGE_CHILDREN)
    return r.ru_utime + r.ru_stime


def interval_bench(args):
    tmp = tempfile.mkdtemp(prefix="twomr_bench_")
    try:
        rows = []
        for interval in [0, 600, 60, 10, 1]:
            path = os.path.join(tmp, "s.json")
            with open(path, "w") as f:
                json.dump(scenario(args.duration, interval), f)
            best = None
            for _ in range(args.repeat):
                before = child_cpu()
                subprocess.run([args.sim, "run", path, "--out", os.path.join(tmp, "out.json")], check=True)
                cpu = child_cpu() - before
                best = cpu if best is None else min(best, cpu)
            rows.append((interval, best))
        base = rows[0][1]
        print("checkpoint_interval_s  cpu_s  extra_vs_off  cpu_per_sim_s_ms")
        for interval, cpu in rows:
            print("%20s  %6.3f  %+6.1f%%  %8.3f" % (interval or "off", cpu, 100 * (cpu / base - 1),
                                                   1000 * cpu / args.duration))
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


class ServerProcess:
    def __init__(self, server, state_dir=None):
        cmd = [server, "--port", "0", "--threads", "2"]
        if state_dir:
            cmd += ["--state-dir", state_dir]
        start = time.perf_counter()
        self.proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True)
        line = self.proc.stdout.readline()
        self.ready_s = time.perf_counter() - start
        self.port = int(line.rsplit(":", 1)[1])

    def stop(self):
        self.proc.send_signal(signal.SIGTERM)
        self.proc.wait()
        self.proc.stdout.close()


def timed(fn):
    start = time.perf_counter()
    value = fn()
    return time.perf_counter() - start, value


def server_bench(args):
    with open(os.path.join(ROOT, "scenarios", "multi-robot.json")) as f:
        robots = json.load(f)["robots"]
    state_dir = args.keep_state or tempfile.mkdtemp(prefix="twomr_bench_state_")
    os.makedirs(state_dir, exist_ok=True)
    try:
        server = ServerProcess(args.server, state_dir)
        c = Client("127.0.0.1", server.port, timeout=3600)
        sim = c.sim_create(robots=robots, sample_dt=0.01)["sim"]
        steps = int(args.hours * 3600.0 // 60)
        t_sim = time.perf_counter()
        for _ in range(steps):
            c.sim_step(sim, 60.0, timeout=3600)
        # The worst case for a restore: just short of the next checkpoint.
        if args.extra > 0:
            c.sim_step(sim, args.extra, timeout=3600)
        total = c.sim_state(sim)["t"]
        sim_wall = time.perf_counter() - t_sim
        log_path = os.path.join(state_dir, sim + ".log")
        log_bytes = os.path.getsize(log_path)
        t_snap, snap = timed(lambda: c.sim_snapshot(sim))
        snap_bytes = len(json.dumps(snap))
        t_fork_now, fork_now = timed(lambda: c.sim_fork(sim))
        t_fork_past, fork_past = timed(lambda: c.sim_fork(sim, t=total - 1830.0))
        t_create, created = timed(lambda: c.sim_create(snapshot=snap))
        for s in (fork_now["sim"], fork_past["sim"], created["sim"]):
            c.sim_destroy(s)
        c.close()
        server.stop()
        restarted = ServerProcess(args.server, state_dir)
        restart_s = restarted.ready_s
        c = Client("127.0.0.1", restarted.port, timeout=60)
        assert c.sim_state(sim)["t"] == total
        c.close()
        restarted.stop()
        empty = tempfile.mkdtemp(prefix="twomr_bench_empty_")
        bare = ServerProcess(args.server, empty)
        bare_s = bare.ready_s
        bare.stop()
        shutil.rmtree(empty, ignore_errors=True)
        print("10 robots, %.0f s of sim time in %d sim.step of 60 s and one of %g s (%.1f s wall)" %
              (total, steps, args.extra, sim_wall))
        print("log: %d bytes, %.1f bytes per simulated second" % (log_bytes, log_bytes / total))
        print("sim.snapshot %.3f s (%d bytes)" % (t_snap, snap_bytes))
        print("sim.fork now %.3f s, 30.5 min back %.3f s" % (t_fork_now, t_fork_past))
        print("sim.create {snapshot} %.3f s" % t_create)
        print("restart to ready line %.3f s (an empty state dir: %.3f s)" % (restart_s, bare_s))
    finally:
        if not args.keep_state:
            shutil.rmtree(state_dir, ignore_errors=True)


def fsync_bench(args):
    state_dir = tempfile.mkdtemp(prefix="twomr_bench_fsync_")
    servers = {"memory": ServerProcess(args.server), "state-dir": ServerProcess(args.server, state_dir)}
    try:
        clients = {k: Client("127.0.0.1", s.port, timeout=60) for k, s in servers.items()}
        sims = {k: c.sim_create(robots=[{"id": "r1"}])["sim"] for k, c in clients.items()}
        times = {k: [] for k in servers}
        for i in range(args.commands):
            for k in (("memory", "state-dir") if i % 2 == 0 else ("state-dir", "memory")):
                start = time.perf_counter()
                clients[k].sim_command(sims[k], "r1", torque=[0, 1, -1])
                times[k].append(time.perf_counter() - start)
        log_bytes = os.path.getsize(os.path.join(state_dir, sims["state-dir"] + ".log"))
        for k, v in times.items():
            v.sort()
            print("%-9s sim.command round trip: median %.3f ms, p90 %.3f ms (%d calls)" %
                  (k, 1000 * statistics.median(v), 1000 * v[int(0.9 * len(v))], len(v)))
        print("log bytes per command (1 robot, no step between): %.1f" % (log_bytes / args.commands))
        for c in clients.values():
            c.close()
    finally:
        for s in servers.values():
            s.stop()
        shutil.rmtree(state_dir, ignore_errors=True)


def main():
    p = argparse.ArgumentParser()
    p.add_argument("what", choices=["interval", "server", "fsync"])
    p.add_argument("--sim", default=os.path.join(ROOT, "build", "sim", "cli", "twomr-sim"))
    p.add_argument("--server", default=os.path.join(ROOT, "build", "server", "twomr-server"))
    p.add_argument("--duration", type=float, default=600.0)
    p.add_argument("--repeat", type=int, default=2)
    p.add_argument("--hours", type=float, default=1.0)
    p.add_argument("--keep-state", default=None, help="server: use this state directory and keep it (to profile a restart)")
    p.add_argument("--extra", type=float, default=59.0, help="sim s past the last whole minute")
    p.add_argument("--commands", type=int, default=400)
    args = p.parse_args()
    {"interval": interval_bench, "server": server_bench, "fsync": fsync_bench}[args.what](args)


if __name__ == "__main__":
    main()
