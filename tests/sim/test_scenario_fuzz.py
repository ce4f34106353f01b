"""Fuzzing the scenario parser with mutations of every built-in scenario.

Keys dropped, duplicated, renamed; values replaced by other types or hostile numbers
(NaN, inf, negative, huge); the YAML text truncated or hit with random bytes. Each
mutant is either refused with a `ScenarioError` naming the file and the field, or
accepted — and then a World builds on it or refuses it with a ValueError/SpawnError.
Never another exception, and never slowly.
"""

from __future__ import annotations

import math
import re
import time
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import yaml
from fuzzing import fuzz, mangled, mutated
from hypothesis import given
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
NEW_KEYS = st.one_of(st.sampled_from(KEYS), st.text("abcxyz_", min_size=1, max_size=8))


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
    @given(data=mutated(original, VALUES, NUMBERS, NEW_KEYS))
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
