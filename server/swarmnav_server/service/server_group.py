"""`ServerGroup`: several `SimulatorServer` processes sharing one port.

One server process decodes, encodes and runs gRPC's Python layer under one interpreter
lock, so under many clients it tops out near one core. ``ServerGroup(options, K)`` runs
K server processes bound to the same port with SO_REUSEPORT; the kernel hands each new
connection to one of them. A process keeps its own sessions and limits, so a session
lives in the process its client's connection reached: a client that reconnects (its
connection broke) may land in another process and get NOT_FOUND for its session, and
must reset again (the trainer does). Clients on one connection always reach the same
process.

The parent does no rpc work: it starts the processes (the first one checks that the
port is free, or picks one for port 0), restarts one that dies, and on `stop` sends
each SIGTERM, so each shuts down gracefully as a lone server does. The processes get
SIGTERM too if the parent dies (PR_SET_PDEATHSIG).
"""

from __future__ import annotations

import logging
import multiprocessing as mp
import os
import socket
import sys
import threading
from dataclasses import replace
from multiprocessing.connection import Connection, wait
from multiprocessing.process import BaseProcess

from swarmnav.parent_death import die_with_parent

from .server import ServerOptions, SimulatorServer, host_port
from .shutdown_signals import ShutdownSignals

log = logging.getLogger(__name__)

READY = "ready"
MEMBER_LOG_FORMAT = "%(asctime)s %(levelname)s %(name)s [%(processName)s]: %(message)s"


def probe_port(host: str, port: int) -> int:
    """``port`` if nothing on this machine listens on ``host`` at it, else RuntimeError; for
    port 0, a free port. Bound without SO_REUSEPORT, so another group's port counts as taken.
    """
    try:
        infos = socket.getaddrinfo(host.strip("[]"), port, type=socket.SOCK_STREAM, flags=socket.AI_PASSIVE)
    except socket.gaierror as exc:
        raise RuntimeError(f"cannot bind {host_port(host, port)}: {exc.strerror}") from None
    probes: list[socket.socket] = []
    chosen = port
    try:
        for family, kind, proto, _, address in dict.fromkeys(infos):
            probe = socket.socket(family, kind, proto)
            probes.append(probe)
            probe.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)  # as gRPC binds
            probe.bind((address[0], chosen, *address[2:]))
            probe.listen(1)
            chosen = probe.getsockname()[1]
    except OSError as exc:
        raise RuntimeError(f"cannot bind {host_port(host, chosen)}: {exc.strerror}") from None
    finally:
        for probe in probes:
            probe.close()
    return chosen


def _die_with_parent() -> None:
    """SIGTERM when the parent exits (`die_with_parent`); exit now if it already has."""
    parent = os.getppid()
    die_with_parent()
    if os.getppid() != parent:  # the parent died before prctl took effect
        sys.exit(0)


def serve_member(options: ServerOptions, probe: bool, pipe: Connection) -> None:
    """One process of a group: bind (after `probe_port` if ``probe``), report, serve until SIGTERM.

    Sends ``(READY, port)`` on ``pipe`` once serving, or an error message and exits 1.
    """
    _die_with_parent()
    signals = ShutdownSignals()
    logging.basicConfig(level=logging.INFO, stream=sys.stderr, format=MEMBER_LOG_FORMAT)
    try:
        if probe:
            options = replace(options, port=probe_port(options.host, options.port))
        server = SimulatorServer(options).start()
    except (RuntimeError, OSError, ValueError) as exc:
        pipe.send(str(exc))
        sys.exit(1)
    pipe.send((READY, server.port))
    pipe.close()
    received = signals.wait()
    log.info("%s received, shutting down", received.name)
    server.stop()


class ServerGroup:
    """K `SimulatorServer` processes on one port; `start`, `address`, `stop` as a lone server.

    Args:
        options: every process's options (``share_port`` is set); ``port`` 0 picks a free one.
        processes: how many server processes (K >= 1).
        startup_timeout_s: how long one process may take to get ready.

    Raises:
        ValueError: ``processes`` < 1.
    """

    def __init__(self, options: ServerOptions, processes: int, startup_timeout_s: float = 180.0) -> None:
        if processes < 1:
            raise ValueError(f"processes: must be >= 1, got {processes}")
        self.options = replace(options, share_port=True)
        self.processes = processes
        self.startup_timeout_s = startup_timeout_s
        self.port = 0
        self._context = mp.get_context("spawn")  # a forked child would inherit gRPC's threads
        self._members: list[BaseProcess | None] = []
        self._lock = threading.Lock()  # guards _members between the watcher and stop()
        self._stopping = threading.Event()
        self._watcher: threading.Thread | None = None

    @property
    def address(self) -> str:
        return host_port(self.options.host, self.port)

    def start(self) -> ServerGroup:
        """Start every process; the first checks the port (or picks one).

        Raises:
            RuntimeError: the port is taken, or a process failed to get ready.
        """
        try:
            first, self.port = self._spawn(0, self.options, probe=True)
            self._members.append(first)
            shared = replace(self.options, port=self.port)
            for index in range(1, self.processes):
                self._members.append(self._spawn(index, shared, probe=False)[0])
        except BaseException:
            self._terminate()
            raise
        self._watcher = threading.Thread(target=self._watch, name="swarmnav-group-watcher", daemon=True)
        self._watcher.start()
        log.info("%d server processes share %s", self.processes, self.address)
        return self

    def _spawn(self, index: int, options: ServerOptions, probe: bool) -> tuple[BaseProcess, int]:
        receiver, sender = self._context.Pipe(duplex=False)
        process = self._context.Process(
            target=serve_member, args=(options, probe, sender), name=f"process {index}"
        )
        process.start()
        sender.close()
        try:
            if not receiver.poll(self.startup_timeout_s):
                process.kill()
                raise RuntimeError(f"server process {index}: not ready within {self.startup_timeout_s:g} s")
            try:
                message = receiver.recv()
            except EOFError:
                process.join(10)
                raise RuntimeError(
                    f"server process {index}: exited with code {process.exitcode} before it was ready"
                ) from None
        finally:
            receiver.close()
        if not (isinstance(message, tuple) and message[0] == READY):
            process.join(10)
            raise RuntimeError(str(message))
        return process, int(message[1])

    def _watch(self) -> None:
        """Restart a member that exits while the group is not stopping (its sessions are lost)."""
        shared = replace(self.options, port=self.port)
        while not self._stopping.is_set():
            with self._lock:
                alive = {m.sentinel: i for i, m in enumerate(self._members) if m is not None}
            if not alive:
                return
            ended = wait(list(alive), timeout=0.5)
            for sentinel in ended:
                index = alive[sentinel]
                with self._lock:
                    if self._stopping.is_set():
                        return
                    dead = self._members[index]
                    self._members[index] = None
                if dead is None:
                    continue
                dead.join(5)  # reap it, so its exit code is known
                log.warning(
                    "server process %d (pid %s) exited with code %s; its sessions are lost; restarting it",
                    index, dead.pid, dead.exitcode,
                )  # fmt: skip
                try:
                    process = self._spawn(index, shared, probe=False)[0]
                except RuntimeError as exc:
                    log.error("server process %d: restart failed: %s", index, exc)
                    continue
                with self._lock:
                    if self._stopping.is_set():
                        process.terminate()
                        return
                    self._members[index] = process

    def stop(self) -> None:
        """SIGTERM every process (each shuts down gracefully), wait, kill stragglers."""
        self._stopping.set()
        if self._watcher is not None:
            self._watcher.join(timeout=self.startup_timeout_s + 5)
        self._terminate()
        log.info("stopped")

    def _terminate(self) -> None:
        with self._lock:
            members = [m for m in self._members if m is not None]
            self._members = []
        for member in members:
            if member.is_alive():
                member.terminate()
        for member in members:
            member.join(self.options.shutdown_grace_seconds + 10)
            if member.is_alive():
                member.kill()
                member.join(5)

    def __enter__(self) -> ServerGroup:
        return self.start()

    def __exit__(self, *exc: object) -> None:
        self.stop()
