"""Python client for twomr-server, protocol version 1 (docs/protocol.md, docs/clients.md).

Standard library only. One `Client` is one TCP connection speaking JSON-RPC 2.0, one message per
line (NDJSON). Every protocol method has a wrapper; `call` reaches any method by name.

    from twomr_client import Client, RpcError
    with Client("127.0.0.1", 7878) as client:
        sim = client.sim_create(robots=[{"id": "r1"}])["sim"]
        client.sim_command(sim, "r1", torque=[0.0, 1.0, -1.0])
        state = client.sim_step(sim, 2.0)
        png_bytes = client.render(sim, width=400, height=400)
        client.sim_destroy(sim)  # simulations outlive the connection until destroyed

Driving it like a robot (docs/protocol.md "sim.command"): a body velocity through the wheel-speed
controller, or a path of waypoints; states show `odometry` and `target`, and the path's events
(`waypoint`, `arrived`) are in `sim_trajectory(...)["events"]` and arrive as `sim.event`
notifications on a connection subscribed to the simulation:

    with Client("127.0.0.1", 7878) as client:
        sim = client.sim_create(robots=[{"id": "r1", "drive": "voltage"}])["sim"]
        client.sim_command(sim, "r1", velocity=[0.2, 0.0, 0.5])               # m/s, m/s, rad/s
        client.sim_command(sim, "r1", velocity=[0.1, 0.1, 0.0], frame="world")
        client.sim_step(sim, 1.0)
        client.sim_command(sim, "r1", waypoints=[[1, 0], [1, 1]], speed=0.3, tolerance=0.02)
        state = client.sim_step(sim, 8.0)["robots"][0]
        print(state["pose"], state["odometry"], client.sim_trajectory(sim)["events"])
        client.sim_destroy(sim)

Responses are matched to requests by id, so requests may be pipelined (`submit` then `result`),
batched (`batch`) and issued from several threads; whichever caller is waiting reads the socket and
files every line it sees: responses under their id, notifications (`sim.state`, `sim.event`,
`sim.finished`) in a
bounded queue read with `notifications()` / `wait_notification()`.

Errors: `RpcError` (the server answered with a JSON-RPC error: `code`, `message`, `data`),
`TransportError` (connecting, the connection, or the peer's framing failed), `RpcTimeout`
(a deadline passed; also a `TimeoutError`).
"""

import base64
import collections
import csv
import itertools
import json
import selectors
import socket
import threading
import time

__all__ = [
    "Client", "Batch", "Notification", "RpcError", "TransportError", "RpcTimeout",
    "write_trajectory_csv", "read_token_file", "DEFAULT_HOST", "DEFAULT_PORT",
    "PARSE_ERROR", "INVALID_REQUEST", "METHOD_NOT_FOUND", "INVALID_PARAMS",
    "UNKNOWN_SIMULATION", "UNKNOWN_ROBOT", "SOLVER_FAILURE", "UNAUTHORIZED", "BUSY",
    "LIMIT_EXCEEDED",
]

DEFAULT_HOST = "127.0.0.1"
DEFAULT_PORT = 7878

# Error codes of docs/protocol.md "Errors".
PARSE_ERROR = -32700
INVALID_REQUEST = -32600
METHOD_NOT_FOUND = -32601
INVALID_PARAMS = -32602
UNKNOWN_SIMULATION = -32001
UNKNOWN_ROBOT = -32002
SOLVER_FAILURE = -32003
UNAUTHORIZED = -32004
BUSY = -32005
LIMIT_EXCEEDED = -32006

PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"


class RpcError(Exception):
    """The server answered a request with a JSON-RPC error object."""

    def __init__(self, code, message, data=None, method=None):
        self.code = code
        self.message = message
        self.data = data          # whatever the server put in `data` (names the field at fault)
        self.method = method      # the method of the failed request, when known
        super().__init__(code, message, data)

    def __str__(self):
        text = f"error {self.code}: {self.message}"
        if self.method:
            text = f"{self.method}: {text}"
        if self.data is not None:
            text += f" (data: {json.dumps(self.data)})"
        return text

    def __repr__(self):
        return f"RpcError(code={self.code!r}, message={self.message!r}, data={self.data!r})"


class TransportError(ConnectionError):
    """Connecting failed, the connection broke, or the peer sent something that is not JSON-RPC."""


class RpcTimeout(TransportError, TimeoutError):
    """No answer (or no matching notification) before the deadline."""


Notification = collections.namedtuple("Notification", ["method", "params"])


class Client:
    """One connection to twomr-server.

    `timeout` (s) bounds connecting and every wait for an answer unless a call passes its own
    `timeout`; None waits forever. `token`: sent with `auth` right after connecting.
    `max_queued_notifications`: beyond it the oldest queued notification is dropped (counted in
    `dropped_notifications`), so a caller that never reads them does not grow without bound.
    """

    def __init__(self, host=DEFAULT_HOST, port=DEFAULT_PORT, token=None, timeout=60.0,
                 max_queued_notifications=10000):
        self.host = host
        self.port = port
        self.timeout = timeout
        self.max_queued_notifications = max_queued_notifications
        self.dropped_notifications = 0
        self.ignored_messages = 0      # lines that were neither ours nor notifications
        self.unmatched_errors = []     # id-null errors that could not be tied to one request

        try:
            self._socket = socket.create_connection((host, port), timeout=timeout)
        except socket.timeout as error:
            raise RpcTimeout(f"timed out connecting to {host}:{port}") from error
        except OSError as error:
            hint = " (is twomr-server running on that port?)" \
                if isinstance(error, ConnectionRefusedError) else ""
            raise TransportError(
                f"cannot connect to {host}:{port}: {error.strerror or error}{hint}") from error
        self._socket.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
        # Reads wait in the selector, with the caller's deadline; the socket's own timeout only
        # bounds sendall.
        self._selector = selectors.DefaultSelector()
        self._selector.register(self._socket, selectors.EVENT_READ)

        self._ids = itertools.count(1)
        self._send_lock = threading.Lock()
        self._state = threading.Condition()
        self._reader_active = False
        self._read_buffer = b""
        self._pending = {}          # request id -> group id (a batch is one group)
        self._methods = {}          # request id -> method, for error messages
        self._responses = {}        # request id -> response object
        self._notifications = collections.deque()
        self._failure = None        # TransportError once the connection is unusable
        self._closed = False

        if token is not None:
            try:
                self.auth(token)
            except BaseException:
                self.close()
                raise

    # ----------------------------------------------------------------------------------------
    # Connection

    def close(self):
        """Closes the connection; waiting callers get TransportError. Safe to call twice."""
        with self._state:
            if self._closed:
                return
            self._closed = True
            if self._failure is None:
                self._failure = TransportError("connection closed by the client")
            self._state.notify_all()
        try:
            self._socket.shutdown(socket.SHUT_RDWR)
        except OSError:
            pass
        self._selector.close()
        self._socket.close()

    def __enter__(self):
        return self

    def __exit__(self, exc_type, exc, traceback):
        self.close()

    def __del__(self):
        try:
            self.close()
        except Exception:  # interpreter shutdown: modules may already be gone
            pass

    # ----------------------------------------------------------------------------------------
    # Generic JSON-RPC

    def call(self, method, params=None, timeout=None):
        """Sends one request and returns its `result`; raises RpcError for an error answer.

        `params` None: the request carries no `params` member. `timeout` None: the client's.
        """
        return self.result(self.submit(method, params), timeout=timeout)

    def submit(self, method, params=None):
        """Sends one request without waiting; returns its id for `result`."""
        return self._send([(method, params, True)], batch=False)[0]

    def result(self, request_id, timeout=None):
        """Waits for the answer to a request sent with `submit`; returns `result` or raises."""
        deadline = self._deadline(timeout)
        with self._state:
            while request_id not in self._responses:
                if request_id not in self._pending:
                    raise KeyError(f"request {request_id} was never sent or was already collected")
                self._raise_if_failed()
                if not self._pump(deadline):
                    method = self._methods.get(request_id, "request")
                    self._forget(request_id)
                    raise RpcTimeout(
                        f"{method}: no answer from "
                        f"{self.host}:{self.port} within {self._timeout_text(timeout)}")
            response = self._responses.pop(request_id)
            method = self._methods.pop(request_id, None)
        return _unwrap(response, method)

    def notify(self, method, params=None):
        """Sends a JSON-RPC notification (no id); the server sends no answer."""
        self._send([(method, params, False)], batch=False)

    def batch(self):
        """A `Batch` that collects calls and sends them as one JSON array."""
        return Batch(self)

    def call_batch(self, calls, timeout=None, raise_errors=False):
        """Sends [(method, params) | method, ...] as one batch; returns results in order.

        A failed entry is returned as its RpcError (or raised, with `raise_errors`).
        """
        batch = self.batch()
        for entry in calls:
            if isinstance(entry, str):
                batch.add(entry)
            else:
                batch.add(*entry)
        return batch.execute(timeout=timeout, raise_errors=raise_errors)

    # ----------------------------------------------------------------------------------------
    # Notifications

    def notifications(self):
        """Yields the notifications received so far (reading whatever already arrived) and stops.

        Each is a `Notification(method, params)`, oldest first.
        """
        with self._state:
            if self._failure is None:
                # A deadline of now files whatever the socket already holds, without waiting.
                # A failure is kept in _failure and raised by the next call; what was queued
                # before it stays readable.
                try:
                    while self._pump(time.monotonic()):
                        pass
                except TransportError:
                    pass
        while True:
            with self._state:
                if not self._notifications:
                    return
                notification = self._notifications.popleft()
            yield notification

    def wait_notification(self, method=None, timeout=None, predicate=None):
        """Returns (and removes) the first queued or incoming notification that matches.

        `method`: its name (e.g. "sim.finished"), or None for any. `predicate`: a further test,
        called with the notification's params dict (not the Notification), e.g. for `sim.state`
        {"sim", "subscription", "t", "robots": [robot state]} and for `sim.finished`
        {"sim", "t", "reason"} (docs/protocol.md "Notifications"); it returns true to take that
        notification. It runs with the client's lock held: it must not call the client.
        Notifications that do not match stay queued. Raises RpcTimeout when none arrives in time.

            client.wait_notification("sim.state", predicate=lambda params: params["t"] >= 1.0)
        """
        deadline = self._deadline(timeout)

        def matches(notification):
            if method is not None and notification.method != method:
                return False
            return predicate is None or predicate(notification.params)

        with self._state:
            while True:
                for index, notification in enumerate(self._notifications):
                    if matches(notification):
                        del self._notifications[index]
                        return notification
                self._raise_if_failed()
                if not self._pump(deadline):
                    raise RpcTimeout(
                        f"no {method or 'matching'} notification within "
                        f"{self._timeout_text(timeout)}")

    def wait_finished(self, sim, timeout=None):
        """Waits for `sim.finished` of simulation `sim`; returns its params {sim, t, reason}."""
        return self.wait_notification(
            "sim.finished", timeout=timeout,
            predicate=lambda params: params.get("sim") == sim).params

    # ----------------------------------------------------------------------------------------
    # Protocol methods (docs/protocol.md "Methods"). Arguments left at None are not sent: the server's
    # defaults apply. Each returns the method's `result` object unless said otherwise.

    def server_info(self):
        """{name, version, protocol, uptime_s, simulations, robots, threads, limits}"""
        return self.call("server.info")

    def model_presets(self):
        """{presets: {name: {param: value}}}"""
        return self.call("model.presets")

    def model_describe(self, preset=None, drive=None, params=None):
        """The robot's bond graph: elements, bonds, causality, states. `params`: overrides of the
        preset's parameters, {name: value} as in a robot spec (errors name "params.<name>")."""
        return self.call("model.describe", _params(preset=preset, drive=drive, params=params))

    def sim_create(self, robots=None, name=None, sample_dt=None, solver=None, world=None,
                   snapshot=None, checkpoint_interval=None):
        """Creates a simulation of `robots` (robot specs), or recreates one from a `snapshot`
        (what sim_snapshot returned, on this server or another of the same build); returns
        {sim, t, robots}. A snapshot that does not reproduce is refused (RpcError -32602).

        `world`: walls, obstacles and the contact law (docs/protocol.md "World").
        """
        if snapshot is not None:
            return self.call("sim.create", {"snapshot": snapshot})
        return self.call("sim.create", _params(name=name, robots=list(robots),
                                               sample_dt=sample_dt, solver=solver, world=world,
                                               checkpoint_interval=checkpoint_interval))

    def sim_snapshot(self, sim):
        """The simulation as a self-contained JSON value (its log, t, state_hash), for sim_create."""
        return self.call("sim.snapshot", {"sim": sim})["snapshot"]

    def sim_fork(self, sim, t=None):
        """A new simulation equal to `sim` at sim time `t` (default: now); returns {sim, t}."""
        return self.call("sim.fork", _params(sim=sim, t=t))

    def sim_list(self):
        """{simulations: [{sim, name, t, robots, running, state}]}; state is "idle", "running"
        (a sim.run) or "stepping" (a sim.step part way)."""
        return self.call("sim.list")

    def sim_destroy(self, sim):
        return self.call("sim.destroy", {"sim": sim})

    def sim_command(self, sim, robot, torque=None, voltage=None, at=None, velocity=None, frame=None,
                    waypoints=None, speed=None, tolerance=None):
        """One of: wheel torques (N·m) or voltages (V); a `velocity` [vx m/s, vy m/s, omega rad/s]
        in `frame` "body" (default) or "world"; or `waypoints` [[x, y] or [x, y, theta], ...]
        (world frame, m, rad) driven through at up to `speed` (m/s), each reached within
        `tolerance` (m). Holds from sim time `at` (default now); {t}."""
        return self.call("sim.command", _params(sim=sim, robot=robot, torque=torque, voltage=voltage,
                                                velocity=velocity, frame=frame, waypoints=waypoints,
                                                speed=speed, tolerance=tolerance, at=at))

    def sim_step(self, sim, dt, timeout=None):
        """Advances `dt` s of sim time; returns {t, robots: [robot state]}, with
        `interrupted: True` if a sim.pause (or sim.destroy) stopped it at `t` before the end."""
        return self.call("sim.step", {"sim": sim, "dt": dt}, timeout=timeout)

    def sim_run(self, sim, duration=None, until=None, rate=None):
        """Starts running in the background; {t, running: true}. `sim.finished` tells the end."""
        return self.call("sim.run", _params(sim=sim, duration=duration, until=until, rate=rate))

    def sim_pause(self, sim):
        """{t, running: false}. Also interrupts this simulation's steps sent before it (they answer
        with `interrupted: True` and the t they reached): send it from another connection to stop
        a long sim_step that this one waits for."""
        return self.call("sim.pause", {"sim": sim})

    def sim_state(self, sim, robot=None):
        """{t, robots: [robot state]}"""
        return self.call("sim.state", _params(sim=sim, robot=robot))

    def sim_trajectory(self, sim, robot=None, since=None, stride=None):
        """{robots: [trajectory], events, from_t, events_from} (columnar: t, x, y, theta, vx,
        vy, omega, wheel_speed, ...); from_t (s) is the oldest sample the server still holds (it
        keeps a window of the latest max_samples robot-samples), events_from (s) the time from
        which it holds events (older ones are dropped with the samples)."""
        return self.call("sim.trajectory", _params(sim=sim, robot=robot, since=since,
                                                   stride=stride))

    def sim_render(self, sim, width=None, height=None, robots=None, window=None, timeout=None):
        """Renders the simulation's paths; returns the PNG file's bytes (decoded)."""
        result = self.call("sim.render", _params(sim=sim, width=width, height=height,
                                                 robots=robots, window=window), timeout=timeout)
        return _decode_png(result, "sim.render")

    def render(self, sim, width=None, height=None, robots=None, window=None, timeout=None):
        """Same as `sim_render`: PNG bytes of the simulation's picture."""
        return self.sim_render(sim, width=width, height=height, robots=robots, window=window,
                               timeout=timeout)

    def sim_subscribe(self, sim, every):
        """`sim.state` notifications every `every` s of sim time; returns {subscription}."""
        return self.call("sim.subscribe", {"sim": sim, "every": every})

    def sim_unsubscribe(self, subscription):
        return self.call("sim.unsubscribe", {"subscription": subscription})

    def scenario_run(self, scenario, render=None, trajectory=None, keep=None, timeout=None):
        """Runs a whole scenario; returns {sim?, t, robots, trajectories?, png?}.

        `render`: (width, height) or {"width", "height"}. `png`, when present, is returned as the
        PNG file's bytes (decoded from the base64 the server sends).
        """
        if render is not None and not isinstance(render, dict):
            width, height = render
            render = {"width": width, "height": height}
        result = self.call("scenario.run", _params(scenario=scenario, render=render,
                                                   trajectory=trajectory, keep=keep),
                           timeout=timeout)
        if isinstance(result, dict) and "png" in result:
            result = dict(result)
            result["png"] = _decode_png(result, "scenario.run")
        return result

    def auth(self, token):
        return self.call("auth", {"token": token})

    # ----------------------------------------------------------------------------------------
    # Internals

    def _deadline(self, timeout):
        timeout = self.timeout if timeout is None else timeout
        return None if timeout is None else time.monotonic() + timeout

    def _timeout_text(self, timeout):
        timeout = self.timeout if timeout is None else timeout
        return f"{timeout:g} s"

    def _raise_if_failed(self):
        if self._failure is not None:
            raise self._failure

    def _forget(self, request_id):
        self._pending.pop(request_id, None)
        self._responses.pop(request_id, None)
        self._methods.pop(request_id, None)

    def _send(self, entries, batch):
        """Sends [(method, params, wants_answer)] as separate messages or as one batch.

        Returns the ids of the entries that want an answer, registered before the bytes leave so
        that a fast answer always finds its waiter.
        """
        with self._send_lock:
            ids = []
            messages = []
            for method, params, wants_answer in entries:
                request_id = next(self._ids) if wants_answer else None
                messages.append(_request(request_id, method, params))
                if wants_answer:
                    ids.append(request_id)
            with self._state:
                self._raise_if_failed()
                for request_id, message in zip(ids, (m for m in messages if "id" in m)):
                    # A batch is one group: an id-null error for it answers all its requests.
                    self._pending[request_id] = ids[0] if batch else request_id
                    self._methods[request_id] = message["method"]
            try:
                self._send_messages_locked([messages] if batch else messages)
            except BaseException:
                with self._state:
                    for request_id in ids:
                        self._forget(request_id)
                raise
        return ids

    def _send_messages_locked(self, messages):
        # allow_nan=False: NaN and Infinity are not JSON; refuse them here, by name.
        data = b"".join(
            json.dumps(message, allow_nan=False, separators=(",", ":")).encode("utf-8") + b"\n"
            for message in messages)
        try:
            self._socket.sendall(data)
        except socket.timeout as error:
            raise RpcTimeout(f"timed out sending to {self.host}:{self.port}") from error
        except OSError as error:
            failure = TransportError(f"sending to {self.host}:{self.port} failed: {error}")
            with self._state:
                if self._failure is None:
                    self._failure = failure
                self._state.notify_all()
            raise failure from error

    def _pump(self, deadline):
        """Makes progress reading the socket, with `_state` held; False once `deadline` passed.

        Only one thread reads at a time; the others wait on the condition until the reader has
        filed what it read.
        """
        remaining = None if deadline is None else deadline - time.monotonic()
        if self._reader_active:
            if remaining is not None and remaining <= 0:
                return False
            self._state.wait(remaining)
            return True
        self._reader_active = True
        lines = []
        failure = None
        self._state.release()
        try:
            lines, failure = self._read_lines(remaining)
        finally:
            self._state.acquire()
            self._reader_active = False
        bad_line = None
        for line in lines:
            try:
                self._dispatch_line(line)
            except TransportError as error:
                # The line is lost but the framing is intact: file the rest, report this one.
                bad_line = bad_line or error
        if failure is not None and self._failure is None:
            self._failure = failure
        self._state.notify_all()
        if failure is not None:
            raise self._failure
        if bad_line is not None:
            raise bad_line
        return deadline is None or bool(lines) or time.monotonic() < deadline

    def _read_lines(self, remaining):
        """Waits up to `remaining` s for data; returns (complete lines, TransportError or None)."""
        if self._closed:
            return [], self._failure
        try:
            ready = self._selector.select(None if remaining is None else max(0.0, remaining))
            if not ready:
                return [], None
            chunk = self._socket.recv(1 << 16)
        except (OSError, ValueError) as error:  # ValueError: selector closed by close()
            if self._closed:
                return [], self._failure
            return [], TransportError(f"receiving from {self.host}:{self.port} failed: {error}")
        if not chunk:
            lines = self._split_lines(final=True)
            return lines, TransportError(f"connection closed by {self.host}:{self.port}")
        self._read_buffer += chunk
        return self._split_lines(final=False), None

    def _split_lines(self, final):
        *lines, self._read_buffer = self._read_buffer.split(b"\n")
        if final and self._read_buffer.strip():
            lines.append(self._read_buffer)
            self._read_buffer = b""
        return [line for line in lines if line.strip()]

    def _dispatch_line(self, line):
        try:
            message = json.loads(line)
        except ValueError as error:
            raise TransportError(f"server sent a line that is not JSON: {line[:200]!r}") from error
        if isinstance(message, list):
            for entry in message:
                self._dispatch_message(entry, top_level=False)
        else:
            self._dispatch_message(message, top_level=True)

    def _dispatch_message(self, message, top_level):
        if not isinstance(message, dict):
            self.ignored_messages += 1
            return
        if "id" not in message:
            if "method" in message:
                self._queue_notification(Notification(message["method"],
                                                      message.get("params", {})))
            else:
                self.ignored_messages += 1
            return
        request_id = message["id"]
        if not isinstance(request_id, (int, str, type(None))):
            self.ignored_messages += 1  # we only send integer ids
            return
        if request_id is None:
            self._dispatch_id_null_error(message, top_level)
            return
        if request_id in self._pending:
            del self._pending[request_id]
            self._responses[request_id] = message
        else:
            self.ignored_messages += 1  # a caller timed out on it, or it was never ours

    def _dispatch_id_null_error(self, message, top_level):
        # The server could not read the id (invalid JSON, oversized line). When one request or
        # one batch is outstanding the answer can only be for it; otherwise keep it for the user.
        groups = set(self._pending.values())
        if top_level and len(groups) == 1 and "error" in message:
            group = groups.pop()
            for request_id in [rid for rid, g in self._pending.items() if g == group]:
                del self._pending[request_id]
                self._responses[request_id] = message
        else:
            self.unmatched_errors.append(message)

    def _queue_notification(self, notification):
        if len(self._notifications) >= self.max_queued_notifications:
            self._notifications.popleft()
            self.dropped_notifications += 1
        self._notifications.append(notification)


class Batch:
    """Calls collected and sent as one JSON-RPC batch (a JSON array on one line).

        batch = client.batch()
        batch.add("server.info")
        batch.add("sim.state", {"sim": sim})
        info, state = batch.execute()

    or `with client.batch() as batch: ...`, after which `batch.results` holds the results.
    """

    def __init__(self, client):
        self._client = client
        self._calls = []         # (method, params, wants_answer)
        self.results = None

    def add(self, method, params=None):
        """Adds a request; returns its index in the results."""
        self._calls.append((method, params, True))
        return sum(1 for _, _, wants_answer in self._calls if wants_answer) - 1

    def notify(self, method, params=None):
        """Adds a notification (no answer, no result entry)."""
        self._calls.append((method, params, False))

    def __len__(self):
        return len(self._calls)

    def execute(self, timeout=None, raise_errors=False):
        """Sends the batch and returns the results of its requests in the order they were added.

        An entry that failed is its RpcError, unless `raise_errors` raises the first one.
        """
        if not self._calls:
            raise ValueError("an empty batch is not valid JSON-RPC")
        client = self._client
        ids = client._send(self._calls, batch=True)
        results = []
        deadline = client._deadline(timeout)
        for request_id in ids:
            remaining = None if deadline is None else max(0.0, deadline - time.monotonic())
            try:
                results.append(client.result(request_id, timeout=remaining))
            except RpcError as error:
                if raise_errors:
                    for rest in ids[len(results) + 1:]:
                        with client._state:
                            client._forget(rest)
                    raise
                results.append(error)
        self.results = results
        return results

    def __enter__(self):
        return self

    def __exit__(self, exc_type, exc, traceback):
        if exc_type is None and self._calls:
            self.execute()


def write_trajectory_csv(trajectory, file):
    """Writes one columnar trajectory as CSV: t, x, y, theta, vx, vy, omega, wheel_speed_1..3.

    `file` is a path or a text file object. Units: s, m, m, rad, m/s, m/s, rad/s, rad/s.
    """
    if isinstance(file, (str, bytes)) or hasattr(file, "__fspath__"):
        with open(file, "w", newline="", encoding="utf-8") as handle:
            write_trajectory_csv(trajectory, handle)
        return
    columns = ["t", "x", "y", "theta", "vx", "vy", "omega"]
    wheel_speed = trajectory.get("wheel_speed", [])
    writer = csv.writer(file)
    writer.writerow(["t_s", "x_m", "y_m", "theta_rad", "vx_m_s", "vy_m_s", "omega_rad_s"]
                    + [f"wheel_speed_{i + 1}_rad_s" for i in range(len(wheel_speed))])
    for k in range(len(trajectory["t"])):
        writer.writerow([repr(trajectory[name][k]) for name in columns]
                        + [repr(series[k]) for series in wheel_speed])


def _params(**values):
    return {name: value for name, value in values.items() if value is not None}


def _request(request_id, method, params):
    if not isinstance(method, str) or not method:
        raise ValueError(f"method must be a non-empty string, got {method!r}")
    message = {"jsonrpc": "2.0", "method": method}
    if request_id is not None:
        message["id"] = request_id
    if params is not None:
        if not isinstance(params, (dict, list, tuple)):
            raise ValueError(f"{method}: params must be a dict or a list, got {type(params).__name__}")
        message["params"] = list(params) if isinstance(params, tuple) else params
    return message


def _unwrap(response, method):
    if "error" in response:
        error = response["error"]
        if not isinstance(error, dict):
            raise TransportError(f"{method}: malformed error object {error!r}")
        raise RpcError(error.get("code"), error.get("message", ""), error.get("data"), method)
    if "result" not in response:
        raise TransportError(f"{method}: response has neither result nor error: {response!r}")
    return response["result"]


def _decode_png(result, method):
    try:
        data = base64.b64decode(result["png"], validate=True)
    except (KeyError, TypeError, ValueError) as error:
        raise TransportError(f"{method}: result carries no valid base64 png") from error
    if not data.startswith(PNG_SIGNATURE):
        raise TransportError(f"{method}: png field does not decode to a PNG file")
    return data


def read_token_file(path):
    """The token of a token file: its first line, surrounding white space stripped, as the server
    and the C++ client read it. Raises OSError if it cannot be read, ValueError if it is empty."""
    with open(path, encoding="utf-8") as handle:
        token = handle.readline().strip(" \t\r\n\f\v")
    if not token:
        raise ValueError(f"token file '{path}' is empty")
    return token


def _main(argv=None):
    """python3 twomr_client.py [--host H] [--port P] [--token-file F | --token T] METHOD [PARAMS_JSON]

    Exit status: 0 success, 1 the server answered with an error, 2 a bad command line or an
    unreadable token file, 3 a connection or transport failure."""
    import argparse
    import sys

    parser = argparse.ArgumentParser(
        description="Send one JSON-RPC call to twomr-server.",
        epilog="--token puts the secret on the command line, where every user of the machine can "
               "read it (ps, /proc/PID/cmdline); prefer --token-file.")
    parser.add_argument("--host", default=DEFAULT_HOST)
    parser.add_argument("--port", type=int, default=DEFAULT_PORT)
    secret = parser.add_mutually_exclusive_group()
    secret.add_argument("--token-file", metavar="F", default=None,
                        help="send auth with the first line of F first (as the server's --token-file)")
    secret.add_argument("--token", metavar="T", default=None,
                        help="send auth with T first; visible to other users in ps: prefer --token-file")
    parser.add_argument("--timeout", type=float, default=120.0)
    parser.add_argument("method")
    parser.add_argument("params", nargs="?", default=None, help="JSON object or array")
    args = parser.parse_args(argv)
    try:
        params = None if args.params is None else json.loads(args.params)
    except ValueError as error:
        parser.error(f"PARAMS_JSON is not valid JSON: {error}")
    token = args.token
    if args.token_file is not None:
        try:
            token = read_token_file(args.token_file)
        except (OSError, ValueError) as error:
            print(f"twomr_client: cannot read token file: {error}", file=sys.stderr)
            return 2
    try:
        with Client(args.host, args.port, token=token, timeout=args.timeout) as client:
            print(json.dumps(client.call(args.method, params), indent=2))
    except RpcError as error:
        print(f"twomr_client: {error}", file=sys.stderr)
        return 1
    except (TransportError, ValueError) as error:
        print(f"twomr_client: {error}", file=sys.stderr)
        return 3
    return 0


if __name__ == "__main__":
    raise SystemExit(_main())
