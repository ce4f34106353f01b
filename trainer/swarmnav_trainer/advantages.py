"""Generalised advantage estimation over a step-major rollout of many agents."""

from __future__ import annotations

import numpy as np


def gae(
    rewards: np.ndarray,
    values: np.ndarray,
    dones: np.ndarray,
    last_values: np.ndarray,
    gamma: float,
    gae_lambda: float,
) -> tuple[np.ndarray, np.ndarray]:
    """Advantages and returns, both [T, S].

    Args:
        rewards: [T, S], the reward after action t of slot s (a timeout's bootstrap
            value already folded in, see :class:`~swarmnav_trainer.rollout.Rollout`).
        values: [T, S], V of the observation action t was chosen on.
        dones: [T, S], True where the slot's trial ended after action t: nothing
            after it is bootstrapped.
        last_values: [S], V of each slot's observation after the last action.
    """
    steps = len(rewards)
    advantages = np.zeros_like(rewards, dtype=np.float32)
    running = np.zeros(rewards.shape[1:], dtype=np.float32)
    for t in reversed(range(steps)):
        next_values = last_values if t == steps - 1 else values[t + 1]
        alive = 1.0 - dones[t].astype(np.float32)
        delta = rewards[t] + gamma * next_values * alive - values[t]
        running = delta + gamma * gae_lambda * alive * running
        advantages[t] = running
    return advantages, advantages + values
