#!/usr/bin/env python3
"""The circle experiment as a user would otherwise write it: docs/model.md "Equations of motion" in NumPy, SciPy's
solve_ivp (BDF, rtol 1e-6, atol 1e-9, finite-difference Jacobian), samples every 0.01 s for 2 s.

State (body-frame formulation of section 3): X, Y, theta (m, m, rad), vx, vy (m/s, body frame),
omega (rad/s), phidot_1..3 (rad/s, wheel shafts). Torque drive, wheel torques [0, 1, 1] N m,
paper parameters (section 5).

Prints one JSON object: the median wall time of --repeats solves, solver statistics and the final
state, so that scripts/bench-sim.sh can compare it with twomr in the same invocation.
"""
import argparse
import json
import math
import statistics
import sys
import time

import numpy as np
import scipy
from scipy.integrate import solve_ivp

# docs/model.md "Parameters", preset "paper"
P = dict(m=9.5, Iz=0.17, L=0.05, mu_w=0.26, mu_r=0.09, g=9.81, k_slip=1000.0, rw=0.04, N=16.0,
         Jm=1.0e-5, Jw=2.4e-4, Bm=5.0e-6, beta_x=1.0, beta_y=1.0, beta_w=0.1)

ALPHA = np.radians([90.0, 210.0, 330.0])
D = np.stack([-np.sin(ALPHA), np.cos(ALPHA)], axis=1)  # drive directions d_i (body frame)
U = np.stack([np.cos(ALPHA), np.sin(ALPHA)], axis=1)   # roller directions u_i
J_EQ = P["Jw"] + P["N"] ** 2 * P["Jm"]
B_EQ = P["N"] ** 2 * P["Bm"]
NORMAL = P["m"] * P["g"] / 3.0
WHEEL_SCALE = P["mu_w"] * NORMAL * 2.0 / math.pi
ROLLER_SCALE = P["mu_r"] * NORMAL * 2.0 / math.pi
TORQUE = np.array([0.0, 1.0, 1.0])


def rhs(_t, s):
    theta, vx, vy, omega = s[2], s[3], s[4], s[5]
    wheel = s[6:9]
    v = np.array([vx, vy])
    slip_wheel = D @ v + P["L"] * omega - P["rw"] * wheel
    slip_roller = U @ v
    f_w = WHEEL_SCALE * np.arctan(P["k_slip"] * slip_wheel)
    f_r = ROLLER_SCALE * np.arctan(P["k_slip"] * slip_roller)
    fx = -(f_w @ D[:, 0] + f_r @ U[:, 0]) - P["beta_x"] * vx
    fy = -(f_w @ D[:, 1] + f_r @ U[:, 1]) - P["beta_y"] * vy
    tz = -P["L"] * f_w.sum() - P["beta_w"] * omega
    c, sn = math.cos(theta), math.sin(theta)
    out = np.empty(9)
    out[0] = c * vx - sn * vy
    out[1] = sn * vx + c * vy
    out[2] = omega
    out[3] = fx / P["m"] + omega * vy
    out[4] = fy / P["m"] - omega * vx
    out[5] = tz / P["Iz"]
    out[6:9] = (TORQUE - B_EQ * wheel + P["rw"] * f_w) / J_EQ
    return out


def solve():
    t_eval = np.arange(201) * 0.01
    return solve_ivp(rhs, (0.0, 2.0), np.zeros(9), method="BDF", rtol=1e-6, atol=1e-9, t_eval=t_eval)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=5,
                    help="timed solves after one warm-up solve (0: the warm-up only, for instruction counts)")
    args = ap.parse_args()
    times, cpu_times = [], []
    result = solve()  # warm-up: first-call costs (imports resolved lazily, caches) are not timed
    for _ in range(args.repeats):
        start, cpu_start = time.perf_counter(), time.process_time()
        result = solve()
        times.append(time.perf_counter() - start)
        cpu_times.append(time.process_time() - cpu_start)
        if not result.success:
            print(json.dumps({"error": result.message}))
            return 1
    final = result.y[:, -1]
    print(json.dumps({
        "scipy": scipy.__version__, "numpy": np.__version__, "python": sys.version.split()[0],
        "repeats": args.repeats, "median_s": statistics.median(times) if times else None,
        "median_cpu_s": statistics.median(cpu_times) if cpu_times else None, "times_s": times, "nfev": int(result.nfev), "njev": int(result.njev), "nlu": int(result.nlu),
        "samples": len(result.t),
        "final": {"pose": final[0:3].tolist(), "velocity": final[3:6].tolist(),
                  "wheel_speed": final[6:9].tolist()},
    }))
    return 0


if __name__ == "__main__":
    sys.exit(main())
