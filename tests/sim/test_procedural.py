"""Procedural maps: the guarantees of every draw, refusals, determinism, worlds on them."""

from __future__ import annotations

import copy
import math
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import shapely
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from shapely.geometry import Polygon, box
from swarmnav_server.sim.config import WorldConfig
from swarmnav_server.sim.navmesh import NavMesh
from swarmnav_server.sim.procedural import KINDS, door_floor
from swarmnav_server.sim.scenario import (
    MAX_FILL,
    Scenario,
    ScenarioError,
    clear_space,
    load_scenario,
    parse_scenario,
    spawn_clearance,
)
from swarmnav_server.sim.spawning import Spawner
from swarmnav_server.sim.world import World

REPO = Path(__file__).resolve().parents[2]
CONFIG = WorldConfig()
# 60 wide: a 2 x 2 grid of cells at most (lane 6, cells at least 24)
TINY: dict[str, Any] = {
    "name": "tiny",
    "arena": {"size": 60},
    "agents": 8,
    "procedural": {
        "density": [0.2, 1.0],
        "cell_size": [24, 27],
        "door_width": [5, 6],
        "corridor_width": [6, 9],
        "pillar_size": [2, 5],
    },
}


def tiny(**procedural: Any) -> dict[str, Any]:
    data = copy.deepcopy(TINY)
    data["procedural"].update(procedural)
    return data


def only(kind: str) -> dict[str, Any]:
    return tiny(kinds={kind: 1})


def check_layout(scenario: Scenario, seed: int, agents: int) -> int:
    """Draw one layout and check every promise; returns its obstacle count."""
    layout = scenario.layout(np.random.default_rng(seed), CONFIG, agents)
    arena = box(*scenario.arena_rect)
    for vertices in layout.obstacles:
        shape = Polygon(vertices)
        assert shape.is_valid and shape.exterior.is_ccw and arena.covers(shape)
    clear = clear_space(layout, spawn_clearance(CONFIG))
    pieces = [p for p in shapely.get_parts(clear) if p.area > 1e-9]
    assert len(pieces) == 1, f"seed {seed}: free space in {len(pieces)} pieces"
    scenario.check_fit(layout, CONFIG, agents)
    # Every start and goal the spawner draws is connected on the navmesh.
    spawner = Spawner(scenario, layout, CONFIG, agents)
    starts, goals, _ = spawner.sample(np.random.default_rng(seed), np.arange(agents), np.zeros((0, 2)))
    navmesh = NavMesh.build(layout, CONFIG.nav_inflation)
    assert np.isfinite(navmesh.plan_paths(starts, goals)[2]).all()
    return len(layout.obstacles)


def test_the_shipped_file_mixes_every_kind() -> None:
    scenario = load_scenario(REPO / "scenarios" / "procedural.yaml")
    spec = scenario.procedural
    assert spec is not None and scenario.redraws_layout and not scenario.obstacles
    assert spec.kinds == (1.0,) * len(KINDS) and spec.door_width[0] >= door_floor(CONFIG)
    for seed in range(3):
        assert check_layout(scenario, seed, scenario.agent_count) > 0


@pytest.mark.parametrize("kind", KINDS)
def test_each_kind_alone_draws_connected_maps(kind: str) -> None:
    scenario = parse_scenario(only(kind))
    counts = [check_layout(scenario, seed, 8) for seed in range(4)]
    assert (max(counts) == 0) == (kind == "open")


@settings(max_examples=30, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    seed=st.integers(0, 2**32 - 1),
    weights=st.lists(st.integers(0, 3), min_size=len(KINDS), max_size=len(KINDS)).filter(any),
    density=st.floats(0.0, 1.0),
    agents=st.integers(1, 60),
)
def test_every_draw_keeps_the_guarantees(seed: int, weights: list[int], density: float, agents: int) -> None:
    data = tiny(kinds=dict(zip(KINDS, weights, strict=True)), density=[density, 1.0])
    check_layout(parse_scenario(data), seed, agents)


def test_a_crowded_world_gets_a_thinner_map_and_one_too_crowded_is_refused() -> None:
    scenario = parse_scenario(tiny(kinds={"pillars": 1, "rooms": 1}, density=[1.0, 1.0]))
    h = scenario.half_size - spawn_clearance(CONFIG)
    most = math.floor(MAX_FILL * (2 * h) ** 2 / (math.pi * (CONFIG.collision_distance / 2) ** 2))
    sparse = [check_layout(scenario, seed, most - 5) for seed in range(3)]
    full = [check_layout(scenario, seed, 8) for seed in range(3)]
    assert sum(sparse) < sum(full)
    with pytest.raises(ScenarioError, match=r"<inline>: spawn\.region: \d+ agents cannot fit"):
        scenario.layout(np.random.default_rng(0), CONFIG, most + 5)


def test_the_same_seed_draws_the_same_maps_and_each_reset_a_new_one() -> None:
    scenario = parse_scenario(tiny())

    def maps(seed: int) -> list[list[np.ndarray]]:
        world = World(scenario, CONFIG, agent_count=4, world_count=2, seed=seed)
        world.reset()
        return [list(layout.obstacles) for layout in world.layouts]

    def same(a: list[np.ndarray], b: list[np.ndarray]) -> bool:
        return len(a) == len(b) and all(np.array_equal(p, q) for p, q in zip(a, b, strict=True))

    first, again, other = maps(3), maps(3), maps(4)
    assert all(same(a, b) for a, b in zip(first, again, strict=True))
    assert not same(first[0], first[1])  # the two worlds of one reset differ
    assert not same(first[0], other[0])


def test_a_world_steps_on_procedural_maps_with_every_spawn_kind() -> None:
    spawns = [
        {"kind": "uniform"},
        {"kind": "opposite_edges", "depth": 5},
        {"kind": "groups", "groups": [{"region": [-28, -28, -18, 28], "goal_region": [18, -28, 28, 28]}]},
        {"kind": "circle", "radius": 20},
    ]
    for spawn in spawns:
        scenario = parse_scenario({**tiny(), "spawn": spawn})
        world = World(scenario, CONFIG, agent_count=6, world_count=2, seed=1)
        batch = world.reset()
        for _ in range(30):
            batch = world.step(np.zeros(len(batch.decision_agents), dtype=np.int64))
        assert np.isfinite(world.positions).all()
        assert world.layouts[0] is not world.layouts[1]


REFUSALS = [
    ({"shape": 1}, "procedural.shape", "unknown key"),
    ({"kinds": {"caves": 1}}, "procedural.kinds.caves", "unknown key"),
    ({"kinds": {"rooms": -1}}, "procedural.kinds.rooms", ">= 0"),
    ({"kinds": {"rooms": 0}}, "procedural.kinds", "at least one kind"),
    ({"kinds": [1, 2]}, "procedural.kinds", "mapping"),
    ({"density": [0.5, 1.5]}, r"procedural.density\[1\]", "at most 1"),
    ({"density": [-0.1, 0.5]}, r"procedural.density\[0\]", ">= 0"),
    ({"density": [0.8, 0.2]}, "procedural.density", "min <= max"),
    ({"density": 0.5}, "procedural.density", "must be a list"),
    ({"door_width": [3, 6]}, "procedural.door_width", "no room for an agent"),
    ({"door_width": [5, True]}, r"procedural.door_width\[1\]", "must be a number"),
    ({"corridor_width": [4, 9]}, "procedural.corridor_width", "door_width's largest"),
    ({"cell_size": [10, 27]}, "procedural.cell_size", "cannot hold a room"),
    ({"cell_size": [24, 80]}, "procedural.cell_size", "larger than the arena"),
    ({"pillar_size": [2, 20]}, "procedural.pillar_size", "larger than the smallest cell"),
    ({"pillar_size": [0, 2]}, r"procedural.pillar_size\[0\]", "> 0"),
]


@pytest.mark.parametrize(("change", "field", "reason"), REFUSALS)
def test_bad_keys_are_refused_naming_the_field(change: dict[str, Any], field: str, reason: str) -> None:
    with pytest.raises(ScenarioError, match=rf"^<inline>: {field}: .*{reason}"):
        parse_scenario(tiny(**change))


@pytest.mark.parametrize(
    ("extra", "reason"),
    [
        ({"obstacles": [{"rect": [0, 0, 1, 1]}]}, "cannot be combined with obstacles"),
        ({"random_obstacles": {"count": 1, "size": [1, 2]}}, "cannot be combined with random_obstacles"),
        ({"procedural": 3}, "must be a mapping"),
    ],
)
def test_procedural_maps_stand_alone(extra: dict[str, Any], reason: str) -> None:
    with pytest.raises(ScenarioError, match=rf"^<inline>: procedural: {reason}"):
        parse_scenario({**tiny(), **extra})


def test_a_world_whose_agents_need_wider_doors_is_refused() -> None:
    scenario = parse_scenario(tiny())
    wide = WorldConfig(nav_margin=0.5)  # floor 2 x 1.5 + 2 = 5 ... still fits [5, 6]
    World(scenario, wide, agent_count=4).reset()
    wider = WorldConfig(nav_margin=1.0)  # floor 6
    with pytest.raises(ScenarioError, match=r"^<inline>: procedural\.door_width: .*no room for an agent"):
        World(scenario, wider, agent_count=4).reset()


GARBAGE = st.lists(st.one_of(st.floats(-5, 100), st.integers(-5, 100), st.booleans(), st.none()), max_size=3)


def span(low: float, high: float) -> st.SearchStrategy[Any]:
    """Mostly sorted pairs in [low, high] (many valid), sometimes anything."""
    pairs = st.lists(st.floats(low, high), min_size=2, max_size=2).map(sorted)
    return st.one_of(pairs, pairs, pairs, GARBAGE)


FIELDS = {
    "kinds": st.one_of(
        st.dictionaries(st.sampled_from(KINDS), st.integers(0, 3), min_size=2),
        st.dictionaries(st.sampled_from([*KINDS, "caves"]), st.one_of(st.integers(-1, 3), st.floats())),
    ),
    "density": span(0.0, 1.0),
    "cell_size": span(20.0, 60.0),
    "door_width": span(3.0, 9.0),
    "corridor_width": span(4.0, 16.0),
    "pillar_size": span(0.5, 20.0),
}


@settings(max_examples=60, deadline=None)
@given(change=st.fixed_dictionaries({}, optional=FIELDS), seed=st.integers(0, 1000))
def test_any_procedural_mapping_is_refused_naming_a_field_or_draws_good_maps(
    change: dict[str, Any], seed: int
) -> None:
    try:
        scenario = parse_scenario(tiny(**change))
    except ScenarioError as error:
        assert str(error).startswith("<inline>: procedural"), str(error)
        return
    check_layout(scenario, seed, 8)
