#!/usr/bin/env python3
"""The paper's two open-loop experiments with the in-process module, plotted with matplotlib.

Sahoo, Chiddarwar, Alakshendra (AIR 2017), section 5 (docs/model.md "Experiments"): torque drive,
preset `paper`, 2 s from rest at pose 0.
  straight line  wheel torques [0, 1, -1] N m: the robot moves along body -y, theta stays 0 and
                 the unpowered wheel 1 does not turn;
  circle         wheel torques [0, 1, 1] N m: the path curves counter-clockwise and friction
                 spins wheel 1 up.
Each experiment runs both models side by side in one scenario, the bond graph and the independent
Newton-Euler model (the paper's validation, its figure 16). Written to --out:
  paper_experiments.png   paths, heading and wheel speeds of both experiments and both models
  <experiment>.png        the renderer's top view of the two robots (twomr-sim run --png draws it)
  summary.json            final poses and the largest difference between the two models

Usage: paper_experiments.py [--out DIR] [--duration S]
Run it with the interpreter twomr was built for (docs/python.md), e.g.
  PYTHONPATH=build/python /usr/bin/python3 python/examples/paper_experiments.py --out out/
"""

import argparse
import json
import os

import matplotlib

matplotlib.use("Agg")  # files only: no display needed
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

import twomr  # noqa: E402

EXPERIMENTS = {"straight line": [0.0, 1.0, -1.0], "circle": [0.0, 1.0, 1.0]}
MODELS = ("bond-graph", "newton-euler")


def scenario(name, torque_n_m, duration_s):
    """The shape of scenarios/paper-*.json: one robot per model, the same torques from t = 0."""
    return {
        "name": f"paper {name}",
        "duration": duration_s,
        "sample_dt": 0.01,
        "solver": {"rtol": 1e-6, "atol": 1e-9},
        "robots": [{"id": model, "model": model, "drive": "torque",
                    "commands": [{"t": 0, "torque": torque_n_m}]} for model in MODELS],
    }


def largest_difference(a, b):
    """Largest |difference| over the samples, per quantity, of two twomr.Trajectory objects."""
    return {
        "position_m": float(np.max(np.abs(a.pose[:, :2] - b.pose[:, :2]))),
        "theta_rad": float(np.max(np.abs(a.theta - b.theta))),
        "wheel_speed_rad_s": float(np.max(np.abs(a.wheel_speed - b.wheel_speed))),
    }


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--out", default="paper_experiments_out", help="output directory")
    parser.add_argument("--duration", type=float, default=2.0, help="sim time (default: the paper's 2 s)")
    args = parser.parse_args(argv)
    os.makedirs(args.out, exist_ok=True)

    results = {name: twomr.run_scenario(scenario(name, torque, args.duration))
               for name, torque in EXPERIMENTS.items()}

    figure, axes = plt.subplots(len(results), 3, figsize=(13, 8), constrained_layout=True)
    styles = {"bond-graph": {"color": "tab:blue", "linestyle": "-"},
              "newton-euler": {"color": "tab:orange", "linestyle": "--"}}
    for row, (name, result) in zip(axes, results.items()):
        path, heading, wheels = row
        for model in MODELS:
            trajectory = result.trajectories[model]
            path.plot(trajectory.x, trajectory.y, label=model, **styles[model])
            heading.plot(trajectory.t, trajectory.theta, label=model, **styles[model])
            for wheel in range(3):
                wheels.plot(trajectory.t, trajectory.wheel_speed[:, wheel],
                            label=f"wheel {wheel + 1}" if model == MODELS[0] else None,
                            color=f"C{wheel + 2}", linestyle=styles[model]["linestyle"])
        path.set(title=f"{name}: path", xlabel="X (m)", ylabel="Y (m)")
        # One scale on both axes, widening the narrow one (the straight line has X at round-off).
        path.set_aspect("equal", adjustable="datalim")
        path.legend()
        heading.set(title=f"{name}: heading", xlabel="t (s)", ylabel="theta (rad)")
        wheels.set(title=f"{name}: wheel speeds",
                   xlabel="t (s)", ylabel="rad/s")
        wheels.legend()
        for axis in row:
            axis.grid(True, alpha=0.3)
    figure.suptitle("Bond graph (solid) and Newton-Euler (dashed), torque drive from rest")
    figure.savefig(os.path.join(args.out, "paper_experiments.png"), dpi=100)
    plt.close(figure)

    summary = {}
    for name, result in results.items():
        file_name = name.replace(" ", "_")
        with open(os.path.join(args.out, f"{file_name}.png"), "wb") as handle:
            handle.write(result.render(600, 600))
        bond_graph, newton_euler = (result.trajectories[model] for model in MODELS)
        summary[file_name] = {
            "final_pose": {model: result.final[model]["pose"].tolist() for model in MODELS},
            "wheel_1_max_abs_speed_rad_s": {model: float(np.max(np.abs(result.trajectories[model].wheel_speed[:, 0])))
                                            for model in MODELS},
            "bond_graph_vs_newton_euler": largest_difference(bond_graph, newton_euler),
        }
    with open(os.path.join(args.out, "summary.json"), "w", encoding="utf-8") as handle:
        json.dump(summary, handle, indent=2)

    for name, numbers in summary.items():
        for model, (x_m, y_m, theta_rad) in numbers["final_pose"].items():
            print(f"{name:>13} {model:>12}: X = {x_m:+.4f} m, Y = {y_m:+.4f} m, theta = {theta_rad:+.4f} rad, "
                  f"max |wheel 1| = {numbers['wheel_1_max_abs_speed_rad_s'][model]:.4f} rad/s")
        difference = numbers["bond_graph_vs_newton_euler"]
        print(f"{name:>13}: bond graph vs Newton-Euler, max |difference| position {difference['position_m']:.2e} m, "
              f"theta {difference['theta_rad']:.2e} rad, wheel speed {difference['wheel_speed_rad_s']:.2e} rad/s")
    print(f"files in {os.path.abspath(args.out)}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
