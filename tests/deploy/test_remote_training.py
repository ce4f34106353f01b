"""docs/deployment.md's remote-training story on loopback: one server, a trainer run and the
Node.js example connected to it at the same time, all finishing cleanly."""

from __future__ import annotations

import json
import subprocess
import sys
from collections.abc import Callable
from pathlib import Path

from node_example import start_node_example
from swarmnav_server.cli import health

TINY_CONFIG = """\
env: {scenario: basic, agents: 4, worlds: 2, sessions: 2, arena_size: 30.0, world: {max_trial_steps: 100}}
model: {hidden_units: 16, layers: 1, frame_stack: 1}
ppo: {buffer_size: 512, batch_size: 128, epochs: 1}
run: {total_steps: 5120, checkpoint_every: 4}
"""


def test_trainer_and_node_client_share_one_server(start_server_process: Callable, tmp_path: Path) -> None:
    server = start_server_process("--max-sessions", "8")
    config = tmp_path / "tiny.yaml"
    config.write_text(TINY_CONFIG, encoding="utf-8")
    train = str(Path(sys.executable).with_name("swarmnav-train"))
    trainer_command = [train, "--config", str(config), "--env", server.address,
                       "--run-dir", str(tmp_path / "run"), "--no-progress"]  # fmt: skip
    trainer = subprocess.Popen(trainer_command, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    node = start_node_example("--address", server.address, "--agents", "40", "--steps", "400", "--json")
    node_out, node_err = node.communicate(timeout=180)
    trainer_out, trainer_err = trainer.communicate(timeout=240)

    assert node.returncode == 0, node_err
    figures = json.loads(node_out)
    assert figures["steps"] == 400 and figures["trials"] > 0
    assert trainer.returncode == 0, trainer_out + trainer_err
    assert f"collecting from 1 server(s): {server.address}" in trainer_out
    assert "update 10: 5,120/5,120 agent-steps, succ" in trainer_out  # a log line, as containers show
    assert (tmp_path / "run" / "checkpoint.pt").is_file()
    assert health.main([server.address]) == 0, "the server is still serving after both clients left"
    server.process.terminate()
    assert server.process.wait(timeout=30) == 0
    assert "Traceback" not in server.logs()
