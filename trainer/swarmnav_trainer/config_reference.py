"""The trainer config's reference in Markdown, generated from TrainConfig: every section's
docstring and every key's type, default and doc (``setting(default, doc)`` in config.py).

``swarmnav-train --config-reference`` prints it; docs/training.md holds it between the
`BEGIN` and `END` markers (`with_reference` rewrites that block).
"""

from __future__ import annotations

import argparse
import inspect
import sys
from itertools import groupby
from pathlib import Path
from typing import Any

from .config import field_docs, section_types
from .markdown_blocks import replace_block

BEGIN = "<!-- config-reference:begin -->"
END = "<!-- config-reference:end -->"


def _cell(text: str) -> str:
    return text.replace("|", "\\|")


def markdown_reference() -> str:
    """Every section and key of TrainConfig as Markdown: a heading, the section's doc and a table."""
    types = section_types()
    parts = []
    for section, items in groupby(field_docs(), key=lambda item: item.section):
        rows = [
            f"| `{section}.{item.name}` | {_cell(item.kind)} | `{_cell(item.default)}` | {_cell(item.doc)} |"
            for item in items
        ]
        table = "\n".join(["| key | type | default | what it does |", "|---|---|---|---|", *rows])
        parts.append(f"### `{section}`\n\n{inspect.cleandoc(types[section].__doc__ or '')}\n\n{table}\n")
    return "\n".join(parts)


def with_reference(document: str) -> str:
    """``document`` with the text between its BEGIN and END markers replaced by the reference.

    Raises:
        ValueError: the markers are missing or out of order.
    """
    return replace_block(document, BEGIN, END, markdown_reference())


class PrintReference(argparse.Action):
    """``--config-reference``: print the reference and exit (as argparse's ``version`` action)."""

    def __init__(self, option_strings: list[str], dest: str, **kwargs: Any) -> None:
        super().__init__(option_strings, dest, nargs=0, default=argparse.SUPPRESS, **kwargs)

    def __call__(self, parser: argparse.ArgumentParser, *args: Any) -> None:
        sys.stdout.write(markdown_reference())
        parser.exit()


def main(argv: list[str] | None = None) -> int:
    """``python -m swarmnav_trainer.config_reference FILE``: rewrite FILE's reference block."""
    parser = argparse.ArgumentParser(prog="python -m swarmnav_trainer.config_reference", description=__doc__)
    parser.add_argument("file", type=Path, help="a Markdown file holding the BEGIN and END markers")
    path = parser.parse_args(argv).file
    try:
        path.write_text(with_reference(path.read_text(encoding="utf-8")), encoding="utf-8")
    except (OSError, ValueError) as error:
        print(f"{parser.prog}: {path}: {error}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
