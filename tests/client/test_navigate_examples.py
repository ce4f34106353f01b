"""The Node.js and Python `navigate` examples give the same figures for the same seed."""

from __future__ import annotations

import json
import subprocess
import sys
from collections.abc import Callable

import pytest
from node_example import REPO, node_command

PYTHON_NAVIGATE = REPO / "clients" / "python" / "examples" / "navigate.py"


@pytest.mark.parametrize(("agents", "worlds", "seed", "steps"), [(80, 1, 0, 300), (20, 3, 11, 200)])
def test_node_and_python_examples_agree(
    start_server_process: Callable, agents: int, worlds: int, seed: int, steps: int
) -> None:
    server = start_server_process()
    args = ["--address", server.address, "--agents", str(agents), "--worlds", str(worlds),
            "--seed", str(seed), "--steps", str(steps), "--json"]  # fmt: skip
    node = subprocess.run(node_command(*args), capture_output=True, text=True, timeout=120)
    python = subprocess.run([sys.executable, str(PYTHON_NAVIGATE), *args], capture_output=True, text=True,
                            timeout=120)  # fmt: skip
    assert node.returncode == 0, node.stderr
    assert python.returncode == 0, python.stderr
    from_node, from_python = json.loads(node.stdout), json.loads(python.stdout)
    assert from_node == from_python
    assert from_node["trials"] > 0
    assert from_node["trials"] == from_node["arrived"] + from_node["collided"] + from_node["timeouts"]
    assert (from_node["agents"], from_node["worlds"], from_node["steps"]) == (agents, worlds, steps)


def test_examples_report_a_server_error_the_same_way(start_server_process: Callable) -> None:
    server = start_server_process()
    args = ["--address", server.address, "--scenario", "no_such_scenario", "--steps", "3", "--json"]
    node = subprocess.run(node_command(*args), capture_output=True, text=True, timeout=60)
    python = subprocess.run([sys.executable, str(PYTHON_NAVIGATE), *args], capture_output=True, text=True,
                            timeout=60)  # fmt: skip
    for run in (node, python):
        assert run.returncode == 1 and run.stdout == ""
        assert "INVALID_ARGUMENT" in run.stderr and "no_such_scenario" in run.stderr
