"""The image tests: both images built with podman, then run (``make test-images``).

Collected only when pytest is pointed at this folder (``pytest tests/images``): ``make test``
runs pytest on ``tests/`` and leaves these out. Fixtures:

- ``podman``: a configured `podman_cli.Podman`; the tests are skipped, saying why, when podman
  cannot run here (under CI=true that fails instead).
- ``images``: the server and trainer images, built once per run under the tags
  docker-compose.yml names; removed at the end with every container the tests made
  (``SWARMNAV_KEEP_TEST_IMAGES=1`` keeps the images, so that a rerun builds from the cache).
  The base image (a debootstrap of Debian bookworm) is kept as a cache for the next run.
"""

from __future__ import annotations

import os
from collections.abc import Iterator
from pathlib import Path

import pytest
import yaml
from opt_in import ignored_unless_named
from podman_cli import REPO, Built, Images, Podman, base_image, build, unavailable

HERE = Path(__file__).resolve().parent
COMPOSE = yaml.safe_load((REPO / "docker-compose.yml").read_text(encoding="utf-8"))
#: What the test run built, for the summary at its end.
BUILT: list[tuple[str, Built]] = []


def pytest_ignore_collect(collection_path: Path, config: pytest.Config) -> bool | None:
    """Leave this folder's tests out unless the command line names it (or a file in it)."""
    return ignored_unless_named(collection_path, config, HERE)


@pytest.fixture(scope="session")
def podman(tmp_path_factory: pytest.TempPathFactory) -> Podman:
    why = unavailable()
    if why is not None:
        if os.environ.get("CI") == "true":
            pytest.fail(f"CI=true: every test must run, but {why}", pytrace=False)
        pytest.skip(f"IMAGES NOT TESTED: {why}")
    return Podman.configured(tmp_path_factory.mktemp("podman"))


@pytest.fixture(scope="session")
def images(podman: Podman, tmp_path_factory: pytest.TempPathFactory) -> Iterator[Images]:
    work = tmp_path_factory.mktemp("images")
    services = {"server": "sim", "trainer": "trainer"}  # the compose service of each target
    tags = {target: COMPOSE["services"][service]["image"] for target, service in services.items()}
    base_image(podman, work)
    try:
        for target, tag in tags.items():  # the server first: the trainer reuses its cached base stage
            BUILT.append((target, build(podman, target, tag, work)))
        yield Images(tags["server"], tags["trainer"], work)
    finally:
        remove_containers(podman, list(tags.values()))
        if os.environ.get("SWARMNAV_KEEP_TEST_IMAGES") != "1":
            podman.run("rmi", "--force", *tags.values(), check=False)


def remove_containers(podman: Podman, images: list[str]) -> None:
    """Every container, running or not, made from these images."""
    for image in images:
        ids = podman.out("ps", "--all", "--quiet", "--filter", f"ancestor={image}").split()
        if ids:
            podman.run("rm", "--force", "--time", "5", *ids, check=False)


def pytest_terminal_summary(terminalreporter: pytest.TerminalReporter) -> None:
    for target, built in BUILT:
        terminalreporter.write_line(f"image {target}: built in {built.seconds:.0f} s (wall), "
                                    f"{built.size / 1e6:.0f} MB ({built.tag})")  # fmt: skip
