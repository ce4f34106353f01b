"""World semantics: outcomes, re-initialisation, rewards, determinism, bad input."""

from __future__ import annotations

import numpy as np
import pytest
from swarmnav_server.sim.collisions import blocked_moves_reference, contact_moves_reference
from swarmnav_server.sim.config import WorldConfig
from swarmnav_server.sim.kinematics import BACKWARD, FORWARD, NAVIGATE, STAY
from swarmnav_server.sim.metrics import Outcome, extra_distance
from swarmnav_server.sim.observation import observation_size
from swarmnav_server.sim.scenario import builtin_scenarios
from swarmnav_server.sim.spatial import StaticIndex
from swarmnav_server.sim.world import World

REWARDS = WorldConfig().rewards


@pytest.fixture(scope="module")
def basic():
    return builtin_scenarios()["basic"]


def make(basic, agents, **config):
    world = World(basic, WorldConfig.from_dict(config), agent_count=agents, seed=7)
    return world, world.reset()


def test_reset_gives_every_agent_a_decision(basic):
    world, batch = make(basic, 12)
    assert batch.decision_agents.tolist() == list(range(12))
    assert batch.observations.shape == (12, observation_size(world.config))
    assert batch.observations.dtype == np.float32
    assert batch.action_mask.shape == (12, 6) and batch.action_mask.all()
    assert len(batch.terminal_agents) == 0
    assert np.isfinite(batch.observations).all()


def test_navigate_reaches_the_goal_and_is_reinitialised(basic):
    world, _ = make(basic, 1)
    world.place(0, (0.0, 0.0), (30.0, 0.0))
    steps = 0
    while steps < 40:
        batch = world.step(np.array([NAVIGATE]))
        steps += 1
        if len(batch.terminal_agents):
            break
    assert batch.outcomes.tolist() == [Outcome.ARRIVED]
    assert steps == 29  # after 29 steps of v0 = 1 the centre is 1 from the goal
    trial = batch.trials[0]
    assert trial["step_count"] == 29
    assert trial["travelled_distance"] == pytest.approx(29.0)
    assert trial["shortest_length"] == pytest.approx(29.0)  # to the arrival circle
    assert extra_distance(batch.trials)[0] == pytest.approx(0.0, abs=1e-9)
    assert batch.terminal_rewards[0] == pytest.approx(REWARDS.step + REWARDS.navigation + REWARDS.arrival)
    assert not batch.interrupted[0]
    # re-initialised at once: in both lists, a fresh trial with zero reward
    assert 0 in batch.decision_agents and batch.rewards[0] == 0.0
    assert not np.allclose(world.goals[0], (30.0, 0.0))
    assert world.trial_steps[0] == 0


def test_two_agents_meeting_head_on_both_collide(basic):
    world, _ = make(basic, 2)
    world.place(0, (0.0, 0.0), (50.0, 0.0))
    world.place(1, (3.0, 0.0), (-50.0, 0.0))
    batch = world.step(np.array([NAVIGATE, NAVIGATE]))
    assert sorted(batch.terminal_agents.tolist()) == [0, 1]
    assert batch.outcomes.tolist() == [Outcome.COLLIDED_AGENT] * 2
    expected = REWARDS.step + REWARDS.navigation + REWARDS.collision
    np.testing.assert_allclose(batch.terminal_rewards, expected, rtol=1e-6)
    # the final observation shows the other agent right ahead, 1 - r = 0 away
    ray_distance = batch.terminal_observations[0, : world.config.ray_count]
    ray_type = batch.terminal_observations[0, world.config.ray_count : 2 * world.config.ray_count]
    assert ray_distance[0] == pytest.approx(0.0, abs=1e-6) and ray_type[0] == 1.0


def test_touching_the_border_is_a_static_collision(basic):
    world, _ = make(basic, 1)
    world.place(0, (98.5, 0.0), (0.0, 50.0), heading=0.0)
    batch = world.step(np.array([FORWARD]))
    assert batch.outcomes.tolist() == [Outcome.COLLIDED_STATIC]


def test_timeout_is_interrupted(basic):
    world, _ = make(basic, 1, max_trial_steps=3)
    world.place(0, (0.0, 0.0), (30.0, 0.0))
    for _ in range(2):
        assert len(world.step(np.array([STAY])).terminal_agents) == 0
    batch = world.step(np.array([STAY]))
    assert batch.outcomes.tolist() == [Outcome.TIMEOUT]
    assert batch.interrupted.tolist() == [True]
    assert batch.trials[0]["step_count"] == 3
    assert batch.terminal_rewards[0] == pytest.approx(REWARDS.step)


def test_reward_terms_are_configurable(basic):
    world, _ = make(basic, 2, rewards={"navigation": 0.5, "step": -0.25, "arrival": 1, "collision": -1})
    world.place(0, (0.0, 0.0), (50.0, 0.0))
    world.place(1, (0.0, 20.0), (50.0, 20.0))
    batch = world.step(np.array([NAVIGATE, STAY]))
    np.testing.assert_allclose(batch.rewards, [0.25, -0.25])


def test_crowding_term_applies_within_d_safe_plus_two_moves(basic):
    # d_safe 2 + 2 x speed 1 = 4, centre to centre, after the step's moves.
    world, _ = make(basic, 4, rewards={"crowding": -0.01, "step": 0.0, "navigation": 0.0})
    world.place(0, (0.0, 0.0), (0.0, 50.0), heading=np.pi / 2)
    world.place(1, (3.9, 0.0), (3.9, 50.0), heading=np.pi / 2)  # 3.9 from agent 0
    world.place(2, (40.0, 0.0), (40.0, 50.0), heading=np.pi / 2)
    world.place(3, (44.1, 0.0), (44.1, 50.0), heading=np.pi / 2)  # 4.1 from agent 2
    batch = world.step(np.full(4, STAY))
    np.testing.assert_allclose(batch.rewards, [-0.01, -0.01, 0.0, 0.0])
    batch = world.step(np.array([STAY, STAY, STAY, BACKWARD]))  # agent 3 has not moved closer
    np.testing.assert_allclose(batch.rewards, [-0.01, -0.01, 0.0, 0.0])


def test_crowding_term_is_off_by_default(basic):
    world, _ = make(basic, 2)
    world.place(0, (0.0, 0.0), (0.0, 50.0))
    world.place(1, (2.5, 0.0), (2.5, 50.0))
    batch = world.step(np.full(2, STAY))
    np.testing.assert_allclose(batch.rewards, [REWARDS.step] * 2)


def test_pure_rl_masks_a0(basic):
    world, batch = make(basic, 3, mask_a0=True)
    assert not batch.action_mask[:, NAVIGATE].any() and batch.action_mask[:, 1:].all()
    with pytest.raises(ValueError, match=r"actions\[1\]: action 0"):
        world.step(np.array([1, 0, 1]))


def test_blocked_moves_are_masked_every_step_and_never_collide():
    scenario = builtin_scenarios()["four_wall"]
    world = World(scenario, WorldConfig(mask_blocked_moves=True), agent_count=30, world_count=2, seed=3)
    batch = world.reset()
    static = StaticIndex.build([w.segments() for w in world.layouts], np.full(2, 100.0), 21.0)
    rng = np.random.default_rng(0)
    masked = 0
    for _ in range(400):
        blocked = blocked_moves_reference(world.positions, world.headings, static, 1.0, 1.0).reshape(-1, 2)
        assert batch.action_mask[:, [FORWARD, BACKWARD]].tolist() == (~blocked).tolist()
        assert batch.action_mask[:, [NAVIGATE, STAY, 3, 4]].all()
        assert not batch.action_mask.flags.writeable
        masked += int(blocked.sum())
        # backward and forward mostly, among the allowed actions: never into a wall
        scores = rng.random((60, 6)) * batch.action_mask * np.array([1, 0.1, 3, 0.5, 0.5, 3])
        batch = world.step(scores.argmax(1))
        assert Outcome.COLLIDED_STATIC not in batch.outcomes
    assert masked > 100


def test_a_masked_move_is_refused_and_changes_nothing(basic):
    world, _ = make(basic, 2, mask_blocked_moves=True)
    twin, _ = make(basic, 2, mask_blocked_moves=True)
    for w in (world, twin):
        w.place(0, (0.0, 98.5), (0.0, 0.0), heading=-np.pi / 2)  # its back to the border
        w.place(1, (0.0, 0.0), (50.0, 0.0))
        batch = w.step(np.array([STAY, STAY]))
    assert batch.action_mask[0].tolist() == [True, True, True, True, True, False]
    assert batch.action_mask[1].all()
    with pytest.raises(ValueError, match=r"actions\[0\]: action 5 \(backward\) is masked .*static obstacle"):
        world.step(np.array([BACKWARD, NAVIGATE]))
    good = np.array([FORWARD, NAVIGATE])
    np.testing.assert_array_equal(world.step(good).observations, twin.step(good).observations)


def _moves_first(rng: np.random.Generator, mask: np.ndarray) -> np.ndarray:
    """Random allowed actions, mostly a0, a2 and a5 (the moves that can meet another agent)."""
    return (rng.random(mask.shape) * mask * np.array([4, 0.1, 2, 0.3, 0.3, 2])).argmax(1)


@pytest.mark.parametrize("name", ["basic", "cross_road", "random_obstacle"])
def test_contact_moves_are_masked_every_step_and_agents_never_collide(name):
    scenario = builtin_scenarios()[name]
    config = WorldConfig(mask_contact_moves=True, turn_unit="radians")
    world = World(scenario, config, agent_count=60, world_count=2, seed=5)
    batch = world.reset()
    rng = np.random.default_rng(1)
    masked = collisions = 0
    for _ in range(250):
        ends = world._move_ends().reshape(2, 60, 3, 2)
        contact = contact_moves_reference(world.positions, ends, 2.0, 1.0).reshape(-1, 3)
        assert batch.action_mask[:, [NAVIGATE, FORWARD, BACKWARD]].tolist() == (~contact).tolist()
        assert batch.action_mask[:, [STAY, 3, 4]].all()
        masked += int(contact.sum())
        batch = world.step(_moves_first(rng, batch.action_mask))
        collisions += int((batch.outcomes == Outcome.COLLIDED_AGENT).sum())
    assert masked > 100
    assert collisions == 0


def test_without_the_contact_mask_the_same_walk_collides():
    scenario = builtin_scenarios()["cross_road"]
    world = World(scenario, WorldConfig(turn_unit="radians"), agent_count=60, world_count=2, seed=5)
    batch = world.reset()
    rng = np.random.default_rng(1)
    collisions = 0
    for _ in range(250):
        batch = world.step(_moves_first(rng, batch.action_mask))
        collisions += int((batch.outcomes == Outcome.COLLIDED_AGENT).sum())
    assert collisions > 10


def test_move_ends_are_where_the_step_puts_agents_even_after_a_deviation():
    scenario = builtin_scenarios()["random_obstacle"]
    world = World(scenario, WorldConfig(mask_contact_moves=True), agent_count=40, seed=2)
    batch = world.reset()
    rng = np.random.default_rng(3)
    checked = deviated = 0
    for step in range(120):
        mask = batch.action_mask
        if step % 2:  # every agent that may takes one move, the same for all
            move = (NAVIGATE, FORWARD, BACKWARD)[step // 2 % 3]
            ends = world._move_ends()[:, (NAVIGATE, FORWARD, BACKWARD).index(move)]
            deviated += int(world._agents.deviated.sum()) if move == NAVIGATE else 0
            actions = np.where(mask[:, move], move, STAY)
            batch = world.step(actions)
            kept = np.setdiff1d(np.flatnonzero(actions == move), batch.terminal_agents)
            np.testing.assert_array_equal(world._agents.positions[kept], ends[kept])
            checked += len(kept)
        else:
            batch = world.step(_moves_first(rng, mask))
    assert checked > 1000 and deviated > 20


class _PlansAgain(World):
    """A world whose replans ignore the paths its contact mask planned."""

    def _replan(self, agents: np.ndarray) -> None:
        self._planned = {}
        super()._replan(agents)


def test_the_contact_mask_plans_each_deviated_agent_once_a_step_and_replans_reuse_it():
    scenario = builtin_scenarios()["random_obstacle"]
    config = WorldConfig(mask_contact_moves=True, turn_unit="radians")
    worlds = [kind(scenario, config, agent_count=40, world_count=2, seed=4) for kind in (World, _PlansAgain)]
    planned = [0, 0]
    for i, world in enumerate(worlds):
        plans = world._plans

        def counted(agents: np.ndarray, i: int = i, plans=plans):
            planned[i] += len(agents)
            return plans(agents)

        world._plans = counted
    batches = [world.reset() for world in worlds]
    rng = np.random.default_rng(8)
    deviated = int(worlds[0]._agents.deviated.sum())  # planned by each mask: after reset, after each step
    replanned = 0
    for _ in range(150):
        actions = _moves_first(rng, batches[0].action_mask)
        replanned += int((worlds[0]._agents.deviated & (actions == NAVIGATE)).sum())
        batches = [world.step(actions) for world in worlds]
        deviated += int(worlds[0]._agents.deviated.sum())
        np.testing.assert_array_equal(batches[0].observations, batches[1].observations)
        np.testing.assert_array_equal(batches[0].action_mask, batches[1].action_mask)
    np.testing.assert_array_equal(worlds[0].waypoints, worlds[1].waypoints)
    assert replanned > 50
    assert planned[0] == deviated and planned[1] == deviated + replanned


def test_a_move_masked_for_contact_is_refused_and_changes_nothing(basic):
    world, _ = make(basic, 2, mask_contact_moves=True)
    twin, _ = make(basic, 2, mask_contact_moves=True)
    for w in (world, twin):
        w.place(0, (0.0, 0.0), (50.0, 0.0), heading=0.0)  # 2.5 short of agent 1, facing it
        w.place(1, (2.5, 0.0), (2.5, 50.0), heading=np.pi / 2)
        batch = w.step(np.array([STAY, STAY]))
    assert batch.action_mask[0].tolist() == [False, True, False, True, True, True]
    assert batch.action_mask[1].tolist() == [True, True, True, True, True, True]
    refusal = r"actions\[0\]: action 0 \(navigate\) is masked .*mask_contact_moves"
    with pytest.raises(ValueError, match=refusal):
        world.step(np.array([NAVIGATE, STAY]))
    good = np.array([BACKWARD, NAVIGATE])
    np.testing.assert_array_equal(world.step(good).observations, twin.step(good).observations)


def test_without_the_option_no_move_is_masked(basic):
    world, _ = make(basic, 1)
    world.place(0, (0.0, 98.5), (0.0, 0.0), heading=-np.pi / 2)
    batch = world.step(np.array([STAY]))
    assert batch.action_mask.all()
    assert world.step(np.array([BACKWARD])).outcomes.tolist() == [Outcome.COLLIDED_STATIC]


@pytest.mark.parametrize(
    ("actions", "message"),
    [
        (np.zeros(3, dtype=np.int64), r"actions: expected shape \(4,\)"),
        (np.zeros(4, dtype=np.float32), "integer dtype"),
        (np.array([0, 6, 0, 0]), r"actions\[1\]: 6 is not in \[0, 6\)"),
        (np.array([0, 0, -1, 0]), r"actions\[2\]"),
    ],
)
def test_bad_actions_are_refused_and_change_nothing(basic, actions, message):
    world, _ = make(basic, 4)
    twin, _ = make(basic, 4)
    with pytest.raises(ValueError, match=message):
        world.step(actions)
    good = np.array([0, 1, 2, 3])
    np.testing.assert_array_equal(world.step(good).observations, twin.step(good).observations)


def test_same_seed_and_actions_give_bit_identical_observations():
    scenario = builtin_scenarios()["random_obstacle"]
    runs = []
    for _ in range(2):
        world = World(scenario, WorldConfig(), agent_count=30, world_count=2, seed=11)
        rng = np.random.default_rng(3)
        frames = [world.reset().observations]
        for _ in range(150):
            frames.append(world.step(rng.integers(0, 6, 60)).observations)
        runs.append(np.stack(frames))
    assert runs[0].tobytes() == runs[1].tobytes()
    other = World(scenario, WorldConfig(), agent_count=30, world_count=2, seed=12).reset()
    assert other.observations.tobytes() != runs[0][0].tobytes()


def test_worlds_are_independent(basic):
    world = World(basic, WorldConfig(), agent_count=2, world_count=2, seed=0)
    world.reset()
    for w in range(2):
        world.place(2 * w, (0.0, 0.0), (50.0, 0.0))
        world.place(2 * w + 1, (0.0, 30.0), (50.0, 30.0))
    # world 1's agent 2 sits where world 0's agent 0 is: no cross-world contact
    batch = world.step(np.zeros(4, dtype=np.int64))
    assert len(batch.terminal_agents) == 0


def test_navigate_policy_mostly_arrives_in_the_basic_scenario(basic):
    world, batch = make(basic, 20)
    outcomes = []
    for _ in range(1500):
        batch = world.step(np.zeros(20, dtype=np.int64))
        outcomes += batch.outcomes.tolist()
    assert len(outcomes) > 150
    assert outcomes.count(Outcome.ARRIVED) / len(outcomes) > 0.5  # the rest collide head-on
    assert Outcome.COLLIDED_STATIC not in outcomes  # a0 never leaves the navmesh


@pytest.mark.parametrize(("name", "agents"), [("random_obstacle", 10), ("four_wall", 6), ("cross_road", 10)])
def test_navigate_never_touches_a_static_obstacle(name, agents):
    """a0 follows navmesh paths, which keep clear of obstacles even where they turn at
    several waypoints in one step (the sweep must not cut the corner)."""
    world = World(builtin_scenarios()[name], WorldConfig(), agent_count=agents, seed=3)
    world.reset()
    outcomes = []
    for _ in range(1500):
        outcomes += world.step(np.zeros(agents, dtype=np.int64)).outcomes.tolist()
    assert Outcome.ARRIVED in outcomes
    assert Outcome.COLLIDED_STATIC not in outcomes


def test_heading_faces_the_goal_at_start(basic):
    world, _ = make(basic, 5)
    delta = world.goals - world.positions.reshape(-1, 2)
    np.testing.assert_allclose(
        np.cos(world.headings.reshape(-1) - np.arctan2(delta[:, 1], delta[:, 0])), 1.0, atol=1e-9
    )
    assert np.isfinite(world.shortest).all() and (world.shortest > 0).all()


@pytest.mark.parametrize("name", ["random_obstacle", "cross_road", "four_wall", "circle_transport"])
def test_reinitialised_trials_keep_the_spawn_guarantees(name):
    """Re-initialisation (the compiled pooled path, or the sampler for circles) places a
    new start clear of every other agent, in free space, with a reachable goal."""
    scenario = builtin_scenarios()[name]
    world = World(scenario, WorldConfig(), agent_count=scenario.agent_count, seed=5)
    world.reset()
    cfg, checked = world.config, 0
    for _ in range(400):
        batch = world.step(np.zeros(world.agent_count, dtype=np.int64))
        for a in batch.terminal_agents.tolist():
            start, goal = world.positions[0, a], world.goals[a]
            others = np.delete(world.positions[0], a, axis=0)
            assert np.hypot(*(others - start).T).min() >= cfg.collision_distance + 0.5 - 1e-9
            navmesh = world._navmeshes[0]
            assert (navmesh.locate(np.array([start, goal])) >= 0).all()
            path = world.waypoints[a, : world.waypoint_count[a]]
            np.testing.assert_array_equal(path[0], start)
            np.testing.assert_array_equal(path[-1], goal)
            assert world.shortest[a] + cfg.arrival_radius >= cfg.min_trip_length
            assert world.trial_steps[a] == 0 and world.travelled[a] == 0.0
            checked += 1
    assert checked > 20
