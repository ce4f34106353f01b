"""docker-compose.yml: valid by the Compose Specification's schema, and every service's
command, as the file spells it, runs on the host (loopback) and reaches a healthy state."""

from __future__ import annotations

import json
import subprocess
import urllib.request
from pathlib import Path

import jsonschema
import pytest
import yaml
from deploy_files import REPO, dockerfile_stages, exec_form, healthcheck_command, interpolate
from processes import Service, environment, free_port, succeeds, wait_until

COMPOSE_FILE = REPO / "docker-compose.yml"
SCHEMA = Path(__file__).with_name("data") / "compose-spec.json"
TINY_TRAINER_CONFIG = """\
env: {scenario: basic, agents: 4, worlds: 1, sessions: 1, arena_size: 30.0, world: {max_trial_steps: 100}}
model: {hidden_units: 16, layers: 1, frame_stack: 1}
ppo: {buffer_size: 256, batch_size: 64, epochs: 1}
run: {total_steps: 1024, checkpoint_every: 2}
"""


@pytest.fixture(scope="module")
def compose() -> dict:
    return yaml.safe_load(COMPOSE_FILE.read_text(encoding="utf-8"))


def test_compose_file_is_valid_by_the_compose_specification(compose: dict) -> None:
    schema = json.loads(SCHEMA.read_text(encoding="utf-8"))
    jsonschema.Draft7Validator.check_schema(schema)
    errors = [f"{'/'.join(map(str, e.absolute_path))}: {e.message}"
              for e in jsonschema.Draft7Validator(schema).iter_errors(compose)]  # fmt: skip
    assert errors == []


def test_the_schema_check_catches_a_broken_file(compose: dict) -> None:
    """The check above can fail: a misspelt key and a wrong type are reported."""
    schema = json.loads(SCHEMA.read_text(encoding="utf-8"))
    broken = json.loads(json.dumps(compose))
    broken["services"]["sim"]["helthcheck"] = broken["services"]["sim"].pop("healthcheck")
    broken["services"]["trainer"]["depends_on"] = 7
    errors = jsonschema.Draft7Validator(schema).iter_errors(broken)
    paths = {"/".join(map(str, e.absolute_path)) for e in errors}
    assert {"services/sim", "services/trainer/depends_on"} <= paths


def test_defaults_are_the_container_setup(compose: dict) -> None:
    """With no variables set the file says what the images and docs/deployment.md say."""
    services = interpolate(compose["services"], {})
    server = dockerfile_stages(REPO / "Dockerfile")["server"]
    image_command = exec_form(server.last("CMD"))
    assert services["sim"]["command"] == [*image_command, "--viewer-port", "8080"]
    assert services["sim"]["healthcheck"]["test"] == ["CMD", *healthcheck_command(server.last("HEALTHCHECK"))]
    assert services["sim"]["build"]["target"] == "server"
    trainer = services["trainer"]
    assert trainer["depends_on"] == {"sim": {"condition": "service_healthy"}}
    assert trainer["command"][trainer["command"].index("--env") + 1] == "dns:///sim:50051"
    assert "runs:/runs" in trainer["volumes"] and "runs" in compose["volumes"]
    assert services["tensorboard"]["command"][:3] == ["tensorboard", "--logdir", "/runs"]


def test_every_service_command_runs_and_gets_healthy(compose: dict, tmp_path: Path) -> None:
    sim_port, tb_port, viewer_port = free_port(), free_port(), free_port()
    (tmp_path / "tiny.yaml").write_text(TINY_TRAINER_CONFIG, encoding="utf-8")
    variables = {
        "SIM_BIND": "127.0.0.1", "SIM_PORT": str(sim_port), "SIM_HOST": "127.0.0.1",
        "TRAIN_CONFIG": str(tmp_path / "tiny.yaml"), "RUNS_DIR": str(tmp_path / "runs"),
        "TB_BIND": "127.0.0.1", "TB_PORT": str(tb_port), "VIEWER_PORT": str(viewer_port),
    }  # fmt: skip
    services = interpolate(compose["services"], variables)
    assert set(services) == {"sim", "trainer", "tensorboard"}, "a new service needs its run here"
    env = environment()
    sim = Service(services["sim"]["command"], env, REPO)
    tensorboard = None
    try:
        health = services["sim"]["healthcheck"]["test"]
        assert health[0] == "CMD"
        wait_until(lambda: succeeds(health[1:], env, REPO), sim, "sim")
        assert _http_ok(f"http://127.0.0.1:{viewer_port}/"), "the sim's browser viewer does not answer"

        tensorboard = Service(services["tensorboard"]["command"], env, REPO)
        wait_until(lambda: _http_ok(f"http://127.0.0.1:{tb_port}/"), tensorboard, "tensorboard")

        trainer = subprocess.run(services["trainer"]["command"], env=env, cwd=REPO,
                                 capture_output=True, text=True, timeout=240)  # fmt: skip
        assert trainer.returncode == 0, trainer.stdout + trainer.stderr
        assert f"collecting from 1 server(s): 127.0.0.1:{sim_port}" in trainer.stdout
        assert (tmp_path / "runs" / "basic" / "checkpoint.pt").is_file()
        assert succeeds(health[1:], env, REPO), "sim unhealthy after the run"
    finally:
        codes = {"sim": sim.stop()}
        if tensorboard is not None:
            codes["tensorboard"] = tensorboard.stop()
    assert codes["sim"] == 0


def _http_ok(url: str) -> bool:
    try:
        with urllib.request.urlopen(url, timeout=2) as reply:
            return reply.status == 200
    except OSError:
        return False
