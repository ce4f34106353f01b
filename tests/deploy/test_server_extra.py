"""A ``.[server]``-only install: every console script it installs answers ``--help``, and a
trainer command that needs what only the trainer extra installs names that extra.

The install is real (``pip install -c constraints.txt '.[server]'`` into a fresh venv, from a
copy of the files a wheel is built from); pip's cache keeps it to about a minute. Without
a reachable package index the test is skipped, saying so loudly.
"""

from __future__ import annotations

import shutil
import subprocess
import sys
import tomllib
from pathlib import Path

import pytest
from deploy_files import REPO
from processes import environment

pytestmark = pytest.mark.timeout(900)

SOURCES = ("pyproject.toml", "README.md", "constraints.txt", "clients/python", "server", "trainer",
           "scenarios")  # fmt: skip
SCRIPTS = sorted(tomllib.loads((REPO / "pyproject.toml").read_text(encoding="utf-8"))["project"]["scripts"])
SKIPPED = shutil.ignore_patterns("__pycache__", "*.pyc", "node_modules", "*.egg-info", "build")
#: pip's words for an index it could not reach (no network), as opposed to a failed install.
UNREACHABLE = ("NewConnectionError", "Failed to establish a new connection", "Temporary failure in name",
               "Network is unreachable", "Name or service not known")  # fmt: skip
EXTRA = "needs the trainer extra (torch is not installed): pip install 'swarmnav[trainer]'"
#: A command of the trainer extra doing real work, and where (the run dir must stay unwritten).
NEEDS_TORCH = {
    "swarmnav-train": ["--run-dir", "run"],
    "swarmnav-export": ["checkpoint.pt", "policy.pt"],
    "swarmnav-eval": ["--checkpoint", "checkpoint.pt"],
    "swarmnav-train-bench": ["model", "--repeats", "1"],
}


@pytest.fixture(scope="module")
def server_only(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, dict[str, str]]:
    """(the venv's bin folder, its environment) after ``pip install '.[server]'`` alone."""
    root = tmp_path_factory.mktemp("server-only")
    source = root / "source"
    for name in SOURCES:
        if (REPO / name).is_dir():
            shutil.copytree(REPO / name, source / name, ignore=SKIPPED)
        else:
            (source / name).parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(REPO / name, source / name)
    venv = root / "venv"
    subprocess.run([sys.executable, "-m", "venv", str(venv)], check=True, timeout=120)
    env = environment(venv / "bin")
    install = [str(venv / "bin" / "python"), "-m", "pip", "install", "-q", "--progress-bar", "off",
               "-c", "constraints.txt", ".[server]"]  # fmt: skip
    done = subprocess.run(install, cwd=source, env=env, capture_output=True, text=True, timeout=800)
    if done.returncode != 0 and any(word in done.stderr for word in UNREACHABLE):
        pytest.skip(
            "NO NETWORK: pip could not reach the package index, so the [server]-only install and its "
            f"console scripts were NOT tested: {done.stderr.strip().splitlines()[-1]}"
        )
    assert done.returncode == 0, f"{done.stdout[-3000:]}\n{done.stderr[-3000:]}"
    return venv / "bin", env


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
