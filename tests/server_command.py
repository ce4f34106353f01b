"""The ``swarmnav-server`` command line that tests start server processes with."""

from __future__ import annotations

import sys
from pathlib import Path


def server_command() -> list[str]:
    """The venv's ``swarmnav-server`` script, or ``python -m`` where it is not installed."""
    script = Path(sys.executable).with_name("swarmnav-server")
    return [str(script)] if script.exists() else [sys.executable, "-m", "swarmnav_server.cli.server"]
