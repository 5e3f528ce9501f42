"""Tests of the twomr-sim command line: results, pictures, determinism across threads, errors.

Run by ctest with the binary's path in TWOMR_SIM and the repository in TWOMR_SOURCE_DIR.
"""
import json
import os
import struct
import subprocess
import sys
import tempfile
import unittest

SIM = os.environ["TWOMR_SIM"]
SCENARIOS = os.path.join(os.environ["TWOMR_SOURCE_DIR"], "scenarios")
sys.path.insert(0, os.path.join(os.environ["TWOMR_SOURCE_DIR"], "tests", "render"))
from world_pixels import check_world_picture  # noqa: E402  (the render tests' pixel reader)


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
        self.assertEqual(set(result), {"name", "t", "robots", "trajectories", "events"})
        self.assertEqual(result["events"], [])
        self.assertAlmostEqual(result["t"], 2.0, places=12)
        for robot in result["robots"]:
            x, y, theta = robot["pose"]
            # docs/model.md "Experiments": straight along body -y, no turn, wheel 1 at rest.
            self.assertLess(abs(theta), 1e-9)
            self.assertLess(abs(x), 1e-9)
            self.assertLess(y, -0.5)
            self.assertLess(abs(robot["wheel_speed"][0]), 1e-9)
        for trajectory in result["trajectories"]:
            self.assertEqual(len(trajectory["t"]), 201)  # 0, 0.01, ..., 2.0
        self.assertEqual(png_size(open(png, "rb").read()), (640, 480))

    def test_pictures_draw_the_world(self):
        # The arena's sides, the walls and the obstacles where they are, the whole world in view.
        for name in ("arena-swarm", "head-on"):
            with open(os.path.join(SCENARIOS, name + ".json"), encoding="utf-8") as handle:
                scenario = json.load(handle)
            scenario["duration"] = 1.0
            path, png = self.path(name + ".json"), self.path(name + ".png")
            with open(path, "w", encoding="utf-8") as handle:
                json.dump(scenario, handle)
            p = run("run", path, "--out", self.path(name + "-result.json"), "--png", png,
                    "--width", "400", "--height", "400")
            self.assertEqual(p.returncode, 0, p.stderr.decode())
            with open(png, "rb") as handle:
                check_world_picture(handle.read(), scenario["world"])

    def test_one_given_side_follows_the_scene_and_title_changes_the_picture(self):
        # paper-straight drives along -y: a tall scene, so a given width gives a taller picture
        # and a given height a narrower one.
        scenario = os.path.join(SCENARIOS, "paper-straight.json")
        tall, narrow = self.path("tall.png"), self.path("narrow.png")
        self.assertEqual(run("run", scenario, "--out", self.path("a.json"), "--png", tall, "--width", "300").returncode, 0)
        self.assertEqual(run("run", scenario, "--out", self.path("b.json"), "--png", narrow, "--height", "300").returncode, 0)
        width, height = png_size(open(tall, "rb").read())
        self.assertEqual(width, 300)
        self.assertGreater(height, 300)
        width, height = png_size(open(narrow, "rb").read())
        self.assertEqual(height, 300)
        self.assertLess(width, 300)
        # --title replaces the scenario's name as the caption ('' for none): other bytes.
        named, plain = self.path("named.png"), self.path("plain.png")
        self.assertEqual(run("run", scenario, "--out", self.path("c.json"), "--png", named).returncode, 0)
        p = run("run", scenario, "--out", self.path("d.json"), "--png", plain, "--title", "")
        self.assertEqual(p.returncode, 0, p.stderr.decode())
        self.assertNotEqual(open(named, "rb").read(), open(plain, "rb").read())
        p = run("run", scenario, "--title", "x")
        self.assertEqual(p.returncode, 2)
        self.assertIn("--title sets the caption of the picture: it needs --png", p.stderr.decode())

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

    def short_scenario(self):
        # A scenario that runs at all writes a result: the tests below check that none appears.
        path = self.path("short.json")
        json.dump({"name": "short", "duration": 0.01, "sample_dt": 0.01,
                   "robots": [{"id": "a", "commands": [{"t": 0, "torque": [0, 1, -1]}]}]},
                  open(path, "w"))
        return path

    def test_too_wide_a_picture_is_refused_before_anything_runs(self):
        out, png = self.path("r.json"), self.path("r.png")
        p = run("run", os.path.join(SCENARIOS, "multi-robot.json"), "--out", out, "--png", png,
                "--width", "10000")
        self.assertEqual(p.returncode, 2)
        lines = p.stderr.decode().splitlines()
        # One line that names the flag and its range, not the usage text.
        self.assertEqual(len(lines), 1, lines)
        self.assertIn("--width", lines[0])
        self.assertIn("16 to 4096", lines[0])
        self.assertIn("10000", lines[0])
        # Nothing ran: no result and no picture, and not even an empty file.
        self.assertFalse(os.path.exists(out))
        self.assertFalse(os.path.exists(png))
        self.assertEqual(p.stdout, b"")

    def test_bad_values_name_their_flag_and_what_it_takes(self):
        scenario = self.short_scenario()
        out = self.path("r.json")
        cases = [
            (["--png", self.path("p.png"), "--height", "3"], ["--height", "16 to 4096"]),
            (["--png", self.path("p.png"), "--width", "wide"], ["--width", "'wide'"]),
            (["--width", "320"], ["--width", "needs --png"]),
            (["--threads", "0"], ["--threads", "1 to 1024"]),
            (["--png", out], ["--out and --png", "two files"]),
        ]
        for extra, fragments in cases:
            with self.subTest(extra=extra):
                p = run("run", scenario, "--out", out, *extra)
                self.assertEqual(p.returncode, 2)
                message = p.stderr.decode()
                self.assertEqual(len(message.splitlines()), 1, message)
                for fragment in fragments:
                    self.assertIn(fragment, message)
                self.assertFalse(os.path.exists(out))

    def test_unwritable_outputs_and_unreadable_input_are_refused_before_the_run(self):
        scenario = self.short_scenario()
        missing_dir = self.path("no-such-dir")
        png = self.path("p.png")
        cases = [
            (["run", scenario, "--out", os.path.join(missing_dir, "r.json"), "--png", png],
             ["--out", "does not exist"]),
            (["run", scenario, "--out", self.dir.name], ["--out", "is a directory"]),
            (["run", scenario, "--png", os.path.join(missing_dir, "p.png")],
             ["--png", "does not exist"]),
            (["run", self.path("absent.json"), "--png", png], ["SCENARIO.json", "absent.json"]),
            (["run", self.dir.name, "--png", png], ["SCENARIO.json", "is a directory"]),
        ]
        for args, fragments in cases:
            with self.subTest(args=args):
                p = run(*args)
                self.assertEqual(p.returncode, 2)
                message = p.stderr.decode()
                for fragment in fragments:
                    self.assertIn(fragment, message)
                # The other output was not written either, and no result went to stdout.
                self.assertFalse(os.path.exists(png))
                self.assertEqual(p.stdout, b"")

    def test_bad_parameters_are_refused_before_the_picture_is_prepared(self):
        bad = self.path("bad.json")
        json.dump({"name": "bad", "duration": 1,
                   "robots": [{"id": "a"}, {"id": "b", "params": {"m": -3}}]}, open(bad, "w"))
        png = self.path("p.png")
        p = run("run", bad, "--png", png)
        self.assertEqual(p.returncode, 2)
        self.assertIn("robots[1].params.m", p.stderr.decode())
        self.assertFalse(os.path.exists(png))

    def test_an_existing_output_is_replaced_only_by_a_run_that_succeeds(self):
        out = self.path("r.json")
        open(out, "w").write("previous")
        p = run("run", self.short_scenario(), "--out", out, "--png", self.path("p.png"),
                "--width", "99999")
        self.assertEqual(p.returncode, 2)
        self.assertEqual(open(out).read(), "previous")
        p = run("run", self.short_scenario(), "--out", out)
        self.assertEqual(p.returncode, 0, p.stderr.decode())
        self.assertEqual(json.load(open(out))["name"], "short")

    def test_not_json_is_a_usage_error(self):
        bad = self.path("nan.json")
        open(bad, "w").write('{"duration": NaN, "robots": []}')
        p = run("run", bad)
        self.assertEqual(p.returncode, 2)
        self.assertIn("not valid JSON", p.stderr.decode())


if __name__ == "__main__":
    unittest.main()
