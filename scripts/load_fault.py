#!/usr/bin/env python3
"""Bounded load-and-fault run against twomr-server on loopback (docs/reliability.md).

Starts the given twomr-server on a free port (with a small --max-message-bytes so oversize lines are
cheap to send), then for --seconds keeps --connections client connections busy with a seeded mix of

  valid requests whose answers are checked (sim.state, sim.step, sim.command, sim.create/destroy,
  server.info, model.presets, batches, invalid params with their expected error code and field),
  malformed lines (bad JSON, NaN, invalid UTF-8, non-requests), oversize lines, abrupt disconnects
  mid-request and mid-response, sim.run with pause / destroy / step races, and solver failures
  (solver.max_num_steps 3: CVODE gives up, -32003, the simulation stays usable).

Afterwards it checks that the server is alive and answers; that reference simulations created
before the load are untouched and, stepped on, bit-identical to fresh twins; that each worker's own
simulation, whose every step and command it tracked, is bit-identical to a twin given the same
commands and one single step; that server memory is back near its baseline; and that the server
exits cleanly on SIGTERM without a sanitizer report. Prints the counts as JSON; exit 1 on any
wrong answer, missing answer, crash or sanitizer report.

Standard library only.  scripts/load_fault.py --server build/server/twomr-server [--seconds 60]
"""
import argparse
import asyncio
import json
import os
import random
import re
import signal
import socket
import struct
import subprocess
import sys
import time
from collections import Counter

MAX_MESSAGE_BYTES = 65536
ANSWER_TIMEOUT_S = 60.0


class Stats:
    def __init__(self):
        self.requests = 0          # requests sent that expect an answer
        self.valid_ok = 0          # valid requests answered correctly
        self.expected_errors = 0   # invalid requests answered with the error they deserve
        self.wrong = []            # answers that were not the correct one (must stay empty)
        self.faults = Counter()    # faults injected, by kind
        self.codes = Counter()     # error codes returned, all connections
        self.notifications = Counter()

    def bad(self, what):
        if len(self.wrong) < 50:
            self.wrong.append(what)
        else:
            self.wrong.append("...")
            del self.wrong[50:-1]


STATS = Stats()


class RpcError(Exception):
    def __init__(self, error):
        super().__init__(json.dumps(error))
        self.error = error
        self.code = error.get("code")


class Connection:
    """One NDJSON connection: pipelined requests matched to answers by id, notifications kept."""

    def __init__(self, reader, writer):
        self.reader, self.writer = reader, writer
        self.next_id = 1
        self.pending = {}
        self.null_id_answers = asyncio.Queue()
        self.notifications = []
        self.notified = asyncio.Event()
        self.task = asyncio.ensure_future(self._read())

    @classmethod
    async def open(cls, port):
        reader, writer = await asyncio.open_connection("127.0.0.1", port, limit=64 << 20)
        return cls(reader, writer)

    async def _read(self):
        try:
            while True:
                line = await self.reader.readline()
                if not line:
                    break
                message = json.loads(line)
                if isinstance(message, list):  # a batch answer: keyed by its first id
                    ids = [m.get("id") for m in message]
                    for m in message:
                        if "error" in m:
                            STATS.codes[m["error"]["code"]] += 1
                    future = self.pending.pop(("batch", ids[0]), None)
                    if future and not future.done():
                        future.set_result(message)
                    continue
                if "error" in message:
                    STATS.codes[message["error"]["code"]] += 1
                if "method" in message and "id" not in message:
                    STATS.notifications[message["method"]] += 1
                    self.notifications.append(message)
                    self.notified.set()
                    continue
                if message.get("id") is None:
                    await self.null_id_answers.put(message)
                    continue
                future = self.pending.pop(message["id"], None)
                if future is None:
                    STATS.bad(f"answer to an id never sent or answered twice: {line[:200]!r}")
                elif not future.done():
                    future.set_result(message)
        except (ConnectionError, asyncio.IncompleteReadError):
            pass
        except Exception as e:  # an answer that is not JSON is a wrong answer
            STATS.bad(f"unreadable answer: {e!r}")
        for future in self.pending.values():
            if not future.done():
                future.set_exception(ConnectionError("connection closed with the request unanswered"))

    async def send_raw(self, data):
        self.writer.write(data)
        await self.writer.drain()

    async def call_raw(self, method, params=None):
        """The whole answer object of one request."""
        rid = self.next_id
        self.next_id += 1
        request = {"jsonrpc": "2.0", "id": rid, "method": method}
        if params is not None:
            request["params"] = params
        future = asyncio.get_running_loop().create_future()
        self.pending[rid] = future
        STATS.requests += 1
        await self.send_raw((json.dumps(request) + "\n").encode())
        answer = await asyncio.wait_for(future, ANSWER_TIMEOUT_S)
        if answer.get("jsonrpc") != "2.0" or ("result" in answer) == ("error" in answer):
            STATS.bad(f"not a JSON-RPC answer: {answer}")
        return answer

    async def call(self, method, params=None):
        answer = await self.call_raw(method, params)
        if "error" in answer:
            raise RpcError(answer["error"])
        return answer["result"]

    async def batch(self, members):
        rid = self.next_id
        self.next_id += len(members)
        requests = [{"jsonrpc": "2.0", "id": rid + k, "method": m, "params": p} for k, (m, p) in enumerate(members)]
        future = asyncio.get_running_loop().create_future()
        self.pending[("batch", rid)] = future
        STATS.requests += 1
        await self.send_raw((json.dumps(requests) + "\n").encode())
        return await asyncio.wait_for(future, ANSWER_TIMEOUT_S)

    async def null_id_answer(self):
        return await asyncio.wait_for(self.null_id_answers.get(), ANSWER_TIMEOUT_S)

    async def wait_notification(self, predicate, timeout_s):
        deadline = time.monotonic() + timeout_s
        while True:
            for n in self.notifications:
                if predicate(n):
                    self.notifications.remove(n)
                    return n
            remaining = deadline - time.monotonic()
            if remaining <= 0:
                return None
            self.notified.clear()
            try:
                await asyncio.wait_for(self.notified.wait(), remaining)
            except asyncio.TimeoutError:
                return None

    async def close(self):
        self.writer.close()
        try:
            await self.writer.wait_closed()
        except ConnectionError:
            pass
        self.task.cancel()


def robot(rid, model="bond-graph", torque=(0.0, 1.0, 1.0)):
    return {"id": rid, "model": model, "commands": [{"t": 0, "torque": list(torque)}]}


def close_enough(a, b):
    return abs(a - b) <= 1e-9 * max(1.0, abs(b))


def expect(condition, what):
    if condition:
        STATS.valid_ok += 1
    else:
        STATS.bad(what)


async def expect_error(conn, method, params, code, field=None):
    answer = await conn.call_raw(method, params)
    error = answer.get("error")
    if error and error.get("code") == code and (field is None or error.get("data") == field):
        STATS.expected_errors += 1
    else:
        STATS.bad(f"{method} {json.dumps(params)[:120]}: expected {code} {field}, got {answer}")


def abrupt_close(writer):
    """Reset the connection (RST, no FIN): the peer sees it mid-whatever it was doing."""
    sock = writer.get_extra_info("socket")
    if sock is not None:
        sock.setsockopt(socket.SOL_SOCKET, socket.SO_LINGER, struct.pack("ii", 1, 0))
    writer.transport.abort()


class Worker:
    """One client connection with its own simulation, whose expected state it tracks exactly."""

    def __init__(self, index, port, rng):
        self.index, self.port, self.rng = index, port, rng
        self.conn = None
        self.sim = None
        self.t = 0.0
        self.commands = []  # (t, torque) as the server confirmed them

    async def start(self):
        self.conn = await Connection.open(self.port)
        model = "bond-graph" if self.index % 2 == 0 else "newton-euler"
        created = await self.conn.call("sim.create", {"name": f"worker-{self.index}", "robots": [robot("a", model)]})
        self.sim, self.spec = created["sim"], robot("a", model)
        self.commands = [(0.0, [0.0, 1.0, 1.0])]

    async def run(self, deadline):
        actions = [
            (30, self.valid_state), (15, self.valid_step), (5, self.valid_command), (5, self.valid_create_destroy),
            (4, self.valid_info), (3, self.valid_batch), (10, self.invalid_params), (8, self.malformed_line),
            (3, self.oversize_line), (4, self.disconnect_mid_request), (4, self.disconnect_mid_response),
            (6, self.run_race), (3, self.solver_failure),
        ]
        weights = [w for w, _ in actions]
        while time.monotonic() < deadline:
            action = self.rng.choices([a for _, a in actions], weights)[0]
            try:
                await action()
            except RpcError as e:
                STATS.bad(f"worker {self.index} {action.__name__}: unexpected error {e}")
            except (asyncio.TimeoutError, ConnectionError) as e:
                STATS.bad(f"worker {self.index} {action.__name__}: no answer ({e!r})")
                await self.reconnect()

    async def reconnect(self):
        try:
            await self.conn.close()
        except Exception:
            pass
        self.conn = await Connection.open(self.port)

    # -- valid requests with known answers ---------------------------------------------------
    async def valid_state(self):
        state = await self.conn.call("sim.state", {"sim": self.sim})
        expect(close_enough(state["t"], self.t) and [r["id"] for r in state["robots"]] == ["a"],
               f"sim.state t {state['t']} expected {self.t}")

    async def valid_step(self):
        dt = self.rng.choice([0.01, 0.02, 0.05, 0.1])
        state = await self.conn.call("sim.step", {"sim": self.sim, "dt": dt})
        self.t = round((self.t + dt) / 0.01) * 0.01
        expect(close_enough(state["t"], self.t) and len(state["robots"]) == 1,
               f"sim.step to {state['t']} expected {self.t}")
        self.t = state["t"]

    async def valid_command(self):
        torque = [round(self.rng.uniform(-1, 1), 3) for _ in range(3)]
        answer = await self.conn.call("sim.command", {"sim": self.sim, "robot": "a", "torque": torque})
        expect(close_enough(answer["t"], self.t), f"sim.command at {answer['t']} expected {self.t}")
        self.commands.append((answer["t"], torque))

    async def valid_create_destroy(self):
        created = await self.conn.call("sim.create", {"robots": [robot("x", "newton-euler"), robot("y")]})
        expect(created["t"] == 0 and created["robots"] == ["x", "y"], f"sim.create gave {created}")
        state = await self.conn.call("sim.step", {"sim": created["sim"], "dt": 0.05})
        expect(close_enough(state["t"], 0.05), f"step of a new simulation gave {state['t']}")
        expect(await self.conn.call("sim.destroy", {"sim": created["sim"]}) == {}, "sim.destroy result")
        await expect_error(self.conn, "sim.state", {"sim": created["sim"]}, -32001, "sim")

    async def valid_info(self):
        info = await self.conn.call("server.info")
        expect(info.get("protocol") == 1 and info.get("name") == "twomr-server", f"server.info {info}")
        presets = await self.conn.call("model.presets")
        expect(presets["presets"]["paper"]["m"] == 9.5, "model.presets paper m")

    async def valid_batch(self):
        answers = await self.conn.batch([("sim.state", {"sim": self.sim}), ("server.info", {}),
                                         ("sim.step", {"sim": "no-such-sim", "dt": 0.1})])
        ok = (len(answers) == 3 and close_enough(answers[0]["result"]["t"], self.t)
              and answers[1]["result"]["protocol"] == 1 and answers[2]["error"]["code"] == -32001)
        expect(ok, f"batch answers {answers}")

    async def invalid_params(self):
        cases = [
            ("sim.step", {"sim": self.sim, "dt": -1}, -32602, "dt"),
            ("sim.step", {"sim": self.sim, "dt": 0}, -32602, "dt"),
            ("sim.step", {"sim": self.sim}, -32602, "dt"),
            ("sim.command", {"sim": self.sim, "robot": "a", "torque": [1, 2]}, -32602, None),
            ("sim.command", {"sim": self.sim, "robot": "ghost", "torque": [1, 2, 3]}, -32002, "robot"),
            ("sim.command", {"sim": self.sim, "robot": "a", "torque": [0, 0, 0], "at": -5}, -32602, "at"),
            ("sim.state", {"sim": "nope"}, -32001, "sim"),
            ("sim.create", {"robots": [{"id": "r", "params": {"m": -1}}]}, -32602, "robots[0].params.m"),
            ("sim.create", {"robots": [{"id": "r", "params": {"mass": 1}}]}, -32602, None),
            ("sim.create", {"robots": [{"id": "r"}, {"id": "r"}]}, -32602, None),
            ("sim.no_such_method", {}, -32601, None),
            ("sim.run", {"sim": self.sim, "untill": 3}, -32602, None),
        ]
        method, params, code, field = self.rng.choice(cases)
        await expect_error(self.conn, method, params, code, field)

    # -- faults ---------------------------------------------------------------------------------
    async def malformed_line(self):
        junk = self.rng.choice([
            b'{"jsonrpc":"2.0","id":1,"method":"sim.state","params":{"sim":',
            b'{"jsonrpc":"2.0","id":1,"method":"sim.step","params":{"dt":NaN}}',
            b"\xff\xfe\xfd not json at all \x00\x01",
            b"}{][",
            b'{"jsonrpc":"2.0","id":' + b"[" * 300 + b"]" * 300 + b"}",
        ])
        STATS.faults["malformed_line"] += 1
        STATS.requests += 1
        await self.conn.send_raw(junk + b"\n")
        answer = await self.conn.null_id_answer()
        code = answer.get("error", {}).get("code")
        if code in (-32700, -32600):
            STATS.expected_errors += 1
        else:
            STATS.bad(f"malformed line {junk[:40]!r} answered {answer}")
        await self.valid_state()  # the connection is still usable

    async def oversize_line(self):
        size = self.rng.choice([MAX_MESSAGE_BYTES + 1, 2 * MAX_MESSAGE_BYTES, 5 * MAX_MESSAGE_BYTES])
        line = json.dumps({"jsonrpc": "2.0", "id": 77, "method": "sim.create",
                           "params": {"name": "x" * size, "robots": [{"id": "r"}]}}).encode()
        STATS.faults["oversize_line"] += 1
        STATS.requests += 1
        for k in range(0, len(line), 65536):  # in pieces, as a slow client would
            await self.conn.send_raw(line[k:k + 65536])
        await self.conn.send_raw(b"\n")
        answer = await self.conn.null_id_answer()
        if answer.get("error", {}).get("code") == -32600:
            STATS.expected_errors += 1
        else:
            STATS.bad(f"oversize line answered {answer}")
        await self.valid_state()

    async def disconnect_mid_request(self):
        STATS.faults["disconnect_mid_request"] += 1
        reader, writer = await asyncio.open_connection("127.0.0.1", self.port)
        request = json.dumps({"jsonrpc": "2.0", "id": 1, "method": "sim.step", "params": {"sim": self.sim, "dt": 0.1}})
        writer.write(request[: self.rng.randrange(1, len(request))].encode())
        await writer.drain()
        await asyncio.sleep(self.rng.uniform(0, 0.01))
        abrupt_close(writer)

    async def disconnect_mid_response(self):
        STATS.faults["disconnect_mid_response"] += 1
        reader, writer = await asyncio.open_connection("127.0.0.1", self.port)
        # Read-only requests with large answers on this worker's simulation, plus a step of a
        # scratch simulation whose answer is lost: neither may disturb anything else.
        lines = [json.dumps({"jsonrpc": "2.0", "id": k, "method": "sim.trajectory", "params": {"sim": self.sim}})
                 for k in range(20)]
        writer.write(("\n".join(lines) + "\n").encode())
        await writer.drain()
        await asyncio.sleep(self.rng.uniform(0, 0.005))
        if self.rng.random() < 0.5:
            await reader.read(self.rng.randrange(1, 4096))  # some of the answer, then gone
        abrupt_close(writer)

    async def run_race(self):
        created = await self.conn.call("sim.create", {"robots": [robot("r", self.rng.choice(["bond-graph", "newton-euler"]))]})
        sim = created["sim"]
        params = {"sim": sim}
        shape = self.rng.choice(["until_paused", "duration", "real_time"])
        if shape == "duration":
            params["duration"] = self.rng.choice([0.05, 0.5, 5.0])
        elif shape == "real_time":
            params.update({"rate": 1, "duration": 10.0})
        run = await self.conn.call("sim.run", params)
        expect(run.get("running") is True, f"sim.run gave {run}")
        STATS.faults["run_race"] += 1
        await asyncio.sleep(self.rng.choice([0, 0, 0.001, 0.01, 0.05]))
        ending = self.rng.choice(["pause", "destroy", "step_then_pause"])
        if ending == "step_then_pause":
            answer = await self.conn.call_raw("sim.step", {"sim": sim, "dt": 0.01})
            # Busy while the run goes on; a short run may be over already, and then the step works.
            busy = answer.get("error", {}).get("code") == -32005
            expect(busy or "result" in answer, f"sim.step during sim.run gave {answer}")
            ending = "pause"
        if ending == "pause":
            paused = await self.conn.call("sim.pause", {"sim": sim})
            expect(paused.get("running") is False, f"sim.pause gave {paused}")
            state = await self.conn.call("sim.state", {"sim": sim})
            expect(close_enough(state["t"], paused["t"]) or state["t"] >= paused["t"],
                   f"state after pause {state['t']} vs {paused['t']}")
            await self.conn.call("sim.destroy", {"sim": sim})
        else:
            expect(await self.conn.call("sim.destroy", {"sim": sim}) == {}, "sim.destroy while running")
        await expect_error(self.conn, "sim.state", {"sim": sim}, -32001, "sim")
        finished = await self.conn.wait_notification(
            lambda n: n["method"] == "sim.finished" and n["params"]["sim"] == sim, 10.0)
        expect(finished is not None and finished["params"]["reason"] in ("done", "paused", "destroyed"),
               f"sim.finished for {sim}: {finished}")

    async def solver_failure(self):
        # CVODE may take only 3 internal steps per output time: the spin-up needs more.
        created = await self.conn.call("sim.create", {"robots": [robot("r", torque=(1, 1, 1))],
                                                      "solver": {"max_num_steps": 3}})
        sim = created["sim"]
        STATS.faults["solver_failure"] += 1
        answer = await self.conn.call_raw("sim.step", {"sim": sim, "dt": 1.0})
        error = answer.get("error", {})
        if error.get("code") == -32003:
            STATS.expected_errors += 1
        else:
            STATS.bad(f"solver failure answered {answer}")
        t_failed = error.get("data", {}).get("t")
        state = await self.conn.call("sim.state", {"sim": sim})  # still usable
        expect(t_failed is not None and state["t"] == t_failed, f"state after failure t {state['t']} vs {t_failed}")
        await self.conn.call("sim.destroy", {"sim": sim})

    # -- after the load ---------------------------------------------------------------------------
    async def check_deterministic(self):
        """A twin with the same commands, scheduled up front, advanced in one step."""
        twin = (await self.conn.call("sim.create", {"robots": [{"id": "a", "model": self.spec["model"]}]}))["sim"]
        for t, torque in self.commands:
            await self.conn.call("sim.command", {"sim": twin, "robot": "a", "torque": torque, "at": t})
        mine = await self.conn.call("sim.state", {"sim": self.sim})
        if self.t > 0:
            twin_state = await self.conn.call("sim.step", {"sim": twin, "dt": mine["t"]})
        else:
            twin_state = await self.conn.call("sim.state", {"sim": twin})
        same = mine["robots"] == twin_state["robots"] and mine["t"] == twin_state["t"]
        expect(same, f"worker {self.index}: simulation differs from its twin at t {mine['t']}")
        await self.conn.call("sim.destroy", {"sim": twin})
        await self.conn.call("sim.destroy", {"sim": self.sim})
        return same


def rss_kB(pid):
    with open(f"/proc/{pid}/status") as f:
        for line in f:
            if line.startswith("VmRSS:"):
                return int(line.split()[1])
    return -1


async def load_round(args, port, rng, server, seconds, memory):
    """Fresh worker connections and simulations, the mixed load for `seconds`, the determinism
    check of every worker's simulation, then everything the round made is destroyed and closed."""
    workers = [Worker(i, port, random.Random(rng.random())) for i in range(args.connections)]
    await asyncio.gather(*(w.start() for w in workers))
    deadline = time.monotonic() + seconds

    async def sample_memory():
        while time.monotonic() < deadline:
            memory["peak_kB"] = max(memory["peak_kB"], rss_kB(server.pid))
            await asyncio.sleep(0.5)

    start = time.monotonic()
    await asyncio.gather(sample_memory(), *(w.run(deadline) for w in workers))
    load_s = time.monotonic() - start
    deterministic = await asyncio.gather(*(w.check_deterministic() for w in workers))
    for w in workers:
        await w.conn.close()
    return load_s, sum(deterministic), len(workers)


async def settled_rss_kB(server):
    await asyncio.sleep(2.0)  # let closed sessions and finished work drain
    return rss_kB(server.pid)


async def main_async(args, server, port):
    rng = random.Random(args.seed)
    control = await Connection.open(port)

    # Reference simulations, stepped before the load and never touched during it.
    references = []
    for k, model in enumerate(["bond-graph", "newton-euler", "bond-graph", "newton-euler"]):
        torque = [(0, 1, 1), (0, 1, -1), (0.5, 0.5, 0.5), (0.3, -0.7, 0.9)][k]
        sim = (await control.call("sim.create", {"name": f"reference-{k}", "robots": [robot("ref", model, torque)]}))["sim"]
        state = await control.call("sim.step", {"sim": sim, "dt": 1.0})
        references.append((sim, model, torque, state))

    # A short warm-up round so that the baseline includes the allocator's and threads' steady state.
    memory = {"peak_kB": 0}
    await load_round(args, port, rng, server, 3.0, memory)
    baseline_kB = await settled_rss_kB(server)
    memory["peak_kB"] = baseline_kB

    load_s, deterministic, worker_sims, after_rounds_kB = 0.0, 0, 0, []
    for _ in range(args.rounds):
        seconds, same, count = await load_round(args, port, rng, server, args.seconds, memory)
        load_s += seconds
        deterministic += same
        worker_sims += count
        after_rounds_kB.append(await settled_rss_kB(server))
    alive_after_load = server.poll() is None

    # Afterwards: alive, references intact (untouched by the load) and deterministic.
    info = await control.call("server.info")
    expect(info["protocol"] == 1, "server.info after the load")
    references_ok = True
    for sim, model, torque, before in references:
        now = await control.call("sim.state", {"sim": sim})
        untouched = now == before
        stepped = await control.call("sim.step", {"sim": sim, "dt": 1.0})
        twin = (await control.call("sim.create", {"robots": [robot("ref", model, torque)]}))["sim"]
        fresh = await control.call("sim.step", {"sim": twin, "dt": 2.0})
        same = stepped["robots"] == fresh["robots"]
        expect(untouched and same, f"reference {sim}: untouched {untouched}, deterministic {same}")
        references_ok &= untouched and same
        await control.call("sim.destroy", {"sim": twin})
        await control.call("sim.destroy", {"sim": sim})
    listing = await control.call("sim.list")
    await control.close()
    final_kB = await settled_rss_kB(server)
    return {
        "load_s": round(load_s, 1), "rounds": args.rounds, "connections": args.connections, "seed": args.seed,
        "alive_after_load": alive_after_load, "references_intact_and_deterministic": references_ok,
        "worker_sims_deterministic": deterministic, "worker_sims": worker_sims,
        "simulations_left": len(listing["simulations"]),
        "rss_MiB": {"baseline": round(baseline_kB / 1024, 1), "peak": round(memory["peak_kB"] / 1024, 1),
                    "after_each_round": [round(k / 1024, 1) for k in after_rounds_kB],
                    "after": round(final_kB / 1024, 1)},
        "rss_growth_MiB": round((final_kB - baseline_kB) / 1024, 1),
    }


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--server", required=True, help="path of the twomr-server executable")
    ap.add_argument("--seconds", type=float, default=60.0)
    ap.add_argument("--connections", type=int, default=64)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--rounds", type=int, default=1,
                    help="load rounds of --seconds each; memory after each shows whether it keeps growing")
    ap.add_argument("--max-rss-growth-mib", type=float, default=32.0,
                    help="memory after the load may exceed the baseline by this much")
    args = ap.parse_args()

    log_path = os.environ.get("LOAD_FAULT_LOG", "/tmp/twomr-load-fault-server.log")
    log = open(log_path, "w")
    # For a sanitizer build of the server: a small ASan quarantine (freed memory ASan keeps back to
    # catch use-after-free, 256 MiB by default) so that its memory figures still mean something,
    # and leak detection at exit. A plain build ignores these variables.
    env = dict(os.environ)
    env.setdefault("ASAN_OPTIONS", "quarantine_size_mb=8:detect_leaks=1")
    env.setdefault("UBSAN_OPTIONS", "print_stacktrace=1:halt_on_error=1")
    server = subprocess.Popen([args.server, "--port", "0", "--max-message-bytes", str(MAX_MESSAGE_BYTES)],
                              stdout=subprocess.PIPE, stderr=log, text=True, env=env)
    first = server.stdout.readline()
    match = re.search(r"listening on .*:(\d+)$", first.strip())
    if not match:
        print(f"load_fault: server did not start: {first!r}, see {log_path}", file=sys.stderr)
        server.kill()
        return 1
    port = int(match.group(1))
    report = {}
    try:
        report = asyncio.run(main_async(args, server, port))
    except Exception as e:  # the run itself broke: the server probably did
        STATS.bad(f"load run aborted: {e!r}")
    crashed = server.poll() is not None
    exit_code = None
    if not crashed:
        server.send_signal(signal.SIGTERM)
        try:
            exit_code = server.wait(timeout=30)
        except subprocess.TimeoutExpired:
            server.kill()
            exit_code = "killed after 30 s"
    log.close()
    with open(log_path, errors="replace") as f:
        server_log = f.read()
    sanitizer_reports = len(re.findall(r"ERROR: (Address|Leak|Thread)Sanitizer|runtime error:", server_log))
    report.update({
        "requests": STATS.requests, "valid_answered_correctly": STATS.valid_ok,
        "invalid_answered_with_expected_error": STATS.expected_errors,
        "faults_injected": dict(STATS.faults), "faults_total": sum(STATS.faults.values()),
        "errors_returned_by_code": {str(k): v for k, v in sorted(STATS.codes.items())},
        "notifications": dict(STATS.notifications), "wrong_or_missing_answers": len(STATS.wrong),
        "crashes": 1 if crashed else 0, "server_exit_code": server.returncode if crashed else exit_code,
        "sanitizer_reports": sanitizer_reports, "server_log": log_path,
    })
    print(json.dumps(report, indent=2))
    for w in STATS.wrong[:20]:
        print("wrong:", w, file=sys.stderr)
    growth = report.get("rss_growth_MiB", float("inf"))
    ok = (not STATS.wrong and not crashed and exit_code == 0 and sanitizer_reports == 0
          and report.get("references_intact_and_deterministic") and growth <= args.max_rss_growth_mib
          and report.get("simulations_left") == 0)
    print(f"load_fault: {'OK' if ok else 'FAILED'}", file=sys.stderr)
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
