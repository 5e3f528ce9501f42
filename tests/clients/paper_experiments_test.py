#!/usr/bin/env python3
"""Runs clients/python/examples/paper_experiments.py against the real server ($TWOMR_SERVER).

Checks that it writes every file it promises and that the results show the paper's experiments
(docs/model.md "Experiments"): the straight line keeps theta and wheel 1 at rest and moves along body -y;
the circle curves one way and spins the unpowered wheel 1 up; the bond graph and the Newton-Euler
model agree.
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
MODELS = ("bond-graph", "newton-euler")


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

    def trajectories(self, name):
        trajectories = {entry["id"]: entry for entry in self.load(name)["trajectories"]}
        self.assertEqual(set(trajectories), set(MODELS))
        return trajectories

    def test_every_file_is_written(self):
        for name in ("straight_line", "circle"):
            for suffix in (".scenario.json", ".json", ".png", "-bond-graph.csv",
                           "-newton-euler.csv"):
                self.assertTrue(os.path.getsize(os.path.join(self.out.name, name + suffix)) > 0,
                                name + suffix)
        for picture in ("straight_line.png", "circle.png", "both.png"):
            with open(os.path.join(self.out.name, picture), "rb") as handle:
                self.assertEqual(handle.read(8), PNG_SIGNATURE, picture)

    def test_csv_matches_the_trajectory(self):
        trajectory = self.trajectories("circle")["bond-graph"]
        with open(os.path.join(self.out.name, "circle-bond-graph.csv"), newline="",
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
        for model, trajectory in self.trajectories("straight_line").items():
            with self.subTest(model=model):
                self.assertLess(max(abs(theta) for theta in trajectory["theta"]), 1e-8)
                self.assertLess(max(abs(x) for x in trajectory["x"]), 1e-8)
                self.assertLess(max(abs(w) for w in trajectory["wheel_speed"][0]), 1e-6)
                self.assertLess(trajectory["y"][-1], -0.05)
                self.assertTrue(all(b <= a for a, b in zip(trajectory["y"], trajectory["y"][1:])))

    def test_circle(self):
        for model, trajectory in self.trajectories("circle").items():
            with self.subTest(model=model):
                self.assertGreater(max(abs(w) for w in trajectory["wheel_speed"][0]), 0.5)
                theta = trajectory["theta"]
                self.assertGreater(abs(theta[-1]), 1.0)
                # The path curves with a constant sense: theta moves one way only.
                steps = [b - a for a, b in zip(theta, theta[1:])]
                self.assertTrue(all(step > 0 for step in steps) or all(step < 0 for step in steps))

    def test_bond_graph_agrees_with_newton_euler(self):
        with open(os.path.join(self.out.name, "summary.json"), encoding="utf-8") as handle:
            agreements = json.load(handle)["bond_graph_vs_newton_euler"]
        self.assertEqual({entry["experiment"] for entry in agreements}, {"straight_line", "circle"})
        for entry in agreements:
            # rtol 1e-6 over a path of about a metre and a few radians.
            self.assertLess(entry["position_m"], 1e-4, entry)
            self.assertLess(entry["theta_rad"], 1e-4, entry)
            self.assertLess(entry["wheel_speed_rad_s"], 1e-2, entry)

    def test_summary(self):
        with open(os.path.join(self.out.name, "summary.json"), encoding="utf-8") as handle:
            summaries = json.load(handle)["robots"]
        self.assertEqual({(entry["experiment"], entry["robot"]) for entry in summaries},
                         {(name, model) for name in ("straight_line", "circle") for model in MODELS})
        final = {state["id"]: state for state in self.load("circle")["robots"]}
        for entry in summaries:
            if entry["experiment"] == "circle":
                self.assertEqual(entry["pose"], final[entry["robot"]]["pose"])
        self.assertIn("straight_line   bond-graph: t = 2.000 s", self.completed.stdout)
        self.assertIn("wheel 1 =", self.completed.stdout)
        self.assertIn("bond graph vs Newton-Euler", self.completed.stdout)


if __name__ == "__main__":
    unittest.main(verbosity=2)
