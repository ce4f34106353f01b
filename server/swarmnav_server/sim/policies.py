"""Built-in reference policies: ``navigate`` (always a0) and ``random``."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from .kinematics import NAVIGATE, STAY

Policy = Callable[[np.ndarray, np.ndarray], np.ndarray]
"""A policy maps (observations (A, D), action_mask (A, 6)) to int64 actions (A,)."""

POLICY_NAMES = ("navigate", "random")


def navigate_policy(observations: np.ndarray, action_mask: np.ndarray) -> np.ndarray:
    """a0 for every agent: follow the navmesh path (the paper's pathfinding-only baseline).

    An agent whose a0 is masked (``mask_contact_moves``, or ``mask_a0``) stays put instead.
    """
    return np.where(action_mask[:, NAVIGATE], NAVIGATE, STAY).astype(np.int64)


def random_policy(seed: int = 0) -> Policy:
    """Uniform over each agent's allowed actions."""
    rng = np.random.default_rng(seed)

    def act(observations: np.ndarray, action_mask: np.ndarray) -> np.ndarray:
        scores = rng.random(action_mask.shape) * action_mask
        return scores.argmax(axis=1)

    return act


def make_policy(name: str, seed: int = 0) -> Policy:
    if name == "navigate":
        return navigate_policy
    if name == "random":
        return random_policy(seed)
    raise ValueError(f"policy: unknown policy {name!r} (known: {', '.join(POLICY_NAMES)})")
