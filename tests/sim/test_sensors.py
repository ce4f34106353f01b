"""Range sensors: hand-computed rays, and the compiled kernel against the numpy reference."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays
from swarmnav_server.sim.layout import Layout
from swarmnav_server.sim.sensors import (
    NOTHING,
    STATIC,
    _direction,
    _on_segment,
    cast_rays,
    cast_rays_reference,
    count_seen_agents,
    ray_basis,
)
from swarmnav_server.sim.spatial import StaticIndex

CASTERS = pytest.mark.parametrize("cast", [cast_rays, cast_rays_reference], ids=["numba", "numpy"])
R = 1.0  # agent radius
RANGE = 20.0
WALL = np.array([[5.0, -10.0, 5.0, 10.0]])  # zero-thickness wall at x = 5


def index(*worlds: np.ndarray, half: float = 100.0, cell: float = RANGE + R) -> StaticIndex:
    return StaticIndex.build(list(worlds), np.full(len(worlds), half), cell)


def world(*points: tuple[float, float], headings: list[float] | None = None):
    positions = np.array([points], dtype=np.float64)
    heading = np.zeros((1, len(points))) if headings is None else np.array([headings], float)
    return positions, heading


EMPTY = np.empty((0, 4))


@CASTERS
def test_agent_ahead_is_hit_at_its_surface(cast):
    positions, headings = world((0.0, 0.0), (10.0, 0.0))
    distance, hit = cast(positions, headings, index(EMPTY), R, 45, RANGE)
    assert distance.dtype == np.float32 and hit.dtype == np.int32
    assert distance.shape == hit.shape == (2, 45)
    assert distance[0, 0] == pytest.approx(9.0) and hit[0, 0] == 1
    assert hit[1, 22] == hit[1, 23] == 0  # agent 1 faces +x: agent 0 is behind it
    assert hit[1, 0] == NOTHING and distance[1, 0] == RANGE


@CASTERS
def test_wall_ahead_and_at_45_degrees(cast):
    positions, headings = world((0.0, 0.0))
    distance, hit = cast(positions, headings, index(WALL), R, 8, RANGE)
    assert distance[0, 0] == pytest.approx(5.0) and hit[0, 0] == STATIC
    assert distance[0, 1] == pytest.approx(5.0 * math.sqrt(2.0)) and hit[0, 1] == STATIC
    assert distance[0, 7] == pytest.approx(5.0 * math.sqrt(2.0)) and hit[0, 7] == STATIC
    assert (hit[0, 2:7] == NOTHING).all() and (distance[0, 2:7] == RANGE).all()


@CASTERS
def test_nothing_in_range_and_own_disc_ignored(cast):
    positions, headings = world((0.0, 0.0))
    distance, hit = cast(positions, headings, index(Layout(100.0).segments()), R, 45, RANGE)
    assert (distance == RANGE).all() and (hit == NOTHING).all()


@CASTERS
def test_heading_turns_rays_counter_clockwise(cast):
    positions, headings = world((0.0, 0.0), (0.0, 10.0), headings=[math.pi / 2, 0.0])
    distance, hit = cast(positions, headings, index(EMPTY), R, 4, RANGE)
    assert distance[0, 0] == pytest.approx(9.0) and hit[0, 0] == 1
    positions, headings = world((0.0, 0.0), (0.0, 10.0))
    distance, hit = cast(positions, headings, index(EMPTY), R, 4, RANGE)
    assert hit[0].tolist() == [NOTHING, 1, NOTHING, NOTHING]


@CASTERS
def test_ray_grazing_a_disc(cast):
    positions, headings = world((0.0, 0.0), (10.0, 1.0))
    distance, hit = cast(positions, headings, index(EMPTY), R, 45, RANGE)
    assert distance[0, 0] == pytest.approx(10.0) and hit[0, 0] == 1
    positions, headings = world((0.0, 0.0), (10.0, 1.0 + 1e-6))
    distance, hit = cast(positions, headings, index(EMPTY), R, 45, RANGE)
    assert distance[0, 0] == RANGE and hit[0, 0] == NOTHING


@CASTERS
def test_ray_starting_inside_another_disc_stops_at_once(cast):
    positions, headings = world((0.0, 0.0), (0.5, 0.0))
    distance, hit = cast(positions, headings, index(EMPTY), R, 45, RANGE)
    assert (distance == 0.0).all() and (hit == np.array([[1], [0]])).all()


@CASTERS
def test_other_worlds_are_invisible_and_ids_are_per_world(cast):
    positions = np.array([[[0.0, 0.0], [50.0, 50.0]], [[0.0, 0.0], [10.0, 0.0]]])
    distance, hit = cast(positions, np.zeros((2, 2)), index(EMPTY, EMPTY), R, 45, RANGE)
    assert hit[0, 0] == NOTHING and distance[0, 0] == RANGE
    assert hit[2, 0] == 1 and distance[2, 0] == pytest.approx(9.0)


@CASTERS
def test_border_is_seen(cast):
    positions, headings = world((95.0, 0.0), (0.0, 0.0), headings=[0.0, math.pi / 2])
    distance, hit = cast(positions, headings, index(Layout(100.0).segments()), R, 45, RANGE)
    assert distance[0, 0] == pytest.approx(5.0) and hit[0, 0] == STATIC
    assert distance[1, 0] == RANGE and hit[1, 0] == NOTHING


@CASTERS
def test_nearer_hit_wins(cast):
    positions, headings = world((0.0, 0.0), (3.0, 0.0), (12.0, 0.0))
    distance, hit = cast(positions, headings, index(WALL), R, 45, RANGE)
    assert distance[0, 0] == pytest.approx(2.0) and hit[0, 0] == 1
    assert hit[2, 22] == hit[2, 23] == STATIC  # agent 2 looks back at the wall, not agent 1
    assert hit[1, 0] == STATIC and distance[1, 0] == pytest.approx(2.0)


def test_count_seen_agents():
    hit = np.array([[-1, -2, 3, 3, 0], [-1, -1, -1, -1, -2], [5, -2, 5, 7, 1]], dtype=np.int32)
    counts = count_seen_agents(hit)
    assert counts.dtype == np.int64 and counts.tolist() == [2, 0, 3]


def test_bad_inputs_are_refused():
    positions, headings = world((0.0, 0.0), (3.0, 0.0))
    static = index(EMPTY)
    with pytest.raises(ValueError, match="headings"):
        cast_rays(positions, headings[:, :1], static, R, 45, RANGE)
    with pytest.raises(ValueError, match="static"):
        cast_rays(positions, headings, index(EMPTY, EMPTY), R, 45, RANGE)
    with pytest.raises(IndexError, match="query"):
        cast_rays(positions, headings, static, R, 45, RANGE, query=np.array([2]))
    with pytest.raises(ValueError, match="query"):
        cast_rays(positions, headings, static, R, 45, RANGE, query=np.zeros((1, 1)))


def test_direction_is_accurate_beyond_the_window_pad():
    angles = np.linspace(-math.pi, math.pi, 100_001)
    for length in (1e-3, 1.0, 1e3):
        got = [_direction(length * math.cos(a), length * math.sin(a)) for a in angles[::7]]
        error = np.angle(np.exp(1j * (np.array(got) - angles[::7])))
        assert np.abs(error).max() < 2e-5


def test_on_segment_matches_the_division():
    tiny, big = 5e-324, 1.7e308
    values = [0.0, -0.0, tiny, -tiny, 1e-300, 0.5, 1.0, 1.0 + 2**-52, 1.0 - 2**-53, 3.0, big]
    values += [-v for v in values]
    for num in values:
        for den in values:
            if den != 0.0:
                assert _on_segment(num, den) == (0.0 <= num / den <= 1.0), (num, den)


def dense(shape, elements):
    """float64 arrays with every element drawn (hypothesis otherwise repeats one fill value)."""
    return arrays(np.float64, shape, elements=elements, fill=st.nothing())


@st.composite
def scenes(draw):
    """Random worlds: agents anywhere (some outside the arena), random rectangle obstacles."""
    n_worlds, n_agents = draw(st.integers(1, 3)), draw(st.integers(1, 60))
    half = draw(st.sampled_from([15.0, 40.0]))
    coord = st.floats(-1.2 * half, 1.2 * half, allow_nan=False)
    positions = draw(dense((n_worlds, n_agents, 2), coord))
    headings = draw(dense((n_worlds, n_agents), st.floats(-7.0, 7.0)))
    segments = []
    for _ in range(n_worlds):
        rects = draw(st.lists(st.tuples(coord, coord, st.floats(0, 12), st.floats(0, 12)), max_size=5))
        obstacles = tuple(np.array([[x, y], [x + w, y], [x + w, y + h], [x, y + h]]) for x, y, w, h in rects)
        segments.append(Layout(half, obstacles).segments())
    ray_range = draw(st.sampled_from([3.0, 20.0]))
    radius = draw(st.sampled_from([0.5, 1.0]))
    cell = draw(st.sampled_from([ray_range + radius, 5.0, 60.0]))  # 5 < 20: whole-world scans
    static = StaticIndex.build(segments, np.full(n_worlds, half), cell)
    ray_count = draw(st.sampled_from([1, 8, 45]))
    return positions, headings, static, radius, ray_count, ray_range


def _distance_to(target, q, j, positions, headings, static, radius, ray_count, ray_range):
    """Distance along ray j of flat agent q to `target` (a hit code), by scalar geometry."""
    n_agents = positions.shape[1]
    w, i = divmod(int(q), n_agents)
    px, py = positions[w, i]
    bx, by = ray_basis(ray_count)[j]
    ch, sh = math.cos(headings[w, i]), math.sin(headings[w, i])
    ux, uy = ch * bx - sh * by, sh * bx + ch * by
    if target == NOTHING:
        return ray_range
    if target == STATIC:
        best = math.inf
        for x0, y0, x1, y1 in static.world_segments(w):
            ex, ey, wx, wy = x1 - x0, y1 - y0, x0 - px, y0 - py
            denom = ux * ey - uy * ex
            if denom != 0:
                t, s = (wx * ey - wy * ex) / denom, (wx * uy - wy * ux) / denom
                if t >= 0 and 0 <= s <= 1:
                    best = min(best, t)
        return best
    mx, my = positions[w, target] - (px, py)
    c2 = mx * mx + my * my - radius * radius
    b = mx * ux + my * uy
    if c2 <= 0:
        return 0.0
    return c2 / (b + math.sqrt(b * b - c2)) if b > 0 and b * b >= c2 else math.inf


def assert_rays_agree(got, want, rows, scene):
    """Same distances; the same hit, or another one at the same distance (a tie within 1e-9)."""
    (distance, hit), (want_distance, want_hit) = got, want
    np.testing.assert_allclose(distance, want_distance, rtol=1e-5, atol=1e-6)
    for row, j in zip(*np.nonzero(hit != want_hit), strict=True):
        d_got = _distance_to(hit[row, j], rows[row], j, *scene)
        d_want = _distance_to(want_hit[row, j], rows[row], j, *scene)
        assert abs(d_got - d_want) <= 1e-9 * max(1.0, d_want), (
            f"agent {rows[row]} ray {j}: hit {hit[row, j]} at {d_got}, "
            f"reference {want_hit[row, j]} at {d_want}"
        )


@pytest.mark.parametrize("side", [-1.0, 1.0])
def test_grazing_rays_agree_with_reference(side):
    """Discs tangent to a ray and segments ending on one sit on the edge of a ray window."""
    rng = np.random.default_rng(7)
    count, rays = 300, 45
    headings = np.stack([rng.uniform(-4.0, 4.0, count), np.zeros(count)], axis=1)
    theta = headings[:, 0] + 2.0 * np.pi * rng.integers(0, rays, count) / rays
    far = rng.uniform(2.5, 19.0, count)
    tangent = theta + side * np.arcsin(R / far)
    positions = np.zeros((count, 2, 2))
    positions[:, 1] = far[:, None] * np.stack([np.cos(tangent), np.sin(tangent)], axis=1)
    end = rng.uniform(1.0, 19.0, count)[:, None] * np.stack([np.cos(theta), np.sin(theta)], 1)
    aside = end + 5.0 * side * np.stack([-np.sin(theta - 1.0), np.cos(theta - 1.0)], axis=1)
    static = index(*np.hstack([end, aside])[:, None, :], half=30.0)
    scene = (positions, headings, static, R, rays, RANGE)
    rows = np.arange(2 * count)
    assert_rays_agree(cast_rays(*scene), cast_rays_reference(*scene), rows, scene)


@settings(max_examples=150, deadline=None)
@given(scenes())
def test_compiled_rays_match_reference(scene):
    rows = np.arange(scene[0].shape[0] * scene[0].shape[1])
    assert_rays_agree(cast_rays(*scene), cast_rays_reference(*scene), rows, scene)


@settings(max_examples=60, deadline=None)
@given(scenes(), st.data())
def test_query_returns_the_rows_of_the_full_call(scene, data):
    total = scene[0].shape[0] * scene[0].shape[1]
    query = np.array(data.draw(st.lists(st.integers(0, total - 1), max_size=2 * total)), np.int64)
    full_distance, full_hit = cast_rays(*scene)
    distance, hit = cast_rays(*scene, query=query)
    assert distance.shape == hit.shape == (len(query), scene[4])
    np.testing.assert_array_equal(distance, full_distance[query])
    np.testing.assert_array_equal(hit, full_hit[query])
    assert_rays_agree((distance, hit), cast_rays_reference(*scene, query=query), query, scene)
