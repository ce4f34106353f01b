"""The embedded server never outlives the trainer that started it; SIGTERM ends a run cleanly."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
from pathlib import Path

import pytest
from trainer_configs import tiny_config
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
        else:  # the run ends after the update in progress, with a checkpoint
            assert code == 128 + sig
            assert (tmp_path / "run" / "checkpoint.pt").exists()
    finally:
        if trainer.poll() is None:
            trainer.kill()
            trainer.wait()
