"""A test venv of its own (e.g. ``.venv-mlagents/``, ``.venv-rllib/``), built from a pinned
requirements file by this venv's pip, and reused while its stamp matches.

The stamp is the file's hash and this Python's version; a file lock (``<venv>.lock`` beside
it) keeps concurrent test runs from building it twice. The venv gets no pip of its own
(installing one costs more CPU than the packages): ours installs into it, with the pip
config this machine has (its find-links give the local CPU torch wheel).
"""

from __future__ import annotations

import fcntl
import hashlib
import shutil
import subprocess
import sys
from pathlib import Path

STAMP_NAME = ".requirements-stamp"


def wanted_stamp(requirements: Path) -> str:
    digest = hashlib.sha256(requirements.read_bytes())
    digest.update(sys.version.encode())
    return digest.hexdigest()


def build_venv(venv: Path, requirements: Path, *, timeout_s: float) -> Path:
    """The interpreter of ``venv``, built (or rebuilt) from ``requirements`` unless its stamp
    matches. Raises RuntimeError with pip's output when a step fails (nothing is left behind)."""
    python = venv / "bin" / "python"
    stamp = venv / STAMP_NAME
    wanted = wanted_stamp(requirements)
    with venv.with_name(venv.name + ".lock").open("w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        if stamp.exists() and stamp.read_text() == wanted and python.exists():
            return python
        shutil.rmtree(venv, ignore_errors=True)
        pip = [sys.executable, "-m", "pip", "--python", str(python), "--disable-pip-version-check"]
        steps = (
            [sys.executable, "-m", "venv", "--without-pip", str(venv)],
            [*pip, "install", "--quiet", "--only-binary=:all:", "-r", str(requirements)],
        )
        for argv in steps:
            result = subprocess.run(argv, capture_output=True, text=True, timeout=timeout_s)
            if result.returncode != 0:
                shutil.rmtree(venv, ignore_errors=True)
                raise RuntimeError(f"{' '.join(argv)} failed:\n{result.stdout}\n{result.stderr}")
        stamp.write_text(wanted)
    return python
