"""Build something once per pytest run, however many pytest-xdist workers need it.

Session fixtures run once PER WORKER; `built_once` makes the first worker that asks build
into a folder of the run (under a file lock) and every later one, in any worker, reuse it.
"""

from __future__ import annotations

import fcntl
import json
import os
import shutil
from collections.abc import Callable
from pathlib import Path
from typing import Any

import pytest


def run_dir(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A folder of this pytest run that all of its workers share (its basetemp without xdist)."""
    base = tmp_path_factory.getbasetemp()
    return base.parent if os.environ.get("PYTEST_XDIST_WORKER") else base


def built_once(tmp_path_factory: pytest.TempPathFactory, name: str, build: Callable[[Path], Any]) -> Any:
    """``build(folder)``'s JSON-able result, built once per run in ``folder`` and shared.

    A build that raised leaves no result behind: the next worker to ask builds again (and
    fails, or skips, the same way).
    """
    root = run_dir(tmp_path_factory)
    folder, result = root / name, root / f"{name}.json"
    with (root / f"{name}.lock").open("w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        if result.is_file():
            return json.loads(result.read_text(encoding="utf-8"))
        if folder.exists():  # a build that failed part-way
            shutil.rmtree(folder)
        folder.mkdir()
        value = build(folder)
        result.write_text(json.dumps(value), encoding="utf-8")
        return value
