"""The image build can fail: a copy of the Dockerfile with one COPY source misspelt does not
build (it fails at that step, early, after the cached ones before it)."""

from __future__ import annotations

from pathlib import Path

from podman_cli import REPO, Images, Podman, build_args

GOOD, BROKEN = "COPY server server", "COPY server-misspelt server"


def test_a_broken_copy_path_fails_the_build(images: Images, podman: Podman, tmp_path: Path) -> None:
    text = (REPO / "Dockerfile").read_text(encoding="utf-8")
    assert text.count(GOOD) == 1
    dockerfile = tmp_path / "Dockerfile"
    dockerfile.write_text(text.replace(GOOD, BROKEN), encoding="utf-8")
    tag = "localhost/swarmnav-test-broken:never"
    done = podman.run(*build_args("server", tag, images.work, dockerfile), timeout=600, check=False)
    assert done.returncode != 0, "a Dockerfile with a missing COPY source built"
    assert "server-misspelt" in done.stderr, done.stderr[-3000:]
    assert not podman.exists("image", tag)
