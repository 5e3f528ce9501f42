#!/usr/bin/env python3
"""Writes a scenario file of N bond-graph robots for timing `twomr-sim run` on large results.

    python3 bench/many_robots_scenario.py N DURATION_S SAMPLE_DT_S > many.json

The robots cycle through bench_many_robots' four command patterns (circle, straight line, spin,
seeded pseudo-random torques in [-1, 1] N m), one command at t = 0 and one at half the duration,
on a grid of start poses 2 m apart. The same arguments give the same file.
"""
import json
import random
import sys


def scenario(robots, duration_s, sample_dt_s):
    rng = random.Random(20261217)
    patterns = [[0, 1, 1], [0, 1, -1], [1, 1, 1]]
    side = max(1, int(robots ** 0.5))
    specs = []
    for i in range(robots):
        kind = i % 4
        if kind < 3:
            first = patterns[kind]
            second = [-v for v in first]
        else:
            first = [round(rng.uniform(-1, 1), 6) for _ in range(3)]
            second = [round(rng.uniform(-1, 1), 6) for _ in range(3)]
        specs.append({
            "id": "r%d" % i,
            "pose": [2.0 * (i % side), 2.0 * (i // side), 0.0],
            "commands": [{"t": 0, "torque": first}, {"t": duration_s / 2, "torque": second}],
        })
    return {"name": "many-%d" % robots, "duration": duration_s, "sample_dt": sample_dt_s,
            "robots": specs}


if __name__ == "__main__":
    if len(sys.argv) != 4:
        sys.exit(__doc__)
    json.dump(scenario(int(sys.argv[1]), float(sys.argv[2]), float(sys.argv[3])), sys.stdout)
    sys.stdout.write("\n")
