"""The RLlib tests (``make test-rllib``): Ray's RLlib in a venv of its own, driven as a subprocess.

Collected only when pytest is pointed at this folder (``pytest tests/rllib``): ``make test``
leaves them out (a Ray cluster costs minutes of CPU). Fixtures:

- ``rllib_python``: the interpreter of ``.venv-rllib/`` (git-ignored), built once from
  ``requirements.txt`` by `side_venv.build_venv` (ray[rllib] pins gymnasium 1.2.2, ours is
  1.4.0, so the two never share a venv); the tests are skipped, saying why, when it cannot be
  built (under CI=true that fails instead).
- ``run_driver(mode, **args)``: ``rllib_driver.py MODE`` in that venv, the repo's client on
  PYTHONPATH; its last JSON line. Ray's workers run at the driver's priority
  (``RAY_worker_niceness=0``): Ray renices them by 15 by default, and on a busy machine an
  env runner at nice 15 barely starts within any bound.
- ``server_command``: this venv's ``swarmnav-server`` (the drivers start it), after the
  simulator's kernels are compiled once.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from collections.abc import Callable
from pathlib import Path

import pytest
from opt_in import ignored_unless_named
from server_command import server_command as venv_server_command
from side_venv import build_venv
from swarmnav_server.bench.rllib import kill_session

ROOT = Path(__file__).resolve().parents[2]
HERE = Path(__file__).resolve().parent
VENV = ROOT / ".venv-rllib"
REQUIREMENTS = HERE / "requirements.txt"
DRIVER = HERE / "rllib_driver.py"
VENV_BUILD_TIMEOUT_S = 900.0  # ray, pyarrow and pandas wheels on a busy machine


def pytest_ignore_collect(collection_path: Path, config: pytest.Config) -> bool | None:
    """Leave this folder's tests out unless the command line names it (or a file in it)."""
    return ignored_unless_named(collection_path, config, HERE)


@pytest.fixture(scope="session")
def rllib_python() -> Path:
    try:
        return build_venv(VENV, REQUIREMENTS, timeout_s=VENV_BUILD_TIMEOUT_S)
    except (RuntimeError, OSError, subprocess.TimeoutExpired) as error:
        why = f"the RLlib venv could not be built: {str(error)[-3000:]}"
        if os.environ.get("CI") == "true":
            pytest.fail(f"CI=true: every test must run, but {why}", pytrace=False)
        pytest.skip(f"RLLIB NOT TESTED: {why}")


@pytest.fixture(scope="session")
def server_command() -> list[str]:
    from swarmnav_server.sim.warmup import warm_up_kernels

    warm_up_kernels()  # numba compiles into its cache here, not in each env runner's server
    return venv_server_command()


@pytest.fixture(scope="session")
def run_driver(rllib_python: Path) -> Callable[..., dict]:
    environ = {
        **os.environ,
        "PYTHONPATH": str(ROOT / "clients" / "python"),
        "PYTHONUNBUFFERED": "1",
        "RAY_DISABLE_USAGE_STATS": "1",
        "RAY_USAGE_STATS_ENABLED": "0",
        "RAY_worker_niceness": "0",
    }

    def run(mode: str, timeout: float, **args: object) -> dict:
        command = [str(rllib_python), str(DRIVER), mode, json.dumps(args)]
        # A session of its own, so that a driver past its time goes with every process it
        # started (Ray's workers have process groups of their own, not sessions).
        driver = subprocess.Popen(command, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                                  cwd=HERE, env=environ, start_new_session=True)  # fmt: skip
        try:
            stdout, stderr = driver.communicate(timeout=timeout)
        except subprocess.TimeoutExpired:
            kill_session(driver.pid)
            stdout, stderr = driver.communicate()
            pytest.fail(f"driver {mode} ran past {timeout:g} s:\n{stderr[-8000:]}")
        finally:
            kill_session(driver.pid)  # whatever of Ray's outlived the driver
        assert driver.returncode == 0, f"driver {mode} failed ({driver.returncode}):\n{stderr[-8000:]}"
        return json.loads(stdout.strip().splitlines()[-1])

    return run


def pytest_report_header() -> str:
    return f"rllib venv: {VENV} (python {sys.version.split()[0]})"
