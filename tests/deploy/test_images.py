"""The Dockerfile's install steps are the README's commands, word for word.

The images themselves are built and run by tests/images (``make test-images``, podman): a
server without torch that its own HEALTHCHECK finds healthy at once, driven from the host,
and the compose setup on the real images.
"""

from __future__ import annotations

import pytest
from deploy_files import REPO, Stage, dockerfile_stages

README = (REPO / "README.md").read_text(encoding="utf-8")
STAGES = dockerfile_stages(REPO / "Dockerfile")


def _one_line(text: str) -> str:
    return " ".join(text.replace("\\\n", " ").split())


def install_steps(stage: Stage) -> list[str]:
    return [run for run in stage.all("RUN") if "pip install" in run]


@pytest.mark.parametrize("stage", ["base", "trainer"])
def test_install_steps_are_the_readme_commands(stage: str) -> None:
    steps = install_steps(STAGES[stage])
    assert steps
    readme = _one_line(README)
    for step in steps:
        assert _one_line(step) in readme, f"Dockerfile step not in README: {step}"


def test_only_the_trainer_stage_installs_torch() -> None:
    assert all("torch" not in run and "[trainer]" not in run for run in install_steps(STAGES["base"]))
    assert any("'.[trainer]'" in run for run in install_steps(STAGES["trainer"]))
