"""Commands started the way a container starts them: argv as given, the project's
virtual environment first on PATH, bounded waits, and a clean stop at the end."""

from __future__ import annotations

import os
import signal
import socket
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable, Sequence
from pathlib import Path

BIN = Path(sys.executable).parent


def environment(bin_dir: Path = BIN, **extra: str) -> dict[str, str]:
    env = dict(os.environ, PATH=f"{bin_dir}{os.pathsep}{os.environ.get('PATH', '')}", **extra)
    env.pop("SWARMNAV_SCENARIOS", None)
    return env


def free_port() -> int:
    with socket.socket() as probe:
        probe.bind(("127.0.0.1", 0))
        return probe.getsockname()[1]


class Service:
    """One long-running command; its output goes to a log file read on failure."""

    def __init__(self, argv: Sequence[str], env: dict[str, str], cwd: Path) -> None:
        self.argv = list(argv)
        self.log = tempfile.NamedTemporaryFile("w+", suffix=".log", encoding="utf-8")
        self.process = subprocess.Popen(
            self.argv, env=env, cwd=cwd, stdout=self.log, stderr=subprocess.STDOUT, text=True
        )

    def output(self) -> str:
        self.log.flush()
        return Path(self.log.name).read_text(encoding="utf-8", errors="replace")

    def stop(self, timeout: float = 20.0) -> int:
        """SIGTERM, as ``docker stop`` sends; the exit status."""
        if self.process.poll() is None:
            self.process.send_signal(signal.SIGTERM)
        try:
            return self.process.wait(timeout=timeout)
        except subprocess.TimeoutExpired:
            self.process.kill()
            self.process.wait(timeout=10)
            message = f"{self.argv[0]} ignored SIGTERM for {timeout} s:\n{self.output()}"
            raise AssertionError(message) from None
        finally:
            self.log.close()


def wait_until(ready: Callable[[], bool], service: Service, what: str, timeout: float = 90.0) -> None:
    """Poll ``ready`` (as a HEALTHCHECK does) until true; fail if the service exits first."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if service.process.poll() is not None:
            raise AssertionError(f"{what}: exited {service.process.returncode}:\n{service.output()}")
        if ready():
            return
        time.sleep(0.5)
    raise AssertionError(f"{what}: not healthy within {timeout} s:\n{service.output()}")


def succeeds(argv: Sequence[str], env: dict[str, str], cwd: Path, timeout: float = 15.0) -> bool:
    try:
        return subprocess.run(argv, env=env, cwd=cwd, capture_output=True, timeout=timeout).returncode == 0
    except subprocess.TimeoutExpired:
        return False
