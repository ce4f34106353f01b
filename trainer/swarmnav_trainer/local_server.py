"""Start a ``swarmnav-server`` child process on a free loopback port."""

from __future__ import annotations

import queue
import subprocess
import sys
import threading
from collections.abc import Sequence
from types import TracebackType

from swarmnav_server.parent_death import die_with_parent

READY_PREFIX = "swarmnav-server listening on "


class LocalServer:
    """A server subprocess, stopped (SIGTERM, then kill) on :meth:`stop` or ``with`` exit.

    The trainer talks to it over gRPC exactly as to a remote one.
    """

    def __init__(
        self, *, host: str = "127.0.0.1", startup_timeout_s: float = 180.0, extra_args: Sequence[str] = ()
    ) -> None:
        command = [
            sys.executable,
            "-m",
            "swarmnav_server.cli.server",
            "--host",
            host,
            "--port",
            "0",
            *extra_args,
        ]
        self.process = subprocess.Popen(
            command,
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
            start_new_session=True,  # a terminal's Ctrl-C reaches the trainer only; it stops the server
            preexec_fn=die_with_parent,  # SIGTERM when the trainer dies, however it dies
        )
        self.address = self._wait_ready(startup_timeout_s)

    def _wait_ready(self, timeout_s: float) -> str:
        lines: queue.Queue[str] = queue.Queue()
        assert self.process.stdout is not None
        stdout = self.process.stdout
        threading.Thread(target=lambda: lines.put(stdout.readline()), daemon=True).start()
        try:
            line = lines.get(timeout=timeout_s)
        except queue.Empty:
            self.stop()
            raise RuntimeError(f"local swarmnav-server did not start within {timeout_s:g} s") from None
        if not line.startswith(READY_PREFIX):
            self.stop()
            error = self.process.stderr.read() if self.process.stderr else ""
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

    def stop(self, timeout_s: float = 10.0) -> None:
        if self.process.poll() is None:
            self.process.terminate()
            try:
                self.process.wait(timeout=timeout_s)
            except subprocess.TimeoutExpired:
                self.process.kill()
                self.process.wait()
        for stream in (self.process.stdout, self.process.stderr):
            if stream is not None:
                stream.close()

    def __enter__(self) -> LocalServer:
        return self

    def __exit__(
        self, kind: type[BaseException] | None, value: BaseException | None, traceback: TracebackType | None
    ) -> None:
        self.stop()

