"""Fixtures for the ML-Agents tests: the real mlagents_envs in a venv of its own, and the env command.

- ``mlagents_python``: the interpreter of ``.venv-mlagents/`` (git-ignored), built once
  from ``requirements.txt`` (every package pinned; installed by this venv's pip, so it has
  no pip of its own) and reused while its stamp matches that file and this Python; a file
  lock keeps concurrent test runs from building it twice. mlagents-envs 0.28.0 needs
  protobuf 3.20.3, which our own stubs cannot import, so the two never share a process.
- ``run_driver(mode, **args)``: ``mlagents_driver.py MODE`` in that venv; its last JSON line.
- ``env_command``: the installed ``swarmnav-mlagents-env`` (a wrapper script when the
  package was not installed), after the simulator's kernels are compiled once.
"""

from __future__ import annotations

import fcntl
import hashlib
import json
import shutil
import subprocess
import sys
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[2]
HERE = Path(__file__).resolve().parent
VENV = ROOT / ".venv-mlagents"
LOCK = ROOT / ".venv-mlagents.lock"
REQUIREMENTS = HERE / "requirements.txt"
DRIVER = HERE / "mlagents_driver.py"
VENV_BUILD_TIMEOUT_S = 240.0
DRIVER_TIMEOUT_S = 180.0


def _wanted_stamp() -> str:
    digest = hashlib.sha256(REQUIREMENTS.read_bytes())
    digest.update(sys.version.encode())
    return digest.hexdigest()


def _build_venv() -> Path:
    python = VENV / "bin" / "python"
    stamp = VENV / ".requirements-stamp"
    wanted = _wanted_stamp()
    with LOCK.open("w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        if stamp.exists() and stamp.read_text() == wanted and python.exists():
            return python
        shutil.rmtree(VENV, ignore_errors=True)
        # No pip of its own (installing one into it costs more CPU than the packages): ours installs.
        pip = [sys.executable, "-m", "pip", "--python", str(python), "--disable-pip-version-check"]
        steps = (
            [sys.executable, "-m", "venv", "--without-pip", str(VENV)],
            [*pip, "install", "--quiet", "--only-binary=:all:", "-r", str(REQUIREMENTS)],
        )
        for argv in steps:
            result = subprocess.run(argv, capture_output=True, text=True, timeout=VENV_BUILD_TIMEOUT_S)
            if result.returncode != 0:
                shutil.rmtree(VENV, ignore_errors=True)
                raise RuntimeError(f"{' '.join(argv)} failed:\n{result.stdout}\n{result.stderr}")
        stamp.write_text(wanted)
    return python


@pytest.fixture(scope="session")
def mlagents_python() -> Path:
    return _build_venv()


@pytest.fixture(scope="session")
def run_driver(mlagents_python: Path) -> Callable[..., dict]:
    def run(mode: str, timeout: float = DRIVER_TIMEOUT_S, **args: object) -> dict:
        result = subprocess.run(
            [str(mlagents_python), str(DRIVER), mode, json.dumps(args)],
            capture_output=True, text=True, timeout=timeout, cwd=HERE,
        )  # fmt: skip
        assert result.returncode == 0, f"driver {mode} failed ({result.returncode}):\n{result.stderr[-6000:]}"
        return json.loads(result.stdout.strip().splitlines()[-1])

    return run


@pytest.fixture(scope="session")
def env_command(tmp_path_factory: pytest.TempPathFactory) -> str:
    """The command's path, as UnityEnvironment(file_name=...) takes it."""
    from swarmnav_server.sim.scenario import builtin_scenarios
    from swarmnav_server.sim.world import World

    world = World(builtin_scenarios()["basic"], agent_count=4)  # numba compiles and caches here,
    world.reset()  # not in the first env, whose trainer is waiting
    world.step(np.zeros(4, dtype=np.int64))
    installed = Path(sys.executable).with_name("swarmnav-mlagents-env")
    if installed.exists():
        return str(installed)
    wrapper = tmp_path_factory.mktemp("bin") / "swarmnav-mlagents-env"
    wrapper.write_text(f'#!/bin/sh\nexec "{sys.executable}" -m swarmnav_server.cli.mlagents_env "$@"\n')
    wrapper.chmod(0o755)
    return str(wrapper)
