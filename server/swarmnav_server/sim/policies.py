"""Built-in reference policies: ``navigate`` (always a0), ``random`` and ``orca``."""

from __future__ import annotations

from collections.abc import Callable
from typing import TYPE_CHECKING

import numpy as np

from .kinematics import NAVIGATE, STAY
from .orca import OrcaConfig, orca_velocities, preferred_velocities

if TYPE_CHECKING:
    from .world import StepBatch, World

Policy = Callable[[np.ndarray, np.ndarray], np.ndarray]
"""A policy maps (observations (A, D), action_mask (A, 6)) to int64 actions (A,)."""

POLICY_NAMES = ("navigate", "random", "orca")


class VelocityPolicy:
    """A policy that moves every agent by a velocity it computes from the world's state
    (`World.step_velocities`) instead of choosing actions from observations."""

    def velocities(self, world: World, batch: StepBatch | None = None) -> np.ndarray:
        """(A, 2) velocities, in world units per step, for every agent of ``world``;
        ``batch``: the last step's, for a policy that reads its observations."""
        raise NotImplementedError


AnyPolicy = Policy | VelocityPolicy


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


class OrcaPolicy(VelocityPolicy):
    """ORCA (`orca`) toward each agent's next navmesh waypoint, the path a0 follows.

    Each agent's current velocity is the last step's: its speed along its heading.
    """

    def __init__(self, config: OrcaConfig | None = None) -> None:
        self.config = config or OrcaConfig()

    def velocities(self, world: World, batch: StepBatch | None = None) -> np.ndarray:
        params = self.config.params(world.config)
        positions = world.positions
        flat = positions.reshape(-1, 2)
        heading, speed = world.headings.reshape(-1), world.velocity
        current = np.stack([speed * np.cos(heading), speed * np.sin(heading)], axis=1)
        preferred = preferred_velocities(
            flat, world.goals, world.waypoints, world.waypoint_count, world.waypoint_next, params.max_speed,
            world.trial_steps, params.perturbation,
        )  # fmt: skip
        return orca_velocities(positions, current, preferred, world.static, params)


def make_policy(name: str, seed: int = 0, orca: OrcaConfig | None = None) -> AnyPolicy:
    """The built-in policy ``name``; ``orca`` sets ORCA's parameters."""
    if name == "navigate":
        return navigate_policy
    if name == "random":
        return random_policy(seed)
    if name == "orca":
        return OrcaPolicy(orca)
    raise ValueError(f"policy: unknown policy {name!r} (known: {', '.join(POLICY_NAMES)})")


def step_policy(world: World, policy: AnyPolicy, batch: StepBatch) -> StepBatch:
    """One step of ``world`` under ``policy``, which saw ``batch`` (the last step's)."""
    if isinstance(policy, VelocityPolicy):
        return world.step_velocities(policy.velocities(world, batch))
    return world.step(policy(batch.observations, batch.action_mask))
