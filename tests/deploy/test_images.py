"""The Dockerfile: its install steps are the README's commands, and the server image's
steps, run on the host from exactly the files it copies, give a server without torch
that its own CMD starts, with its kernels already compiled, and its own HEALTHCHECK
finds healthy."""

from __future__ import annotations

import subprocess
import time
from pathlib import Path

import pytest
from deploy_files import REPO, exec_form, healthcheck_command
from processes import Service, free_port, succeeds, wait_until
from server_image import STAGES, ServerImage, install_steps

README = (REPO / "README.md").read_text(encoding="utf-8")
WARM_START_S = 30.0  # a start that compiled the kernels takes about 40 s here, a warm one 1-2 s


def _one_line(text: str) -> str:
    return " ".join(text.replace("\\\n", " ").split())


def test_the_images_are_a_server_without_torch_and_a_trainer() -> None:
    assert {"base", "server", "trainer"} <= set(STAGES)
    server, trainer = STAGES["server"], STAGES["trainer"]
    assert server.base == trainer.base == "base"
    assert exec_form(server.last("CMD")) == ["swarmnav-server", "--host", "0.0.0.0", "--port", "50051"]
    assert healthcheck_command(server.last("HEALTHCHECK"))[0] == "swarmnav-health"
    assert all("torch" not in run and "[trainer]" not in run for run in install_steps(STAGES["base"]))
    assert any("'.[trainer]'" in run for run in install_steps(trainer))
    assert "USER swarmnav" in [f"USER {user}" for user in server.all("USER")]
    assert "python -m swarmnav_server.sim.warmup" in server.all("RUN")


@pytest.mark.parametrize("stage", ["base", "trainer"])
def test_install_steps_are_the_readme_commands(stage: str) -> None:
    steps = install_steps(STAGES[stage])
    assert steps
    readme = _one_line(README)
    for step in steps:
        assert _one_line(step) in readme, f"Dockerfile step not in README: {step}"


def test_server_image_steps_give_a_healthy_server_without_torch(
    server_image: ServerImage, tmp_path: Path
) -> None:
    assert all("simulator kernels ready in" in output for output in server_image.run_outputs)
    server, env = STAGES["server"], server_image.env
    python = str(server_image.bin / "python")
    probe = "import importlib.util as u; print(u.find_spec('torch') is None)"
    found = subprocess.run([python, "-c", probe], capture_output=True, text=True, env=env)
    assert found.stdout.strip() == "True", "torch is in the server image"

    port = free_port()  # the CMD as written, then loopback flags (argparse: the last one wins)
    command = [*exec_form(server.last("CMD")), "--host", "127.0.0.1", "--port", str(port)]
    health = [word.replace(":50051", f":{port}") for word in healthcheck_command(server.last("HEALTHCHECK"))]
    began = time.monotonic()
    running = Service(command, env, tmp_path)  # not the checkout: only what was installed
    try:
        wait_until(lambda: succeeds(health, env, tmp_path), running, "server image CMD")
        assert time.monotonic() - began < WARM_START_S, "the image's kernels were compiled again"
        scenarios = subprocess.run(
            [python, "-c", "import sys, swarmnav; c = swarmnav.Client(sys.argv[1]); "
             "print(' '.join(s.name for s in c.list_scenarios())); c.close()", f"127.0.0.1:{port}"],
            cwd=tmp_path, env=env, capture_output=True, text=True, timeout=60,
        )  # fmt: skip
        builtin = sorted(path.stem for path in (REPO / "scenarios").glob("*.yaml"))
        assert scenarios.stdout.split() == builtin, scenarios
    finally:
        assert running.stop() == 0
