"""Start/goal samplers: clearance, separation, trip length, the per-kind rules, determinism."""

from __future__ import annotations

import functools
import math
from pathlib import Path

import numpy as np
import pytest
import shapely
from hypothesis import given, reject, settings
from hypothesis import strategies as st
from shapely.geometry import Polygon
from swarmnav_server.sim.config import WorldConfig
from swarmnav_server.sim.layout import Layout
from swarmnav_server.sim.scenario import Scenario, ScenarioError, load_scenario, parse_scenario
from swarmnav_server.sim.spawning import Spawner, SpawnError

SCENARIOS = Path(__file__).resolve().parents[2] / "scenarios"
CONFIG = WorldConfig()
CLEARANCE = CONFIG.nav_inflation + 0.05
SEPARATION = CONFIG.collision_distance + 0.5
AREA_KINDS = ("basic", "cross_road", "four_wall", "random_obstacle")


@functools.cache
def world(name: str) -> tuple[Scenario, Layout, Spawner]:
    scenario = load_scenario(SCENARIOS / f"{name}.yaml")
    layout = scenario.layout(np.random.default_rng(0), CONFIG)
    return scenario, layout, Spawner(scenario, layout, CONFIG, scenario.agent_count)


def static_clearance(layout: Layout, points: np.ndarray) -> np.ndarray:
    """Exact distance from each point to the nearest obstacle or border (negative inside)."""
    h = layout.half_size
    border = h - np.abs(points).max(axis=1)
    if not layout.obstacles:
        return border
    solid = shapely.union_all([Polygon(v) for v in layout.obstacles])
    spots = shapely.points(points)
    gap = np.where(shapely.contains(solid, spots), -1.0, shapely.distance(solid, spots))
    return np.minimum(border, gap)


def pair_distances(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return np.linalg.norm(a[:, None, :] - b[None, :, :], axis=-1)


def check_guarantees(
    layout: Layout, starts: np.ndarray, goals: np.ndarray, headings: np.ndarray, occupied: np.ndarray
) -> None:
    k = len(starts)
    assert starts.shape == goals.shape == (k, 2) and headings.shape == (k,)
    assert np.all(static_clearance(layout, starts) >= CLEARANCE - 1e-9)
    assert np.all(static_clearance(layout, goals) >= CLEARANCE - 1e-9)
    if len(occupied):
        assert pair_distances(starts, occupied).min() >= SEPARATION
    apart = pair_distances(starts, starts) + np.eye(k) * 1e9
    assert apart.min() >= SEPARATION
    trip = goals - starts
    assert np.all(np.hypot(trip[:, 0], trip[:, 1]) >= CONFIG.min_trip_length)
    np.testing.assert_allclose(headings, np.arctan2(trip[:, 1], trip[:, 0]))


@pytest.mark.parametrize("name", AREA_KINDS)
def test_a_full_reset_places_every_agent(name: str) -> None:
    scenario, layout, spawner = world(name)
    n = scenario.agent_count
    for seed in range(5):
        starts, goals, headings = spawner.sample(np.random.default_rng(seed), np.arange(n), np.empty((0, 2)))
        check_guarantees(layout, starts, goals, headings, np.empty((0, 2)))


@settings(max_examples=60, deadline=None)
@given(
    name=st.sampled_from(AREA_KINDS),
    seed=st.integers(0, 2**32 - 1),
    k=st.integers(1, 5),
    crowd=st.integers(0, 120),
)
def test_reinitialised_agents_keep_clear(name: str, seed: int, k: int, crowd: int) -> None:
    scenario, layout, spawner = world(name)
    rng = np.random.default_rng(seed)
    others = spawner.sample(rng, np.arange(scenario.agent_count), np.empty((0, 2)))[0]
    others = np.vstack([others, rng.uniform(-layout.half_size, layout.half_size, (crowd, 2))])
    slots = rng.choice(scenario.agent_count, size=k, replace=False)
    starts, goals, headings = spawner.sample(rng, slots, others)
    check_guarantees(layout, starts, goals, headings, others)


@settings(max_examples=40, deadline=None)
@given(
    seed=st.integers(0, 2**32 - 1),
    centre=st.tuples(st.floats(-60, 60), st.floats(-60, 60)),
    radius=st.floats(3, 30),
    sides=st.integers(3, 9),
    corner=st.tuples(st.floats(-95, 60), st.floats(-95, 60)),
)
def test_guarantees_hold_around_any_obstacle(
    seed: int, centre: tuple[float, float], radius: float, sides: int, corner: tuple[float, float]
) -> None:
    angles = np.linspace(0, 2 * math.pi, sides, endpoint=False) + seed % 7
    polygon = np.column_stack([np.cos(angles), np.sin(angles)]) * radius + centre
    x, y = corner
    data = {
        "name": "any",
        "agents": 20,
        "obstacles": [{"polygon": polygon.tolist()}],
        "spawn": {"kind": "uniform", "region": [x, y, x + 35, y + 35]},
    }
    try:
        scenario = parse_scenario(data)
    except ScenarioError as error:  # the obstacle leaves too little of the region
        assert "spawn.region: 20 agents cannot fit" in str(error)
        reject()
    layout = scenario.layout(np.random.default_rng(seed), CONFIG)
    spawner = Spawner(scenario, layout, CONFIG, 20)
    rng = np.random.default_rng(seed)
    starts, goals, headings = spawner.sample(rng, np.arange(20), np.empty((0, 2)))
    check_guarantees(layout, starts, goals, headings, np.empty((0, 2)))
    assert np.all((starts >= [x, y]) & (starts <= [x + 35, y + 35]))
    again = spawner.sample(rng, np.arange(3), starts[3:])
    check_guarantees(layout, *again, starts[3:])


@pytest.mark.parametrize("slots", [[4, 1, 7], list(range(12))])  # pooled and rejection paths
def test_same_rng_state_gives_the_same_samples(slots: list[int]) -> None:
    for name in AREA_KINDS:
        occupied = np.array([[0.0, 0.0], [50.0, -20.0]])
        runs = []
        scenario, layout, _ = world(name)
        for seed in (42, 42, 43):
            spawner = Spawner(scenario, layout, CONFIG, scenario.agent_count)
            rng = np.random.default_rng(seed)
            runs.append([spawner.sample(rng, np.array(slots), occupied) for _ in range(3)])
        for calls_a, calls_b in zip(runs[0], runs[1], strict=True):
            for a, b in zip(calls_a, calls_b, strict=True):
                np.testing.assert_array_equal(a, b)
        assert not np.array_equal(runs[0][0][0], runs[2][0][0])


def test_starts_and_goals_spread_over_the_whole_basic_square() -> None:
    _, _, spawner = world("basic")
    rng = np.random.default_rng(0)
    starts = np.vstack([spawner.sample(rng, np.arange(80), np.empty((0, 2)))[0] for _ in range(20)])
    quadrant = (starts[:, 0] > 0) * 2 + (starts[:, 1] > 0)
    assert np.all(np.abs(np.bincount(quadrant, minlength=4) / len(starts) - 0.25) < 0.05)
    assert np.abs(starts).max() > 97


def test_groups_go_from_their_region_to_their_goal_region() -> None:
    _, layout, spawner = world("four_wall")
    rng = np.random.default_rng(5)
    for _ in range(10):
        starts, goals, _ = spawner.sample(rng, np.arange(30), np.empty((0, 2)))
        north_east, south_west = slice(0, 15), slice(15, 30)
        assert np.all((starts[north_east] >= 80) & (goals[north_east] <= -80))
        assert np.all((starts[south_west] <= -80) & (goals[south_west] >= 80))
        assert np.all(np.abs(starts) <= layout.half_size - CLEARANCE)


@pytest.mark.parametrize("name", ["cross_road", "random_obstacle"])
def test_opposite_edges_goals_are_on_the_opposite_edge(name: str) -> None:
    scenario, _, spawner = world(name)
    depth, h = scenario.spawn.depth, scenario.half_size
    rng = np.random.default_rng(9)
    starts, goals, _ = spawner.sample(rng, np.arange(80), np.empty((0, 2)))
    for _ in range(20):
        more = spawner.sample(rng, np.arange(5), np.empty((0, 2)))
        starts, goals = np.vstack([starts, more[0]]), np.vstack([goals, more[1]])

    def near(points: np.ndarray, axis: int, sign: int) -> np.ndarray:
        return sign * points[:, axis] >= h - depth

    edges = [(1, -1), (0, 1), (1, 1), (0, -1)]  # bottom, right, top, left
    used = np.zeros(4, dtype=int)
    matched = np.zeros(len(starts), dtype=bool)
    for e, (axis, sign) in enumerate(edges):
        pair = near(starts, axis, sign) & near(goals, axis, -sign)
        used[e] = pair.sum()
        matched |= pair
    assert matched.all()
    assert np.all(used > 10), used


def test_circle_slots_start_on_the_circle_and_go_to_the_antipode() -> None:
    _, layout, spawner = world("circle_transport")
    slots = np.arange(20)
    starts, goals, headings = spawner.sample(np.random.default_rng(0), slots, np.empty((0, 2)))
    angle = 2 * np.pi * slots / 20
    np.testing.assert_array_equal(starts, 80 * np.column_stack([np.cos(angle), np.sin(angle)]))
    np.testing.assert_array_equal(goals, -starts)
    np.testing.assert_allclose(headings, np.arctan2(-starts[:, 1], -starts[:, 0]))
    check_guarantees(layout, starts, goals, headings, np.empty((0, 2)))
    again = spawner.sample(np.random.default_rng(1), np.array([7]), starts[:7])
    np.testing.assert_array_equal(again[0], starts[7:8])


def test_a_blocked_circle_slot_moves_to_the_nearest_free_point_on_the_circle() -> None:
    _, layout, spawner = world("circle_transport")
    slot_start = np.array([[80.0 * math.cos(2 * math.pi * 3 / 20), 80 * math.sin(2 * math.pi * 3 / 20)]])
    blocker = slot_start * (81.0 / 80.0)
    starts, goals, headings = spawner.sample(np.random.default_rng(0), np.array([3]), blocker)
    np.testing.assert_allclose(np.hypot(*starts[0]), 80.0)
    np.testing.assert_array_equal(goals, -starts)
    gap = np.linalg.norm(starts - blocker)
    assert SEPARATION <= gap <= SEPARATION + 0.1
    check_guarantees(layout, starts, goals, headings, blocker)
    both = spawner.sample(np.random.default_rng(0), np.array([3, 3]), blocker)[0]
    assert np.linalg.norm(both[0] - both[1]) >= SEPARATION
    twice = spawner.sample(np.random.default_rng(0), np.array([5, 5]), np.empty((0, 2)))[0]
    angle = 2 * np.pi * 5 / 20
    np.testing.assert_array_equal(twice[0], 80 * np.array([np.cos(angle), np.sin(angle)]))
    assert np.linalg.norm(twice[0] - twice[1]) >= SEPARATION
    np.testing.assert_allclose(np.hypot(*twice[1]), 80.0)


def test_a_crowded_region_raises_spawn_error() -> None:
    _, _, spawner = world("four_wall")
    grid = np.stack(np.meshgrid(np.arange(79, 101, 2.0), np.arange(79, 101, 2.0)), -1)
    with pytest.raises(SpawnError, match=r"four_wall: no valid start for slots \[0\]"):
        spawner.sample(np.random.default_rng(0), np.array([0]), grid.reshape(-1, 2))


def test_slots_outside_the_world_are_refused() -> None:
    _, _, spawner = world("basic")
    with pytest.raises(ValueError, match=r"slots must be in \[0, 80\)"):
        spawner.sample(np.random.default_rng(0), np.array([80]), np.empty((0, 2)))
    empty = spawner.sample(np.random.default_rng(0), np.array([], dtype=np.int64), np.empty((0, 2)))
    assert [a.shape for a in empty] == [(0, 2), (0, 2), (0,)]


def test_goals_keep_clear_of_an_obstacle_corner_to_the_last_digit() -> None:
    scenario = parse_scenario(
        {
            "name": "corner",
            "agents": 200,
            "obstacles": [{"rect": [0, 0, 10, 10]}],
            "spawn": {"kind": "uniform", "goal_region": [10, 10, 13, 13]},
        }
    )
    layout = scenario.layout(np.random.default_rng(0), CONFIG)
    spawner = Spawner(scenario, layout, CONFIG, 200)
    rng = np.random.default_rng(0)
    goals = np.vstack([spawner.sample(rng, np.arange(200), np.empty((0, 2)))[1] for _ in range(50)])
    gap = static_clearance(layout, goals)
    assert gap.min() >= CLEARANCE - 1e-9
    assert gap.min() < CLEARANCE + 0.01, "the goals reach the edge of the allowed area"
