"""The trainer's commands where the trainer extra is missing: ``--help`` works and real work
names the extra (torch hidden from a real interpreter; tests/deploy installs ``.[server]``)."""

from __future__ import annotations

import subprocess
import sys

import pytest

# Runs COMMAND's main with torch unimportable (as in a [server]-only install).
WITHOUT_TORCH = """
import sys
sys.modules["torch"] = None
from swarmnav_trainer.cli.{module} import main
sys.exit(main(sys.argv[1:]))
"""


def run_without_torch(module: str, *args: str) -> subprocess.CompletedProcess[str]:
    code = WITHOUT_TORCH.format(module=module)
    return subprocess.run([sys.executable, "-c", code, *args], capture_output=True, text=True, timeout=120)


@pytest.mark.parametrize(
    ("module", "command", "work"),
    [
        ("train", "swarmnav-train", ["--run-dir", "{tmp}/run"]),
        ("export", "swarmnav-export", ["{tmp}/checkpoint.pt", "{tmp}/policy.pt"]),
        ("bench", "swarmnav-train-bench", ["model", "--repeats", "1"]),
        ("eval", "swarmnav-eval", ["--checkpoint", "{tmp}/checkpoint.pt"]),
    ],
)
def test_without_torch_help_works_and_work_names_the_extra(module, command, work, tmp_path):
    helped = run_without_torch(module, "--help")
    assert helped.returncode == 0 and helped.stdout.startswith(f"usage: {command}"), helped.stderr
    (tmp_path / "checkpoint.pt").write_bytes(b"unread")
    refused = run_without_torch(module, *(arg.format(tmp=tmp_path) for arg in work))
    assert refused.returncode == 2 and refused.stdout == ""
    assert refused.stderr == (
        f"{command} needs the trainer extra (torch is not installed): pip install 'swarmnav[trainer]'\n"
    )
    assert not (tmp_path / "run").exists()
