"""Podman for the image tests: one configured command line, the base image, the builds.

- `Podman`: ``podman ...`` with this suite's settings (runtime runc, explicit ulimits: see
  `containers_conf`), in an environment that podman-compose inherits too.
- `base_image(podman, work)`: the stand-in for ``python:3.11-slim``, made once with
  debootstrap and kept as a cache (no container registry is reachable from here).
- `build(podman, target, tag)`: ``podman build --target TARGET .`` with the host's pip
  settings mounted at build time only (`pip_mounts`); the Dockerfile is the users' one.
- `unavailable()`: why podman cannot run here, or None.
"""

from __future__ import annotations

import os
import re
import shutil
import subprocess
import sys
import time
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]
#: The image the Dockerfile's ``PYTHON_IMAGE`` build argument names in these tests.
BASE_IMAGE = "localhost/swarmnav-test-base:bookworm"
#: What debootstrap puts in it: Debian's Python 3.11 (bookworm's python3, the minor version of
#: python:3.11-slim), ``python`` and pip as that image has them, and CA certificates.
BASE_PACKAGES = ("python3", "python3-pip", "python3-venv", "python-is-python3", "ca-certificates")
ULIMITS = ("--ulimit", "nofile=1024:1024", "--ulimit", "nproc=1024:1024")
#: Where the build-time mount of the host's pip settings lands (root's pip config folder: the
#: RUN steps that install run as root; pip reads ``pip.conf`` there by itself).
PIP_MOUNT = "/root/.config/pip"
BUILD_TIMEOUT_S = 1800


def containers_conf(folder: Path) -> Path:
    """A containers.conf for every podman this suite starts (``CONTAINERS_CONF``).

    runc: crun refuses a hybrid cgroup layout ("cgroups in hybrid mode not supported"); the
    default ulimits fail with "setrlimit RLIMIT_NOFILE: Operation not permitted" where the
    host's hard limits are lower than podman's defaults.
    """
    path = folder / "containers.conf"
    path.write_text('[containers]\ndefault_ulimits = ["nofile=1024:1024", "nproc=1024:1024"]\n'
                    '[engine]\nruntime = "runc"\n', encoding="utf-8")  # fmt: skip
    return path


def unavailable() -> str | None:
    """Why podman cannot build and run containers here, or None when it can."""
    if shutil.which("podman") is None:
        return "podman is not installed (`make test-images` installs podman, runc and debootstrap as root)"
    try:
        info = subprocess.run(["podman", "info"], capture_output=True, text=True, timeout=120)
    except subprocess.TimeoutExpired:
        return "`podman info` did not answer within 120 s"
    if info.returncode != 0:
        return f"`podman info` failed (no user namespaces?): {info.stderr.strip()[-500:]}"
    cached = subprocess.run(["podman", "image", "exists", BASE_IMAGE], capture_output=True, timeout=120)
    if cached.returncode != 0 and (shutil.which("debootstrap") is None or os.geteuid() != 0):
        return f"no {BASE_IMAGE}, and making it takes debootstrap, run as root"
    return None


@dataclass
class Podman:
    """``podman ARGS`` with this suite's containers.conf; ``env`` is for podman-compose too."""

    env: dict[str, str]

    @classmethod
    def configured(cls, folder: Path) -> Podman:
        return cls(dict(os.environ, CONTAINERS_CONF=str(containers_conf(folder))))

    def run(
        self, *args: str, timeout: float = 120, check: bool = True, input: str | None = None
    ) -> subprocess.CompletedProcess[str]:
        done = subprocess.run(["podman", *args], env=self.env, capture_output=True, text=True, input=input,
                              timeout=timeout)  # fmt: skip
        if check and done.returncode != 0:
            raise AssertionError(f"podman {' '.join(args)}: exit {done.returncode}\n{done.stderr[-4000:]}")
        return done

    def out(self, *args: str, timeout: float = 120) -> str:
        return self.run(*args, timeout=timeout).stdout.strip()

    def exists(self, kind: str, name: str) -> bool:
        return self.run(kind, "exists", name, check=False).returncode == 0

    def wait_healthy(self, names: Sequence[str], timeout_s: float) -> None:
        """Run each container's own HEALTHCHECK (``podman healthcheck run``) until it passes.

        Podman runs health checks from systemd timers; without systemd nothing runs them, so
        this does, every half second. A container that exits, or stays unhealthy, fails.
        """
        deadline = time.monotonic() + timeout_s
        for name in names:
            while (check := self.run("healthcheck", "run", name, check=False)).returncode != 0:
                state = self.out("inspect", "--format", "{{.State.Status}}", name)
                if state != "running" or time.monotonic() > deadline:
                    raise AssertionError(f"{name} is {state}, not healthy within {timeout_s} s: "
                                         f"{check.stdout}{check.stderr}\n{self.logs(name)}")  # fmt: skip
                time.sleep(0.5)

    def logs(self, name: str) -> str:
        done = self.run("logs", name, check=False)
        return done.stdout + done.stderr


def debian_mirror(sources: Sequence[Path] = ()) -> str:
    """The Debian mirror this machine's apt uses (its sources lists), else deb.debian.org."""
    listed = sorted(Path("/etc/apt/sources.list.d").glob("*"))
    paths = list(sources) or [Path("/etc/apt/sources.list"), *listed]
    for path in paths:
        try:
            text = path.read_text(encoding="utf-8")
        except OSError:
            continue
        for uri in re.findall(r"^(?:URIs:|deb)\s+(?:\[[^]]*\]\s+)?(\S+)", text, flags=re.M):
            if uri.rstrip("/").endswith("/debian"):
                return uri
    return "http://deb.debian.org/debian"


def base_image(podman: Podman, work: Path) -> str:
    """`BASE_IMAGE`, made with debootstrap unless a previous run left it (it is only a cache)."""
    if podman.exists("image", BASE_IMAGE):
        return BASE_IMAGE
    rootfs = work / "rootfs"
    done = subprocess.run(["debootstrap", "--variant=minbase", f"--include={','.join(BASE_PACKAGES)}",
                           "bookworm", str(rootfs), debian_mirror()],
                          capture_output=True, text=True, timeout=BUILD_TIMEOUT_S)  # fmt: skip
    assert done.returncode == 0, f"debootstrap failed:\n{done.stdout[-3000:]}\n{done.stderr[-3000:]}"
    # As in python:3.11-slim: pip may install into the system Python; no package lists or .debs.
    (rootfs / "usr/lib/python3.11/EXTERNALLY-MANAGED").unlink(missing_ok=True)
    for cache in ("var/cache/apt/archives", "var/lib/apt/lists"):
        for item in (rootfs / cache).glob("*"):
            if item.is_file():
                item.unlink()
    tar = subprocess.Popen(["tar", "-C", str(rootfs), "-c", "."], stdout=subprocess.PIPE)
    imported = subprocess.run(["podman", "import", "-", BASE_IMAGE], stdin=tar.stdout, env=podman.env,
                              capture_output=True, text=True, timeout=600)  # fmt: skip
    tar.stdout.close()
    assert tar.wait() == 0 and imported.returncode == 0, f"podman import failed: {imported.stderr[-3000:]}"
    shutil.rmtree(rootfs)
    return BASE_IMAGE


def host_pip_settings() -> dict[str, str]:
    """The host's pip settings that matter inside a build: ``find-links`` and ``cert``."""
    listed = subprocess.run([sys.executable, "-m", "pip", "config", "list"], capture_output=True, text=True)
    found: dict[str, str] = {}
    for line in listed.stdout.splitlines():
        key, _, value = line.partition("=")
        name = key.rsplit(".", 1)[-1]
        if name in ("find-links", "cert") and name not in found:
            found[name] = value.strip().strip("'\"")
    return found


def pip_mounts(work: Path) -> list[str]:
    """``podman build -v`` arguments giving the RUN steps the host's pip settings.

    The local wheel folder the host's pip finds torch in (``find-links``; the Dockerfile's
    PyTorch CPU index is not reachable from here), the host's CA bundle (``cert``), and
    ``retries = 1``: each page of the unreachable index then costs one retry, not five.
    Nothing of this is written into the image: build-time mounts only.
    """
    settings = host_pip_settings()
    folder = work / "pip"
    (folder / "wheels").mkdir(parents=True, exist_ok=True)
    lines = ["[global]", "retries = 1"]
    mounts = ["-v", f"{folder}:{PIP_MOUNT}:ro"]
    links = [Path(link.removeprefix("file://")) for link in settings.get("find-links", "").split()]
    local = [link for link in links if link.is_dir()]
    if local:
        lines.append(f"find-links = {PIP_MOUNT}/wheels")
        mounts += ["-v", f"{local[0]}:{PIP_MOUNT}/wheels:ro"]
    if settings.get("cert") and Path(settings["cert"]).is_file():
        shutil.copy(settings["cert"], folder / "ca.crt")
        lines.append(f"cert = {PIP_MOUNT}/ca.crt")
    (folder / "pip.conf").write_text("\n".join(lines) + "\n", encoding="utf-8")
    return mounts


@dataclass(frozen=True)
class Images:
    """The images a test run built (tags), and its folder for build inputs and scratch files."""

    server: str
    trainer: str
    work: Path


@dataclass(frozen=True)
class Built:
    tag: str
    seconds: float  # wall clock of the ``podman build``
    size: int  # bytes, as ``podman image inspect`` reports


def build(podman: Podman, target: str, tag: str, work: Path, dockerfile: Path | None = None) -> Built:
    """``podman build --target TARGET -t TAG`` of the repository on `BASE_IMAGE`."""
    began = time.monotonic()
    done = podman.run(*build_args(target, tag, work, dockerfile), timeout=BUILD_TIMEOUT_S, check=False)
    seconds = time.monotonic() - began
    output = f"{done.stdout[-4000:]}\n{done.stderr[-4000:]}"
    assert done.returncode == 0, f"building {target}: exit {done.returncode}\n{output}"
    size = int(podman.out("image", "inspect", "--format", "{{.Size}}", tag))
    return Built(tag, seconds, size)


def build_args(target: str, tag: str, work: Path, dockerfile: Path | None = None) -> list[str]:
    """The ``podman build`` arguments: docker format (OCI images drop HEALTHCHECK), host network."""
    return ["build", "--format", "docker", "--network", "host", *ULIMITS, *pip_mounts(work),
            "--build-arg", f"PYTHON_IMAGE={BASE_IMAGE}", "--target", target, "-t", tag,
            "-f", str(dockerfile or REPO / "Dockerfile"), str(REPO)]  # fmt: skip
