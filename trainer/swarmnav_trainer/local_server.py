"""Start a ``swarmnav-server`` child process on a free loopback port (and again if it dies)."""

from __future__ import annotations

import contextlib
import queue
import subprocess
import sys
import threading
from collections.abc import Sequence
from types import TracebackType

from swarmnav.parent_death import die_with_parent
from swarmnav.processes import stop_process

READY_PREFIX = "swarmnav-server listening on "


class LocalServer:
    """A server subprocess, stopped (SIGTERM, then kill) on :meth:`stop` or ``with`` exit.

    The trainer talks to it over gRPC exactly as to a remote one. If the process dies,
    :meth:`restart_if_exited` starts it again on the same address.
    """

    def __init__(
        self, *, host: str = "127.0.0.1", startup_timeout_s: float = 180.0, extra_args: Sequence[str] = ()
    ) -> None:
        self.host, self.startup_timeout_s, self.extra_args = host, startup_timeout_s, tuple(extra_args)
        self.restarts = 0
        self.process = self._start(port=0)
        self.address = self._wait_ready()

    def _start(self, port: int) -> subprocess.Popen[str]:
        command = [sys.executable, "-m", "swarmnav_server.cli.server", "--host", self.host,
                   "--port", str(port), *self.extra_args]  # fmt: skip
        return subprocess.Popen(
            command,
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
            start_new_session=True,  # a terminal's Ctrl-C reaches the trainer only; it stops the server
            preexec_fn=die_with_parent,  # SIGTERM when the trainer dies, however it dies
        )

    def _wait_ready(self) -> str:
        lines: queue.Queue[str] = queue.Queue()
        assert self.process.stdout is not None
        stdout = self.process.stdout
        threading.Thread(target=lambda: lines.put(stdout.readline()), daemon=True).start()
        try:
            line = lines.get(timeout=self.startup_timeout_s)
        except queue.Empty:
            self.stop()
            timeout = self.startup_timeout_s
            raise RuntimeError(f"local swarmnav-server did not start within {timeout:g} s") from None
        if not line.startswith(READY_PREFIX):
            with contextlib.suppress(subprocess.TimeoutExpired):  # an early exit: its stderr says why
                self.process.wait(timeout=10)
            ended = self.process.stderr is not None and self.process.poll() is not None
            error = self.process.stderr.read() if ended else ""  # type: ignore[union-attr]
            self.stop()
            raise RuntimeError(f"local swarmnav-server failed to start: {error.strip()[-2000:]}")
        # stderr is drained in the background so a chatty server never blocks on a full pipe
        threading.Thread(target=self._drain_stderr, daemon=True).start()
        return line[len(READY_PREFIX) :].strip()

    def _drain_stderr(self) -> None:
        try:
            for _ in self.process.stderr or ():
                pass
        except (OSError, ValueError):  # closed by stop()
            pass

    def restart_if_exited(self) -> int | None:
        """Start the server again on its address if its process has ended; returns the
        exit code of the process that ended (None: it is running, nothing was done).

        Raises RuntimeError if the new process does not start (e.g. the port was taken).
        """
        code = self.process.poll()
        if code is None:
            return None
        self.stop()  # closes the old pipes
        port = int(self.address.rsplit(":", 1)[1])
        self.process = self._start(port)
        self.restarts += 1
        self._wait_ready()  # the same address: the port is fixed
        return code

    def stop(self, timeout_s: float = 10.0) -> None:
        stop_process(self.process, timeout_s)

    def __enter__(self) -> LocalServer:
        return self

    def __exit__(
        self, kind: type[BaseException] | None, value: BaseException | None, traceback: TracebackType | None
    ) -> None:
        self.stop()
