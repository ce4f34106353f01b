"""Which server an RLlib env talks to: one of a list of addresses, or a server of its own.

Standard library only (no ray): an env runner picks its address with `pick_addresses`, or,
given none, starts a `swarmnav-server` subprocess on its own node with `SpawnedServer`.
"""

from __future__ import annotations

import contextlib
import os
import queue
import re
import subprocess
import threading
from collections.abc import Sequence
from types import TracebackType

from ..parent_death import die_with_parent
from ..processes import stop_process

READY_PREFIX = "swarmnav-server listening on "
DNS_PREFIX = "dns:///"
DEFAULT_SERVER_COMMAND = ("swarmnav-server",)
_HOST_PORT = re.compile(r"(\[[0-9A-Fa-f:.]+\]|[^\s:/\[\]]+):(\d{1,5})")


def check_address(address: object, where: str = "servers") -> str:
    """``address`` if it is ``HOST:PORT``, ``[V6]:PORT`` or ``dns:///NAME:PORT``, else ValueError."""
    if not isinstance(address, str):
        raise ValueError(f"{where}: expected an address string, got {address!r}")
    rest = address[len(DNS_PREFIX) :] if address.startswith(DNS_PREFIX) else address
    match = _HOST_PORT.fullmatch(rest)
    if match is None or not 0 < int(match.group(2)) < 65536:
        raise ValueError(
            f"{where}: {address!r} is not HOST:PORT or dns:///NAME:PORT with a port in [1, 65535]"
        )
    return address


def pick_addresses(servers: Sequence[str], worker_index: int, vector_index: int = 0) -> list[str]:
    """Every address of ``servers``, the env's own first, then the others in list order.

    The env of env runner ``worker_index`` (1, 2, ... for remote env runners; 0 for the
    local one) and sub-env ``vector_index`` gets ``servers[(worker_index - 1 + vector_index)
    % len(servers)]`` as its own: remote env runners 1..K spread over K servers in order. The
    others follow so that the env can fail over to a remaining server when its own is down.
    """
    if isinstance(servers, str) or not servers:
        raise ValueError(f"servers: expected a non-empty list of addresses, got {servers!r}")
    checked = [check_address(address, f"servers[{i}]") for i, address in enumerate(servers)]
    first = (max(worker_index - 1, 0) + vector_index) % len(checked)
    return checked[first:] + checked[:first]


class SpawnedServer:
    """A ``swarmnav-server --host HOST --port 0`` subprocess and the address it printed.

    It gets SIGTERM when the process that started it exits, however that exits (an env
    runner killed by Ray takes its server with it); :meth:`stop` ends it earlier.

    Args:
        command: The server command (argv), e.g. ``["swarmnav-server"]`` or a venv's script.
        host: The address to bind: loopback, as the env runner is on the same node.
        extra_args: Further options (``--token-file``, ``--tls-cert``/``--tls-key``, ...).
        startup_timeout_s: How long to wait for the ``listening on`` line (a fresh install
            compiles the simulator's kernels first).
    """

    def __init__(
        self,
        command: Sequence[str] = DEFAULT_SERVER_COMMAND,
        *,
        host: str = "127.0.0.1",
        extra_args: Sequence[str] = (),
        startup_timeout_s: float = 180.0,
    ) -> None:
        if isinstance(command, str) or not command or not all(isinstance(a, str) for a in command):
            raise ValueError(f"server_command: expected a non-empty list of strings, got {command!r}")
        argv = [*command, "--host", host, "--port", "0", *extra_args]
        try:
            self.process = subprocess.Popen(
                argv, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                start_new_session=True, preexec_fn=die_with_parent,
            )  # fmt: skip
        except OSError as error:
            raise RuntimeError(f"server_command: cannot start {argv[0]!r}: {error}") from None
        self.address = self._wait_ready(startup_timeout_s)

    @property
    def pid(self) -> int:
        return self.process.pid

    def _wait_ready(self, timeout_s: float) -> str:
        lines: queue.Queue[str] = queue.Queue()
        stdout = self.process.stdout
        assert stdout is not None
        threading.Thread(target=lambda: lines.put(stdout.readline()), daemon=True).start()
        try:
            line = lines.get(timeout=timeout_s)
        except queue.Empty:
            self.stop()
            raise RuntimeError(f"swarmnav-server did not start within {timeout_s:g} s") from None
        if not line.startswith(READY_PREFIX):
            with contextlib.suppress(subprocess.TimeoutExpired):
                self.process.wait(timeout=10)
            ended = self.process.poll() is not None and self.process.stderr is not None
            error = self.process.stderr.read() if ended else ""  # type: ignore[union-attr]
            self.stop()
            raise RuntimeError(f"swarmnav-server failed to start: {error.strip()[-2000:]}")
        threading.Thread(target=self._drain_stderr, daemon=True).start()  # never block on a full pipe
        return line[len(READY_PREFIX) :].strip()

    def _drain_stderr(self) -> None:
        with contextlib.suppress(OSError, ValueError):  # closed by stop()
            for _ in self.process.stderr or ():
                pass

    def stop(self, timeout_s: float = 10.0) -> None:
        """SIGTERM, then SIGKILL after ``timeout_s``; safe to call twice."""
        stop_process(self.process, timeout_s)

    def __enter__(self) -> SpawnedServer:
        return self

    def __exit__(
        self, kind: type[BaseException] | None, value: BaseException | None, traceback: TracebackType | None
    ) -> None:
        self.stop()


def server_command_from(value: object) -> list[str]:
    """The configured server command, or env ``SWARMNAV_SERVER_COMMAND`` (split on spaces),
    or ``swarmnav-server``."""
    if value is None:
        env = os.environ.get("SWARMNAV_SERVER_COMMAND", "").split()
        return env or list(DEFAULT_SERVER_COMMAND)
    if isinstance(value, str):
        return value.split()
    if isinstance(value, Sequence) and all(isinstance(a, str) for a in value):
        return list(value)
    raise ValueError(f"server_command: expected a list of strings, got {value!r}")
