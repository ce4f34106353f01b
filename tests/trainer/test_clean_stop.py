"""Ctrl-C / SIGTERM: a clean stop exits 0 with a checkpoint and the command that resumes it,
also through `make train`; the run's clock, kept in the checkpoint, goes on after --resume."""

from __future__ import annotations

import json
import os
import pty
import select
import shlex
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
import torch
from swarmnav_trainer.checkpoint import read_checkpoint
from swarmnav_trainer.cli import train as train_cli
from swarmnav_trainer.reporting import Reporter
from swarmnav_trainer.train import CHECKPOINT_NAME, train
from trainer_configs import logged_updates, rows_done, tiny_config
from waiting import wait_until

UPDATES = 12
ROOT = Path(__file__).resolve().parents[2]
TRAIN_SCRIPT = str(Path(sys.executable).with_name("swarmnav-train"))


def write_config(path: Path) -> Path:
    path.write_text(json.dumps(tiny_config(total_steps=UPDATES * 512).to_dict()), encoding="utf-8")
    return path


def resume_line(output: str) -> str:
    (line,) = [line for line in output.splitlines() if "resume: " in line]
    return line.split("resume: ", 1)[1].strip()


def test_ctrl_c_after_the_first_update_exits_0_and_resume_continues(server_address, tmp_path):
    run_dir, config = tmp_path / "run", write_config(tmp_path / "tiny.yaml")
    command = [TRAIN_SCRIPT, "--config", str(config), "--env", server_address, "--run-dir", str(run_dir),
               "--no-progress"]  # fmt: skip
    trainer = subprocess.Popen(command, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                               start_new_session=True)  # fmt: skip
    try:
        assert wait_until(lambda: rows_done(run_dir) >= 1, 120, 0.005), "no first update"
        os.killpg(trainer.pid, signal.SIGINT)  # as a terminal's Ctrl-C does
        out, err = trainer.communicate(timeout=60)
    finally:
        if trainer.poll() is None:
            trainer.kill()
            trainer.wait()
    assert trainer.returncode == 0, err
    assert "SIGINT: stopping after the update in progress" in err
    saved = read_checkpoint(run_dir / CHECKPOINT_NAME)
    assert 1 <= saved["update"] == rows_done(run_dir) < UPDATES
    resume = resume_line(out)
    assert shlex.split(resume) == ["swarmnav-train", "--run-dir", str(run_dir), "--resume", "--env",
                                   server_address, "--no-progress"]  # fmt: skip
    assert train_cli.main(shlex.split(resume)[1:]) == 0
    assert read_checkpoint(run_dir / CHECKPOINT_NAME)["update"] == UPDATES
    assert logged_updates(run_dir) == list(range(1, UPDATES + 1))  # each update once: continued, not redone


def read_pty(fd: int, until, timeout_s: float) -> bytes:
    """What the terminal shows until ``until()`` (or the timeout)."""
    out, end = b"", time.monotonic() + timeout_s
    while time.monotonic() < end and not until():
        if select.select([fd], [], [], 0.05)[0]:
            try:
                out += os.read(fd, 65536)
            except OSError:  # the terminal closed: every process on it has exited
                break
    return out


@pytest.mark.skipif(shutil.which("make") is None, reason="needs GNU make")
def test_ctrl_c_of_make_train_exits_0_and_names_the_make_command(tmp_path):
    # the installs' stamps: `install` itself always runs (a sub-make that builds them at once)
    stamps = [".venv/.installed-stamp", "node_modules/.installed-stamp"]
    stamps.append("clients/node/node_modules/.installed-stamp")
    if subprocess.run(["make", "-q", *stamps], cwd=ROOT, capture_output=True).returncode != 0:
        pytest.skip("make install is not up to date here")  # make train would install first
    run_dir, config = tmp_path / "run", write_config(tmp_path / "tiny.yaml")
    pid, fd = pty.fork()  # a terminal: Ctrl-C is its character, sent to the foreground job
    if pid == 0:
        os.chdir(ROOT)
        os.execvp("make", ["make", "--no-print-directory", "train", f"CONFIG={config}", f"RUN={run_dir}"])
    code = None
    try:
        shown = read_pty(fd, lambda: rows_done(run_dir) >= 1, 180)
        assert rows_done(run_dir) >= 1, shown.decode(errors="replace")
        os.write(fd, b"\x03")
        shown += read_pty(fd, lambda: False, 60)  # until make exits and the terminal closes
        code = os.waitpid(pid, 0)[1]
    finally:
        os.close(fd)
        if code is None:  # make is still running: stop it and its job
            os.kill(pid, signal.SIGKILL)
            os.waitpid(pid, 0)
    text = shown.decode(errors="replace")
    assert code is not None and os.waitstatus_to_exitcode(code) == 0, text
    assert "Error" not in text and "Interrupt" not in text, text
    assert resume_line(text) == f"make train RUN={run_dir} RESUME=1"
    assert read_checkpoint(run_dir / CHECKPOINT_NAME)["update"] == rows_done(run_dir) < UPDATES


def test_the_runs_clock_goes_on_after_resume_and_old_checkpoints_start_it_at_0(server_address, tmp_path):
    config = tiny_config(checkpoint_every=2)
    first = train(config, tmp_path, [server_address], progress=False, max_updates=2)
    saved = read_checkpoint(tmp_path / CHECKPOINT_NAME)
    assert saved["elapsed_s"] == first.seconds == first.session_seconds > 0
    second = train(config, tmp_path, [server_address], resume=True, progress=False, max_updates=2)
    assert (second.updates, second.session_updates) == (4, 2)
    assert second.seconds == pytest.approx(first.seconds + second.session_seconds)
    assert read_checkpoint(tmp_path / CHECKPOINT_NAME)["elapsed_s"] == second.seconds
    line = train_cli.summary(second)
    assert f"4 updates, {second.agent_steps:,} agent-steps in 0:00:" in line
    assert "(this session: 2 updates in 0:00:" in line
    # a checkpoint written before the clock was kept: it resumes, counting from 0
    payload = read_checkpoint(tmp_path / CHECKPOINT_NAME)
    del payload["elapsed_s"]
    torch.save(payload, tmp_path / CHECKPOINT_NAME)
    third = train(config, tmp_path, [server_address], resume=True, progress=False, max_updates=1)
    assert third.updates == 5 and third.seconds == third.session_seconds < second.seconds


def test_the_bar_and_the_lines_show_the_whole_runs_time(tmp_path, capsys):
    bar = Reporter(tmp_path / "bar", 1000, 400, True, [], start_elapsed_s=3600.0)
    try:
        assert 3600 <= bar.bar.format_dict["elapsed"] < 3700 and bar.elapsed() >= 3600
        assert bar.bar.format_dict["initial"] == 0  # the rate is over the whole run's 400 agent-steps
        assert bar.bar.format_dict["n"] == 400
    finally:
        bar.close()
    lines = Reporter(tmp_path / "lines", 1000, 400, "lines", [], start_elapsed_s=3600.0)
    figures = dict.fromkeys(["charts/success_rate", "charts/collision_rate", "charts/edp",
                             "charts/trial_return", "charts/agent_steps_per_s"], 0.5)  # fmt: skip
    lines.log(10, 500, figures)
    lines.close()
    assert ", 1:00:0" in capsys.readouterr().out  # 1:00:00 (or a second more) elapsed


def test_a_short_run_says_when_best_pt_will_come(server_address, tmp_path, capsys):
    config = tiny_config(total_steps=3 * 512)
    config.validation.every = 2
    config.validation.trials = 8
    config.validation.max_steps = 50
    config.validation.scenarios = {"basic": 4}
    train(config, tmp_path, [server_address], progress="lines", max_updates=2)
    err = capsys.readouterr().err
    assert "no best.pt yet: the first validation (which writes best.pt) comes at update 2, in about" in err
    without = tiny_config()
    train(without, tmp_path / "unvalidated", [server_address], progress="lines", max_updates=2)
    assert "best.pt (the best training success over 50 updates) comes at update 50" in capsys.readouterr().err
