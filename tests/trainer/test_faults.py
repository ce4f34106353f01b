"""Faults: a simulator killed mid-run (and restarted on its port) or hung (stopped, then
continued), a trainer killed mid-save.

A server that dies is a real ``swarmnav-server`` process on a fixed loopback port (below
the ephemeral range, so nothing else takes it while the server is down), SIGKILLed and
started again on that port; a trainer that dies is the swarmnav-train CLI in a process.
Every wait is bounded.
"""

from __future__ import annotations

import json
import random
import signal
import socket
import subprocess
import sys
import threading
import time
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import pytest
from server_command import server_command
from swarmnav_trainer import train as train_module
from swarmnav_trainer.checkpoint import read_checkpoint
from swarmnav_trainer.cli import train as train_cli
from swarmnav_trainer.config import ConfigError, TrainConfig
from swarmnav_trainer.train import CHECKPOINT_NAME, session_seed, train
from trainer_configs import logged_updates, rows_done, tiny_config
from waiting import wait_until

HOST = "127.0.0.1"
READY_PREFIX = "swarmnav-server listening on "
WAIT_S = 60.0  # bound of every wait for a server, a row or a process
UPDATE_STEPS = 128  # agent-steps of one update: 2 sessions × 2 worlds × 4 agents × 8 steps


def small_config(**run: Any) -> TrainConfig:
    """`tiny_config` with short rollouts and one epoch: an update takes a few milliseconds."""
    config = tiny_config(**run)
    config.ppo.buffer_size = config.ppo.batch_size = UPDATE_STEPS
    config.ppo.epochs = 1
    return config


def write_config(path: Path, config: TrainConfig) -> Path:
    path.write_text(json.dumps(config.to_dict()), encoding="utf-8")
    return path


def free_low_port() -> int:
    """A free port under the ephemeral range: no port-0 bind or outgoing connection takes it."""
    for _ in range(100):
        port = random.randint(20_000, 32_000)
        with socket.socket() as probe:
            try:
                probe.bind((HOST, port))
            except OSError:
                continue
            return port
    raise AssertionError("no free port in 20000-32000")


class RestartableServer:
    """A ``swarmnav-server`` process on one fixed port, killed and restarted there."""

    def __init__(self, log_dir: Path) -> None:
        self.port = free_low_port()
        self.address = f"{HOST}:{self.port}"
        self.log_dir = log_dir
        self.process: subprocess.Popen[str] | None = None
        self.starts = 0

    def start(self) -> None:
        command = [*server_command(), "--host", HOST, "--port", str(self.port)]
        self.starts += 1
        log = (self.log_dir / f"server-{self.starts}.log").open("w", encoding="utf-8")
        self.process = subprocess.Popen(command, stdout=subprocess.PIPE, stderr=log, text=True)
        log.close()
        line = read_line(self.process, WAIT_S)
        assert line.startswith(READY_PREFIX + self.address), f"server did not start: {line!r}"

    def kill(self) -> None:
        assert self.process is not None
        self.process.kill()  # SIGKILL
        self.process.wait(timeout=WAIT_S)
        self.process.stdout.close()  # type: ignore[union-attr]

    def pause(self) -> None:
        """SIGSTOP: the port stays open, every call waits (a hung server)."""
        assert self.process is not None
        self.process.send_signal(signal.SIGSTOP)

    def resume(self) -> None:
        assert self.process is not None
        self.process.send_signal(signal.SIGCONT)

    def stop(self) -> None:
        if self.process is not None and self.process.poll() is None:
            self.kill()


def read_line(process: subprocess.Popen[str], timeout_s: float) -> str:
    lines: list[str] = []
    reader = threading.Thread(target=lambda: lines.append(process.stdout.readline()), daemon=True)  # type: ignore[union-attr]
    reader.start()
    reader.join(timeout_s)
    return lines[0] if lines else ""


@pytest.fixture
def restartable_server(tmp_path: Path) -> Iterator[RestartableServer]:
    server = RestartableServer(tmp_path)
    server.start()
    yield server
    server.stop()


def in_background(work: Callable[[], None]) -> Callable[[], None]:
    """Run ``work`` in a thread; the returned join re-raises what it raised."""
    failures: list[BaseException] = []

    def target() -> None:
        try:
            work()
        except BaseException as error:  # noqa: BLE001 - reported by join
            failures.append(error)

    thread = threading.Thread(target=target, daemon=True)
    thread.start()

    def join() -> None:
        thread.join(WAIT_S)
        assert not thread.is_alive(), "the background work did not end"
        if failures:
            raise failures[0]

    return join


def test_the_reconnect_budget_is_a_number_of_seconds_not_below_0():
    assert TrainConfig().env.reconnect_timeout_s == 300.0
    with pytest.raises(ConfigError, match="env.reconnect_timeout_s: must be >= 0"):
        TrainConfig.from_dict({"env": {"reconnect_timeout_s": -1}})


def test_reconnect_seeds_differ_from_checkpoint_seeds():
    checkpoint_seeds = {session_seed(7, update, session) for update in range(10_000) for session in range(64)}
    for faults in (1, 2, 3):
        assert not {session_seed(7, update, 0, faults) for update in range(10_000)} & checkpoint_seeds


# --- the simulator dies -------------------------------------------------------------------


def test_a_run_survives_two_server_kills(restartable_server, tmp_path, capsys):
    server, run_dir, updates = restartable_server, tmp_path / "run", 30
    config = small_config(checkpoint_every=7)
    config.env.reconnect_timeout_s = 30.0

    def kill_twice() -> None:
        for after in (5, 15):
            done = wait_until(lambda after=after: rows_done(run_dir) >= after, WAIT_S, 0.005)
            assert done, f"no update {after}"
            server.kill()
            time.sleep(0.2)  # down for a while: the trainer sees refused connections
            server.start()

    join = in_background(kill_twice)
    result = train(config, run_dir, [server.address], progress=False, max_updates=updates)
    join()
    assert server.starts == 3
    assert result.updates == updates and result.agent_steps == updates * UPDATE_STEPS  # no partial rollout
    assert logged_updates(run_dir) == list(range(1, updates + 1))
    saved = read_checkpoint(run_dir / CHECKPOINT_NAME)
    assert saved["update"] == updates and [row["update"] for row in saved["progress"]] == list(
        range(1, updates + 1)
    )
    err = capsys.readouterr().err
    assert err.count(f"swarmnav-train: {server.address} unavailable (UNAVAILABLE: ") == 2, err
    assert err.count("), reconnecting\n") == 2, err
    assert err.count(f"swarmnav-train: {server.address} reconnected after ") == 2, err


def test_a_run_survives_a_hung_server(restartable_server, tmp_path, capsys):
    server, run_dir, updates = restartable_server, tmp_path / "run", 12
    config = small_config()
    config.env.timeout_s = 1.0  # the deadline that finds the server hung
    config.env.reconnect_timeout_s = 30.0

    def hang_for_a_while() -> None:
        assert wait_until(lambda: rows_done(run_dir) >= 4, WAIT_S, 0.005), "no update 4"
        server.pause()
        time.sleep(2.5)  # over two deadlines: the step and at least one reset time out
        server.resume()

    join = in_background(hang_for_a_while)
    try:
        result = train(config, run_dir, [server.address], progress=False, max_updates=updates)
    finally:
        server.resume()  # never leave a stopped process behind a failed run
    join()
    assert server.starts == 1
    assert result.updates == updates and result.agent_steps == updates * UPDATE_STEPS
    assert logged_updates(run_dir) == list(range(1, updates + 1))
    err = capsys.readouterr().err
    assert f"swarmnav-train: {server.address} unavailable (DEADLINE_EXCEEDED: " in err, err
    assert f"swarmnav-train: {server.address} reconnected after " in err, err


@pytest.mark.parametrize("fault", ["killed", "hung"])
def test_the_cli_gives_up_after_the_reconnect_budget(restartable_server, tmp_path, capsys, fault):
    server, run_dir = restartable_server, tmp_path / "run"
    config_path = write_config(tmp_path / "small.yaml", small_config(total_steps=10**9))

    def fail_for_good() -> None:
        assert wait_until(lambda: rows_done(run_dir) >= 2, WAIT_S, 0.005), "training never started"
        server.kill() if fault == "killed" else server.pause()

    join = in_background(fail_for_good)
    started = time.monotonic()
    args = ["--config", str(config_path), "--env", server.address, "--run-dir", str(run_dir),
            "--no-progress", "--env.reconnect_timeout_s", "1.5"]  # fmt: skip
    if fault == "hung":
        args += ["--env.timeout_s", "0.5"]
    try:
        assert train_cli.main(args) == 1
    finally:
        if fault == "hung":
            server.resume()
    join()
    assert time.monotonic() - started < 30
    err = capsys.readouterr().err
    code = "UNAVAILABLE" if fault == "killed" else "DEADLINE_EXCEEDED"
    assert f"{server.address} unavailable ({code}: " in err
    gave_up = f"{server.address} did not come back within 1.5 s (env.reconnect_timeout_s)"
    if fault == "hung":
        gave_up += ", each call waiting up to 0.5 s (env.timeout_s)"
    assert gave_up in err, err
    saved = read_checkpoint(run_dir / CHECKPOINT_NAME)  # the last completed update, not the last checkpoint
    assert saved["update"] == rows_done(run_dir) >= 2
    assert f"holds update {saved['update']}: --resume continues" in err


def test_a_stop_request_while_reconnecting_keeps_the_completed_updates(
    restartable_server, tmp_path, monkeypatch
):
    server, run_dir = restartable_server, tmp_path / "run"
    config = small_config(total_steps=10**9)
    config.env.reconnect_timeout_s = 120.0
    logged: list[str] = []
    monkeypatch.setattr(train_module, "log", logged.append)

    def kill_for_good() -> None:
        assert wait_until(lambda: rows_done(run_dir) >= 2, WAIT_S, 0.005), "training never started"
        server.kill()

    join = in_background(kill_for_good)
    started = time.monotonic()
    reconnecting = lambda: any(line.endswith("reconnecting") for line in logged)  # noqa: E731
    result = train(config, run_dir, [server.address], progress=False, should_stop=reconnecting)
    join()
    assert time.monotonic() - started < 30, logged  # not the 120 s budget
    assert read_checkpoint(run_dir / CHECKPOINT_NAME)["update"] == result.updates == rows_done(run_dir) >= 2


# --- the trainer dies while saving ------------------------------------------------------------

#: The swarmnav-train CLI in a process that SIGKILLs itself in its second checkpoint
#: save: halfway through writing the temporary file, or once it is written, not renamed.
KILLED_IN_SAVE = """
import io, os, signal, sys
from swarmnav_trainer import checkpoint
from swarmnav_trainer.cli.train import main

where, saves = sys.argv.pop(1), []
real_save, real_publish = checkpoint.torch.save, checkpoint._publish

def save(payload, file):
    saves.append(file)
    if len(saves) == 2 and where == "mid-write":
        buffer = io.BytesIO()
        real_save(payload, buffer)
        file.write(buffer.getvalue()[: len(buffer.getvalue()) // 2])
        file.flush()
        os.kill(os.getpid(), signal.SIGKILL)
    real_save(payload, file)

def publish(temporary, path):
    if len(saves) == 2 and where == "before-rename":
        os.kill(os.getpid(), signal.SIGKILL)
    real_publish(temporary, path)

checkpoint.torch.save, checkpoint._publish = save, publish
sys.exit(main())
"""
TRAIN_SCRIPT = str(Path(sys.executable).with_name("swarmnav-train"))


def train_args(server_address: str, run_dir: Path, config_path: Path) -> list[str]:
    return ["--config", str(config_path), "--env", server_address, "--run-dir", str(run_dir), "--no-progress"]


def resume_and_check(server_address: str, run_dir: Path, config_path: Path, updates: int) -> None:
    """``--resume`` from what the killed trainer left runs to the end, each update once."""
    assert train_cli.main([*train_args(server_address, run_dir, config_path), "--resume"]) == 0
    saved = read_checkpoint(run_dir / CHECKPOINT_NAME)
    assert saved["update"] == updates and saved["agent_steps"] == updates * UPDATE_STEPS
    assert logged_updates(run_dir) == list(range(1, updates + 1))
    assert not list(run_dir.glob("*.tmp")), "the killed save's temporary file was left behind"


@pytest.mark.parametrize("where", ["mid-write", "before-rename"])
def test_a_trainer_killed_in_a_checkpoint_save_resumes_from_the_previous_one(server_address, tmp_path, where):
    run_dir, updates = tmp_path / "run", 6
    config_path = write_config(tmp_path / "small.yaml", small_config(total_steps=updates * UPDATE_STEPS,
                                                                     checkpoint_every=2))  # fmt: skip
    command = [sys.executable, "-c", KILLED_IN_SAVE, where, *train_args(server_address, run_dir, config_path)]
    killed = subprocess.run(command, capture_output=True, text=True, timeout=WAIT_S)
    assert killed.returncode == -signal.SIGKILL, killed.stderr
    assert len(list(run_dir.glob("checkpoint.pt.*.tmp"))) == 1  # killed inside the save
    assert rows_done(run_dir) == 4  # killed in the save after update 4 ...
    assert read_checkpoint(run_dir / CHECKPOINT_NAME)["update"] == 2  # ... which loses updates 3-4 only
    resume_and_check(server_address, run_dir, config_path, updates)


def test_a_trainer_killed_as_its_temporary_checkpoint_appears_resumes(server_address, tmp_path):
    run_dir, updates = tmp_path / "run", 20
    config_path = write_config(tmp_path / "small.yaml", small_config(total_steps=updates * UPDATE_STEPS,
                                                                     checkpoint_every=2))  # fmt: skip
    command = [TRAIN_SCRIPT, *train_args(server_address, run_dir, config_path)]
    trainer = subprocess.Popen(command, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        assert wait_until(lambda: (run_dir / CHECKPOINT_NAME).exists(), WAIT_S, 0.001), "no first checkpoint"
        saving = lambda: any(run_dir.glob("checkpoint.pt.*.tmp")) or trainer.poll() is not None  # noqa: E731
        seen = wait_until(saving, WAIT_S, 0.0002) and trainer.poll() is None
        trainer.send_signal(signal.SIGKILL)
        code = trainer.wait(timeout=WAIT_S)
    finally:
        if trainer.poll() is None:
            trainer.kill()
            trainer.wait()
    assert seen and code == -signal.SIGKILL, "the run ended before a temporary checkpoint was seen"
    kept = read_checkpoint(run_dir / CHECKPOINT_NAME)["update"]
    assert kept % 2 == 0 and 0 <= rows_done(run_dir) - kept <= 2  # at most the updates since the last save
    resume_and_check(server_address, run_dir, config_path, updates)
