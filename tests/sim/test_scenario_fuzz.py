"""Fuzzing the scenario parser with mutations of every built-in scenario.

Keys dropped, duplicated, renamed; values replaced by other types or hostile numbers
(NaN, inf, negative, huge); the YAML text truncated or hit with random bytes. Each
mutant is either refused with a `ScenarioError` naming the file and the field, or
accepted — and then a World builds on it or refuses it with a ValueError/SpawnError.
Never another exception, and never slowly.
"""

from __future__ import annotations

import math
import os
import re
import time
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import yaml
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from swarmnav_server.sim.config import WorldConfig
from swarmnav_server.sim.scenario import (
    MAX_FILE_BYTES,
    Scenario,
    ScenarioError,
    load_scenario,
    parse_scenario,
)
from swarmnav_server.sim.spawning import SpawnError
from swarmnav_server.sim.world import World

REPO = Path(__file__).resolve().parents[2]
FILES = sorted((REPO / "scenarios").glob("*.yaml"))
SCALE = float(os.environ.get("SWARMNAV_FUZZ_SCALE", "1"))
SLOW_S = 10.0  # generous: a 2-core machine shared with other test runs
KEYS = ["name", "description", "arena", "size", "agents", "obstacles", "rect", "polygon",
        "random_obstacles", "count", "keep_clear", "spawn", "kind", "region", "goal_region",
        "depth", "groups", "radius", "uniform", "circle"]  # fmt: skip
NUMBERS = st.one_of(
    st.sampled_from([math.nan, math.inf, -math.inf, -1, 0, 0.5, 1e300, -1e300, 5e-324, 10**30, 2**63]),
    st.integers(-(10**6), 10**6),
    st.floats(),
)
LEAVES = st.one_of(NUMBERS, st.none(), st.booleans(), st.text(max_size=12), st.sampled_from(KEYS))
VALUES = st.recursive(
    LEAVES,
    lambda inner: st.one_of(
        st.lists(inner, max_size=5), st.dictionaries(st.sampled_from(KEYS), inner, max_size=3)
    ),
    max_leaves=10,
)


def fuzz(examples: int) -> settings:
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
def mutated(draw, tree: Any) -> Any:
    """``tree`` (YAML data) after 1 to 4 random edits: drop, duplicate, rename, replace."""
    tree = yaml.safe_load(yaml.safe_dump(tree))  # a fresh copy
    for _ in range(draw(st.integers(1, 4))):
        paths = nodes(tree)
        if not paths:
            return draw(VALUES)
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
            parent[draw(st.one_of(st.sampled_from(KEYS), st.text("abcxyz_", min_size=1, max_size=8)))] = value
        else:
            parent[key] = draw(NUMBERS if op == "number" else VALUES)
    return tree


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
            data[at:at] = draw(
                st.one_of(
                    st.binary(min_size=1, max_size=6),
                    st.sampled_from([b"[", b"{", b": ", b"&a ", b"*a", b"!!python/object "]),
                )
            )
    return bytes(data)


# A field path: "<top level>", or names and indices, any odd key quoted ('a: b')
FIELD = r"""(<top level>|(?:[^\s:'"]|'(?:[^'\\]|\\.)*'|"(?:[^"\\]|\\.)*")+)"""


def check_refusal(error: ScenarioError, source: str) -> None:
    """``"<source>: <field path>: <reason>"``."""
    assert re.match(rf"{re.escape(source)}: {FIELD}: \S", str(error)), str(error)


def check_accepted(scenario: Scenario) -> None:
    """A World builds on an accepted scenario, or says in a ValueError why it cannot."""
    try:
        World(scenario, WorldConfig(), agent_count=min(scenario.agent_count, 40), seed=1).reset()
    except (ValueError, SpawnError):
        pass


def parse(data: Any, source: str = "fuzz") -> None:
    started = time.monotonic()
    try:
        scenario = parse_scenario(data, source)
    except ScenarioError as error:
        check_refusal(error, source)
    else:
        check_accepted(scenario)
    assert time.monotonic() - started < SLOW_S


@pytest.mark.parametrize("path", FILES, ids=[p.stem for p in FILES])
def test_mutated_scenario_data_is_refused_by_field_or_accepted(path):
    original = yaml.safe_load(path.read_text())

    @fuzz(80)
    @given(data=mutated(original))
    def check(data: Any) -> None:
        parse(data)

    check()


@pytest.mark.parametrize("path", FILES, ids=[p.stem for p in FILES])
def test_mangled_scenario_files_are_refused_by_field_or_accepted(path, tmp_path):
    target = tmp_path / path.name

    @fuzz(40)
    @given(data=mangled(path.read_text()))
    def check(data: bytes) -> None:
        target.write_bytes(data)
        try:
            scenario = load_scenario(target)
        except ScenarioError as error:
            check_refusal(error, str(target))
        else:
            check_accepted(scenario)

    check()


def test_random_data_is_refused_by_field_or_accepted():
    @fuzz(100)
    @given(data=VALUES)
    def check(data: Any) -> None:
        parse(data)

    check()


def polygon(count: int, radius: float = 50.0) -> list[list[float]]:
    angles = np.linspace(0, 2 * np.pi, count, endpoint=False)
    return (radius * np.column_stack([np.cos(angles), np.sin(angles)])).tolist()


@pytest.mark.parametrize(
    ("data", "field"),
    [
        ({"obstacles": [{"polygon": [[0, 0]] * 1_000_000}]}, "obstacles[0].polygon"),
        ({"obstacles": [{"polygon": polygon(6_000)}, {"polygon": polygon(6_000, 9)}]},
         "obstacles[1].polygon"),
        ({"obstacles": [{"rect": [0, 0, 1, 1]}] * 100_000}, "obstacles"),
        ({"arena": {"size": 1e300}}, "arena.size"),
        ({"arena": {"size": 10**400}}, "arena.size"),
        ({"agents": 10**12}, "agents"),
        ({"description": "x" * 1_000_000}, "description"),
        ({"random_obstacles": {"count": 10**9, "size": [1, 2]}}, "random_obstacles.count"),
        ({"spawn": {"kind": "groups", "groups": [{"region": [0, 0, 1, 1]}] * 10**5}}, "spawn.groups"),
        ({"spawn": {"kind": "circle", "radius": 1.7e308}}, "spawn.radius"),
    ],
)  # fmt: skip
def test_hostile_sizes_are_refused_quickly(data, field):
    started = time.monotonic()
    with pytest.raises(ScenarioError) as caught:
        parse_scenario({"name": "hostile", **data}, "fuzz")
    assert str(caught.value).startswith(f"fuzz: {field}: ")
    assert time.monotonic() - started < 2.0


HOSTILE_TEXTS = {
    "brackets": ("[" * 100_000, "<top level>"),
    "mappings": ("a: " * 30_000 + "1", "<top level>"),
    "sequences": ("- " * 50_000 + "x", "<top level>"),
    "self-alias": ("&a [*a]", "<top level>"),
    "too-large": ("x" * (MAX_FILE_BYTES + 1), "<top level>"),
    "long-int": ("name: x\nagents: " + "1" * 5000, "<top level>"),  # PyYAML: ValueError
    "bad-bool": ("name: x\nobstacles: !!bool maybe", "<top level>"),  # PyYAML: KeyError
    "bad-date": ("name: x\ndescription: 2001-13-45", "<top level>"),  # PyYAML: ValueError
    "huge-hex-int": ("name: x\nagents: 0x" + "f" * 5000, "agents"),
    "huge-hex-key": ("name: x\n0x" + "f" * 5000 + ": 1", "<top level>"),
    "huge-hex-in-list": ("name: x\nobstacles: [[0x" + "f" * 5000 + "]]", "obstacles[0]"),
}


@pytest.mark.parametrize(("text", "field"), HOSTILE_TEXTS.values(), ids=HOSTILE_TEXTS)
def test_hostile_files_are_refused(text, field, tmp_path):
    path = tmp_path / "hostile.yaml"
    path.write_text(text)
    with pytest.raises(ScenarioError) as caught:
        load_scenario(path)
    message = str(caught.value)
    assert message.startswith(f"{path}: {field}: ") and len(message) < 1000, message
