"""Test folders left out of ``make test``: collected only when the command line names them."""

from __future__ import annotations

from pathlib import Path

import pytest


def ignored_unless_named(collection_path: Path, config: pytest.Config, folder: Path) -> bool | None:
    """For ``pytest_ignore_collect`` in ``folder``'s conftest: True (leave it out) for the
    folder's test files unless the command line names the folder or a file in it."""
    if collection_path.resolve() == folder / "conftest.py" or collection_path.suffix != ".py":
        return None
    start = config.invocation_params.dir
    for arg in config.args:
        path = (start / arg.split("::")[0]).resolve()
        if path == folder or folder in path.parents:
            return None
    return True
