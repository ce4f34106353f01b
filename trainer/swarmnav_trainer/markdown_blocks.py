"""Generated blocks in hand-written Markdown: the text between a BEGIN and an END marker."""

from __future__ import annotations


def replace_block(document: str, begin: str, end: str, body: str, tight_end: bool = False) -> str:
    """``document`` with the text between its ``begin`` and ``end`` markers replaced by ``body``:
    a blank line after ``begin`` and one before ``end``, or none before it with ``tight_end``
    (the marker on the line after a table's last row, which ends the table).

    Raises:
        ValueError: the markers are missing or out of order.
    """
    start, stop = document.find(begin), document.find(end)
    if start < 0 or stop < start:
        raise ValueError(f"expected {begin} ... {end} in the document")
    gap = "\n" if tight_end else "\n\n"
    return f"{document[: start + len(begin)]}\n\n{body.rstrip()}{gap}{document[stop:]}"
