"""Observation stacks: newest frame last, trial starts fill every frame."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from swarmnav_trainer.stacking import ObservationStack


def test_a_restart_fills_every_frame_and_a_push_shifts_by_one():
    stack = ObservationStack(rows=2, observation_size=1, depth=3)
    stack.restart(np.array([[1.0], [5.0]]))
    assert stack.current().tolist() == [[1, 1, 1], [5, 5, 5]]
    assert stack.push(np.array([[2.0], [6.0]])).tolist() == [[1, 1, 2], [5, 5, 6]]
    # row 1's trial ended: its new trial's first observation fills its stack
    out = stack.push(np.array([[3.0], [9.0]]), restarted=np.array([False, True]))
    assert out.tolist() == [[1, 2, 3], [9, 9, 9]]


def test_peek_shows_the_next_stack_without_changing_it():
    stack = ObservationStack(rows=3, observation_size=2, depth=2)
    stack.restart(np.arange(6, dtype=np.float32).reshape(3, 2))
    before = stack.current()
    peeked = stack.peek(np.array([2]), np.array([[10.0, 11.0]]))
    assert peeked.tolist() == [[4, 5, 10, 11]]
    assert np.array_equal(stack.current(), before)


@settings(deadline=None)  # no timing assertion: it runs first, beside the kernels' compile
@given(st.integers(1, 4), st.lists(st.floats(-1, 1, width=32), min_size=1, max_size=10))
def test_depth_one_is_the_plain_observation(depth, values):
    stack = ObservationStack(rows=1, observation_size=1, depth=depth)
    stack.restart(np.array([[values[0]]]))
    for value in values:
        out = stack.push(np.array([[value]], np.float32))
        assert out[0, -1] == np.float32(value) and out.shape == (1, depth)


def test_depth_must_be_positive():
    with pytest.raises(ValueError, match="frame_stack"):
        ObservationStack(1, 1, 0)
