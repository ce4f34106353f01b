"""Each action's effect, and the compiled kernel against its numpy twin."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from swarmnav_server.sim.kinematics import (
    BACKWARD,
    FORWARD,
    NAVIGATE,
    STAY,
    TURN_LEFT,
    TURN_RIGHT,
    apply_actions,
    apply_actions_reference,
    move_ends,
)

KERNELS = [apply_actions, apply_actions_reference]


TURN = math.radians(1)


def run(kernel, positions, headings, actions, waypoints, count, speed=1.0, turn=TURN):
    a = len(positions)
    state = {
        "positions": np.array(positions, dtype=np.float64).reshape(a, 2),
        "headings": np.array(headings, dtype=np.float64),
        "waypoint_next": np.ones(a, dtype=np.int64),
        "moved": np.zeros(a),
        "velocity": np.zeros(a),
        "deviated": np.zeros(a, dtype=bool),
    }
    kernel(
        state["positions"], state["headings"], np.asarray(actions, dtype=np.int64),
        np.asarray(waypoints, dtype=np.float64), np.asarray(count, dtype=np.int64),
        state["waypoint_next"], speed, turn, state["moved"], state["velocity"], state["deviated"],
    )  # fmt: skip
    return state


def single(kernel, action, heading=0.0, path=((0.0, 0.0), (10.0, 0.0))):
    waypoints = np.zeros((1, 4, 2))
    waypoints[0, : len(path)] = path
    return run(kernel, [[0.0, 0.0]], [heading], [action], waypoints, [len(path)])


@pytest.mark.parametrize("kernel", KERNELS)
def test_navigate_moves_v0_along_path_and_faces_it(kernel):
    s = single(kernel, NAVIGATE, heading=2.0, path=((0, 0), (0, 10)))
    np.testing.assert_allclose(s["positions"][0], [0.0, 1.0], atol=1e-12)
    assert s["headings"][0] == pytest.approx(math.pi / 2)
    assert s["moved"][0] == pytest.approx(1.0)
    assert s["velocity"][0] == pytest.approx(1.0)
    assert not s["deviated"][0]


@pytest.mark.parametrize("kernel", KERNELS)
def test_navigate_turns_at_a_waypoint_within_the_step(kernel):
    s = single(kernel, NAVIGATE, path=((0, 0), (0.25, 0), (0.25, 10)))
    np.testing.assert_allclose(s["positions"][0], [0.25, 0.75], atol=1e-12)
    assert s["headings"][0] == pytest.approx(math.pi / 2)
    assert s["waypoint_next"][0] == 2
    assert s["moved"][0] == pytest.approx(1.0)


@pytest.mark.parametrize("kernel", KERNELS)
def test_navigate_stops_at_the_goal(kernel):
    s = single(kernel, NAVIGATE, path=((0, 0), (0.4, 0)))
    np.testing.assert_allclose(s["positions"][0], [0.4, 0.0], atol=1e-12)
    assert s["moved"][0] == pytest.approx(0.4)
    assert s["waypoint_next"][0] == 2


@pytest.mark.parametrize("kernel", KERNELS)
def test_stay_changes_nothing(kernel):
    s = single(kernel, STAY, heading=0.3)
    np.testing.assert_array_equal(s["positions"][0], [0.0, 0.0])
    assert s["headings"][0] == 0.3
    assert s["moved"][0] == 0.0


@pytest.mark.parametrize("kernel", KERNELS)
@pytest.mark.parametrize(("action", "sign"), [(FORWARD, 1.0), (BACKWARD, -1.0)])
def test_forward_and_backward_move_v0_along_heading(kernel, action, sign):
    s = single(kernel, action, heading=math.pi / 6)
    expected = sign * np.array([math.cos(math.pi / 6), math.sin(math.pi / 6)])
    np.testing.assert_allclose(s["positions"][0], expected, atol=1e-12)
    assert s["headings"][0] == pytest.approx(math.pi / 6)
    assert s["velocity"][0] == pytest.approx(sign)
    assert s["moved"][0] == pytest.approx(1.0)
    assert s["deviated"][0]


@pytest.mark.parametrize("kernel", KERNELS)
@pytest.mark.parametrize(("action", "delta"), [(TURN_LEFT, 1.0), (TURN_RIGHT, -1.0)])
def test_turns_rotate_by_w0_without_moving(kernel, action, delta):
    s = single(kernel, action, heading=0.5)
    assert s["headings"][0] == pytest.approx(0.5 + delta * math.radians(1))
    np.testing.assert_array_equal(s["positions"][0], [0.0, 0.0])
    assert not s["deviated"][0]


@pytest.mark.parametrize("kernel", KERNELS)
def test_heading_wraps_into_minus_pi_pi(kernel):
    s = single(kernel, TURN_LEFT, heading=math.pi - 0.001)
    assert -math.pi <= s["headings"][0] < math.pi
    assert s["headings"][0] == pytest.approx(-math.pi + math.radians(1) - 0.001)


@settings(max_examples=60, deadline=None)
@given(
    seed=st.integers(0, 2**32 - 1),
    agents=st.integers(1, 40),
    speed=st.floats(0.1, 5.0),
    turn=st.floats(0.0, 3.0),
)
def test_compiled_kernel_matches_numpy_reference(seed, agents, speed, turn):
    rng = np.random.default_rng(seed)
    positions = rng.uniform(-50, 50, (agents, 2))
    headings = rng.uniform(-math.pi, math.pi, agents)
    actions = rng.integers(0, 6, agents)
    count = rng.integers(1, 6, agents)
    waypoints = np.cumsum(rng.uniform(-2, 2, (agents, 6, 2)), axis=1) + positions[:, None]
    results = [run(k, positions, headings, actions, waypoints, count, speed, turn) for k in KERNELS]
    for key in results[0]:
        np.testing.assert_allclose(results[0][key], results[1][key], rtol=1e-12, atol=1e-12)


@settings(max_examples=40, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), agents=st.integers(1, 40), speed=st.floats(0.1, 5.0))
def test_move_ends_are_where_each_move_puts_every_agent(seed, agents, speed):
    rng = np.random.default_rng(seed)
    positions = rng.uniform(-50, 50, (agents, 2))
    headings = rng.uniform(-math.pi, math.pi, agents)
    count = rng.integers(1, 6, agents)
    waypoints = np.cumsum(rng.uniform(-2, 2, (agents, 6, 2)), axis=1) + positions[:, None]
    following = np.ones(agents, dtype=np.int64)
    ends = move_ends(positions, headings, waypoints, count, following, speed)
    for m, action in enumerate((NAVIGATE, FORWARD, BACKWARD)):
        moved = run(apply_actions, positions, headings, np.full(agents, action), waypoints, count, speed)
        np.testing.assert_array_equal(ends[:, m], moved["positions"])
    assert following.tolist() == [1] * agents  # the inputs are left as they were
