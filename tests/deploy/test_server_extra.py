"""A ``.[server]``-only install: every console script it installs answers ``--help``, and a
trainer command that needs what only the trainer extra installs names that extra.

The install is real: the server image's (``pip install -c constraints.txt '.[server]'`` into a
fresh venv, from the files the Dockerfile copies; the ``server_image`` fixture of
tests/deploy/server_image.py builds it once per test run). Without a reachable package index
the tests are skipped, saying so loudly.
"""

from __future__ import annotations

import subprocess
import tomllib
from pathlib import Path

import pytest
from deploy_files import REPO
from server_image import ServerImage

pytestmark = pytest.mark.timeout(900)

SCRIPTS = sorted(tomllib.loads((REPO / "pyproject.toml").read_text(encoding="utf-8"))["project"]["scripts"])
EXTRA = "needs the trainer extra (torch is not installed): pip install 'swarmnav[trainer]'"
#: A command of the trainer extra doing real work, and where (the run dir must stay unwritten).
NEEDS_TORCH = {
    "swarmnav-train": ["--run-dir", "run"],
    "swarmnav-export": ["checkpoint.pt", "policy.pt"],
    "swarmnav-eval": ["--checkpoint", "checkpoint.pt"],
    "swarmnav-train-bench": ["model", "--repeats", "1"],
}


@pytest.fixture
def server_only(server_image: ServerImage) -> tuple[Path, dict[str, str]]:
    """(the venv's bin folder, its environment) after ``pip install '.[server]'`` alone."""
    return server_image.bin, server_image.env


def run(bin_dir: Path, env: dict[str, str], cwd: Path, *argv: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run([str(bin_dir / argv[0]), *argv[1:]], cwd=cwd, env=env, capture_output=True,
                          text=True, timeout=180)  # fmt: skip


def test_the_install_has_no_torch_and_every_console_script(server_only, tmp_path):
    bin_dir, env = server_only
    probe = "import importlib.util as u; print(u.find_spec('torch') is None)"
    assert run(bin_dir, env, tmp_path, "python", "-c", probe).stdout.strip() == "True"
    assert all((bin_dir / name).is_file() for name in SCRIPTS)


@pytest.mark.parametrize("script", SCRIPTS)
def test_every_console_script_answers_help(server_only, script, tmp_path):
    bin_dir, env = server_only
    done = run(bin_dir, env, tmp_path, script, "--help")  # not the checkout: only what was installed
    assert done.returncode == 0, done.stderr[-3000:]
    assert done.stdout.startswith("usage:"), done.stdout[:500]


@pytest.mark.parametrize("script", sorted(NEEDS_TORCH))
def test_a_command_needing_torch_names_the_trainer_extra(server_only, script, tmp_path):
    bin_dir, env = server_only
    (tmp_path / "checkpoint.pt").write_bytes(b"never read")
    done = run(bin_dir, env, tmp_path, script, *NEEDS_TORCH[script])
    assert (done.returncode, done.stdout, done.stderr) == (2, "", f"{script} {EXTRA}\n")
    assert not (tmp_path / "run").exists()
