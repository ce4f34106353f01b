"""Test folders left out of ``make test``: collected only when the command line names them.

Each folder's conftest leaves its files out with `ignored_unless_named`; the root conftest
prints `left_out_lines` at the end of every run that left one out, so that a green
``make test`` never reads as if those tests had run.
"""

from __future__ import annotations

from pathlib import Path

import pytest

TESTS = Path(__file__).resolve().parent
#: Each opt-in folder of tests/ and the command that runs it.
OPT_IN = {"rllib": "make test-rllib", "images": "make test-images"}


def named(config: pytest.Config, folder: Path) -> bool:
    """Whether the command line names ``folder`` or a file in it."""
    start = config.invocation_params.dir
    for arg in config.args:
        path = (start / arg.split("::")[0]).resolve()
        if path == folder or folder in path.parents:
            return True
    return False


def ignored_unless_named(collection_path: Path, config: pytest.Config, folder: Path) -> bool | None:
    """For ``pytest_ignore_collect`` in ``folder``'s conftest: True (leave it out) for the
    folder's test files unless the command line names the folder or a file in it."""
    if collection_path.resolve() == folder / "conftest.py" or collection_path.suffix != ".py":
        return None
    return None if named(config, folder) else True


def left_out_lines(config: pytest.Config) -> list[str]:
    """One line per `OPT_IN` folder that this run's arguments reach but do not name."""
    start = config.invocation_params.dir
    reached = [(start / arg.split("::")[0]).resolve() for arg in config.args]
    return [
        f"NOT RUN: tests/{name} (opt-in; `{command}` or `pytest tests/{name}` runs it)"
        for name, command in OPT_IN.items()
        if not named(config, TESTS / name) and any(p in (TESTS / name).parents for p in reached)
    ]
