"""Shared pieces of the fuzz tests: bounded, repeatable hypothesis settings and random
edits of YAML data trees.

``SWARMNAV_FUZZ_SCALE=20`` multiplies every example count for a longer local run.
"""

from __future__ import annotations

import os
from typing import Any

import yaml
from hypothesis import HealthCheck, settings
from hypothesis import strategies as st

SCALE = float(os.environ.get("SWARMNAV_FUZZ_SCALE", "1"))


def fuzz(examples: int) -> settings:
    """``examples`` × SCALE examples, derandomized, no database, no deadline."""
    return settings(
        max_examples=max(1, int(examples * SCALE)), deadline=None, derandomize=True,
        database=None, suppress_health_check=list(HealthCheck),
    )  # fmt: skip


def nodes(tree: Any, path: tuple = ()) -> list[tuple]:
    """The path (keys and indices) of every node below ``tree``."""
    items = tree.items() if isinstance(tree, dict) else enumerate(tree) if isinstance(tree, list) else ()
    found = []
    for key, child in items:
        found.append((*path, key))
        found.extend(nodes(child, (*path, key)))
    return found


@st.composite
def mutated(
    draw, tree: Any, values: st.SearchStrategy, numbers: st.SearchStrategy, new_keys: st.SearchStrategy
) -> Any:
    """``tree`` (YAML data) after 1 to 4 random edits: drop, duplicate, rename (to a key
    from ``new_keys``), replace (by one of ``values`` or ``numbers``)."""
    tree = yaml.safe_load(yaml.safe_dump(tree))  # a fresh copy
    for _ in range(draw(st.integers(1, 4))):
        paths = nodes(tree)
        if not paths:
            return draw(values)
        *parent_path, key = draw(st.sampled_from(paths))
        parent = tree
        for part in parent_path:
            parent = parent[part]
        op = draw(st.sampled_from(["drop", "duplicate", "rename", "replace", "number"]))
        if op == "drop":
            del parent[key]
        elif op in ("duplicate", "rename") and isinstance(parent, list):
            parent.insert(key, parent[key])
        elif op in ("duplicate", "rename"):  # a mapping: the value under another key too
            value = parent.pop(key) if op == "rename" else parent[key]
            parent[draw(new_keys)] = value
        else:
            parent[key] = draw(numbers if op == "number" else values)
    return tree


#: Fragments that make YAML text interesting: flow starts, anchors, tags, bad UTF-8.
YAML_FRAGMENTS = [b"[", b"{", b": ", b"&a ", b"*a", b"!!python/object ", b"\xff"]


@st.composite
def mangled(draw, text: str) -> bytes:
    """``text`` truncated, a line repeated (a duplicate key), or bytes replaced or inserted."""
    data = bytearray(text.encode())
    for _ in range(draw(st.integers(1, 3))):
        op = draw(st.sampled_from(["truncate", "repeat_line", "replace", "insert"]))
        at = draw(st.integers(0, len(data)))
        if op == "truncate":
            del data[at:]
        elif op == "repeat_line":
            lines = data.split(b"\n")
            line = draw(st.integers(0, len(lines) - 1))
            lines.insert(line, lines[line])
            data = bytearray(b"\n".join(lines))
        elif op == "replace":
            data[at : at + 1] = draw(st.binary(min_size=1, max_size=1))
        else:
            data[at:at] = draw(st.one_of(st.binary(min_size=1, max_size=6), st.sampled_from(YAML_FRAGMENTS)))
    return bytes(data)
