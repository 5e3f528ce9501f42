"""Starts the real twomr-server on a free port for the client tests, and stops it.

The executable comes from $TWOMR_SERVER (ctest sets it to $<TARGET_FILE:twomr-server>). The
server is started with `--port 0`; its line `twomr-server listening on ADDR:PORT` says where.
"""

import os
import re
import selectors
import subprocess
import tempfile
import threading
import time

READY_LINE = re.compile(r"twomr-server listening on (.+):(\d+)\s*$")


def server_executable():
    path = os.environ.get("TWOMR_SERVER")
    if not path:
        raise RuntimeError("set TWOMR_SERVER to the twomr-server executable "
                           "(ctest does: see tests/clients/CMakeLists.txt)")
    if not os.access(path, os.X_OK):
        raise RuntimeError(f"TWOMR_SERVER={path} is not an executable file")
    return path


class ServerProcess:
    """`with ServerProcess(["--token-file", f]) as server:` then server.host, server.port."""

    def __init__(self, extra_args=(), ready_timeout_s=30.0):
        self.extra_args = list(extra_args)
        self.ready_timeout_s = ready_timeout_s
        self.process = None
        self.host = None
        self.port = None
        self._log = None
        self._drain = None

    def start(self):
        self._log = tempfile.TemporaryFile(mode="w+b")
        command = [server_executable(), "--port", "0", *self.extra_args]
        self.process = subprocess.Popen(command, stdin=subprocess.DEVNULL,
                                        stdout=subprocess.PIPE, stderr=self._log)
        try:
            self.host, self.port = self._wait_ready()
        except BaseException:
            self.stop()
            raise
        # Keep reading stdout so that a chatty server never blocks on a full pipe.
        self._drain = threading.Thread(target=self._drain_stdout, daemon=True)
        self._drain.start()
        return self

    def _wait_ready(self):
        deadline = time.monotonic() + self.ready_timeout_s
        seen = b""
        descriptor = self.process.stdout.fileno()
        with selectors.DefaultSelector() as selector:
            selector.register(descriptor, selectors.EVENT_READ)
            while time.monotonic() < deadline:
                if not selector.select(max(0.0, deadline - time.monotonic())):
                    continue
                # os.read, not readline: a buffered reader could hide the ready line from select.
                chunk = os.read(descriptor, 4096)
                if not chunk:
                    self.process.wait(timeout=5)
                    raise RuntimeError(
                        f"twomr-server exited with status {self.process.returncode} before "
                        f"listening; stdout: {seen!r}; stderr: {self.log_tail()}")
                seen += chunk
                for line in seen.split(b"\n")[:-1]:
                    match = READY_LINE.search(line.decode("utf-8", "replace"))
                    if match:
                        host = match.group(1).strip("[]")
                        if host in ("0.0.0.0", "::", ""):
                            host = "127.0.0.1"
                        return host, int(match.group(2))
        raise RuntimeError(f"twomr-server printed no ready line within {self.ready_timeout_s} s; "
                           f"stdout: {seen!r}; stderr: {self.log_tail()}")

    def _drain_stdout(self):
        try:
            while self.process.stdout.read(4096):
                pass
        except (OSError, ValueError):
            pass

    def alive(self):
        return self.process is not None and self.process.poll() is None

    def log_tail(self, max_bytes=4000):
        if self._log is None:
            return ""
        self._log.flush()
        self._log.seek(0, os.SEEK_END)
        size = self._log.tell()
        self._log.seek(max(0, size - max_bytes))
        return self._log.read().decode("utf-8", "replace")

    def stop(self):
        """Stops the server (SIGTERM, then SIGKILL); returns its exit status."""
        if self.process is None:
            return None
        if self.process.poll() is None:
            self.process.terminate()
            try:
                self.process.wait(timeout=10)
            except subprocess.TimeoutExpired:
                self.process.kill()
                self.process.wait(timeout=10)
        if self.process.stdout:
            self.process.stdout.close()
        if self._drain is not None:
            self._drain.join(timeout=5)
        return self.process.returncode

    def close(self):
        self.stop()
        if self._log is not None:
            self._log.close()
            self._log = None

    def __enter__(self):
        return self.start()

    def __exit__(self, exc_type, exc, traceback):
        self.close()
