"""A World stepped on several threads gives exactly the results of one thread."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from swarmnav_server.sim.config import WorldConfig
from swarmnav_server.sim.scenario import builtin_scenarios
from swarmnav_server.sim.world import World


@pytest.mark.parametrize(("scenario", "worlds", "threads"), [
    ("random_obstacle", 5, 2), ("random_obstacle", 3, 4), ("basic", 4, 3), ("cross_road", 2, 2),
])  # fmt: skip
def test_parallel_steps_are_bit_identical_to_serial_ones(scenario, worlds, threads):
    config = WorldConfig()
    serial, parallel = (
        World(builtin_scenarios()[scenario], config, agent_count=30, world_count=worlds, seed=5, threads=t)
        for t in (1, threads)
    )
    batches = (serial.reset(), parallel.reset())
    rng = np.random.default_rng(0)
    ended = 0
    for step in range(120):
        # a0 mostly, with bursts of random moves (deviations, then replanning)
        actions = rng.integers(0, 6, 30 * worlds) if step % 4 == 3 else np.zeros(30 * worlds, np.int64)
        batches = (serial.step(actions), parallel.step(actions))
        for field in dataclasses.fields(batches[0]):
            one, other = (getattr(b, field.name) for b in batches)
            assert one.dtype == other.dtype and one.shape == other.shape, (step, field.name)
            assert one.tobytes() == other.tobytes(), (step, field.name)
        ended += len(batches[0].terminal_agents)
    assert ended > 0  # the re-initialisation path ran


@pytest.mark.parametrize("contact", [False, True])
def test_move_masks_are_bit_identical_on_threads(contact):
    config = WorldConfig(mask_blocked_moves=True, mask_contact_moves=contact)
    serial, parallel = (
        World(builtin_scenarios()["four_wall"], config, agent_count=30, world_count=3, seed=2, threads=t)
        for t in (1, 2)
    )
    batches = (serial.reset(), parallel.reset())
    rng = np.random.default_rng(1)
    masked = 0
    for _ in range(150):
        # backward and forward mostly, among the allowed actions
        scores = rng.random((90, 6)) * batches[0].action_mask * np.array([1, 0.1, 3, 0.5, 0.5, 3])
        batches = (serial.step(scores.argmax(1)), parallel.step(scores.argmax(1)))
        assert batches[0].action_mask.tobytes() == batches[1].action_mask.tobytes()
        assert batches[0].observations.tobytes() == batches[1].observations.tobytes()
        masked += int((~batches[0].action_mask).sum())
    assert masked > 0


def test_a_refused_step_changes_no_chunk():
    world = World(builtin_scenarios()["basic"], WorldConfig(), agent_count=10, world_count=4, threads=2)
    world.reset()
    before = world.positions.copy()
    actions = np.zeros(40, np.int64)
    actions[-1] = 9  # bad in the last chunk only
    with pytest.raises(ValueError, match=r"actions\[39\]"):
        world.step(actions)
    assert np.array_equal(world.positions, before)


def test_threads_must_be_positive():
    with pytest.raises(ValueError, match="threads"):
        World(builtin_scenarios()["basic"], WorldConfig(), agent_count=10, threads=0)
