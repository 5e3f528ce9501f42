#!/usr/bin/env python3
"""Reads the files scripts/bench-sim.sh wrote into one results folder and prints the figures of
docs/performance.md: medians over repetitions, the spread (min..max) as the noise, and every ratio
taken between runs of the same invocation."""
import json
import math
import os
import statistics
import sys


def load(folder, name):
    path = os.path.join(folder, name)
    if not os.path.exists(path):
        return None
    with open(path) as f:
        return json.load(f)


def runs_by_name(gbench):
    """Google Benchmark JSON -> {name: [iteration runs]} (aggregates dropped, medians done here)."""
    out = {}
    for b in gbench["benchmarks"]:
        if b.get("run_type") == "aggregate":
            continue
        out.setdefault(b["run_name"], []).append(b)
    return out


def to_seconds(value, unit):
    return value * {"ns": 1e-9, "us": 1e-6, "ms": 1e-3, "s": 1.0}[unit]


def med(runs, key):
    return statistics.median(to_seconds(r[key], r["time_unit"]) for r in runs)


def spread(runs, key):
    values = [to_seconds(r[key], r["time_unit"]) for r in runs]
    m = statistics.median(values)
    return f"{100 * (min(values) / m - 1):+.0f}%..{100 * (max(values) / m - 1):+.0f}%"


def fmt(seconds):
    if seconds < 1e-6:
        return f"{seconds * 1e9:.0f} ns"
    if seconds < 1e-3:
        return f"{seconds * 1e6:.1f} us"
    if seconds < 1:
        return f"{seconds * 1e3:.2f} ms"
    return f"{seconds:.2f} s"


def main(folder):
    lines = []
    say = lines.append
    counts = load(folder, "instructions.json") or {}

    rhs = load(folder, "rhs.json")
    if rhs:
        r = runs_by_name(rhs)
        say("## Right-hand side and Jacobian (one evaluation, torque drive, state at t = 1 s of the circle)\n")
        say(f"{len(r['BM_Rhs/bond_graph'])} repetitions, random interleaving; median wall and CPU time, spread of wall time.\n")
        say("| evaluation | bond-graph plan | Newton-Euler | ratio BG/NE (wall) | ratio (CPU) | ratio (instructions) |")
        say("| --- | --- | --- | --- | --- | --- |")
        for what, key in (("rhs", "Rhs"), ("Jacobian", "Jacobian")):
            bg, ne = r[f"BM_{key}/bond_graph"], r[f"BM_{key}/newton_euler"]
            ratio_i = ""
            ib, inn = counts.get(f"{what}_bond_graph"), counts.get(f"{what}_newton_euler")
            if ib and inn:
                ratio_i = f"{ib / inn:.2f} ({ib:.0f} vs {inn:.0f} instr.)"
            say(f"| {what} | {fmt(med(bg, 'real_time'))} (CPU {fmt(med(bg, 'cpu_time'))}, {spread(bg, 'real_time')}) "
                f"| {fmt(med(ne, 'real_time'))} (CPU {fmt(med(ne, 'cpu_time'))}, {spread(ne, 'real_time')}) "
                f"| {med(bg, 'real_time') / med(ne, 'real_time'):.2f} | {med(bg, 'cpu_time') / med(ne, 'cpu_time'):.2f} | {ratio_i} |")
        say("")

    circle = load(folder, "circle.json")
    scipy_runs = [s for s in (load(folder, f"scipy_{k}.json") for k in range(1, 4)) if s]
    if circle:
        r = runs_by_name(circle)
        say("## One robot, the circle experiment (2 s, torque [0, 1, 1] N m, sample_dt 0.01 s)\n")
        say("| variant | wall (median, spread) | CPU | x real time (wall) | x real time (CPU) | steps | rhs evals | Jacobians |")
        say("| --- | --- | --- | --- | --- | --- | --- | --- |")
        for name, runs in r.items():
            w, c = med(runs, "real_time"), med(runs, "cpu_time")
            say(f"| {name} | {fmt(w)} ({spread(runs, 'real_time')}) | {fmt(c)} | {2.0 / w:.0f} | {2.0 / c:.0f} "
                f"| {runs[0]['steps']:.0f} | {runs[0]['rhs_evals']:.0f} | {runs[0]['jac_evals']:.0f} |")
        say("")
        if scipy_runs:
            sw = statistics.median(t for s in scipy_runs for t in s["times_s"])
            sc = statistics.median(s["median_cpu_s"] for s in scipy_runs)
            s0 = scipy_runs[0]
            say(f"SciPy {s0['scipy']} / NumPy {s0['numpy']} / Python {s0['python']} solve_ivp BDF (rtol 1e-6, atol 1e-9, "
                f"finite-difference Jacobian): {fmt(sw)} wall, {fmt(sc)} CPU (median of "
                f"{sum(len(s['times_s']) for s in scipy_runs)} solves in {len(scipy_runs)} rounds interleaved with twomr), "
                f"nfev {s0['nfev']}, njev {s0['njev']}, LU {s0['nlu']}.\n")
            # SciPy's model is defined once, outside its timed solves: BM_CircleSimulation (plan
            # retained from the run before) is the same measurement; the cold one adds the compile.
            for name, label, key in (("BM_CircleSimulation", "Simulation, bond graph, model compiled before",
                                      "circle_twomr"),
                                     ("BM_CircleSimulationCold", "Simulation, bond graph, model compiled in the run",
                                      "circle_twomr_cold")):
                if name not in r:
                    continue
                tw, tc = med(r[name], "real_time"), med(r[name], "cpu_time")
                ratio_line = f"**twomr ({label}) vs SciPy: {sw / tw:.0f}x faster (wall), {sc / tc:.0f}x (CPU)"
                if counts.get(key) and counts.get("circle_scipy"):
                    ratio_line += (f", {counts['circle_scipy'] / counts[key]:.0f}x fewer instructions "
                                   f"({counts[key] / 1e6:.2f} M vs {counts['circle_scipy'] / 1e6:.1f} M per run)")
                say(ratio_line + ".**\n")
        final = load(folder, "circle_final.json")
        if final and scipy_runs:
            sf = scipy_runs[0]["final"]
            say("Same equations? Final state at t = 2 s:\n")
            say("| | X (m) | Y (m) | theta (rad) | phidot_1 (rad/s) |")
            say("| --- | --- | --- | --- | --- |")
            for label, f in (("twomr bond graph", final["bond-graph"]), ("twomr Newton-Euler", final["newton-euler"]),
                             ("SciPy", sf)):
                say(f"| {label} | {f['pose'][0]:.7f} | {f['pose'][1]:.7f} | {f['pose'][2]:.7f} | {f['wheel_speed'][0]:.6f} |")
            say("")

    many = load(folder, "many.json")
    many_big = load(folder, "many_10000.json")
    if many or many_big:
        runs = {}
        for doc in (many, many_big):
            if doc:
                runs.update(runs_by_name(doc))
        say("## Many robots (mixed commands, 10 s of sim time, no trajectory recorded)\n")
        say("Wall figures depend on how much of the shared machine the run got (cores used = CPU / wall); "
            "robot-s per CPU s does not.\n")
        say("| robots | threads | wall (median) | robot-s per wall s | x real time (batch) | cores used | robot-s per CPU s "
            "| heap per robot | speed-up 2 vs 1 thread (wall) |")
        say("| --- | --- | --- | --- | --- | --- | --- | --- | --- |")
        for variant in ("BM_ManyRobots", "BM_ManyRobotsRobotMajor"):
            for n in (1, 10, 100, 1000, 10000):
                for t in (1, 2):
                    name = f"{variant}/robots:{n}/threads:{t}/min_time:0.500/manual_time"
                    if name not in runs:
                        continue
                    rr = runs[name]
                    w = med(rr, "real_time")
                    up = ""
                    one = runs.get(name.replace("threads:2", "threads:1"))
                    if t == 2 and one:
                        up = f"{med(one, 'real_time') / w:.2f}"
                    label = f"{n}" if variant == "BM_ManyRobots" else f"{n} (robot-major baseline)"
                    cores = statistics.median(x.get("cores_used", float("nan")) for x in rr)
                    per_cpu = statistics.median(x.get("robot_s_per_cpu_s", float("nan")) for x in rr)
                    heap = statistics.median(x.get("heap_kB_per_robot", float("nan")) for x in rr)
                    say(f"| {label} | {t} | {fmt(w)} ({len(rr)} runs) | {n * 10.0 / w:.0f} | {10.0 / w:.3g} | {cores:.2f} "
                        f"| {per_cpu:.0f} | {heap:.1f} kB | {up} |")
        say("")
        for n in (1000, 10000):
            m = load(folder, f"memory_{n}.json")
            if m:
                say(f"Fresh process, {n} robots: VmRSS growth {m['rss_kB_per_robot']:.1f} kB per robot, heap "
                    f"{m['heap_kB_per_robot']:.1f} kB per robot.")
        say("")
    print("\n".join(lines))


if __name__ == "__main__":
    main(sys.argv[1] if len(sys.argv) > 1 else ".")
