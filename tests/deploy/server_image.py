"""The server image, built once per test run on the host and shared by the deploy tests.

The ``server_image`` fixture (tests/deploy/conftest.py offers it) runs the Dockerfile's
``base`` and ``server`` stages as plain commands: exactly the files its COPY lines copy,
into a folder standing for the image's WORKDIR, a fresh venv, the stages' ``pip install``
steps (``.[server]``: no torch) and the server stage's other RUN steps (the kernel
warm-up). It is one real ``.[server]``-only install: tests/deploy/test_server_extra.py
checks its console scripts, tests/deploy/test_images.py starts the image's CMD from it.
Without a reachable package index it is skipped, saying so loudly (under CI=true that
fails instead).
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path

import pytest
from deploy_files import REPO, Stage, dockerfile_stages
from processes import environment
from run_shared import built_once

STAGES = dockerfile_stages(REPO / "Dockerfile")
SKIPPED_BY_CONTEXT = shutil.ignore_patterns("__pycache__", "*.pyc", "node_modules", "*.egg-info", "build")
#: pip's words for an index it could not reach (no network), as opposed to a failed install.
UNREACHABLE = ("NewConnectionError", "Failed to establish a new connection", "Temporary failure in name",
               "Network is unreachable", "Name or service not known")  # fmt: skip
STEP_TIMEOUT_S = 600


@dataclass(frozen=True)
class ServerImage:
    """The image's steps as run on the host."""

    context: Path  # the image's WORKDIR, holding what its COPY lines copied
    bin: Path  # the venv's bin folder
    run_outputs: list[str]  # the stdout of each of the server stage's RUN steps

    @property
    def env(self) -> dict[str, str]:
        return environment(self.bin)


def install_steps(stage: Stage) -> list[str]:
    return [run for run in stage.all("RUN") if "pip install" in run]


@pytest.fixture(scope="session")
def server_image(tmp_path_factory: pytest.TempPathFactory) -> ServerImage:
    built = built_once(tmp_path_factory, "server-image", _build_server_image)
    if "skip" in built:
        if os.environ.get("CI") == "true":
            pytest.fail(f"CI=true: {built['skip']}", pytrace=False)
        pytest.skip(built["skip"])
    return ServerImage(Path(built["context"]), Path(built["bin"]), built["run_outputs"])


def _build_server_image(root: Path) -> dict:
    base, server = STAGES["base"], STAGES["server"]
    assert base.last("WORKDIR") == "/opt/swarmnav"
    context = root / "opt-swarmnav"
    _copy_context(base, context)
    venv = root / "venv"
    subprocess.run([sys.executable, "-m", "venv", str(venv)], check=True, timeout=120)
    env = environment(venv / "bin")
    for step in install_steps(base):
        done = _run_step(step, context, env)
        if done.returncode != 0 and any(word in done.stderr for word in UNREACHABLE):
            return {"skip": "NO NETWORK: pip could not reach the package index, so the server image's "
                            "[server]-only install, its CMD and its console scripts were NOT tested: "
                            f"{done.stderr.strip().splitlines()[-1]}"}  # fmt: skip
        assert done.returncode == 0, f"{step}\n{done.stdout[-3000:]}\n{done.stderr[-3000:]}"
    outputs = []
    for step in server.all("RUN"):  # as the image's user: fill numba's cache
        done = _run_step(step, context, env)
        assert done.returncode == 0, f"{step}\n{done.stdout[-3000:]}\n{done.stderr[-3000:]}"
        outputs.append(done.stdout)
    return {"context": str(context), "bin": str(venv / "bin"), "run_outputs": outputs}


def _copy_context(base: Stage, context: Path) -> None:
    """What the stage's COPY lines copy from the repository, where they put it."""
    for copy in base.all("COPY"):
        *sources, destination = copy.split()
        for source in sources:
            target = context / destination
            if destination.endswith("/"):
                target = target / Path(source).name
            if (REPO / source).is_dir():
                shutil.copytree(REPO / source, target, ignore=SKIPPED_BY_CONTEXT)
            else:
                target.parent.mkdir(parents=True, exist_ok=True)
                shutil.copy2(REPO / source, target)


def _run_step(step: str, context: Path, env: dict[str, str]) -> subprocess.CompletedProcess[str]:
    return subprocess.run(["bash", "-c", step], cwd=context, env=env, capture_output=True, text=True,
                          timeout=STEP_TIMEOUT_S)  # fmt: skip
