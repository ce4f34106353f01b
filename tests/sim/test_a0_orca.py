"""``a0_mode: orca``: the agents that choose a0 move by ORCA toward their next waypoint."""

from __future__ import annotations

import math

import numpy as np
import pytest
from swarmnav_server.sim.config import ConfigError, RewardConfig, WorldConfig
from swarmnav_server.sim.kinematics import FORWARD, NAVIGATE, STAY, TURN_LEFT, current_velocities
from swarmnav_server.sim.metrics import Outcome
from swarmnav_server.sim.policies import OrcaPolicy
from swarmnav_server.sim.scenario import builtin_scenarios
from swarmnav_server.sim.world import World

NO_R0 = RewardConfig(navigation=0.0)  # a0's r0 is the one reward the ORCA policy (no a0 chosen) lacks


def fresh(scenario: str, agents: int, worlds: int = 1, threads: int = 1, **config) -> World:
    world = World(
        builtin_scenarios()[scenario], WorldConfig(**config), agents, worlds, seed=3, threads=threads
    )
    world.reset()
    return world


@pytest.mark.parametrize(
    "scenario, agents, worlds, threads", [("basic", 40, 1, 1), ("random_obstacle", 20, 3, 2)]
)
def test_every_agent_on_a0_walks_as_the_orca_policy(scenario, agents, worlds, threads):
    """Positions, headings, observations, rewards (r0 set to 0) and trial records agree bit
    for bit, step after step, restarts included; the a0 world's agents stay on their path
    (not deviated), the ORCA policy's count as having left it."""
    hybrid = fresh(scenario, agents, worlds, threads, a0_mode="orca", rewards=NO_R0)
    alone = fresh(scenario, agents, worlds, threads, rewards=NO_R0)
    policy, everyone, ended = OrcaPolicy(), np.full(agents * worlds, NAVIGATE), 0
    for step in range(400):  # at least 150 steps, and until some trials have ended
        if step >= 150 and ended:
            break
        a = hybrid.step(everyone)
        b = alone.step_velocities(policy.velocities(alone))
        np.testing.assert_array_equal(hybrid.positions, alone.positions)
        np.testing.assert_array_equal(hybrid.headings, alone.headings)
        np.testing.assert_array_equal(a.observations, b.observations)
        np.testing.assert_array_equal(a.rewards, b.rewards)
        np.testing.assert_array_equal(a.trials, b.trials)
        ended += len(a.trials)
    assert ended > 0  # restarts were compared too
    assert not hybrid._agents.deviated.any()


def test_a0_pays_r0_with_orca_as_with_the_path():
    world = fresh("basic", 10, a0_mode="orca")
    batch = world.step(np.full(10, NAVIGATE))
    ongoing = np.setdiff1d(np.arange(10), batch.terminal_agents)
    terms = world.config.rewards
    np.testing.assert_allclose(batch.rewards[ongoing], terms.step + terms.navigation, rtol=1e-6)


def place(world: World, starts: list, goals: list) -> None:
    for agent, (start, goal) in enumerate(zip(starts, goals, strict=True)):
        world.place(agent, np.array(start, float), np.array(goal, float))


def run(world: World, actions: np.ndarray, steps: int) -> tuple[float, dict[int, int]]:
    """Step ``actions`` until agent 0's first trial ends: (the smallest centre distance from
    agent 0 to another agent while it ran, each ended agent's first outcome)."""
    outcomes: dict[int, int] = {}
    closest = math.inf
    for _ in range(steps):
        batch = world.step(actions)
        for record in batch.trials:
            outcomes.setdefault(int(record["agent_id"]), int(record["outcome"]))
        if 0 in outcomes:
            break
        p = world.positions[0]
        closest = min(closest, float(np.hypot(*(p[1:] - p[0]).T).min()))
    return closest, outcomes


@pytest.mark.parametrize("offset", [0.0, 0.3])
def test_two_a0_agents_head_on_avoid_each_other(offset):
    starts, goals = [(-15.0, offset), (15.0, 0.0)], [(15.0, 0.0), (-15.0, offset)]
    world = fresh("basic", 2, a0_mode="orca")
    place(world, starts, goals)
    closest, outcomes = run(world, np.full(2, NAVIGATE), 200)
    assert outcomes.get(0) == outcomes.get(1) == Outcome.ARRIVED
    assert closest >= world.config.collision_distance
    path = fresh("basic", 2)  # the same encounter with a0 following the path collides
    place(path, starts, goals)
    assert run(path, np.full(2, NAVIGATE), 200)[1][0] == Outcome.COLLIDED_AGENT


def test_an_a0_agent_goes_around_one_that_stays_taking_all_the_responsibility():
    world = fresh("basic", 2, a0_mode="orca")
    place(world, [(-15.0, 0.0), (0.0, 0.2)], [(15.0, 0.0), (0.0, 10.0)])
    closest, outcomes = run(world, np.array([NAVIGATE, STAY]), 200)
    assert outcomes == {0: Outcome.ARRIVED}
    assert closest >= world.config.collision_distance


def test_the_other_actions_are_unchanged_and_a0_replans_after_them():
    """a1-a5 move as with ``a0_mode: path``; an agent that left its path by a2 replans on a0."""
    actions = np.array([STAY, FORWARD, TURN_LEFT, FORWARD, FORWARD, TURN_LEFT])
    orca, path = fresh("basic", 6, a0_mode="orca"), fresh("basic", 6)
    for _ in range(3):
        orca.step(actions), path.step(actions)
    np.testing.assert_array_equal(orca.positions, path.positions)
    np.testing.assert_array_equal(orca.headings, path.headings)
    assert orca._agents.deviated[1]
    orca.step(np.array([STAY, NAVIGATE, STAY, STAY, STAY, STAY]))
    assert not orca._agents.deviated[1]
    assert orca.waypoint_next[1] >= 1


def test_current_velocities_read_the_last_step_for_a0_and_this_step_for_the_rest():
    headings = np.array([0.0, math.pi / 2, math.pi, 0.3, 0.3, 0.3])
    velocity = np.array([0.5, 1.0, -1.0, 1.0, 1.0, 1.0])
    actions = np.array([NAVIGATE, FORWARD, 5, STAY, TURN_LEFT, 4])  # 5 = a5, 4 = a4
    got = current_velocities(headings, velocity, actions, 0.8)
    np.testing.assert_allclose(got, [[0.5, 0.0], [0.0, 0.8], [0.8, 0.0], [0, 0], [0, 0], [0, 0]], atol=1e-15)


@pytest.mark.parametrize(
    "values, message",
    [
        ({"a0_mode": "rvo"}, r"a0_mode: must be one of \('path', 'orca'\), got 'rvo'"),
        ({"a0_mode": None}, "a0_mode: must be one of"),
        (
            {"a0_mode": "orca", "mask_contact_moves": True},
            "a0_mode: 'orca' cannot be combined with mask_contact",
        ),
    ],
)
def test_bad_a0_modes_are_refused_by_name(values, message):
    with pytest.raises(ConfigError, match=message):
        WorldConfig(**values)
    with pytest.raises(ConfigError, match=message):
        WorldConfig().replace(**values)
