"""Tests of the twomr-sim command line: results, pictures, determinism across threads, errors.

Run by ctest with the binary's path in TWOMR_SIM and the repository in TWOMR_SOURCE_DIR.
"""
import json
import os
import struct
import subprocess
import tempfile
import unittest

SIM = os.environ["TWOMR_SIM"]
SCENARIOS = os.path.join(os.environ["TWOMR_SOURCE_DIR"], "scenarios")


def run(*args):
    return subprocess.run([SIM, *args], capture_output=True, timeout=120)


def png_size(data):
    # The IHDR chunk follows the 8-byte signature: length, "IHDR", width, height (big endian).
    assert data[:8] == b"\x89PNG\r\n\x1a\n", "not a PNG"
    assert data[12:16] == b"IHDR"
    return struct.unpack(">II", data[16:24])


class TwomrSimCli(unittest.TestCase):
    def setUp(self):
        self.dir = tempfile.TemporaryDirectory()

    def tearDown(self):
        self.dir.cleanup()

    def path(self, name):
        return os.path.join(self.dir.name, name)

    def test_straight_line_result_and_picture(self):
        out, png = self.path("r.json"), self.path("r.png")
        p = run("run", os.path.join(SCENARIOS, "paper-straight.json"), "--out", out, "--png", png,
                "--width", "640", "--height", "480")
        self.assertEqual(p.returncode, 0, p.stderr.decode())
        result = json.load(open(out))
        # The shape scenario.run answers with, the scenario's name included.
        self.assertEqual(result["name"], json.load(open(os.path.join(SCENARIOS, "paper-straight.json")))["name"])
        self.assertEqual(set(result), {"name", "t", "robots", "trajectories"})
        self.assertAlmostEqual(result["t"], 2.0, places=12)
        for robot in result["robots"]:
            x, y, theta = robot["pose"]
            # model.md section 6: straight along body -y, no turn, wheel 1 at rest.
            self.assertLess(abs(theta), 1e-9)
            self.assertLess(abs(x), 1e-9)
            self.assertLess(y, -0.5)
            self.assertLess(abs(robot["wheel_speed"][0]), 1e-9)
        for trajectory in result["trajectories"]:
            self.assertEqual(len(trajectory["t"]), 201)  # 0, 0.01, ..., 2.0
        self.assertEqual(png_size(open(png, "rb").read()), (640, 480))

    def test_threads_do_not_change_a_byte(self):
        scenario = os.path.join(SCENARIOS, "multi-robot.json")
        one, four = self.path("1.json"), self.path("4.json")
        self.assertEqual(run("run", scenario, "--out", one, "--threads", "1").returncode, 0)
        self.assertEqual(run("run", scenario, "--out", four, "--threads", "4").returncode, 0)
        self.assertEqual(open(one, "rb").read(), open(four, "rb").read())

    def test_bad_scenario_names_field_and_robot(self):
        bad = self.path("bad.json")
        json.dump({"name": "bad", "duration": 1,
                   "robots": [{"id": "a"}, {"id": "b", "params": {"m": -3}}]}, open(bad, "w"))
        p = run("run", bad)
        self.assertEqual(p.returncode, 2)
        message = p.stderr.decode()
        self.assertIn("robots[1].params.m", message)
        self.assertIn("'b'", message)

    def test_bad_picture_size_is_a_usage_error(self):
        p = run("run", os.path.join(SCENARIOS, "paper-circle.json"), "--out", self.path("c.json"),
                "--png", self.path("c.png"), "--width", "8")
        self.assertEqual(p.returncode, 2)
        self.assertIn("width", p.stderr.decode())

    def test_not_json_is_a_usage_error(self):
        bad = self.path("nan.json")
        open(bad, "w").write('{"duration": NaN, "robots": []}')
        p = run("run", bad)
        self.assertEqual(p.returncode, 2)
        self.assertIn("not valid JSON", p.stderr.decode())


if __name__ == "__main__":
    unittest.main()
