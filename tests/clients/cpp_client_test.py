#!/usr/bin/env python3
"""Drives the twomr-client executable ($TWOMR_CLIENT) against the real server ($TWOMR_SERVER).

Checks what scripts rely on: the result as JSON on stdout with exit status 0; a JSON-RPC error on
stderr (code, message, data) with status 1; status 2 for a bad command line or input file;
status 3 when nothing listens; scenario --png writes a real PNG and --json the result.
"""

import json
import os
import subprocess
import sys
import tempfile
import unittest

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)
from server_process import ServerProcess  # noqa: E402

SCENARIO_DIR = os.path.join(HERE, "..", "..", "scenarios")
PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"


def client_executable():
    path = os.environ.get("TWOMR_CLIENT")
    if not path or not os.access(path, os.X_OK):
        raise RuntimeError("set TWOMR_CLIENT to the twomr-client executable")
    return path


class ClientProcessTest(unittest.TestCase):
    server_args = ()

    @classmethod
    def setUpClass(cls):
        cls.server = ServerProcess(cls.server_args).start()

    @classmethod
    def tearDownClass(cls):
        cls.server.close()

    def setUp(self):
        self.tmp = tempfile.TemporaryDirectory()
        self.addCleanup(self.tmp.cleanup)

    def run_client(self, *args, port=None):
        port = self.server.port if port is None else port
        command = [client_executable(), "--host", self.server.host, "--port", str(port), *args]
        return subprocess.run(command, capture_output=True, text=True, timeout=120)

    def assertExit(self, completed, status):
        self.assertEqual(completed.returncode, status,
                         f"exit {completed.returncode}\nstdout: {completed.stdout}\n"
                         f"stderr: {completed.stderr}")

    def path(self, name):
        return os.path.join(self.tmp.name, name)


class CallTest(ClientProcessTest):
    def test_server_info(self):
        completed = self.run_client("call", "server.info", "{}")
        self.assertExit(completed, 0)
        info = json.loads(completed.stdout)
        self.assertEqual(info["protocol"], 1)
        self.assertIn("limits", info)
        self.assertIn("\n  ", completed.stdout)  # pretty printed

    def test_call_without_params(self):
        completed = self.run_client("call", "model.presets")
        self.assertExit(completed, 0)
        self.assertEqual(json.loads(completed.stdout)["presets"]["paper"]["m"], 9.5)

    def test_sequence_over_separate_connections(self):
        created = self.run_client("call", "sim.create", '{"robots": [{"id": "r1"}]}')
        self.assertExit(created, 0)
        sim = json.loads(created.stdout)["sim"]
        command = json.dumps({"sim": sim, "robot": "r1", "torque": [0.0, 1.0, -1.0]})
        self.assertExit(self.run_client("call", "sim.command", command), 0)
        stepped = self.run_client("call", "sim.step", json.dumps({"sim": sim, "dt": 0.2}))
        self.assertExit(stepped, 0)
        state = json.loads(stepped.stdout)
        self.assertAlmostEqual(state["t"], 0.2, places=12)
        self.assertLess(state["robots"][0]["pose"][1], 0.0)  # straight line: along body -y
        self.assertExit(self.run_client("call", "sim.destroy", json.dumps({"sim": sim})), 0)

    def test_velocity_and_waypoint_commands(self):
        created = self.run_client("call", "sim.create", '{"robots": [{"id": "r1", "drive": "voltage"}]}')
        self.assertExit(created, 0)
        sim = json.loads(created.stdout)["sim"]
        command = json.dumps({"sim": sim, "robot": "r1", "waypoints": [[0.2, 0]], "speed": 0.3})
        self.assertExit(self.run_client("call", "sim.command", command), 0)
        stepped = json.loads(self.run_client("call", "sim.step", json.dumps({"sim": sim, "dt": 3.0})).stdout)
        self.assertEqual(stepped["robots"][0]["control"], "path")
        trajectory = json.loads(self.run_client("call", "sim.trajectory", json.dumps({"sim": sim})).stdout)
        self.assertEqual([e["event"] for e in trajectory["events"]], ["waypoint", "arrived"])
        bad = self.run_client("call", "sim.command", json.dumps({"sim": sim, "robot": "r1", "velocity": [1, 0, 0],
                                                                 "frame": "robot"}))
        self.assertExit(bad, 1)
        self.assertEqual(json.loads(bad.stderr.strip().splitlines()[-1])["data"], "frame")
        self.assertExit(self.run_client("call", "sim.destroy", json.dumps({"sim": sim})), 0)

    def test_rpc_error_goes_to_stderr_with_status_1(self):
        completed = self.run_client("call", "sim.step",
                                    '{"sim": "no-such-sim", "dt": -1}')
        self.assertExit(completed, 1)
        self.assertEqual(completed.stdout, "")
        self.assertIn("-32602", completed.stderr)
        # The last line is the error object itself, for scripts.
        error = json.loads(completed.stderr.strip().splitlines()[-1])
        self.assertEqual(error["code"], -32602)
        self.assertTrue(error["message"])
        self.assertIn("dt", json.dumps(error["data"]))

    def test_unknown_method(self):
        completed = self.run_client("call", "sim.fly", "{}")
        self.assertExit(completed, 1)
        self.assertEqual(json.loads(completed.stderr.strip().splitlines()[-1])["code"], -32601)

    def test_invalid_json_argument(self):
        completed = self.run_client("call", "sim.step", "{dt: 1}")
        self.assertExit(completed, 2)
        # One line naming the argument and where the JSON went wrong; no usage text under it.
        lines = completed.stderr.splitlines()
        self.assertEqual(len(lines), 1, completed.stderr)
        self.assertIn("PARAMS_JSON for sim.step is not valid JSON", lines[0])
        self.assertIn("line 1, column 2", lines[0])
        self.assertNotIn("usage:", completed.stderr)
        self.assertEqual(completed.stdout, "")

    def test_structural_mistakes_still_show_the_usage(self):
        completed = subprocess.run([client_executable(), "--frobnicate"], capture_output=True,
                                   text=True, timeout=30)
        self.assertExit(completed, 2)
        self.assertIn("unknown option '--frobnicate'", completed.stderr)
        self.assertIn("usage:", completed.stderr)

    def test_bad_arguments(self):
        for args in (["call"], ["launch", "x"], ["--port", "notaport", "call", "server.info"],
                     ["call", "server.info", "{}", "--png", "x.png"], ["--frobnicate"]):
            with self.subTest(args=args):
                completed = subprocess.run([client_executable(), *args], capture_output=True,
                                           text=True, timeout=30)
                self.assertExit(completed, 2)
                self.assertIn("twomr-client:", completed.stderr)

    def test_help(self):
        completed = subprocess.run([client_executable(), "--help"], capture_output=True,
                                   text=True, timeout=30)
        self.assertExit(completed, 0)
        self.assertIn("usage:", completed.stdout)

    def test_connection_refused(self):
        with ServerProcess() as stopped:
            port = stopped.port
        completed = self.run_client("call", "server.info", port=port)
        self.assertExit(completed, 3)
        self.assertIn(f":{port}", completed.stderr)
        self.assertIn("refused", completed.stderr.lower())


class ScenarioTest(ClientProcessTest):
    def test_scenario_png_and_json(self):
        png, out = self.path("straight.png"), self.path("straight.json")
        completed = self.run_client(
            "scenario", os.path.join(SCENARIO_DIR, "paper-straight.json"),
            "--png", png, "--json", out, "--width", "320", "--height", "240")
        self.assertExit(completed, 0)
        self.assertIn("bond-graph: t = ", completed.stdout)  # the per-robot summary lines
        with open(png, "rb") as handle:
            data = handle.read()
        self.assertEqual(data[:8], PNG_SIGNATURE)
        self.assertEqual(data[12:16], b"IHDR")
        self.assertEqual(int.from_bytes(data[16:20], "big"), 320)
        self.assertEqual(int.from_bytes(data[20:24], "big"), 240)
        with open(out, encoding="utf-8") as handle:
            result = json.load(handle)
        self.assertLessEqual({"t", "robots", "trajectories"}, set(result))
        self.assertNotIn("png", result)
        self.assertAlmostEqual(result["t"], 2.0, places=12)
        self.assertEqual([robot["id"] for robot in result["robots"]],
                         [trajectory["id"] for trajectory in result["trajectories"]])
        for trajectory in result["trajectories"]:
            self.assertEqual(len(trajectory["t"]), 201)
            # Straight line (docs/model.md "Experiments"): theta and wheel 1 stay at rest, Y decreases.
            self.assertLess(max(abs(theta) for theta in trajectory["theta"]), 1e-8)
            self.assertLess(max(abs(w) for w in trajectory["wheel_speed"][0]), 1e-6)
            self.assertLess(trajectory["y"][-1], -0.05)

    def test_scenario_to_stdout_without_png(self):
        completed = self.run_client("scenario", os.path.join(SCENARIO_DIR, "paper-circle.json"))
        self.assertExit(completed, 0)
        result = json.loads(completed.stdout)
        self.assertIn("trajectories", result)
        self.assertNotIn("png", result)
        self.assertGreater(abs(result["trajectories"][0]["wheel_speed"][0][-1]), 0.1)

    def test_scenario_file_errors(self):
        missing = self.run_client("scenario", self.path("missing.json"))
        self.assertExit(missing, 2)
        self.assertIn("cannot read", missing.stderr)
        broken = self.path("broken.json")
        with open(broken, "w", encoding="utf-8") as handle:
            handle.write('{"duration": 1, "robots": [')
        completed = self.run_client("scenario", broken)
        self.assertExit(completed, 2)
        self.assertIn("not valid JSON", completed.stderr)

    def test_invalid_scenario_is_an_rpc_error(self):
        bad = self.path("bad.json")
        with open(bad, "w", encoding="utf-8") as handle:
            json.dump({"duration": -1.0, "robots": [{"id": "r1"}]}, handle)
        completed = self.run_client("scenario", bad)
        self.assertExit(completed, 1)
        error = json.loads(completed.stderr.strip().splitlines()[-1])
        self.assertEqual(error["code"], -32602)
        self.assertIn("duration", json.dumps(error["data"]))


class TokenTest(ClientProcessTest):
    @classmethod
    def setUpClass(cls):
        cls.token_dir = tempfile.TemporaryDirectory()
        cls.token_file = os.path.join(cls.token_dir.name, "token")
        with open(cls.token_file, "w", encoding="utf-8") as handle:
            handle.write("\tletmein  \n")
        cls.server_args = ("--token-file", cls.token_file)
        super().setUpClass()

    @classmethod
    def tearDownClass(cls):
        super().tearDownClass()
        cls.token_dir.cleanup()

    def test_without_token_is_unauthorized(self):
        completed = self.run_client("call", "server.info")
        self.assertExit(completed, 1)
        self.assertEqual(json.loads(completed.stderr.strip().splitlines()[-1])["code"], -32004)

    def test_with_token_file(self):
        completed = self.run_client("--token-file", self.token_file, "call", "server.info")
        self.assertExit(completed, 0)
        self.assertEqual(json.loads(completed.stdout)["protocol"], 1)
        png = self.path("circle.png")
        completed = self.run_client("--token-file", self.token_file, "scenario",
                                    os.path.join(SCENARIO_DIR, "paper-circle.json"), "--png", png,
                                    "--width", "64", "--height", "64", "--json",
                                    self.path("circle.json"))
        self.assertExit(completed, 0)
        with open(png, "rb") as handle:
            self.assertEqual(handle.read(8), PNG_SIGNATURE)

    def test_wrong_token_file(self):
        wrong = self.path("wrong")
        with open(wrong, "w", encoding="utf-8") as handle:
            handle.write("nope\n")
        completed = self.run_client("--token-file", wrong, "call", "server.info")
        self.assertExit(completed, 1)
        self.assertEqual(json.loads(completed.stderr.strip().splitlines()[-1])["code"], -32004)

    def test_missing_token_file(self):
        completed = self.run_client("--token-file", self.path("absent"), "call", "server.info")
        self.assertExit(completed, 2)
        self.assertIn("token file", completed.stderr)


if __name__ == "__main__":
    unittest.main(verbosity=2)
