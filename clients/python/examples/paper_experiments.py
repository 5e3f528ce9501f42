#!/usr/bin/env python3
"""The paper's two open-loop experiments (docs/model.md "Experiments"), run on a twomr-server.

Sahoo, Chiddarwar, Alakshendra (AIR 2017), section 5: torque drive, preset `paper`, 2 s from rest.
  straight line  wheel torques [0, 1, -1] N·m: the robot moves along body -y, theta stays 0 and the
                 unpowered wheel 1 does not turn;
  circle         wheel torques [0, 1, 1] N·m: the path curves and friction spins wheel 1 up.

Each experiment runs the robot twice in one scenario, as the bond graph and as the independent
Newton-Euler model (the paper's validation, its figure 16), with scenario.run (trajectories and
picture in one call). The two bond-graph robots are then run side by side in one simulation through
sim.create / sim.step / sim.render, for one picture of both paths. Written to --out:
  <name>.scenario.json      the scenario sent (rerun it with `twomr-client scenario ...`)
  <name>.json               final states and trajectories, as the server returned them
  <name>-<robot>.csv        one trajectory, one row per sample (units in the header)
  <name>.png                the server's picture of the paths
  both.png, summary.json

Usage: paper_experiments.py [--host 127.0.0.1] [--port 7878] [--token-file F] [--out DIR]
"""

import argparse
import copy
import json
import os
import sys

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.join(HERE, ".."))

from twomr_client import (Client, RpcError, TransportError, DEFAULT_HOST,  # noqa: E402
                          DEFAULT_PORT, write_trajectory_csv)

# Wheel-shaft torques (N·m) of docs/model.md "Experiments", held from t = 0.
EXPERIMENTS = {
    "straight_line": [0.0, 1.0, -1.0],
    "circle": [0.0, 1.0, 1.0],
}
MODELS = ("bond-graph", "newton-euler")


def make_scenario(name, torque_n_m, duration_s):
    return {
        "name": f"paper-{name}",
        "duration": duration_s,
        "sample_dt": 0.01,
        "robots": [{"id": model, "preset": "paper", "model": model, "drive": "torque",
                    "pose": [0.0, 0.0, 0.0], "commands": [{"t": 0.0, "torque": torque_n_m}]}
                   for model in MODELS],
    }


def read_token(path):
    with open(path, encoding="utf-8") as handle:
        return handle.readline().strip()


def summarize(name, final_state, trajectory):
    """Final pose and the unpowered wheel's speed: the numbers the paper's figures show."""
    wheel_1 = trajectory["wheel_speed"][0]
    path_length_m = sum(
        ((x1 - x0) ** 2 + (y1 - y0) ** 2) ** 0.5
        for x0, y0, x1, y1 in zip(trajectory["x"], trajectory["y"],
                                  trajectory["x"][1:], trajectory["y"][1:]))
    return {
        "experiment": name,
        "robot": final_state["id"],
        "t_s": final_state["t"],
        "pose": final_state["pose"],  # [X m, Y m, theta rad]
        "wheel_1_speed_rad_s": wheel_1[-1],
        "wheel_1_max_abs_speed_rad_s": max(abs(w) for w in wheel_1),
        "path_length_m": path_length_m,
    }


def max_difference(first, second):
    """Largest |difference| over all samples of position (m), heading (rad), wheel speeds (rad/s)."""
    def largest(a, b):
        return max(abs(u - v) for u, v in zip(a, b))
    return {
        "position_m": max(largest(first["x"], second["x"]), largest(first["y"], second["y"])),
        "theta_rad": largest(first["theta"], second["theta"]),
        "wheel_speed_rad_s": max(largest(a, b) for a, b in zip(first["wheel_speed"],
                                                               second["wheel_speed"])),
    }


def run_experiment(client, name, scenario, out_dir, size_px):
    result = client.scenario_run(scenario, render=(size_px, size_px), trajectory=True,
                                 timeout=600)
    with open(os.path.join(out_dir, f"{name}.scenario.json"), "w", encoding="utf-8") as handle:
        json.dump(scenario, handle, indent=2)
    with open(os.path.join(out_dir, f"{name}.json"), "w", encoding="utf-8") as handle:
        json.dump({"scenario": scenario, "t": result["t"], "robots": result["robots"],
                   "trajectories": result["trajectories"]}, handle, indent=2)
    with open(os.path.join(out_dir, f"{name}.png"), "wb") as handle:
        handle.write(result["png"])

    trajectories = {trajectory["id"]: trajectory for trajectory in result["trajectories"]}
    summaries = []
    for final_state in result["robots"]:
        trajectory = trajectories[final_state["id"]]
        write_trajectory_csv(trajectory, os.path.join(out_dir, f"{name}-{final_state['id']}.csv"))
        summaries.append(summarize(name, final_state, trajectory))
    agreement = None
    if all(model in trajectories for model in MODELS):
        agreement = {"experiment": name, **max_difference(*(trajectories[m] for m in MODELS))}
    return summaries, agreement


def render_side_by_side(client, scenarios, out_dir, size_px):
    """The experiments' bond-graph robots in one simulation, stepped and rendered via sim.*."""
    robots = []
    for name, scenario in scenarios.items():
        robot = copy.deepcopy(scenario["robots"][0])
        robot["id"] = name
        robots.append(robot)
    duration_s = max(scenario["duration"] for scenario in scenarios.values())
    sim = client.sim_create(robots, name="paper-experiments", sample_dt=0.01)["sim"]
    try:
        client.sim_step(sim, duration_s, timeout=600)
        png = client.render(sim, width=size_px, height=size_px)
    finally:
        client.sim_destroy(sim)
    path = os.path.join(out_dir, "both.png")
    with open(path, "wb") as handle:
        handle.write(png)
    return path


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--host", default=DEFAULT_HOST)
    parser.add_argument("--port", type=int, default=DEFAULT_PORT)
    parser.add_argument("--token-file", default=None, help="send auth with this file's first line")
    parser.add_argument("--out", default="paper_experiments_out", help="output directory")
    parser.add_argument("--duration", type=float, default=2.0,
                        help="seconds of sim time (default: the paper's 2 s)")
    parser.add_argument("--size", type=int, default=800, help="picture width and height (px)")
    args = parser.parse_args(argv)

    os.makedirs(args.out, exist_ok=True)
    token = read_token(args.token_file) if args.token_file else None
    try:
        with Client(args.host, args.port, token=token, timeout=120) as client:
            scenarios = {name: make_scenario(name, torque, args.duration)
                         for name, torque in EXPERIMENTS.items()}
            summaries, agreements = [], []
            for name, scenario in scenarios.items():
                experiment_summaries, agreement = run_experiment(client, name, scenario,
                                                                 args.out, args.size)
                summaries.extend(experiment_summaries)
                if agreement:
                    agreements.append(agreement)
            both = render_side_by_side(client, scenarios, args.out, args.size)
    except (RpcError, TransportError) as error:
        print(f"paper_experiments: {error}", file=sys.stderr)
        return 1

    with open(os.path.join(args.out, "summary.json"), "w", encoding="utf-8") as handle:
        json.dump({"robots": summaries, "bond_graph_vs_newton_euler": agreements}, handle,
                  indent=2)
    for summary in summaries:
        x_m, y_m, theta_rad = summary["pose"]
        print(f"{summary['experiment']:>13} {summary['robot']:>12}: t = {summary['t_s']:.3f} s, "
              f"X = {x_m:+.4f} m, Y = {y_m:+.4f} m, theta = {theta_rad:+.4f} rad, "
              f"wheel 1 = {summary['wheel_1_speed_rad_s']:+.4f} rad/s "
              f"(max |.| {summary['wheel_1_max_abs_speed_rad_s']:.4f}), "
              f"path {summary['path_length_m']:.4f} m")
    for agreement in agreements:
        print(f"{agreement['experiment']:>13}: bond graph vs Newton-Euler, max |difference| "
              f"position {agreement['position_m']:.2e} m, theta {agreement['theta_rad']:.2e} rad, "
              f"wheel speed {agreement['wheel_speed_rad_s']:.2e} rad/s")
    print(f"files in {os.path.abspath(args.out)} (both paths: {os.path.basename(both)})")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
