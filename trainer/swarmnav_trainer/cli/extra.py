"""The trainer's commands without the trainer extra: ``--help`` works, work names the extra.

A ``[server]`` install has every console script, the trainer's too, but not torch,
tensorboard, matplotlib or tqdm. The commands import those only when they need them, and
`needs_trainer_extra` turns the ``ModuleNotFoundError`` of one into a one-line message.
"""

from __future__ import annotations

import functools
import sys
from collections.abc import Callable

#: Top-level modules that only the trainer extra installs.
TRAINER_EXTRA_MODULES = frozenset({"torch", "tensorboard", "matplotlib", "tqdm"})
INSTALL = "pip install 'swarmnav[trainer]'"

Main = Callable[[list[str] | None], int]


def needs_trainer_extra(command: str) -> Callable[[Main], Main]:
    """Decorate ``command``'s ``main``: a trainer-extra module that is not installed prints
    ``COMMAND needs the trainer extra (...): pip install 'swarmnav[trainer]'`` and returns 2."""

    def decorate(main: Main) -> Main:
        @functools.wraps(main)
        def run(argv: list[str] | None = None) -> int:
            try:
                return main(argv)
            except ModuleNotFoundError as error:
                module = (error.name or "").partition(".")[0]
                if module not in TRAINER_EXTRA_MODULES:
                    raise
                print(f"{command} needs the trainer extra ({module} is not installed): {INSTALL}",
                      file=sys.stderr)  # fmt: skip
                return 2

        return run

    return decorate
