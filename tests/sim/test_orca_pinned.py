"""`OrcaConfig.pinned_responsibility`: an agent whose program is infeasible (its velocity
comes from the 3-D fallback, which keeps the static edges hard) does not reciprocate, so
its neighbours take all of the avoidance toward it."""

from __future__ import annotations

import math

import numpy as np
import pytest
from swarmnav_server.sim import orca, orca_reference
from swarmnav_server.sim.config import RewardConfig, WorldConfig
from swarmnav_server.sim.kinematics import NAVIGATE
from swarmnav_server.sim.orca import OrcaConfig
from swarmnav_server.sim.policies import OrcaPolicy
from swarmnav_server.sim.scenario import builtin_scenarios
from swarmnav_server.sim.world import World

ON, OFF = OrcaConfig(pinned_responsibility=True), OrcaConfig(pinned_responsibility=False)


def fresh(scenario: str, agents: int, worlds: int = 1, **config) -> World:
    world = World(builtin_scenarios()[scenario], WorldConfig(**config), agents, worlds, seed=1)
    world.reset()
    return world


def corner_squeeze(config: OrcaConfig, kernel=orca.orca_velocities) -> tuple[float, np.ndarray]:
    """A stands in a corner of `basic`'s arena; B walks at it along the diagonal at v0,
    C just behind B on a slightly steeper line, both keeping their velocities as preferred:
    (the closest centre distance, the end positions)."""
    world = fresh("basic", 3)
    params = config.params(world.config)
    corner = np.full(2, -100.0 + 1.15)  # 0.05 outside A's ORCA disc from both walls
    diagonal, slant = (
        np.array([math.cos(math.pi / 4), math.sin(math.pi / 4)]),
        np.array([math.cos(1.0), math.sin(1.0)]),
    )
    positions = np.array([[corner, corner + 5.0 * diagonal, corner + 5.0 * diagonal + 2.6 * slant]])
    velocities = np.array([[0.0, 0.0], -diagonal, -slant])
    preferred = velocities.copy()
    closest = math.inf
    for _ in range(40):
        velocities = kernel(positions, velocities, preferred, world.static, params)
        positions[0] += velocities
        gaps = positions[0][:, None] - positions[0][None]
        distance = np.hypot(gaps[..., 0], gaps[..., 1])
        closest = min(closest, distance[np.triu_indices(3, 1)].min())
    return closest, positions


def test_a_neighbour_squeezed_onto_a_pinned_agent_collides_without_the_option_not_with_it():
    without, _ = corner_squeeze(OFF)
    with_, positions = corner_squeeze(ON)
    assert without < 2.0  # a contact: centres closer than 2r
    assert with_ >= 2.0
    assert positions[0].min() > -100.0 + 1.0  # nobody pushed into a wall


def test_the_option_is_deterministic_and_the_twins_agree_on_it():
    closest, positions = corner_squeeze(ON)
    again, positions_again = corner_squeeze(ON)
    assert again == closest
    np.testing.assert_array_equal(positions_again, positions)
    twin, twin_positions = corner_squeeze(ON, orca_reference.orca_velocities)
    np.testing.assert_allclose(twin_positions, positions, atol=1e-9)


def current(world: World) -> np.ndarray:
    heading, speed = world.headings.reshape(-1), world.velocity
    return np.stack([speed * np.cos(heading), speed * np.sin(heading)], axis=1)


@pytest.mark.parametrize("scenario, agents, arena", [("random_obstacle", 80, None), ("basic", 60, 40.0)])
def test_the_compiled_kernel_matches_its_twin_with_the_option(scenario, agents, arena):
    """Crowds where agents get pinned (the option changes some velocities), with a few
    agents inactive (`orca_velocities_of`, as a0_mode: orca calls it)."""
    chosen = builtin_scenarios()[scenario]
    world = World(
        chosen.with_arena_size(arena) if arena else chosen, agent_count=agents, world_count=2, seed=1
    )
    world.reset()
    policy, changed = OrcaPolicy(ON), 0
    active = np.arange(2 * agents) % 7 != 3
    for step in range(30):
        if step % 10 == 9:
            params = ON.params(world.config)
            flat = world.positions.reshape(-1, 2)
            preferred = orca.preferred_velocities(
                flat, world.goals, world.waypoints, world.waypoint_count, world.waypoint_next, 1.0,
                world.trial_steps, params.perturbation,
            )  # fmt: skip
            state = (world.positions, current(world), preferred, world.static, params)
            for mask in (None, active):
                compiled = (
                    orca.orca_velocities(*state) if mask is None else orca.orca_velocities_of(*state, mask)
                )
                np.testing.assert_allclose(compiled, orca_reference.orca_velocities(*state, mask), atol=1e-9)
            off = orca.orca_velocities(*state[:-1], OFF.params(world.config))
            changed += int((np.abs(orca.orca_velocities(*state) - off).max(axis=1) > 0).sum())
        world.step_velocities(policy.velocities(world))
    assert changed > 0


def test_a0_mode_orca_uses_the_option_as_the_orca_policy_does():
    """The world's a0 kernel gets `OrcaConfig`'s default, and with every agent on a0 walks
    as the `orca` policy with that default, bit for bit, among obstacles where agents get
    pinned; the policy with the option flipped walks otherwise."""
    default = OrcaConfig()
    no_r0 = RewardConfig(navigation=0.0)
    hybrid = fresh("random_obstacle", 80, a0_mode="orca", rewards=no_r0)
    alone, flipped = fresh("random_obstacle", 80, rewards=no_r0), fresh("random_obstacle", 80, rewards=no_r0)
    (params,) = hybrid._extra_args[next(iter(hybrid._extra_args))]
    assert params.pinned_responsibility == default.pinned_responsibility
    other = OrcaConfig(pinned_responsibility=not default.pinned_responsibility)
    everyone, differs = np.full(80, NAVIGATE), False
    for _ in range(60):
        hybrid.step(everyone)
        alone.step_velocities(OrcaPolicy(default).velocities(alone))
        flipped.step_velocities(OrcaPolicy(other).velocities(flipped))
        np.testing.assert_array_equal(hybrid.positions, alone.positions)
        differs = differs or not np.array_equal(flipped.positions, alone.positions)
    assert differs


@pytest.mark.parametrize("bad", [1, 0, "yes", None, 1.0])
def test_a_bad_value_is_refused_by_name(bad):
    with pytest.raises(ValueError, match="orca.pinned_responsibility"):
        OrcaConfig(pinned_responsibility=bad)
