"""Fixtures for the ML-Agents tests: the real mlagents_envs in a venv of its own, and the env command.

- ``mlagents_python``: the interpreter of ``.venv-mlagents/`` (git-ignored), built once
  from ``requirements.txt`` (every package pinned) by `side_venv.build_venv`, reused while
  its stamp matches that file and this Python. mlagents-envs 0.28.0 needs
  protobuf 3.20.3, which our own stubs cannot import, so the two never share a process.
- ``run_driver(mode, **args)``: ``mlagents_driver.py MODE`` in that venv; its last JSON line.
- ``env_command``: the installed ``swarmnav-mlagents-env`` (a wrapper script when the
  package was not installed), after the simulator's kernels are compiled once.
"""

from __future__ import annotations

import json
import subprocess
import sys
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest
from side_venv import build_venv

ROOT = Path(__file__).resolve().parents[2]
HERE = Path(__file__).resolve().parent
VENV = ROOT / ".venv-mlagents"
REQUIREMENTS = HERE / "requirements.txt"
DRIVER = HERE / "mlagents_driver.py"
VENV_BUILD_TIMEOUT_S = 240.0
DRIVER_TIMEOUT_S = 180.0


@pytest.fixture(scope="session")
def mlagents_python() -> Path:
    return build_venv(VENV, REQUIREMENTS, timeout_s=VENV_BUILD_TIMEOUT_S)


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
