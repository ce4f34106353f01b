"""Shared fixtures: real swarmnav servers on free loopback ports, and stubs to call them.

- ``server`` / ``server_address`` / ``channel`` / ``stub``: one in-process server for
  the whole test session, default options except room for thousands of sessions (create
  your own sessions; closing them is optional).
- ``make_server(**options)``: a fresh in-process server with `ServerOptions` overrides
  (e.g. ``max_sessions=2``), stopped after the test.
- ``start_server_process(*args)``: the ``swarmnav-server`` command in a subprocess on
  port 0; returns a `ServerProcess` once it has printed its ``listening on`` line.
"""

from __future__ import annotations

import os
import queue
import subprocess
import tempfile
import threading
from collections.abc import Callable, Iterator, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import IO, Any

import grpc
import pytest
from server_command import server_command
from swarmnav.v1 import simulator_pb2_grpc
from swarmnav_server.cli.server import ViewedServer
from swarmnav_server.service import ServerOptions, SimulatorServer
from swarmnav_server.sim.scenario import Scenario

# A developer's own token settings must not reach the servers and clients the tests start
# (tests of auth set them explicitly).
for _name in ("SWARMNAV_TOKEN", "SWARMNAV_TOKEN_FILE"):
    os.environ.pop(_name, None)

HOST = "127.0.0.1"
READY_PREFIX = "swarmnav-server listening on "
STARTUP_TIMEOUT_S = 180.0  # a fresh install compiles the kernels first (about 40 s here)
SHARED_MAX_SESSIONS = 4096  # tests need not close their sessions on the shared server


@pytest.fixture(scope="session")
def server() -> Iterator[SimulatorServer]:
    """The shared in-process server: default options but room for every test's sessions."""
    running = SimulatorServer(ServerOptions(host=HOST, port=0, max_sessions=SHARED_MAX_SESSIONS)).start()
    yield running
    running.stop(grace=1.0)


@pytest.fixture(scope="session")
def server_address(server: SimulatorServer) -> str:
    return server.address


@pytest.fixture(scope="session")
def channel(server_address: str) -> Iterator[grpc.Channel]:
    with grpc.insecure_channel(server_address) as ch:
        grpc.channel_ready_future(ch).result(timeout=10)
        yield ch


@pytest.fixture(scope="session")
def stub(channel: grpc.Channel) -> simulator_pb2_grpc.SimulatorServiceStub:
    return simulator_pb2_grpc.SimulatorServiceStub(channel)


@pytest.fixture
def make_server() -> Iterator[Callable[..., SimulatorServer]]:
    """Factory: ``make_server(max_sessions=2, ...)`` starts a server with those options.

    ``scenarios=`` replaces the built-in scenarios (a name → `Scenario` mapping);
    ``viewer_port=`` adds the browser viewer as ``swarmnav-server --viewer-port`` does
    (`ViewedServer`: its ``viewer`` attribute).
    """
    started: list[SimulatorServer] = []

    def make(
        scenarios: Mapping[str, Scenario] | None = None, viewer_port: int | None = None, **options: Any
    ) -> SimulatorServer:
        settings = ServerOptions(host=HOST, port=0, **options)
        running = ViewedServer(settings, scenarios, viewer_port=viewer_port).start()
        started.append(running)
        return running

    yield make
    for running in started:
        running.stop(grace=1.0)


@dataclass
class ServerProcess:
    """A running ``swarmnav-server`` subprocess."""

    process: subprocess.Popen[str]
    address: str
    stderr: IO[str]

    @property
    def port(self) -> int:
        return int(self.address.rsplit(":", 1)[1])

    def logs(self) -> str:
        """What the server has written to stderr so far."""
        self.stderr.flush()
        return Path(self.stderr.name).read_text(encoding="utf-8", errors="replace")


@pytest.fixture
def start_server_process() -> Iterator[Callable[..., ServerProcess]]:
    """Factory: ``start_server_process("--max-sessions", "4")`` → a ready `ServerProcess`."""
    running: list[ServerProcess] = []

    def start(*args: str) -> ServerProcess:
        stderr = tempfile.NamedTemporaryFile("w+", suffix=".log", encoding="utf-8")
        command = [*server_command(), "--host", HOST, "--port", "0", *args]
        process = subprocess.Popen(command, stdout=subprocess.PIPE, stderr=stderr, text=True)
        handle = ServerProcess(process, "", stderr)
        running.append(handle)
        handle.address = _ready_address(handle)
        return handle

    yield start
    for handle in running:
        if handle.process.poll() is None:
            handle.process.kill()
        handle.process.wait(timeout=10)
        handle.process.stdout.close()  # type: ignore[union-attr]
        handle.stderr.close()


def _ready_address(handle: ServerProcess) -> str:
    """Wait for the single ``listening on HOST:PORT`` line and return ``HOST:PORT``."""
    lines: queue.Queue[str] = queue.Queue()
    reader = threading.Thread(
        target=lambda: lines.put(handle.process.stdout.readline()),  # type: ignore[union-attr]
        daemon=True,
    )
    reader.start()
    try:
        line = lines.get(timeout=STARTUP_TIMEOUT_S)
    except queue.Empty:
        raise AssertionError(f"no ready line within {STARTUP_TIMEOUT_S} s:\n{handle.logs()}") from None
    assert line.startswith(READY_PREFIX), f"unexpected first line {line!r}:\n{handle.logs()}"
    return line[len(READY_PREFIX) :].strip()
