"""`swarmnav-server --processes K`: K real server processes sharing one loopback port."""

from __future__ import annotations

import os
import signal
import socket
import subprocess
from pathlib import Path

import grpc
import numpy as np
import pytest
from server_command import server_command
from swarmnav import Client, SwarmnavError
from swarmnav_server.service.server_group import probe_port
from waiting import wait_until

HOST = "127.0.0.1"
CLIENTS = 16  # all on one of two processes by chance: 2 ** -15
WAIT_S = 60.0


def member_pids(parent: int) -> set[int]:
    """The group's server processes: the parent's children running multiprocessing's spawn."""
    members = set()
    for entry in Path("/proc").iterdir():
        if not entry.name.isdigit():
            continue
        try:
            stat = (entry / "stat").read_text()
            command = (entry / "cmdline").read_bytes()
        except OSError:
            continue
        ppid = int(stat.rsplit(")", 1)[1].split()[1])
        if ppid == parent and b"spawn_main" in command:
            members.add(int(entry.name))
    return members


def established_connections(pid: int, port: int) -> int:
    """How many established TCP connections process ``pid`` holds on local ``port``."""
    inodes = set()
    for table in ("/proc/net/tcp", "/proc/net/tcp6"):
        for line in Path(table).read_text().splitlines()[1:]:
            fields = line.split()
            local_port, state, inode = int(fields[1].rsplit(":", 1)[1], 16), fields[3], fields[9]
            if local_port == port and state == "01":
                inodes.add(f"socket:[{inode}]")
    held = 0
    for fd in Path(f"/proc/{pid}/fd").iterdir():
        try:
            held += os.readlink(fd) in inodes
        except OSError:
            continue
    return held


def open_clients(address: str, count: int) -> list[Client]:
    clients = []
    for seed in range(count):
        client = Client(address, timeout=30.0)
        client.reset("basic", agent_count=4, seed=seed)
        clients.append(client)
    return clients


def step_all(clients: list[Client], steps: int = 3) -> None:
    for client in clients:
        for _ in range(steps):
            client.set_actions(np.zeros(4, np.int32))
            client.step()


def test_processes_share_the_port_and_the_kernel_spreads_connections(start_server_process):
    proc = start_server_process("--processes", "2", "--max-sessions", str(CLIENTS))
    members = member_pids(proc.process.pid)
    assert len(members) == 2, proc.logs()
    clients = open_clients(proc.address, CLIENTS)
    try:
        step_all(clients)
        held = {pid: established_connections(pid, proc.port) for pid in members}
        assert sum(held.values()) == CLIENTS, held
        assert all(count >= 1 for count in held.values()), held
    finally:
        for client in clients:
            client.close()
    assert "2 server processes share" in proc.logs()


def test_a_process_that_dies_is_restarted_and_the_others_keep_their_sessions(start_server_process):
    proc = start_server_process("--processes", "2")
    clients = open_clients(proc.address, CLIENTS)
    try:
        members = member_pids(proc.process.pid)
        victim = next(pid for pid in members if established_connections(pid, proc.port))
        held_by_survivor = established_connections((members - {victim}).pop(), proc.port)
        os.kill(victim, signal.SIGKILL)
        assert wait_until(lambda: len(member_pids(proc.process.pid) - {victim}) == 2, WAIT_S), proc.logs()
        assert "exited with code -9; its sessions are lost; restarting it" in proc.logs()
        stepped = 0
        for client in clients:  # the survivor's sessions step on; the victim's are gone
            try:
                step_all([client])
                stepped += 1
            except SwarmnavError as error:
                assert error.code in (grpc.StatusCode.NOT_FOUND, grpc.StatusCode.UNAVAILABLE), error
        assert stepped == held_by_survivor
        fresh = open_clients(proc.address, 4)  # the group serves new sessions on both
        step_all(fresh)
        for client in fresh:
            client.close()
    finally:
        for client in clients:
            client.close()


def test_sigterm_stops_every_process_and_exits_0(start_server_process):
    proc = start_server_process("--processes", "2")
    members = member_pids(proc.process.pid)
    proc.process.send_signal(signal.SIGTERM)
    assert proc.process.wait(timeout=30) == 0, proc.logs()
    assert wait_until(lambda: not any(Path(f"/proc/{pid}").exists() for pid in members), 10)
    assert proc.logs().count("SIGTERM received, shutting down") == 3  # the parent and both


def test_the_processes_die_with_a_killed_parent(start_server_process):
    proc = start_server_process("--processes", "2")
    members = member_pids(proc.process.pid)
    assert len(members) == 2
    proc.process.kill()
    proc.process.wait(timeout=10)
    assert wait_until(lambda: not any(Path(f"/proc/{pid}").exists() for pid in members), 30)


def run_server(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [*server_command(), "--host", HOST, *args], capture_output=True, text=True, timeout=120
    )


def test_a_busy_port_is_refused_by_a_group_and_a_group_port_by_a_lone_server(start_server_process):
    lone = start_server_process()
    busy = run_server("--port", str(lone.port), "--processes", "2")
    assert busy.returncode == 1 and busy.stdout == ""
    assert f"cannot bind {HOST}:{lone.port}" in busy.stderr
    group = start_server_process("--processes", "2")
    busy = run_server("--port", str(group.port))
    assert busy.returncode == 1 and str(group.port) in busy.stderr
    busy = run_server("--port", str(group.port), "--processes", "2")  # no silent joining
    assert busy.returncode == 1 and f"cannot bind {HOST}:{group.port}" in busy.stderr


def test_a_viewer_needs_a_single_process():
    refused = run_server("--port", "0", "--processes", "2", "--viewer-port", "0")
    assert refused.returncode == 1 and refused.stdout == ""
    assert "--viewer-port" in refused.stderr and "--processes 1" in refused.stderr


@pytest.mark.parametrize("value", ["0", "-1", "two"])
def test_processes_must_be_a_positive_integer(value: str):
    refused = run_server("--processes", value)
    assert refused.returncode == 2 and "--processes" in refused.stderr


def test_probe_port_picks_a_free_port_and_refuses_a_listening_one():
    port = probe_port(HOST, 0)
    assert 0 < port < 65536
    with socket.create_server((HOST, 0)) as listening:
        taken = listening.getsockname()[1]
        with pytest.raises(RuntimeError, match=f"cannot bind {HOST}:{taken}"):
            probe_port(HOST, taken)
