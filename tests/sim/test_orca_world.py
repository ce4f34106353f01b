"""`World.step_velocities`: agents moved by given velocities under the discrete step's rules."""

from __future__ import annotations

import math

import numpy as np
import pytest
from swarmnav_server.sim.config import WorldConfig
from swarmnav_server.sim.kinematics import NAVIGATE
from swarmnav_server.sim.policies import OrcaPolicy
from swarmnav_server.sim.scenario import builtin_scenarios
from swarmnav_server.sim.world import World


def fresh(scenario: str = "basic", agents: int = 6, worlds: int = 1, threads: int = 1, **config) -> World:
    chosen = builtin_scenarios()[scenario]
    world = World(chosen, WorldConfig(**config), agents, worlds, seed=4, threads=threads)
    world.reset()
    return world


@pytest.mark.parametrize(
    "velocities, message",
    [
        (np.zeros((5, 2)), r"velocities: expected shape \(6, 2\)"),
        (np.zeros(12), r"velocities: expected shape"),
        (np.array([[0.0, 0.0]] * 5 + [[np.nan, 0.0]]), r"velocities\[5\]: .* is not finite"),
        (np.array([[0.0, 0.0]] * 3 + [[np.inf, 0.0]] * 3), r"velocities\[3\]"),
        (np.array([["a", "b"]] * 6), "velocities: expected a number dtype"),
    ],
)
def test_bad_velocities_are_refused_by_name_and_change_nothing(velocities, message):
    world, twin = fresh(), fresh()
    with pytest.raises(ValueError, match=message):
        world.step_velocities(velocities)
    np.testing.assert_array_equal(world.positions, twin.positions)
    moves = np.full((6, 2), 0.5)
    a, b = world.step_velocities(moves), twin.step_velocities(moves)
    np.testing.assert_array_equal(a.observations, b.observations)


def test_a_velocity_step_clips_to_v0_faces_the_motion_and_earns_no_r0():
    world = fresh(speed=0.5)
    before, headings = world.positions[0].copy(), world.headings[0].copy()
    moves = np.zeros((6, 2))
    moves[0] = 3.0, 4.0  # |v| = 5: clipped to 0.5
    moves[1] = 0.0, -0.2
    batch = world.step_velocities(moves)
    np.testing.assert_allclose(world.positions[0, 0] - before[0], [0.3, 0.4])
    np.testing.assert_allclose(world.positions[0, 1] - before[1], [0.0, -0.2])
    assert world.headings[0, 0] == pytest.approx(math.atan2(4, 3))
    assert world.headings[0, 1] == pytest.approx(-math.pi / 2)
    np.testing.assert_array_equal(world.positions[0, 2:], before[2:])  # zero velocity: stays
    np.testing.assert_array_equal(world.headings[0, 2:], headings[2:])
    np.testing.assert_allclose(world.velocity[:3], [0.5, 0.2, 0.0])
    ongoing = np.setdiff1d(np.arange(6), batch.terminal_agents)
    np.testing.assert_allclose(batch.rewards[ongoing], world.config.rewards.step)


def test_velocity_steps_repeat_bit_for_bit_on_any_thread_count():
    serial, parallel = fresh("random_obstacle", 30, 3), fresh("random_obstacle", 30, 3, threads=2)
    policy = OrcaPolicy()
    for _ in range(60):
        a = serial.step_velocities(policy.velocities(serial))
        b = parallel.step_velocities(policy.velocities(parallel))
        np.testing.assert_array_equal(a.observations, b.observations)
        np.testing.assert_array_equal(a.rewards, b.rewards)
        np.testing.assert_array_equal(a.trials, b.trials)
    np.testing.assert_array_equal(serial.positions, parallel.positions)


def test_the_next_waypoint_advances_within_v0_and_a0_replans_after_velocity_moves():
    world = fresh("four_wall", 30)
    agent = int(np.flatnonzero(world.waypoint_count > 2)[0])
    first = world.waypoints[agent, 1].copy()
    for _ in range(400):
        if world.waypoint_next[agent] > 1:
            break
        moves = np.zeros((30, 2))
        moves[agent] = first - world.positions.reshape(-1, 2)[agent]
        world.step_velocities(moves)
    reached = int(world.waypoint_next[agent])
    assert reached >= 2
    passed = world.waypoints[agent, 1:reached] - world.positions.reshape(-1, 2)[agent]
    assert (np.hypot(passed[:, 0], passed[:, 1]) <= world.config.speed).all()
    ahead = world.waypoints[agent, reached] - world.positions.reshape(-1, 2)[agent]
    assert np.hypot(*ahead) > world.config.speed
    assert world._agents.deviated[agent]
    world.step(np.full(30, NAVIGATE))  # a0 after velocity moves: replanned from where it stands
    assert not world._agents.deviated[agent]
