"""GAE against values computed by hand."""

from __future__ import annotations

import numpy as np
import pytest
from swarmnav_trainer.advantages import gae


def test_gae_matches_hand_computed_values():
    rewards = np.array([[1.0], [2.0], [3.0]], np.float32)
    values = np.array([[0.5], [1.0], [1.5]], np.float32)
    dones = np.array([[False], [True], [False]])
    # t=2: δ = 3 + 0.5·2 - 1.5 = 2.5 → A = 2.5
    # t=1: the trial ended: δ = 2 - 1 = 1, nothing carried → A = 1
    # t=0: δ = 1 + 0.5·1 - 0.5 = 1; A = 1 + 0.5·0.5·1 = 1.25
    advantages, returns = gae(rewards, values, dones, np.array([2.0], np.float32), gamma=0.5, gae_lambda=0.5)
    assert advantages[:, 0] == pytest.approx([1.25, 1.0, 2.5])
    assert returns[:, 0] == pytest.approx([1.75, 2.0, 4.0])


def test_slots_are_independent_and_lambda_one_gives_discounted_returns():
    rng = np.random.default_rng(0)
    rewards = rng.normal(size=(5, 3)).astype(np.float32)
    values = rng.normal(size=(5, 3)).astype(np.float32)
    last = rng.normal(size=3).astype(np.float32)
    dones = np.zeros((5, 3), bool)
    _, returns = gae(rewards, values, dones, last, gamma=0.9, gae_lambda=1.0)
    for slot in range(3):
        expected = last[slot]
        for t in reversed(range(5)):
            expected = rewards[t, slot] + 0.9 * expected
            assert returns[t, slot] == pytest.approx(expected, rel=1e-5)
    alone, _ = gae(rewards[:, :1], values[:, :1], dones[:, :1], last[:1], 0.9, 1.0)
    together, _ = gae(rewards, values, dones, last, 0.9, 1.0)
    assert np.allclose(alone[:, 0], together[:, 0])
