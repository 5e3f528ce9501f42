"""twomr-server --state-dir as a process (docs/protocol.md "Durability").

- SIGKILL at random moments: a server under a stream of commands, steps and runs is killed with
  SIGKILL a few times; after each restart every simulation acknowledged is there, at or after the
  last acknowledged time, and a fork at each acknowledged state's time has that state's hash, so
  no acknowledged command or step is missing.
- `twomr-sim replay --verify` passes on a log of the state directory and reports the first
  divergence (line, time, robot) on one whose recorded hash was altered.

Bounded: a few kills of under a second each. Environment: TWOMR_SERVER, TWOMR_SIM.
"""

import json
import os
import random
import shutil
import signal
import subprocess
import sys
import tempfile
import threading
import time
import unittest

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.join(HERE, "..", "..", "clients", "python"))
from twomr_client import Client, RpcError, TransportError  # noqa: E402

SERVER = os.environ.get("TWOMR_SERVER", "build/server/twomr-server")
SIM = os.environ.get("TWOMR_SIM", "build/sim/cli/twomr-sim")

ROBOTS = [
    {"id": "bg", "model": "bond-graph", "commands": [{"t": 0, "torque": [0, 1, 1]}]},
    {"id": "ne", "model": "newton-euler", "drive": "voltage", "commands": [{"t": 0.1, "voltage": [3, 6, -2]}]},
]


class ServerProcess:
    def __init__(self, state_dir):
        self.proc = subprocess.Popen(
            [SERVER, "--port", "0", "--threads", "2", "--state-dir", state_dir],
            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        line = self.proc.stdout.readline()
        if "listening on" not in line:
            self.proc.kill()
            raise RuntimeError("no ready line: " + line + self.proc.stderr.read())
        self.port = int(line.rsplit(":", 1)[1])

    def kill(self):
        if self.proc.poll() is None:
            self.proc.send_signal(signal.SIGKILL)
        self.proc.wait()
        return self.close()

    def stop(self):
        self.proc.send_signal(signal.SIGTERM)
        self.proc.wait(timeout=20)
        return self.close()

    def close(self):
        text = self.proc.stderr.read()
        self.proc.stdout.close()
        self.proc.stderr.close()
        return text


class SigkillTest(unittest.TestCase):
    def test_nothing_acknowledged_is_lost_after_sigkill_at_random_moments(self):
        rng = random.Random(13)
        state_dir = tempfile.mkdtemp(prefix="twomr_fault_")
        # Per simulation: the last acknowledged time, and acknowledged (t, state_hash) pairs taken
        # right after a command (before time moves on), which a fork at t must reproduce.
        last_t, states = {}, {}
        try:
            for cycle in range(5):
                server = ServerProcess(state_dir)
                client = Client("127.0.0.1", server.port, timeout=30)
                if cycle > 0:
                    self.check_restored(client, last_t, states, cycle)
                else:
                    for _ in range(2):
                        sim = client.sim_create(robots=ROBOTS, sample_dt=0.01, checkpoint_interval=0.5)["sim"]
                        last_t[sim], states[sim] = 0.0, []
                # The kill comes at a random moment after the fourth acknowledged request, so that
                # every cycle is killed in the middle of work however loaded the machine is.
                killer = threading.Timer(rng.uniform(0.15, 0.9), server.proc.send_signal, [signal.SIGKILL])
                try:
                    acknowledged = self.drive_until_killed(client, rng, last_t, states, killer)
                finally:
                    if not killer.is_alive() and not killer.finished.is_set():
                        killer.start()
                    killer.join()
                    client.close()
                    report = server.kill()
                self.assertNotIn("not restored", report)
                # Each cycle is killed in the middle of work, not before it.
                self.assertGreater(acknowledged, 3, "cycle %d" % cycle)
        finally:
            shutil.rmtree(state_dir, ignore_errors=True)

    def drive_until_killed(self, client, rng, last_t, states, killer):
        sims = sorted(last_t)
        acknowledged = 0
        try:
            while True:
                if acknowledged == 4:
                    killer.start()
                acknowledged += 1
                sim = rng.choice(sims)
                t = client.sim_command(sim, "bg", torque=[rng.uniform(-1, 1) for _ in range(3)])["t"]
                last_t[sim] = max(last_t[sim], t)
                state = client.sim_state(sim)
                states[sim].append((state["t"], state["state_hash"]))
                if rng.random() < 0.7:
                    last_t[sim] = max(last_t[sim], client.sim_step(sim, rng.uniform(0.05, 0.4))["t"])
                else:
                    client.sim_run(sim, duration=rng.uniform(0.2, 2.0))
                    time.sleep(rng.uniform(0.0, 0.05))
                    last_t[sim] = max(last_t[sim], client.sim_pause(sim)["t"])
        except (TransportError, OSError, ConnectionError):
            return acknowledged  # killed

    def check_restored(self, client, last_t, states, cycle):
        listed = {s["sim"]: s for s in client.sim_list()["simulations"]}
        for sim, t in last_t.items():
            self.assertIn(sim, listed, "cycle %d: %s was acknowledged and is missing" % (cycle, sim))
            self.assertFalse(listed[sim]["running"])
            self.assertGreaterEqual(listed[sim]["t"], t, "cycle %d: %s is back before its last acknowledged t" % (cycle, sim))
            # The last few acknowledged states, each by a fork at its time.
            for t_ack, hash_ack in states[sim][-3:]:
                fork = client.sim_fork(sim, t=t_ack)["sim"]
                try:
                    self.assertEqual(client.sim_state(fork)["state_hash"], hash_ack,
                                     "cycle %d: %s at t = %r" % (cycle, sim, t_ack))
                finally:
                    client.sim_destroy(fork)
            checked = len(states[sim][-3:])
            self.assertGreater(checked, 0, "cycle %d: %s" % (cycle, sim))
            last_t[sim] = listed[sim]["t"]


class ReplayVerifyTest(unittest.TestCase):
    def test_replay_verify_passes_and_reports_the_first_divergence(self):
        state_dir = tempfile.mkdtemp(prefix="twomr_replay_")
        try:
            server = ServerProcess(state_dir)
            with Client("127.0.0.1", server.port, timeout=30) as client:
                sim = client.sim_create(robots=ROBOTS, sample_dt=0.01, checkpoint_interval=0.5)["sim"]
                client.sim_step(sim, 0.37)
                client.sim_command(sim, "ne", voltage=[-3, 2, 2])
                client.sim_step(sim, 0.81)
                client.sim_command(sim, "bg", torque=[0.5, 0.5, -1], at=1.5)
                client.sim_step(sim, 0.6)
                final = client.sim_state(sim)
            server.stop()
            log = os.path.join(state_dir, sim + ".log")
            out = os.path.join(state_dir, "replayed.json")
            done = subprocess.run([SIM, "replay", log, "--verify", "--out", out], capture_output=True, text=True)
            self.assertEqual(done.returncode, 0, done.stderr)
            self.assertIn("every one reproduces", done.stderr)
            with open(out) as f:
                replayed = json.load(f)
            self.assertEqual(replayed["t"], final["t"])
            self.assertEqual(replayed["robots"], final["robots"])

            with open(log) as f:
                lines = f.read().splitlines()
            target = next(i for i, line in enumerate(lines) if line.startswith('{"advance":') and
                          json.loads(line)["t"] > 1.0)
            record = json.loads(lines[target])
            record["robots"][1] = "0" * 16
            record["hash"] = "f" * 64
            lines[target] = json.dumps(record, separators=(",", ":"), sort_keys=True)
            altered = os.path.join(state_dir, "altered.log")
            with open(altered, "w") as f:
                f.write("\n".join(lines) + "\n")
            bad = subprocess.run([SIM, "replay", altered, "--verify"], capture_output=True, text=True)
            self.assertEqual(bad.returncode, 1, bad.stderr)
            self.assertIn("altered.log:%d: first divergence at t = " % (target + 1), bad.stderr)
            self.assertIn("robot 'ne'", bad.stderr)
        finally:
            shutil.rmtree(state_dir, ignore_errors=True)


if __name__ == "__main__":
    unittest.main(verbosity=2)
