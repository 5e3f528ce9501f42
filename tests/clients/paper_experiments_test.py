#!/usr/bin/env python3
"""Runs clients/python/examples/paper_experiments.py against the real server ($TWOMR_SERVER).

Checks that it writes every file it promises and that the results show the paper's experiments
(model.md section 6): the straight line keeps theta and wheel 1 at rest and moves along body -y;
the circle curves one way and spins the unpowered wheel 1 up.
"""

import csv
import json
import os
import subprocess
import sys
import tempfile
import unittest

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)
from server_process import ServerProcess  # noqa: E402

EXAMPLE = os.path.join(HERE, "..", "..", "clients", "python", "examples", "paper_experiments.py")
PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"


class PaperExperimentsTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.out = tempfile.TemporaryDirectory()
        with ServerProcess() as server:
            cls.completed = subprocess.run(
                [sys.executable, EXAMPLE, "--host", server.host, "--port", str(server.port),
                 "--out", cls.out.name, "--size", "256"],
                capture_output=True, text=True, timeout=300)

    @classmethod
    def tearDownClass(cls):
        cls.out.cleanup()

    def setUp(self):
        self.assertEqual(self.completed.returncode, 0,
                         f"stdout: {self.completed.stdout}\nstderr: {self.completed.stderr}")

    def load(self, name):
        with open(os.path.join(self.out.name, f"{name}.json"), encoding="utf-8") as handle:
            return json.load(handle)

    def test_every_file_is_written(self):
        for name in ("straight_line", "circle"):
            for suffix in (".scenario.json", ".json", ".csv", ".png"):
                self.assertTrue(os.path.getsize(os.path.join(self.out.name, name + suffix)) > 0,
                                name + suffix)
        for picture in ("straight_line.png", "circle.png", "both.png"):
            with open(os.path.join(self.out.name, picture), "rb") as handle:
                self.assertEqual(handle.read(8), PNG_SIGNATURE, picture)

    def test_csv_matches_the_trajectory(self):
        trajectory = self.load("circle")["trajectories"][0]
        with open(os.path.join(self.out.name, "circle.csv"), newline="",
                  encoding="utf-8") as handle:
            rows = list(csv.reader(handle))
        self.assertEqual(rows[0][:4], ["t_s", "x_m", "y_m", "theta_rad"])
        self.assertEqual(len(rows) - 1, len(trajectory["t"]))
        self.assertEqual(len(trajectory["t"]), 201)  # 2 s at 0.01 s, both ends included
        last = [float(value) for value in rows[-1]]
        self.assertEqual(last[:4], [trajectory["t"][-1], trajectory["x"][-1], trajectory["y"][-1],
                                    trajectory["theta"][-1]])
        self.assertEqual(last[7], trajectory["wheel_speed"][0][-1])

    def test_straight_line(self):
        trajectory = self.load("straight_line")["trajectories"][0]
        self.assertLess(max(abs(theta) for theta in trajectory["theta"]), 1e-8)
        self.assertLess(max(abs(x) for x in trajectory["x"]), 1e-8)
        self.assertLess(max(abs(w) for w in trajectory["wheel_speed"][0]), 1e-6)
        self.assertLess(trajectory["y"][-1], -0.05)
        self.assertTrue(all(b <= a for a, b in zip(trajectory["y"], trajectory["y"][1:])))

    def test_circle(self):
        trajectory = self.load("circle")["trajectories"][0]
        self.assertGreater(max(abs(w) for w in trajectory["wheel_speed"][0]), 0.1)
        theta = trajectory["theta"]
        self.assertGreater(abs(theta[-1]), 0.1)
        # The path curves with a constant sense: theta moves one way only.
        steps = [b - a for a, b in zip(theta, theta[1:]) if abs(b - a) > 1e-12]
        self.assertTrue(all(step > 0 for step in steps) or all(step < 0 for step in steps))

    def test_summary(self):
        with open(os.path.join(self.out.name, "summary.json"), encoding="utf-8") as handle:
            summaries = {entry["experiment"]: entry for entry in json.load(handle)}
        self.assertEqual(set(summaries), {"straight_line", "circle"})
        self.assertEqual(summaries["circle"]["pose"], self.load("circle")["robots"][0]["pose"])
        self.assertIn("straight_line: t = 2.000 s", self.completed.stdout)
        self.assertIn("wheel 1 =", self.completed.stdout)


if __name__ == "__main__":
    unittest.main(verbosity=2)
