#!/usr/bin/env python3
"""Tests of clients/python/twomr_client.py against the real twomr-server ($TWOMR_SERVER).

Every protocol method is exercised through its wrapper, with the shapes of docs/protocol.md "Methods"; errors must
arrive as RpcError with the code of docs/protocol.md "Errors" and `data` naming the field; batches, pipelined and
threaded calls must each get their own answer; notifications (sim.state, sim.finished) must be
queued and retrievable; a server started with --token-file must refuse everything before `auth`.
"""

import json
import math
import os
import sys
import tempfile
import threading
import time
import unittest

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)
sys.path.insert(0, os.path.join(HERE, "..", "..", "clients", "python"))

import twomr_client  # noqa: E402
from twomr_client import Client, RpcError  # noqa: E402
from server_process import ServerProcess  # noqa: E402

PAPER_PARAMETER_NAMES = {"m", "Iz", "L", "mu_w", "mu_r", "g", "k_slip", "rw", "N", "Jm", "Jw",
                         "Bm", "La", "Ra", "kt", "beta_x", "beta_y", "beta_w", "V_max", "I_max"}
ROBOT_STATE_KEYS = {"id", "t", "pose", "velocity", "wheel_speed", "current", "slip", "energy",
                    "odometry", "target", "saturated", "control"}
TRAJECTORY_KEYS = {"id", "t", "x", "y", "theta", "vx", "vy", "omega", "wheel_speed",
                   "odometry_x", "odometry_y", "odometry_theta"}
STRAIGHT_LINE_TORQUE_N_M = [0.0, 1.0, -1.0]  # docs/model.md "Experiments"
CIRCLE_TORQUE_N_M = [0.0, 1.0, 1.0]


def png_size(png):
    """(width, height) from a PNG file's IHDR chunk."""
    assert png[:8] == twomr_client.PNG_SIGNATURE, png[:8]
    assert png[12:16] == b"IHDR", png[12:16]
    return int.from_bytes(png[16:20], "big"), int.from_bytes(png[20:24], "big")


def names_field(data, field):
    """True when the error's `data` names `field` (docs/protocol.md "Errors": data names the field at fault)."""
    return field in json.dumps(data)


class ServerTestCase(unittest.TestCase):
    server_args = ()

    @classmethod
    def setUpClass(cls):
        cls.server = ServerProcess(cls.server_args).start()

    @classmethod
    def tearDownClass(cls):
        cls.server.close()

    def connect(self, **kwargs):
        kwargs.setdefault("timeout", 30.0)
        client = Client(self.server.host, self.server.port, **kwargs)
        self.addCleanup(client.close)
        return client

    def assertRpcError(self, code, call, *args, field=None, **kwargs):
        with self.assertRaises(RpcError) as caught:
            call(*args, **kwargs)
        error = caught.exception
        self.assertEqual(error.code, code, f"expected error {code}, got {error!r}")
        self.assertIsInstance(error.message, str)
        if field is not None:
            self.assertTrue(names_field(error.data, field),
                            f"error data {error.data!r} does not name '{field}'")
        return error

    def tearDown(self):
        self.assertTrue(self.server.alive(), f"twomr-server died: {self.server.log_tail()}")


class MethodsTest(ServerTestCase):
    def setUp(self):
        self.client = self.connect()

    def create(self, robots=None, **kwargs):
        robots = robots or [{"id": "r1"}]
        result = self.client.sim_create(robots, **kwargs)
        self.addCleanup(self.destroy_quietly, result["sim"])
        return result["sim"]

    def destroy_quietly(self, sim):
        try:
            self.client.sim_destroy(sim)
        except (RpcError, twomr_client.TransportError):
            pass

    def test_server_info(self):
        info = self.client.server_info()
        self.assertEqual(info["protocol"], 1)
        self.assertLessEqual({"name", "version", "protocol", "uptime_s", "simulations", "robots",
                              "threads", "limits"}, set(info))
        self.assertGreaterEqual(info["uptime_s"], 0.0)
        self.assertIsInstance(info["limits"], dict)

    def test_server_info_counts_simulations_and_robots(self):
        before = self.client.server_info()
        self.create([{"id": "a"}, {"id": "b"}])
        after = self.client.server_info()
        self.assertEqual(after["simulations"], before["simulations"] + 1)
        self.assertEqual(after["robots"], before["robots"] + 2)

    def test_model_presets(self):
        paper = self.client.model_presets()["presets"]["paper"]
        self.assertLessEqual(PAPER_PARAMETER_NAMES, set(paper))
        self.assertEqual(paper["m"], 9.5)
        self.assertEqual(paper["Iz"], 0.17)
        self.assertEqual(paper["L"], 0.05)
        self.assertEqual(paper["mu_w"], 0.26)

    def test_model_describe(self):
        torque = self.client.model_describe()
        self.assertLessEqual({"elements", "bonds", "states"}, set(torque))
        # Causality is assigned on every bond (docs/bondgraph-format.md): who sets effort and flow.
        for bond in torque["bonds"]:
            self.assertLessEqual({"effort_by", "flow_by"}, set(bond["causality"]), bond)
        voltage = self.client.model_describe(preset="paper", drive="voltage")

        def physical_states(description):
            # The energy accumulators (supplied, dissipated) are listed too, with kind "energy".
            return [state for state in description["states"] if state["kind"] != "energy"]

        # docs/model.md "States and energy": 9 states in torque drive, 12 with the armature circuits.
        self.assertEqual(len(physical_states(torque)), 9)
        self.assertEqual(len(physical_states(voltage)), 12)
        self.assertGreater(len(voltage["elements"]), len(torque["elements"]))

    def test_model_describe_unknown_preset(self):
        self.assertRpcError(twomr_client.INVALID_PARAMS, self.client.model_describe,
                            preset="no-such-preset", field="preset")

    def test_model_describe_takes_params(self):
        # The documented overrides of the preset: accepted, and checked by the server.
        heavier = self.client.model_describe(params={"m": 12.0})
        self.assertEqual(heavier, self.client.model_describe(preset="paper", params={"m": 12.0}))
        self.assertNotEqual(heavier, self.client.model_describe())
        self.assertIn("12", json.dumps(heavier))
        self.assertRpcError(twomr_client.INVALID_PARAMS, self.client.model_describe,
                            params={"m": -1.0}, field="params.m")

    def test_simulation_lifecycle(self):
        created = self.client.sim_create([{"id": "r1"}, {"id": "r2", "pose": [1.0, 0.0, 0.0]}],
                                         name="lifecycle", sample_dt=0.01)
        sim = created["sim"]
        self.addCleanup(self.destroy_quietly, sim)
        self.assertIsInstance(sim, str)
        self.assertEqual(created["t"], 0)
        self.assertEqual(created["robots"], ["r1", "r2"])

        listed = [entry for entry in self.client.sim_list()["simulations"] if entry["sim"] == sim]
        self.assertEqual(len(listed), 1)
        self.assertEqual(listed[0]["name"], "lifecycle")
        self.assertEqual(listed[0]["robots"], ["r1", "r2"])
        self.assertIs(listed[0]["running"], False)

        self.assertEqual(self.client.sim_command(sim, "r1", torque=STRAIGHT_LINE_TORQUE_N_M)["t"], 0)
        stepped = self.client.sim_step(sim, 0.5)
        self.assertAlmostEqual(stepped["t"], 0.5, places=12)
        self.assertEqual({robot["id"] for robot in stepped["robots"]}, {"r1", "r2"})
        for robot in stepped["robots"]:
            self.assertLessEqual(ROBOT_STATE_KEYS, set(robot))
            self.assertEqual(len(robot["pose"]), 3)
            self.assertEqual(len(robot["velocity"]), 3)
            self.assertEqual(len(robot["wheel_speed"]), 3)
            self.assertEqual(robot["current"], [0, 0, 0])  # torque drive
            self.assertLessEqual({"stored", "supplied", "dissipated"}, set(robot["energy"]))

        state = self.client.sim_state(sim, robot="r2")
        self.assertEqual(state["t"], stepped["t"])
        self.assertEqual([robot["id"] for robot in state["robots"]], ["r2"])
        # r2 got no command: it stays where it was put.
        self.assertEqual(state["robots"][0]["pose"], [1.0, 0.0, 0.0])
        r1 = next(robot for robot in stepped["robots"] if robot["id"] == "r1")
        self.assertEqual(self.client.sim_state(sim, "r1")["robots"][0]["pose"], r1["pose"])

        trajectory = self.client.sim_trajectory(sim, robot="r1")["robots"]
        self.assertEqual(len(trajectory), 1)
        trajectory = trajectory[0]
        self.assertLessEqual(TRAJECTORY_KEYS, set(trajectory))
        self.assertEqual(trajectory["id"], "r1")
        # Samples sit at k*sample_dt exactly, and survive the JSON round trip bit for bit.
        self.assertEqual(trajectory["t"], [k * 0.01 for k in range(51)])
        for column in ("x", "y", "theta", "vx", "vy", "omega"):
            self.assertEqual(len(trajectory[column]), 51, column)
        self.assertEqual(len(trajectory["wheel_speed"]), 3)
        self.assertEqual([trajectory["x"][-1], trajectory["y"][-1], trajectory["theta"][-1]],
                         r1["pose"])

        both = self.client.sim_trajectory(sim)["robots"]
        self.assertEqual({entry["id"] for entry in both}, {"r1", "r2"})
        later = self.client.sim_trajectory(sim, robot="r1", since=0.25, stride=5)["robots"][0]
        self.assertTrue(later["t"])
        self.assertGreaterEqual(later["t"][0], 0.25 - 1e-12)
        for earlier, next_t in zip(later["t"], later["t"][1:]):
            self.assertAlmostEqual(next_t - earlier, 0.05, places=12)

        png = self.client.sim_render(sim, width=320, height=240)
        self.assertEqual(png_size(png), (320, 240))
        self.assertEqual(png_size(self.client.render(sim, width=64, height=48, robots=["r2"],
                                                     window=[-1.0, -1.0, 2.0, 1.0])), (64, 48))
        self.assertEqual(png_size(self.client.render(sim)), (800, 800))  # protocol defaults

        self.assertEqual(self.client.sim_destroy(sim), {})
        self.assertRpcError(twomr_client.UNKNOWN_SIMULATION, self.client.sim_state, sim)
        self.assertNotIn(sim, [entry["sim"] for entry in self.client.sim_list()["simulations"]])

    def test_command_at_a_later_time_holds_from_then(self):
        sim = self.create()
        self.assertIsInstance(
            self.client.sim_command(sim, "r1", torque=CIRCLE_TORQUE_N_M, at=0.2)["t"], (int, float))
        self.client.sim_step(sim, 0.2)
        trajectory = self.client.sim_trajectory(sim, "r1")["robots"][0]
        # Zero input until 0.2 s: the robot has not moved.
        self.assertEqual(set(trajectory["x"]), {0.0})
        moved = self.client.sim_step(sim, 0.3)["robots"][0]
        self.assertNotEqual(moved["pose"], [0.0, 0.0, 0.0])

    def test_velocity_and_waypoint_commands(self):
        with self.connect() as c:
            sim = c.sim_create(robots=[{"id": "r1", "drive": "voltage", "params": {"mu_w": 50}}])["sim"]
            try:
                c.sim_command(sim, "r1", velocity=[0.1, 0, 0], frame="world")
                state = c.sim_step(sim, dt=2.0)["robots"][0]
                self.assertEqual(state["control"], "velocity")
                self.assertAlmostEqual(state["velocity"][0], 0.1, delta=1e-3)
                c.sim_command(sim, "r1", waypoints=[[0.4, 0.1]], speed=0.3, tolerance=0.02)
                state = c.sim_step(sim, dt=3.0)["robots"][0]
                self.assertLess(math.hypot(state["odometry"][0] - 0.4, state["odometry"][1] - 0.1), 0.02)
                events = c.sim_trajectory(sim)["events"]
                self.assertEqual([e["event"] for e in events], ["waypoint", "arrived"])
                self.assertEqual([e["index"] for e in events], [0, 0])
                with self.assertRaises(RpcError) as caught:
                    c.sim_command(sim, "r1", waypoints=[[0, 0]], speed=-1)
                self.assertEqual(caught.exception.code, -32602)
                self.assertTrue(names_field(caught.exception.data, "speed"))
            finally:
                c.sim_destroy(sim)

    def test_voltage_drive_draws_current(self):
        sim = self.create([{"id": "v", "drive": "voltage"}])
        self.client.sim_command(sim, "v", voltage=[0.0, 6.0, -6.0])
        state = self.client.sim_step(sim, 0.1)["robots"][0]
        self.assertNotEqual(state["current"], [0, 0, 0])
        self.assertGreater(state["energy"]["supplied"], 0.0)

    def test_scenario_run(self):
        scenario = {"name": "straight", "duration": 0.5,
                    "robots": [{"id": "r1", "commands": [{"t": 0, "torque":
                                                          STRAIGHT_LINE_TORQUE_N_M}]}]}
        result = self.client.scenario_run(scenario, render=(200, 150), trajectory=True)
        self.assertNotIn("sim", result)  # keep defaults to false
        self.assertAlmostEqual(result["t"], 0.5, places=12)
        self.assertEqual([robot["id"] for robot in result["robots"]], ["r1"])
        self.assertEqual(png_size(result["png"]), (200, 150))
        trajectory = result["trajectories"][0]
        self.assertLessEqual(TRAJECTORY_KEYS, set(trajectory))
        self.assertEqual(len(trajectory["t"]), 51)

        # docs/protocol.md "scenario.run": trajectory defaults to true, keep to false.
        self.assertIn("trajectories", self.client.scenario_run(scenario))
        kept = self.client.scenario_run(scenario, trajectory=False, keep=True)
        self.addCleanup(self.destroy_quietly, kept["sim"])
        self.assertNotIn("png", kept)
        self.assertNotIn("trajectories", kept)
        # The same scenario gives the same final state (docs/protocol.md "Independence and determinism").
        self.assertEqual(kept["robots"][0]["pose"], result["robots"][0]["pose"])
        self.assertIn(kept["sim"], [entry["sim"] for entry in self.client.sim_list()["simulations"]])
        self.assertAlmostEqual(self.client.sim_state(kept["sim"])["t"], 0.5, places=12)

    def test_step_matches_scenario_bit_for_bit(self):
        robots = [{"id": "r1", "commands": [{"t": 0, "torque": CIRCLE_TORQUE_N_M}]}]
        whole = self.client.scenario_run({"duration": 0.4, "robots": robots}, trajectory=True)
        sim = self.create(robots)
        for _ in range(4):
            self.client.sim_step(sim, 0.1)
        pieces = self.client.sim_trajectory(sim, "r1")["robots"][0]
        for column in ("t", "x", "y", "theta", "wheel_speed"):
            self.assertEqual(pieces[column], whole["trajectories"][0][column], column)

    def test_simulation_outlives_its_connection(self):
        creator = Client(self.server.host, self.server.port, timeout=30)
        sim = creator.sim_create([{"id": "r1"}])["sim"]
        creator.sim_step(sim, 0.05)
        creator.close()
        self.addCleanup(self.destroy_quietly, sim)
        self.assertAlmostEqual(self.client.sim_state(sim)["t"], 0.05, places=12)


class ErrorsTest(ServerTestCase):
    def setUp(self):
        self.client = self.connect()
        self.sim = self.client.sim_create([{"id": "r1"}])["sim"]

    def tearDown(self):
        try:
            self.client.sim_destroy(self.sim)
        except RpcError:
            pass
        super().tearDown()

    def test_method_not_found(self):
        error = self.assertRpcError(twomr_client.METHOD_NOT_FOUND, self.client.call, "sim.fly",
                                    {"sim": self.sim})
        self.assertEqual(error.method, "sim.fly")

    def test_invalid_params_name_the_field(self):
        invalid = twomr_client.INVALID_PARAMS
        self.assertRpcError(invalid, self.client.sim_step, self.sim, -1.0, field="dt")
        self.assertRpcError(invalid, self.client.sim_step, self.sim, 0.0, field="dt")
        self.assertRpcError(invalid, self.client.call, "sim.step", {"sim": self.sim}, field="dt")
        self.assertRpcError(invalid, self.client.call, "sim.step", {"sim": self.sim, "dt": "1"},
                            field="dt")
        self.assertRpcError(invalid, self.client.sim_create, [{"id": "a"}, {"id": "a"}],
                            field="id")
        self.assertRpcError(invalid, self.client.sim_create,
                            [{"id": "a", "params": {"no_such_parameter": 1.0}}],
                            field="no_such_parameter")
        self.assertRpcError(invalid, self.client.sim_create, [{"id": "a", "params": {"m": -1.0}}],
                            field="m")
        self.assertRpcError(invalid, self.client.sim_create, [{"id": "a"}], sample_dt=-0.01,
                            field="sample_dt")
        self.assertRpcError(invalid, self.client.sim_command, self.sim, "r1",
                            voltage=[1.0, 1.0, 1.0], field="voltage")  # a torque-drive robot
        self.assertRpcError(invalid, self.client.sim_command, self.sim, "r1", torque=[1.0, 1.0],
                            field="torque")
        self.assertRpcError(invalid, self.client.sim_render, self.sim, width=8, height=100,
                            field="width")
        self.assertRpcError(invalid, self.client.sim_subscribe, self.sim, 0.0, field="every")
        self.assertRpcError(invalid, self.client.sim_unsubscribe, "no-such-subscription",
                            field="subscription")

    def test_command_in_the_past(self):
        self.client.sim_step(self.sim, 0.1)
        self.assertRpcError(twomr_client.INVALID_PARAMS, self.client.sim_command, self.sim, "r1",
                            torque=CIRCLE_TORQUE_N_M, at=0.05, field="at")

    def test_unknown_simulation_and_robot(self):
        self.assertRpcError(twomr_client.UNKNOWN_SIMULATION, self.client.sim_step, "no-such-sim",
                            0.1)
        self.assertRpcError(twomr_client.UNKNOWN_ROBOT, self.client.sim_command, self.sim, "r9",
                            torque=CIRCLE_TORQUE_N_M)
        self.assertRpcError(twomr_client.UNKNOWN_ROBOT, self.client.sim_state, self.sim, "r9")

    def test_image_over_the_limit(self):
        self.assertRpcError(twomr_client.LIMIT_EXCEEDED, self.client.sim_render, self.sim,
                            width=1_000_000, height=1_000_000)

    def test_busy_while_running_then_paused(self):
        self.assertIs(self.client.sim_run(self.sim)["running"], True)  # until paused
        self.assertRpcError(twomr_client.BUSY, self.client.sim_step, self.sim, 0.1)
        paused = self.client.sim_pause(self.sim)
        self.assertIs(paused["running"], False)
        finished = self.client.wait_finished(self.sim, timeout=30)
        self.assertEqual(finished["reason"], "paused")
        self.assertEqual(finished["t"], paused["t"])
        self.client.sim_step(self.sim, 0.01)  # usable again

    def test_connection_survives_errors(self):
        for _ in range(3):
            self.assertRpcError(twomr_client.UNKNOWN_SIMULATION, self.client.sim_state, "nope")
        self.assertEqual(self.client.server_info()["protocol"], 1)

    def test_oversized_line_is_answered_with_id_null_and_attributed(self):
        limit = self.client.server_info()["limits"].get("max_message_bytes", 8 << 20)
        # The server answers a line over the limit with -32600 and id null; with one request
        # outstanding the client must hand that error to it instead of waiting forever.
        self.assertRpcError(twomr_client.INVALID_REQUEST, self.client.call, "server.info",
                            {"padding": "x" * (limit + 1)})
        self.assertEqual(self.client.server_info()["protocol"], 1)

    def test_rpc_error_text(self):
        error = self.assertRpcError(twomr_client.INVALID_PARAMS, self.client.sim_step, self.sim,
                                    -1.0)
        self.assertIn("-32602", str(error))
        self.assertIn("sim.step", str(error))

    def test_non_finite_numbers_are_refused_before_sending(self):
        with self.assertRaises(ValueError):
            self.client.sim_step(self.sim, math.nan)
        self.assertEqual(self.client.server_info()["protocol"], 1)


class BatchAndPipeliningTest(ServerTestCase):
    def setUp(self):
        self.client = self.connect()

    def test_batch_results_in_order_with_errors_in_place(self):
        results = self.client.call_batch(["server.info",
                                          ("sim.state", {"sim": "no-such-sim"}),
                                          ("model.presets", None)])
        self.assertEqual(len(results), 3)
        self.assertEqual(results[0]["protocol"], 1)
        self.assertIsInstance(results[1], RpcError)
        self.assertEqual(results[1].code, twomr_client.UNKNOWN_SIMULATION)
        self.assertIn("paper", results[2]["presets"])
        with self.assertRaises(RpcError):
            self.client.call_batch([("sim.state", {"sim": "no-such-sim"}), "server.info"],
                                   raise_errors=True)
        self.assertEqual(self.client.server_info()["protocol"], 1)

    def test_batch_builder_with_notification(self):
        sim = self.client.sim_create([{"id": "r1"}])["sim"]
        self.addCleanup(self.client.sim_destroy, sim)
        with self.client.batch() as batch:
            batch.add("sim.step", {"sim": sim, "dt": 0.1})
            # A notification: applied, never answered (the step below sees its torque).
            batch.notify("sim.command", {"sim": sim, "robot": "r1", "torque": CIRCLE_TORQUE_N_M})
            batch.add("sim.step", {"sim": sim, "dt": 0.1})
            batch.add("sim.state", {"sim": sim})
        first, second, state = batch.results
        self.assertAlmostEqual(first["t"], 0.1, places=12)
        self.assertAlmostEqual(second["t"], 0.2, places=12)
        self.assertEqual(state["t"], second["t"])
        self.assertNotEqual(state["robots"][0]["pose"], [0.0, 0.0, 0.0])

    def test_notification_only_batch_gets_no_answer(self):
        batch = self.client.batch()
        batch.notify("server.info")
        self.assertEqual(batch.execute(), [])
        ignored = self.client.ignored_messages
        self.assertEqual(self.client.server_info()["protocol"], 1)
        self.assertEqual(self.client.ignored_messages, ignored)

    def test_pipelined_requests_are_matched_by_id(self):
        sims = [self.client.sim_create([{"id": "r1"}])["sim"] for _ in range(3)]
        for sim in sims:
            self.addCleanup(self.client.sim_destroy, sim)
        steps_s = [0.05, 0.1, 0.15]
        step_ids = [self.client.submit("sim.step", {"sim": sim, "dt": dt})
                    for sim, dt in zip(sims, steps_s)]
        info_id = self.client.submit("server.info")
        state_ids = [self.client.submit("sim.state", {"sim": sim}) for sim in sims]
        # Collected in the reverse order: every answer waits under its own id.
        for sim, dt, state_id in reversed(list(zip(sims, steps_s, state_ids))):
            self.assertAlmostEqual(self.client.result(state_id)["t"], dt, places=12)
        self.assertEqual(self.client.result(info_id)["protocol"], 1)
        for dt, step_id in reversed(list(zip(steps_s, step_ids))):
            self.assertAlmostEqual(self.client.result(step_id)["t"], dt, places=12)

    def test_threads_share_one_client(self):
        sims = [self.client.sim_create([{"id": f"r{k}"}])["sim"] for k in range(4)]
        for sim in sims:
            self.addCleanup(self.client.sim_destroy, sim)
        failures = []

        def work(index):
            try:
                for step in range(1, 11):
                    result = self.client.sim_step(sims[index], 0.01)
                    if abs(result["t"] - 0.01 * step) > 1e-12 or \
                            result["robots"][0]["id"] != f"r{index}":
                        failures.append((index, step, result["t"]))
            except Exception as error:  # reported below, on the test's thread
                failures.append((index, repr(error)))

        threads = [threading.Thread(target=work, args=(k,)) for k in range(4)]
        for thread in threads:
            thread.start()
        for thread in threads:
            thread.join(timeout=60)
        self.assertEqual(failures, [])


class NotificationsTest(ServerTestCase):
    def setUp(self):
        self.client = self.connect()
        self.sim = self.client.sim_create([{"id": "r1", "commands": [
            {"t": 0, "torque": CIRCLE_TORQUE_N_M}]}])["sim"]
        self.addCleanup(self.client.sim_destroy, self.sim)

    def states_of(self, subscription, until_t, timeout=30):
        times = []
        while not times or times[-1] < until_t - 1e-9:
            notification = self.client.wait_notification(
                "sim.state", timeout=timeout,
                predicate=lambda params: params.get("subscription") == subscription)
            params = notification.params
            self.assertLessEqual({"sim", "subscription", "t", "robots"}, set(params))
            self.assertEqual(params["sim"], self.sim)
            self.assertLessEqual(ROBOT_STATE_KEYS, set(params["robots"][0]))
            times.append(params["t"])
        return times

    def test_subscribe_step_unsubscribe(self):
        subscription = self.client.sim_subscribe(self.sim, 0.1)["subscription"]
        self.assertIsInstance(subscription, str)
        self.client.sim_step(self.sim, 0.5)
        times = self.states_of(subscription, 0.5)
        # One notification per multiple of `every` passed (0.1 ... 0.5 from t = 0), in order.
        self.assertEqual([round(t / 0.1) for t in times], [1, 2, 3, 4, 5])
        for k, t in enumerate(times, start=1):
            self.assertAlmostEqual(t, 0.1 * k, places=12)

        self.assertEqual(self.client.sim_unsubscribe(subscription), {})
        self.client.sim_step(self.sim, 0.3)
        self.client.server_info()  # a round trip after the step: anything sent has arrived
        late = [n for n in self.client.notifications()
                if n.method == "sim.state" and n.params.get("subscription") == subscription
                and n.params["t"] > 0.5 + 1e-9]
        self.assertEqual(late, [])

    def test_run_sends_states_and_finished(self):
        subscription = self.client.sim_subscribe(self.sim, 0.05)["subscription"]
        started = self.client.sim_run(self.sim, duration=0.3)
        self.assertIs(started["running"], True)
        finished = self.client.wait_finished(self.sim, timeout=30)
        self.assertEqual(finished["reason"], "done")
        self.assertAlmostEqual(finished["t"], 0.3, places=12)
        times = self.states_of(subscription, 0.3)
        self.assertAlmostEqual(times[-1], 0.3, places=12)
        self.assertEqual(times, sorted(times))
        self.assertAlmostEqual(self.client.sim_state(self.sim)["t"], 0.3, places=12)

        self.client.sim_run(self.sim, until=0.4)
        finished = self.client.wait_finished(self.sim, timeout=30)
        self.assertEqual(finished["reason"], "done")
        self.assertAlmostEqual(finished["t"], 0.4, places=12)

    def test_the_predicate_receives_the_params_dict(self):
        subscription = self.client.sim_subscribe(self.sim, 0.1)["subscription"]
        seen = []

        def late_enough(params):
            seen.append(params)
            return params["subscription"] == subscription and params["t"] >= 0.3 - 1e-9

        self.client.sim_step(self.sim, 0.5)
        notification = self.client.wait_notification("sim.state", timeout=30, predicate=late_enough)
        self.assertTrue(seen and all(type(params) is dict for params in seen))
        self.assertIs(seen[-1], notification.params)
        self.assertAlmostEqual(notification.params["t"], 0.3, places=12)
        # The ones it refused stay queued, in order, for the next call.
        self.assertAlmostEqual(self.client.wait_notification("sim.state", timeout=30).params["t"], 0.1, places=12)

    def test_destroy_ends_a_run(self):
        sim = self.client.sim_create([{"id": "r1"}])["sim"]
        self.client.sim_run(sim, rate=1.0)  # real time, until paused: still running below
        self.assertEqual(self.client.sim_destroy(sim), {})
        self.assertEqual(self.client.wait_finished(sim, timeout=30)["reason"], "destroyed")

    def test_notifications_generator_drains_the_queue(self):
        self.client.sim_subscribe(self.sim, 0.1)
        self.client.sim_step(self.sim, 0.3)
        self.client.server_info()
        drained = [n for n in self.client.notifications() if n.method == "sim.state"]
        self.assertGreaterEqual(len(drained), 3)
        self.assertEqual(list(self.client.notifications()), [])
        with self.assertRaises(twomr_client.RpcTimeout):
            self.client.wait_notification("sim.state", timeout=0.2)

    def test_queue_is_bounded(self):
        small = self.connect(max_queued_notifications=4)
        sim = small.sim_create([{"id": "r1"}])["sim"]
        self.addCleanup(self.client.sim_destroy, sim)
        small.sim_subscribe(sim, 0.01)
        small.sim_step(sim, 0.2)
        small.server_info()
        queued = list(small.notifications())
        self.assertEqual(len(queued), 4)
        self.assertGreater(small.dropped_notifications, 0)
        self.assertAlmostEqual(queued[-1].params["t"], 0.2, places=12)  # the newest are kept


class AuthTest(ServerTestCase):
    TOKEN = "s3cret-token"

    @classmethod
    def setUpClass(cls):
        cls.token_dir = tempfile.TemporaryDirectory()
        token_file = os.path.join(cls.token_dir.name, "token")
        with open(token_file, "w", encoding="utf-8") as handle:
            handle.write(f"  {cls.TOKEN} \nsecond line is not part of the token\n")
        cls.server_args = ("--token-file", token_file)
        super().setUpClass()

    @classmethod
    def tearDownClass(cls):
        super().tearDownClass()
        cls.token_dir.cleanup()

    def test_calls_before_auth_are_unauthorized(self):
        client = self.connect()
        self.assertRpcError(twomr_client.UNAUTHORIZED, client.server_info)
        self.assertRpcError(twomr_client.UNAUTHORIZED, client.sim_list)

    def test_wrong_token_is_refused(self):
        with self.assertRaises(RpcError) as caught:
            self.connect(token="wrong")
        self.assertEqual(caught.exception.code, twomr_client.UNAUTHORIZED)

    def test_token_opens_the_connection(self):
        client = self.connect(token=self.TOKEN)
        self.assertEqual(client.server_info()["protocol"], 1)
        late = self.connect()
        self.assertEqual(late.auth(self.TOKEN), {})
        self.assertIn("presets", late.model_presets())


class CommandLineTest(ServerTestCase):
    """python3 twomr_client.py: --token-file as the C++ client takes it, --token still working."""

    CLIENT = os.path.join(HERE, "..", "..", "clients", "python", "twomr_client.py")
    TOKEN = AuthTest.TOKEN

    @classmethod
    def setUpClass(cls):
        cls.token_dir = tempfile.TemporaryDirectory()
        token_file = os.path.join(cls.token_dir.name, "token")
        with open(token_file, "w", encoding="utf-8") as handle:
            handle.write(cls.TOKEN + "\n")
        cls.server_args = ("--token-file", token_file)
        super().setUpClass()

    @classmethod
    def tearDownClass(cls):
        super().tearDownClass()
        cls.token_dir.cleanup()

    def run_client(self, *args):
        import subprocess
        return subprocess.run([sys.executable, self.CLIENT, "--port", str(self.server.port), *args],
                              capture_output=True, text=True, timeout=120)

    def secret_file(self, text):
        path = os.path.join(self.token_dir.name, f"client-{len(text)}-{abs(hash(text))}")
        with open(path, "w", encoding="utf-8") as handle:
            handle.write(text)
        return path

    def test_token_file_opens_the_connection(self):
        done = self.run_client("--token-file", self.secret_file(f"\t{self.TOKEN}  \r\nnot this\n"), "server.info")
        self.assertEqual(done.returncode, 0, done.stderr)
        self.assertEqual(json.loads(done.stdout)["protocol"], 1)
        self.assertEqual(twomr_client.read_token_file(self.secret_file(self.TOKEN)), self.TOKEN)

    def test_token_still_works_and_without_one_it_is_refused(self):
        done = self.run_client("--token", self.TOKEN, "model.presets")
        self.assertEqual(done.returncode, 0, done.stderr)
        self.assertIn("paper", json.loads(done.stdout)["presets"])
        refused = self.run_client("server.info")
        self.assertEqual(refused.returncode, 1)
        self.assertIn(str(twomr_client.UNAUTHORIZED), refused.stderr)
        wrong = self.run_client("--token-file", self.secret_file("wrong\n"), "server.info")
        self.assertEqual(wrong.returncode, 1)

    def test_bad_token_files_and_both_options_are_usage_errors(self):
        for args in (("--token-file", os.path.join(self.token_dir.name, "missing")),
                     ("--token-file", self.secret_file("  \n")),
                     ("--token-file", self.secret_file(self.TOKEN), "--token", self.TOKEN)):
            done = self.run_client(*args, "server.info")
            self.assertEqual(done.returncode, 2, (args, done.stderr))
            self.assertIn("token", done.stderr)
        self.assertIn("ps", self.run_client("--help").stdout)


class ConnectionTest(unittest.TestCase):
    def test_refused_connection_is_a_clear_transport_error(self):
        with ServerProcess() as server:
            host, port = server.host, server.port
        with self.assertRaises(twomr_client.TransportError) as caught:
            Client(host, port, timeout=5)
        self.assertIn(f"{host}:{port}", str(caught.exception))

    def test_server_going_away_fails_waiting_calls(self):
        server = ServerProcess().start()
        try:
            client = Client(server.host, server.port, timeout=10)
            self.assertEqual(client.server_info()["protocol"], 1)
        finally:
            server.close()
        with self.assertRaises(twomr_client.TransportError):
            client.server_info()
        client.close()


if __name__ == "__main__":
    unittest.main(verbosity=2)
