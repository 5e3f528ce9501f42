"""Tests of `twomr-sim run --out RESULT.h5`: the file read back with h5py holds the JSON result's
numbers bit for bit, every dataset has its units, and a bad output is refused before the run.

Run by ctest with the binary's path in TWOMR_SIM and the repository in TWOMR_SOURCE_DIR; needs
h5py and NumPy (Debian python3-h5py, python3-numpy; scripts/deps.sh installs them).
"""
import glob
import json
import os
import shutil
import subprocess
import tempfile
import unittest

import h5py
import numpy as np

SIM = os.environ["TWOMR_SIM"]
SCENARIOS = os.path.join(os.environ["TWOMR_SOURCE_DIR"], "scenarios")

# docs/protocol.md "Result files: HDF5": every numeric dataset and its units attribute.
TRAJECTORY_UNITS = {"t": "s", "x": "m", "y": "m", "theta": "rad", "vx": "m/s", "vy": "m/s",
                    "omega": "rad/s", "wheel_speed": "rad/s", "odometry_x": "m", "odometry_y": "m",
                    "odometry_theta": "rad"}
SERIES = [name for name in TRAJECTORY_UNITS if name != "wheel_speed"]
FINAL_UNITS = {"t": "s", "pose": "[m, m, rad]", "velocity": "[m/s, m/s, rad/s]",
               "wheel_speed": "rad/s", "current": "A", "slip": "m/s", "odometry": "[m, m, rad]",
               "target": "rad/s", "energy/stored": "J", "energy/supplied": "J",
               "energy/dissipated": "J"}
OTHER_UNITS = {"events/t": "s"}


def run(*args):
    return subprocess.run([SIM, *args], capture_output=True, timeout=120)


def bits(values):
    """The IEEE doubles of `values` as bytes, so that equality is bit for bit (and -0.0 != 0.0).
    JSON writes a non-finite number as null, which would become NaN here: a result holds none."""
    array = np.asarray(values, dtype="<f8")
    assert np.all(np.isfinite(array)), "a non-finite number in the result"
    return array.tobytes()


class TwomrSimHdf5(unittest.TestCase):
    def setUp(self):
        self.dir = tempfile.TemporaryDirectory()
        self.json_results = {}

    def tearDown(self):
        self.dir.cleanup()

    def path(self, name):
        return os.path.join(self.dir.name, name)

    def run_to(self, scenario, out, *options):
        p = run("run", scenario, "--out", out, *options)
        self.assertEqual(p.returncode, 0, p.stderr.decode())
        self.assertEqual(p.stdout, b"")

    def json_result(self, scenario):
        """The JSON result of a scenario, run once for all the layouts compared with it."""
        if scenario not in self.json_results:
            out_json = self.path("r.json")
            self.run_to(scenario, out_json)
            with open(out_json) as f:
                self.json_results[scenario] = json.load(f)
        return self.json_results[scenario]

    def check_against_json(self, scenario, layout):
        extra = [] if layout is None else ["--h5-layout", layout]
        layout = layout or "columns"  # the default
        expected = self.json_result(scenario)
        out_h5 = self.path("r.h5")
        self.run_to(scenario, out_h5, *extra)
        with open(scenario) as f:
            spec = json.load(f)
        with h5py.File(out_h5, "r") as f:
            self.assertEqual(f.attrs["name"], expected["name"])
            self.assertEqual(bits([f.attrs["t"]]), bits([expected["t"]]))
            self.assertEqual(f.attrs["sample_dt"], spec.get("sample_dt", 0.01))
            self.assertEqual(f.attrs["duration"], spec["duration"])
            self.assertEqual(f.attrs["program"], "twomr-sim")
            self.assertRegex(f.attrs["version"], r"^\d+\.\d+\.\d+$")
            self.assertEqual(f.attrs["layout"], layout)

            ids = [i.decode() if isinstance(i, bytes) else i for i in f["ids"][()]]
            self.assertEqual(ids, [r["id"] for r in expected["robots"]])
            self.assertEqual([t["id"] for t in expected["trajectories"]], ids)

            if layout == "columns":
                self.assertNotIn("robots", f)
                columns = f["trajectories"]
                self.assertEqual(set(columns), set(TRAJECTORY_UNITS))
                n = len(expected["trajectories"][0]["t"])
                self.assertEqual(columns["t"].shape, (n,))
                self.assertEqual(columns["wheel_speed"].shape, (len(ids), n, 3))
            else:
                self.assertNotIn("trajectories", f)
                self.assertEqual(sorted(f["robots"]), sorted(ids))
            for row, trajectory in enumerate(expected["trajectories"]):
                if layout == "columns":
                    # One row per robot in /ids order; the sample times once, shared by all.
                    read = {name: columns[name][()] if name == "t" else columns[name][row]
                            for name in TRAJECTORY_UNITS}
                else:
                    group = f["robots"][trajectory["id"]]
                    self.assertEqual(set(group), set(TRAJECTORY_UNITS))
                    read = {name: group[name][()] for name in TRAJECTORY_UNITS}
                for name in SERIES:
                    self.assertEqual(read[name].shape, (len(trajectory["t"]),))
                    self.assertEqual(read[name].tobytes(), bits(trajectory[name]), name)
                # JSON has one array per wheel; HDF5 one row (three wheels) per sample.
                self.assertEqual(read["wheel_speed"].shape, (len(trajectory["t"]), 3))
                self.assertEqual(read["wheel_speed"].tobytes(), bits(np.transpose(trajectory["wheel_speed"])))

            final = f["final"]
            robots = expected["robots"]
            self.assertEqual(final["t"][()].tobytes(), bits([r["t"] for r in robots]))
            for name in ("pose", "velocity", "wheel_speed", "current", "slip", "odometry", "target"):
                self.assertEqual(final[name].shape, (len(robots), 3))
                self.assertEqual(final[name][()].tobytes(), bits([r[name] for r in robots]), name)
            for name in ("stored", "supplied", "dissipated"):
                self.assertEqual(final["energy"][name][()].tobytes(),
                                 bits([r["energy"][name] for r in robots]), name)
            self.assertEqual(list(final["control"].asstr()[()]), [r["control"] for r in robots])
            self.assertEqual([bool(v) for v in final["saturated"][()]], [r["saturated"] for r in robots])

            events = f["events"]
            self.assertEqual(events["t"][()].tobytes(), bits([e["t"] for e in expected["events"]]))
            self.assertEqual(list(events["robot"].asstr()[()]), [e["robot"] for e in expected["events"]])
            self.assertEqual(list(events["event"].asstr()[()]), [e["event"] for e in expected["events"]])
            self.assertEqual(list(events["index"][()]), [e.get("index", -1) for e in expected["events"]])
            self.assertEqual(list(events["with"].asstr()[()]), [e.get("with", "") for e in expected["events"]])
            return len(expected["events"])

    def test_every_number_of_every_robot_equals_the_json_result(self):
        scenarios = sorted(glob.glob(os.path.join(SCENARIOS, "*.json")))
        self.assertGreaterEqual(len(scenarios), 4)
        scenarios.append(self.path_scenario())
        events = 0
        for scenario in scenarios:
            for layout in (None, "robots"):  # None: the default, columns
                with self.subTest(scenario=os.path.basename(scenario), layout=layout):
                    events += self.check_against_json(scenario, layout)
        self.assertGreater(events, 0)  # the events' columns were compared with something

    def test_many_robots_are_written_in_several_slabs_bit_for_bit(self):
        # The columns writer writes whole robots' rows of at most 32768 numbers at a time: 40
        # robots x 1001 samples is a slab of 32 robots and a short one of 8 for each quantity,
        # and four of 10 robots for the wheel speeds (three numbers per sample); every number must
        # still be where its robot and sample say.
        path = self.path("many.json")
        with open(path, "w") as f:
            json.dump({"name": "many", "duration": 10, "sample_dt": 0.01, "robots": [
                {"id": "r%d" % i, "pose": [i, 0, 0], "commands": [{"t": 0, "torque": [0.01 * i, 1, -1]}]}
                for i in range(40)]}, f)
        self.check_against_json(path, None)

    def path_scenario(self):
        # A path follower, so that the result has events (waypoints, arrival), odometry and
        # closed-loop final states.
        path = self.path("path.json")
        with open(path, "w") as f:
            json.dump({"name": "path", "duration": 6, "robots": [
                {"id": "p", "commands": [{"t": 0, "waypoints": [[0.3, 0], [0.3, 0.3]], "speed": 0.3}]},
                {"id": "q", "pose": [1, 1, 0], "commands": [{"t": 0, "velocity": [0.1, 0, 0.2]}]}]}, f)
        return path

    def test_every_dataset_has_its_units(self):
        for layout, per_trajectory in (("robots", 10), ("columns", 1)):
            with self.subTest(layout=layout):
                self.check_units(layout, per_trajectory)

    def check_units(self, layout, trajectory_sets):
        out_h5 = self.path("r.h5")
        self.run_to(os.path.join(SCENARIOS, "multi-robot.json"), out_h5, "--h5-layout", layout)
        with h5py.File(out_h5, "r") as f:
            numeric = []
            f.visititems(lambda name, obj: numeric.append(name)
                         if isinstance(obj, h5py.Dataset) and obj.dtype.kind == "f" else None)
            self.assertEqual(len(numeric),
                             trajectory_sets * len(TRAJECTORY_UNITS) + len(FINAL_UNITS) + len(OTHER_UNITS))
            for name in numeric:
                parts = name.split("/")
                if name in OTHER_UNITS:
                    expected = OTHER_UNITS[name]
                elif parts[0] == "robots":
                    expected = TRAJECTORY_UNITS[parts[2]]
                elif parts[0] == "trajectories":
                    expected = TRAJECTORY_UNITS[parts[1]]
                else:
                    self.assertEqual(parts[0], "final")
                    expected = FINAL_UNITS["/".join(parts[1:])]
                self.assertEqual(f[name].attrs["units"], expected, name)

    def test_threads_do_not_change_a_byte_of_the_file(self):
        scenario = os.path.join(SCENARIOS, "multi-robot.json")
        one, four = self.path("1.h5"), self.path("4.h5")
        self.assertEqual(run("run", scenario, "--out", one, "--threads", "1").returncode, 0)
        self.assertEqual(run("run", scenario, "--out", four, "--threads", "4").returncode, 0)
        with open(one, "rb") as a, open(four, "rb") as b:
            self.assertEqual(a.read(), b.read())

    def long_scenario(self, ids=("a", "b")):
        # Refused after the run, these would fail in the writer instead: exit status 1, not 2.
        path = self.path("long.json")
        with open(path, "w") as f:
            json.dump({"name": "long", "duration": 20, "sample_dt": 0.01,
                       "robots": [{"id": i, "commands": [{"t": 0, "torque": [0, 1, -1]}]} for i in ids]}, f)
        return path

    def test_a_bad_output_is_refused_before_the_run(self):
        scenario = self.long_scenario()
        os.mkdir(self.path("dir.h5"))
        cases = [
            (os.path.join(self.path("no-such-dir"), "r.h5"), ["--out", "does not exist"]),
            (self.path("dir.h5"), ["--out", "is a directory"]),
        ]
        for out, fragments in cases:
            with self.subTest(out=out):
                p = run("run", scenario, "--out", out)
                self.assertEqual(p.returncode, 2)
                lines = p.stderr.decode().splitlines()
                self.assertEqual(len(lines), 1, lines)
                for fragment in fragments:
                    self.assertIn(fragment, lines[0])
                self.assertEqual(p.stdout, b"")
        self.assertEqual(os.listdir(self.path("dir.h5")), [])
        self.assertFalse(os.path.exists(self.path("no-such-dir")))

    def test_a_layout_needs_an_hdf5_output_and_a_known_name(self):
        scenario = self.long_scenario()
        cases = [
            (["--out", self.path("r.json"), "--h5-layout", "columns"], ["--h5-layout", "--out RESULT.h5"]),
            (["--h5-layout", "robots"], ["--h5-layout", "--out RESULT.h5"]),
            (["--out", self.path("r.h5"), "--h5-layout", "rows"], ["--h5-layout", "robots or columns", "'rows'"]),
        ]
        for args, fragments in cases:
            with self.subTest(args=args):
                p = run("run", scenario, *args)
                self.assertEqual(p.returncode, 2)
                lines = p.stderr.decode().splitlines()
                self.assertEqual(len(lines), 1, lines)
                for fragment in fragments:
                    self.assertIn(fragment, lines[0])
                self.assertEqual(p.stdout, b"")
        self.assertEqual(os.listdir(self.dir.name), ["long.json"])

    def test_a_missing_writer_module_is_reported_before_the_run(self):
        # twomr-sim loads its HDF5 writer (libtwomr_sim_hdf5.so) from its own directory.
        alone = self.path("twomr-sim")
        shutil.copy(SIM, alone)
        out = self.path("r.h5")
        p = subprocess.run([alone, "run", self.long_scenario(), "--out", out], capture_output=True, timeout=120)
        self.assertEqual(p.returncode, 1)
        lines = p.stderr.decode().splitlines()
        self.assertEqual(len(lines), 1, lines)
        self.assertIn("libtwomr_sim_hdf5.so", lines[0])
        self.assertFalse(os.path.exists(out))
        # JSON needs no module.
        p = subprocess.run([alone, "run", self.long_scenario(), "--out", self.path("r.json")],
                           capture_output=True, timeout=120)
        self.assertEqual(p.returncode, 0, p.stderr.decode())

    def test_an_id_that_cannot_name_a_group_is_refused_before_the_run(self):
        scenario = self.long_scenario(ids=("a", "left/front"))
        out = self.path("r.h5")
        p = run("run", scenario, "--out", out, "--h5-layout", "robots")
        self.assertEqual(p.returncode, 2)
        message = p.stderr.decode()
        self.assertEqual(len(message.splitlines()), 1, message)
        self.assertIn("robots[1].id", message)
        self.assertIn("'/'", message)
        self.assertFalse(os.path.exists(out))
        # The default layout names no group after a robot: the id is a string of /ids, and the
        # robot's row is found by it, as docs/protocol.md reads a robot.
        p = run("run", scenario, "--out", out)
        self.assertEqual(p.returncode, 0, p.stderr.decode())
        with h5py.File(out, "r") as f:
            row = {robot: i for i, robot in enumerate(f["ids"].asstr()[()])}["left/front"]
            self.assertEqual(row, 1)
            self.assertEqual(f["trajectories"]["y"][row].shape, f["trajectories"]["t"].shape)
            self.assertLess(f["trajectories"]["y"][row][-1], 0)  # torques [0, 1, -1]: along -Y

    def test_an_existing_file_is_replaced_only_by_a_run_that_succeeds(self):
        out = self.path("r.h5")
        with open(out, "w") as f:
            f.write("previous")
        scenario = os.path.join(SCENARIOS, "paper-circle.json")
        p = run("run", scenario, "--out", out, "--png", self.path("p.png"), "--width", "99999")
        self.assertEqual(p.returncode, 2)
        with open(out) as f:
            self.assertEqual(f.read(), "previous")
        self.assertEqual(run("run", scenario, "--out", out).returncode, 0)
        with h5py.File(out, "r") as f:
            self.assertEqual(f.attrs["name"], "paper-circle")


if __name__ == "__main__":
    unittest.main()
