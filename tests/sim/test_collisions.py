"""Contact detection: hand-made cases, and the compiled kernels against the numpy references."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays
from swarmnav_server.sim.collisions import (
    agent_contacts,
    agent_contacts_reference,
    blocked_moves,
    blocked_moves_reference,
    contact_moves,
    contact_moves_reference,
    static_contacts,
    static_contacts_reference,
)
from swarmnav_server.sim.layout import Layout
from swarmnav_server.sim.spatial import StaticIndex

R = 1.0
AGENT = pytest.mark.parametrize(
    "contacts", [agent_contacts, agent_contacts_reference], ids=["numba", "numpy"]
)
STATIC = pytest.mark.parametrize(
    "contacts", [static_contacts, static_contacts_reference], ids=["numba", "numpy"]
)
THIN_WALL = np.array([[0.0, -10.0, 0.0, 10.0]])  # zero thickness, at x = 0


def index(*worlds: np.ndarray, half: float = 100.0, cell: float = 21.0) -> StaticIndex:
    return StaticIndex.build(list(worlds), np.full(len(worlds), half), cell)


@AGENT
def test_agents_closer_than_the_collision_distance(contacts):
    positions = np.array([[[0.0, 0.0], [1.9, 0.0], [10.0, 0.0], [12.0, 0.0]]])
    assert contacts(positions, 2.0).tolist() == [[True, True, False, False]]


@AGENT
def test_agents_of_other_worlds_never_touch(contacts):
    positions = np.array([[[0.0, 0.0], [50.0, 0.0]], [[0.5, 0.0], [-50.0, 0.0]]])
    assert not contacts(positions, 2.0).any()


@AGENT
def test_agents_on_the_same_spot_touch(contacts):
    positions = np.array([[[3.0, 4.0], [3.0, 4.0]]])
    assert contacts(positions, 2.0).all()


@STATIC
def test_fast_agent_cannot_tunnel_through_a_thin_wall(contacts):
    previous, positions = np.array([[[-3.0, 0.0]]]), np.array([[[3.0, 0.0]]])
    assert contacts(previous, positions, index(THIN_WALL), R).tolist() == [[True]]
    assert contacts(positions, positions, index(THIN_WALL), R).tolist() == [[False]]


@STATIC
def test_contact_means_closer_than_the_radius(contacts):
    previous = np.array([[[5.0, -3.0], [0.999, 50.0], [1.0, 50.0]]])
    positions = np.array([[[5.0, 3.0], [0.999, 51.0], [1.0, 51.0]]])
    static = index(np.array([[0.0, -10.0, 0.0, 60.0]]))
    assert contacts(previous, positions, static, R).tolist() == [[False, True, False]]


@STATIC
def test_border_and_obstacle_edges_are_static(contacts):
    square = np.array([[10.0, 10.0], [20.0, 10.0], [20.0, 20.0], [10.0, 20.0]])
    static = index(Layout(100.0, (square,)).segments())
    previous = np.array([[[99.5, 0.0], [0.0, 0.0], [15.0, 8.0], [15.0, 15.0]]])
    assert contacts(previous, previous, static, R).tolist() == [[True, False, False, False]]
    positions = previous + [[[0.0, 0.0], [0.0, 0.0], [0.0, 2.5], [0.0, 0.0]]]
    assert contacts(previous, positions, static, R).tolist() == [[True, False, True, False]]


@pytest.mark.parametrize("blocked", [blocked_moves, blocked_moves_reference], ids=["numba", "numpy"])
def test_a_move_is_blocked_when_it_would_sweep_into_a_wall(blocked):
    # The thin wall at x = 0; agents facing +x at x = -1.8 (forward blocked), at x = 1.8
    # (backward blocked), at x = -10 (neither), and facing +y at x = -1.5 (neither: the
    # move runs along the wall, 1.5 > r from it).
    positions = np.array([[[-1.8, 0.0], [1.8, 0.0], [-10.0, 0.0], [-1.5, 0.0]]])
    headings = np.array([[0.0, 0.0, 0.0, np.pi / 2]])
    got = blocked(positions, headings, index(THIN_WALL), R, 1.0)
    assert got.tolist() == [[[True, False], [False, True], [False, False], [False, False]]]


@pytest.mark.parametrize("contact", [contact_moves, contact_moves_reference], ids=["numba", "numpy"])
def test_a_move_is_masked_when_it_heads_toward_an_agent_and_ends_within_reach(contact):
    # Agent 0 at the origin, agent 1 at x = 3.5; d_safe 2 and speed 1 make the reach 3.
    # Agent 0's moves end at x = 1 (toward 1, 2.5 from it: masked), at x = -1 (away: never
    # masked) and at y = 1 (sideways, no component toward 1: allowed). Agent 1's moves
    # end at x = 2.5 (toward 0, 2.5 from it: masked), at
    # x = 4.5 (away) and at x = 3.5, y = 1 (sideways).
    positions = np.array([[[0.0, 0.0], [3.5, 0.0]]])
    ends = np.array([[
        [[1.0, 0.0], [-1.0, 0.0], [0.0, 1.0]],
        [[2.5, 0.0], [4.5, 0.0], [3.5, 1.0]],
    ]])  # fmt: skip
    assert contact(positions, ends, 2.0, 1.0).tolist() == [[[True, False, False], [True, False, False]]]
    far = positions + [[[0.0, 0.0], [4.5, 0.0]]]  # 8 apart: ends 7 away, beyond the reach
    assert not contact(far, ends + [[[[0.0, 0.0]], [[4.5, 0.0]]]], 2.0, 1.0).any()


def test_bad_inputs_are_refused():
    positions = np.zeros((1, 2, 2))
    with pytest.raises(ValueError, match="positions"):
        agent_contacts(np.zeros((2, 2)), 2.0)
    with pytest.raises(ValueError, match="previous"):
        static_contacts(positions[:, :1], positions, index(THIN_WALL), R)
    with pytest.raises(ValueError, match="static"):
        static_contacts(positions, positions, index(THIN_WALL, THIN_WALL), R)
    with pytest.raises(ValueError, match="headings"):
        blocked_moves(positions, np.zeros((1, 3)), index(THIN_WALL), R, 1.0)
    with pytest.raises(ValueError, match="ends"):
        contact_moves(positions, np.zeros((1, 3, 3, 2)), 2.0, 1.0)


def dense(shape, elements):
    """float64 arrays with every element drawn (hypothesis otherwise repeats one fill value)."""
    return arrays(np.float64, shape, elements=elements, fill=st.nothing())


@st.composite
def motions(draw):
    """Random worlds with random rectangles; agents anywhere, steps short and long."""
    n_worlds, n_agents = draw(st.integers(1, 3)), draw(st.integers(1, 60))
    half = draw(st.sampled_from([15.0, 40.0]))
    coord = st.floats(-1.2 * half, 1.2 * half, allow_nan=False)
    previous = draw(dense((n_worlds, n_agents, 2), coord))
    step = draw(st.sampled_from([0.0, 1.0, 30.0]))  # 30 outreaches a cell: whole-world scans
    moves = draw(dense((n_worlds, n_agents, 2), st.floats(-1, 1)))
    segments = []
    for _ in range(n_worlds):
        rects = draw(st.lists(st.tuples(coord, coord, st.floats(0, 12), st.floats(0, 12)), max_size=5))
        obstacles = tuple(np.array([[x, y], [x + w, y], [x + w, y + h], [x, y + h]]) for x, y, w, h in rects)
        segments.append(Layout(half, obstacles).segments())
    cell = draw(st.sampled_from([2.0, 21.0, 60.0]))
    radius = draw(st.sampled_from([0.5, 1.0, 3.0]))
    static = StaticIndex.build(segments, np.full(n_worlds, half), cell)
    return previous, previous + step * moves, static, radius


@settings(max_examples=150, deadline=None)
@given(motions())
def test_compiled_static_contacts_match_reference(motion):
    np.testing.assert_array_equal(static_contacts(*motion), static_contacts_reference(*motion))


@settings(max_examples=150, deadline=None)
@given(motions(), st.sampled_from([0.5, 2.0, 7.0]))
def test_compiled_agent_contacts_match_reference(motion, distance):
    positions = motion[1]
    np.testing.assert_array_equal(
        agent_contacts(positions, distance), agent_contacts_reference(positions, distance)
    )


@settings(max_examples=100, deadline=None)
@given(motions(), st.sampled_from([0.5, 1.0, 6.0]))
def test_compiled_blocked_moves_match_reference(motion, speed):
    positions, moved, static, radius = motion
    headings = np.arctan2(moved[..., 1] - positions[..., 1], moved[..., 0] - positions[..., 0])
    np.testing.assert_array_equal(
        blocked_moves(positions, headings, static, radius, speed),
        blocked_moves_reference(positions, headings, static, radius, speed),
    )


@settings(max_examples=100, deadline=None)
@given(motions(), st.sampled_from([0.5, 2.0, 5.0]), st.sampled_from([0.5, 1.0, 4.0]))
def test_compiled_contact_moves_match_reference(motion, distance, speed):
    positions, moved, _, _ = motion
    rng = np.random.default_rng(int(abs(positions).sum() * 1000) % 2**32)
    angles = rng.uniform(-np.pi, np.pi, positions.shape[:2] + (3,))
    lengths = rng.uniform(0, speed, angles.shape) * rng.integers(0, 2, angles.shape)  # some stay put
    ends = positions[:, :, None] + lengths[..., None] * np.stack([np.cos(angles), np.sin(angles)], -1)
    expected = contact_moves_reference(positions, ends, distance, speed)
    np.testing.assert_array_equal(contact_moves(positions, ends, distance, speed), expected)
