"""docker-compose.yml itself, run by podman-compose on the built images: two sims
(``--scale sim=2``) get healthy, then the trainer (``--env dns:///sim:50051``) opens one
session on each of the two containers and runs a few updates beside TensorBoard, and
``stop trainer`` ends the run cleanly with a checkpoint in the ``runs`` volume.

podman-compose here ignores ``depends_on: condition: service_healthy`` (it needs podman 4.6;
Debian bookworm has 4.3, and says so with a warning): the test starts ``sim`` first and waits for
its own HEALTHCHECK, which is what that condition does. Podman also refuses the file's default
``50051-50054:50051`` (a host port range for one container port): ``SIM_PUBLISH`` and
``VIEWER_PUBLISH`` give each replica a free loopback port instead.
"""

from __future__ import annotations

import json
import os
import re
import shutil
import socket
import subprocess
import sys
import time
import urllib.request
from collections.abc import Iterator
from pathlib import Path

import pytest
from podman_cli import REPO, Images, Podman

SIMS = 2
RUN_NAME = "compose-test"
UPDATES = 10  # the trainer prints a line every 10 updates
TRAIN_TIMEOUT_S = 300
#: The trainer's config (``TRAIN_CONFIG``), put in the ``runs`` volume beforehand: one session
#: per server, tiny updates, and far more steps than the test waits for, so that only the stop
#: ends the run.
CONFIG = "/runs/compose-test.yaml"
TINY_CONFIG = """\
env: {scenario: basic, agents: 4, worlds: 1, sessions: 1, arena_size: 30.0, world: {max_trial_steps: 100}}
model: {hidden_units: 16, layers: 1, frame_stack: 1}
ppo: {buffer_size: 256, batch_size: 64, epochs: 1}
run: {total_steps: 100000000, checkpoint_every: 1000}
"""


def podman_compose() -> str:
    venv_first = f"{Path(sys.executable).parent}{os.pathsep}{os.environ['PATH']}"
    found = shutil.which("podman-compose", path=venv_first)
    assert found, "podman-compose is not installed (`make test-images` installs it into .venv)"
    return found


class Compose:
    """``podman-compose -p PROJECT -f docker-compose.yml ...`` with the test's variables."""

    def __init__(self, podman: Podman, project: str, variables: dict[str, str]) -> None:
        self.podman, self.project = podman, project
        compose_file = str(REPO / "docker-compose.yml")
        self.argv = [podman_compose(), "--in-pod", "false", "-p", project, "-f", compose_file]
        self.env = dict(podman.env, **variables)

    def __call__(self, *args: str, timeout: float = 180) -> str:
        done = subprocess.run([*self.argv, *args], env=self.env, cwd=REPO, capture_output=True, text=True,
                              timeout=timeout)  # fmt: skip
        why = f"podman-compose {' '.join(args)}: exit {done.returncode}\n{done.stderr[-4000:]}"
        assert done.returncode == 0, why
        return done.stdout

    def containers(self, service: str) -> list[str]:
        return self.podman.out("ps", "--all", "--format", "{{.Names}}",
                               "--filter", f"label=io.podman.compose.project={self.project}",
                               "--filter", f"label=com.docker.compose.service={service}").split()  # fmt: skip


@pytest.fixture
def compose(images: Images, podman: Podman) -> Iterator[Compose]:
    project = f"swarmnav-test-{os.getpid()}"
    variables = {"SIM_PUBLISH": "127.0.0.1:", "VIEWER_PUBLISH": "127.0.0.1:", "TB_PORT": str(free_port()),
                 "TRAIN_CONFIG": CONFIG, "RUN_NAME": RUN_NAME}  # fmt: skip
    running = Compose(podman, project, variables)
    volume = f"{project}_runs"
    try:
        podman.run("volume", "create", "--label", f"io.podman.compose.project={project}", volume)
        write = ["sh", "-c", f"cat > {CONFIG}"]
        podman.run("run", "--rm", "-i", "-v", f"{volume}:/runs", images.trainer, *write, input=TINY_CONFIG)
        yield running
    finally:
        running("down", "--volumes", "--timeout", "5")
        # podman-compose's down knows one container per service: the other sims are still there.
        label = f"label=io.podman.compose.project={project}"
        left = podman.out("ps", "--all", "--format", "{{.Names}}", "--filter", label).split()
        if left:
            podman.run("rm", "--force", "--time", "5", *left)
            podman.run("network", "rm", f"{project}_default", check=False)
            podman.run("volume", "rm", volume, check=False)
    assert set(left) <= {f"{project}_sim_{n}" for n in range(2, SIMS + 1)}, f"left after down: {left}"
    assert not podman.exists("volume", volume) and not podman.exists("network", f"{project}_default")


def test_two_sims_healthy_then_a_trainer_on_both_then_a_clean_stop(compose: Compose, podman: Podman) -> None:
    compose("up", "--detach", "--no-build", "--scale", f"sim={SIMS}", "sim")
    sims = compose.containers("sim")
    assert len(sims) == SIMS
    podman.wait_healthy(sims, 60.0)
    compose("up", "--detach", "--no-build", "--scale", f"sim={SIMS}", "trainer", "tensorboard")
    assert sorted(compose.containers("sim")) == sorted(sims), "starting the trainer recreated the sims"
    (trainer,) = compose.containers("trainer")

    addresses = sorted(f"{ip_address(podman, sim)}:50051" for sim in sims)
    collecting = wait_for_log(podman, trainer, r"collecting from (\d+) server\(s\): (.*)")
    assert sorted(collecting.group(2).split(", ")) == addresses, "dns:///sim:50051 is not both replicas"
    viewers = [f"http://{podman.out('port', sim, '8080/tcp')}/api/sessions" for sim in sims]
    deadline = time.monotonic() + 120
    while (counts := [len(get_json(url)["sessions"]) for url in viewers]) != [1] * SIMS:  # env.sessions: 1
        assert time.monotonic() < deadline, f"sessions per sim container: {counts}\n{podman.logs(trainer)}"
        time.sleep(0.5)
    wait_for_log(podman, trainer, rf"^update {UPDATES}: ")
    compose("stop", "trainer", timeout=120)  # SIGTERM: the update in progress ends with a checkpoint
    (tensorboard,) = compose.containers("tensorboard")
    tb_port = compose.env["TB_PORT"]
    assert get_ok(f"http://127.0.0.1:{tb_port}/"), f"TensorBoard does not answer:\n{podman.logs(tensorboard)}"
    assert podman.out("inspect", "--format", "{{.State.ExitCode}}", trainer) == "0", podman.logs(trainer)
    assert "stopped before run.total_steps" in podman.logs(trainer)
    checkpoint = f"/runs/{RUN_NAME}/checkpoint.pt"
    podman.run("run", "--rm", "-v", f"{compose.project}_runs:/runs:ro", podman_image(podman, trainer),
               "test", "-s", checkpoint)  # fmt: skip
    podman.wait_healthy(sims, 0.0)  # the sims outlive their trainer


def wait_for_log(podman: Podman, name: str, pattern: str) -> re.Match[str]:
    deadline = time.monotonic() + TRAIN_TIMEOUT_S
    while (found := re.search(pattern, logs := podman.logs(name), flags=re.M)) is None:
        state = podman.out("inspect", "--format", "{{.State.Status}}", name)
        why = f"{name} ({state}): no {pattern!r}:\n{logs}"
        assert state == "running" and time.monotonic() < deadline, why
        time.sleep(1.0)
    return found


def ip_address(podman: Podman, name: str) -> str:
    return podman.out("inspect", "--format", "{{range .NetworkSettings.Networks}}{{.IPAddress}}{{end}}", name)


def podman_image(podman: Podman, name: str) -> str:
    return podman.out("inspect", "--format", "{{.ImageName}}", name)


def get_json(url: str) -> dict:
    with urllib.request.urlopen(url, timeout=5) as reply:
        return json.load(reply)


def get_ok(url: str, timeout_s: float = 60.0) -> bool:
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        try:
            with urllib.request.urlopen(url, timeout=5) as reply:
                return reply.status == 200
        except OSError:
            time.sleep(1.0)
    return False


def free_port() -> int:
    with socket.socket() as probe:
        probe.bind(("127.0.0.1", 0))
        return probe.getsockname()[1]
