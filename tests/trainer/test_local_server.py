"""The embedded server never outlives the trainer that started it, and is restarted if it
dies mid-run; SIGTERM ends a run cleanly."""

from __future__ import annotations

import json
import os
import signal
import socket
import subprocess
import sys
import threading
from pathlib import Path

import pytest
from swarmnav import Client
from swarmnav_trainer.local_server import LocalServer
from swarmnav_trainer.train import train
from trainer_configs import logged_updates, rows_done, tiny_config
from waiting import wait_until

pytestmark = pytest.mark.skipif(not sys.platform.startswith("linux"), reason="reads /proc")


def children(pid: int) -> list[int]:
    found = []
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            fields = stat.read_text().rsplit(")", 1)[1].split()
        except OSError:
            continue
        if int(fields[1]) == pid:
            found.append(int(stat.parent.name))
    return found


def alive(pid: int) -> bool:
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except OSError:
        return False
    return state != "Z"


@pytest.mark.parametrize(
    ("sig", "whole_group"),
    [(signal.SIGTERM, False), (signal.SIGKILL, False), (signal.SIGINT, True)],
    ids=["sigterm", "sigkill", "ctrl-c-to-the-process-group"],
)
def test_the_local_server_stops_with_the_trainer(tmp_path, sig, whole_group):
    config = tiny_config(total_steps=10**9)
    (tmp_path / "tiny.yaml").write_text(json.dumps(config.to_dict()), encoding="utf-8")
    command = [sys.executable, "-m", "swarmnav_trainer.cli.train", "--config", str(tmp_path / "tiny.yaml"),
               "--run-dir", str(tmp_path / "run"), "--no-progress"]  # fmt: skip
    trainer = subprocess.Popen(
        command, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=whole_group
    )
    try:
        assert wait_until(lambda: (tmp_path / "run" / "progress.csv").exists(), 120), "training never started"
        (server,) = children(trainer.pid)
        if whole_group:  # as a terminal's Ctrl-C does
            os.killpg(trainer.pid, sig)
        else:
            os.kill(trainer.pid, sig)
        code = trainer.wait(timeout=30)
        assert wait_until(lambda: not alive(server), 15), "the local server outlived the trainer"
        if sig == signal.SIGKILL:
            assert code == -signal.SIGKILL
        else:  # the run ends after the update in progress, with a checkpoint: a clean stop
            assert code == 0
            assert (tmp_path / "run" / "checkpoint.pt").exists()
    finally:
        if trainer.poll() is None:
            trainer.kill()
            trainer.wait()


def server_children() -> list[int]:
    """This process's local ``swarmnav-server`` children that are alive."""
    found = []
    for pid in children(os.getpid()):
        try:
            command = Path(f"/proc/{pid}/cmdline").read_bytes()
        except OSError:
            continue
        if b"swarmnav_server.cli.server" in command and alive(pid):
            found.append(pid)
    return found


def test_a_local_server_that_died_is_restarted_on_its_address_unless_its_port_was_taken():
    # One server for both cases (each start imports and warms the simulator up).
    with LocalServer() as server:
        assert server.restart_if_exited() is None  # running: nothing done
        first = server.process.pid
        server.process.kill()
        server.process.wait(timeout=30)
        assert server.restart_if_exited() == -signal.SIGKILL
        assert server.process.pid != first and server.restarts == 1
        client = Client(server.address, timeout=30)
        try:
            client.reset("basic", agent_count=4, seed=1, arena_size=30.0)
            assert client.behavior_spec.action_count == 6
        finally:
            client.close()
        port = int(server.address.rsplit(":", 1)[1])
        server.process.kill()
        server.process.wait(timeout=30)
        with socket.socket() as squatter:  # no SO_REUSEPORT: the new server cannot bind beside it
            squatter.bind(("127.0.0.1", port))
            squatter.listen()
            with pytest.raises(RuntimeError, match="(?s)failed to start: .*Failed to bind to address"):
                server.restart_if_exited()


def test_a_run_on_the_local_server_survives_its_death(tmp_path, capsys):
    config = tiny_config()
    config.ppo.buffer_size = config.ppo.batch_size = 128
    config.ppo.epochs = 1
    config.env.reconnect_timeout_s = 60.0
    run_dir, updates, killed = tmp_path / "run", 10, []

    def kill_the_server() -> None:
        assert wait_until(lambda: rows_done(run_dir) >= 3, 120, 0.005), "no update 3"
        (pid,) = server_children()
        os.kill(pid, signal.SIGKILL)
        killed.append(pid)

    killer = threading.Thread(target=kill_the_server, daemon=True)
    killer.start()
    result = train(config, run_dir, progress=False, max_updates=updates)
    killer.join(30)
    assert killed, "the server was never killed"
    assert result.updates == updates
    assert logged_updates(run_dir) == list(range(1, updates + 1))
    err = capsys.readouterr().err
    assert "the local server exited with code -9; restarted it (restart 1)" in err, err
    assert " reconnected after " in err, err
    assert server_children() == []  # stopped with the run


