"""ORCA: the linear program's cases, two-agent encounters at small steps, and the compiled
kernel against its plain-numpy twin on crowded worlds with obstacles."""

from __future__ import annotations

import math

import numpy as np
import pytest
from swarmnav_server.sim import orca, orca_reference
from swarmnav_server.sim.config import WorldConfig
from swarmnav_server.sim.evaluation import evaluate
from swarmnav_server.sim.metrics import Outcome
from swarmnav_server.sim.orca import OrcaConfig
from swarmnav_server.sim.policies import OrcaPolicy, make_policy, navigate_policy
from swarmnav_server.sim.scenario import builtin_scenarios
from swarmnav_server.sim.world import World

TWINS = (orca.linear_program, orca_reference.linear_program)


def line(px: float, py: float, dx: float, dy: float) -> list[float]:
    """A half-plane: velocities left of the line through (px, py) along (dx, dy)."""
    norm = math.hypot(dx, dy)
    return [px, py, dx / norm, dy / norm]


def solve_both(lines: list[list[float]], preferred: tuple[float, float], radius: float, obstacles: int = 0):
    """The program's answer; both twins must give it."""
    rows = np.array(lines, dtype=np.float64).reshape(-1, 4)
    compiled, reference = (program(rows, np.array(preferred), radius, obstacles) for program in TWINS)
    np.testing.assert_allclose(compiled, reference, atol=1e-12)
    return compiled


# ----------------------------------------------------------------- the linear program


def test_without_lines_the_preferred_velocity_is_kept_or_clipped_to_the_disc():
    np.testing.assert_allclose(solve_both([], (0.3, -0.4), 1.0), [0.3, -0.4])
    np.testing.assert_allclose(solve_both([], (3.0, 4.0), 1.0), [0.6, 0.8])


def test_a_feasible_program_projects_onto_the_violated_line():
    x_at_most_half = line(0.5, 0.0, 0.0, 1.0)  # left of "up" through x = 0.5: x <= 0.5
    np.testing.assert_allclose(solve_both([x_at_most_half], (1.0, 0.2), 2.0), [0.5, 0.2])
    y_at_most_half = line(0.0, 0.5, -1.0, 0.0)
    np.testing.assert_allclose(solve_both([x_at_most_half, y_at_most_half], (1.0, 1.0), 2.0), [0.5, 0.5])


def test_a_feasible_program_stops_at_the_speed_disc():
    x_at_most_half = line(0.5, 0.0, 0.0, 1.0)
    v = solve_both([x_at_most_half], (5.0, 5.0), 1.0)  # where the line meets the disc
    np.testing.assert_allclose(v, [0.5, math.sqrt(0.75)])


def test_an_infeasible_program_splits_the_violation_between_agent_lines():
    x_at_most = line(-0.5, 0.0, 0.0, 1.0)  # x <= -0.5
    x_at_least = line(0.5, 0.0, 0.0, -1.0)  # x >= 0.5
    v = solve_both([x_at_most, x_at_least], (1.0, 0.0), 2.0)
    assert v[0] == pytest.approx(0.0, abs=1e-9)  # 0.5 outside each: the least largest violation


def test_an_infeasible_program_keeps_the_obstacle_lines():
    wall = line(-0.5, 0.0, 0.0, 1.0)  # hard: x <= -0.5
    agent = line(0.5, 0.0, 0.0, -1.0)  # x >= 0.5
    v = solve_both([wall, agent], (1.0, 0.0), 2.0, obstacles=1)
    assert v[0] <= -0.5 + 1e-9


def test_a_line_that_leaves_the_speed_disc_no_room_falls_back_to_the_nearest_point():
    x_at_least_three = line(3.0, 0.0, 0.0, -1.0)
    np.testing.assert_allclose(solve_both([x_at_least_three], (0.0, 1.0), 1.0), [1.0, 0.0], atol=1e-9)


def test_degenerate_parallel_lines():
    # the same half-plane twice, then an anti-parallel pair that touches at x = 0
    twice = [line(0.5, 0.0, 0.0, 1.0), line(0.5, 3.0, 0.0, 1.0)]
    np.testing.assert_allclose(solve_both(twice, (1.0, 0.0), 2.0), [0.5, 0.0])
    touching = [line(0.0, 0.0, 0.0, 1.0), line(0.0, 0.0, 0.0, -1.0)]
    np.testing.assert_allclose(solve_both(touching, (1.0, 0.5), 2.0), [0.0, 0.5], atol=1e-9)
    # an anti-parallel pair with no gap: the fallback stands midway
    apart = [line(-0.25, 0.0, 0.0, 1.0), line(0.25, 0.0, 0.0, -1.0), line(0.0, 0.0, 1.0, 1e-9)]
    v = solve_both(apart, (1.0, 1.0), 2.0)
    assert v[0] == pytest.approx(0.0, abs=1e-6)


def test_random_programs_agree_between_the_twins():
    rng = np.random.default_rng(3)
    for _ in range(300):
        count = int(rng.integers(1, 12))
        rows = [line(*rng.uniform(-1.5, 1.5, 2), *rng.normal(size=2)) for _ in range(count)]
        solve_both(rows, tuple(rng.uniform(-2, 2, 2)), 1.0, int(rng.integers(0, 3)))


# ----------------------------------------------------------------- two agents

SLOW = WorldConfig(speed=0.1)  # dt = 0.1 of a unit-speed world
SLOW_ORCA = OrcaConfig(time_horizon=50.0, time_horizon_obstacles=50.0)  # 5 time units at dt = 0.1


def encounter(starts: list[tuple[float, float]], goals: list[tuple[float, float]]) -> tuple[float, list]:
    """Run ORCA on agents placed at ``starts`` until each first trial ends: (the smallest
    centre distance seen, the outcomes)."""
    world = World(builtin_scenarios()["basic"], SLOW, agent_count=len(starts), seed=0)
    world.reset()
    for agent, (start, goal) in enumerate(zip(starts, goals, strict=True)):
        world.place(agent, np.array(start), np.array(goal))
    policy, outcomes, closest = OrcaPolicy(SLOW_ORCA), {}, math.inf
    for _ in range(2000):
        batch = world.step_velocities(policy.velocities(world))
        for record in batch.trials:
            outcomes.setdefault(int(record["agent_id"]), int(record["outcome"]))
        if len(outcomes) == len(starts):
            break
        p = world.positions[0]
        gaps = [np.hypot(*(p[i] - p[j])) for i in range(len(p)) for j in range(i) if i not in outcomes]
        closest = min([closest, *gaps])
    return closest, [outcomes.get(a) for a in range(len(starts))]


@pytest.mark.parametrize("offset", [0.0, 0.3])
def test_two_agents_head_on_pass_without_touching(offset):
    closest, outcomes = encounter([(-15.0, offset), (15.0, 0.0)], [(15.0, 0.0), (-15.0, offset)])
    assert outcomes == [Outcome.ARRIVED, Outcome.ARRIVED]
    assert closest >= 2.0


def test_two_agents_crossing_pass_without_touching():
    closest, outcomes = encounter([(-15.0, 0.0), (0.0, -15.0)], [(15.0, 0.0), (0.0, 15.0)])
    assert outcomes == [Outcome.ARRIVED, Outcome.ARRIVED]
    assert closest >= 2.0


# ----------------------------------------------------------------- the twins on real worlds


@pytest.mark.parametrize(
    "scenario, agents, arena, fallbacks",
    [("random_obstacle", 40, None, False), ("pillars", 60, None, False), ("basic", 60, 40.0, True)],
)
def test_the_compiled_kernel_matches_its_numpy_twin(scenario, agents, arena, fallbacks, monkeypatch):
    """Crowds among obstacles; ``basic`` packed into a 40 x 40 arena also runs the 3-D fallback."""
    fallback_runs = []
    program3 = orca_reference.program3
    monkeypatch.setattr(orca_reference, "program3", lambda *a: fallback_runs.append(1) or program3(*a))
    chosen = builtin_scenarios()[scenario]
    chosen = chosen.with_arena_size(arena) if arena else chosen
    world = World(chosen, agent_count=agents, world_count=2, seed=1)
    world.reset()
    policy = OrcaPolicy()
    params = policy.config.params(world.config)
    for step in range(40):
        if step % 10 == 9:
            flat = world.positions.reshape(-1, 2)
            heading, speed = world.headings.reshape(-1), world.velocity
            current = np.stack([speed * np.cos(heading), speed * np.sin(heading)], axis=1)
            args = (flat, world.goals, world.waypoints, world.waypoint_count, world.waypoint_next, 1.0,
                    world.trial_steps, params.perturbation)  # fmt: skip
            preferred = orca.preferred_velocities(*args)
            np.testing.assert_allclose(preferred, orca_reference.preferred_velocities(*args), atol=1e-12)
            state = (world.positions, current, preferred, world.static, params)
            compiled, reference = orca.orca_velocities(*state), orca_reference.orca_velocities(*state)
            np.testing.assert_allclose(compiled, reference, atol=1e-9)
        world.step_velocities(policy.velocities(world))
    if fallbacks:
        assert fallback_runs


def test_orca_avoids_far_more_collisions_than_path_following():
    basic = builtin_scenarios()["basic"]
    with_orca = evaluate(make_policy("orca"), basic, 80, 150, seed=0).summary
    following = evaluate(navigate_policy, basic, 80, 150, seed=0).summary
    assert with_orca.collision_rate < 0.1 < following.collision_rate
    assert with_orca.success_rate > 0.9


def test_orca_config_refuses_bad_values_by_name():
    with pytest.raises(ValueError, match="orca.neighbour_distance"):
        OrcaConfig(neighbour_distance=0.0)
    with pytest.raises(ValueError, match="orca.max_neighbours"):
        OrcaConfig(max_neighbours=-1)
    with pytest.raises(ValueError, match="orca.time_horizon_obstacles"):
        OrcaConfig(time_horizon_obstacles=math.nan)
    with pytest.raises(ValueError, match="orca.safety_margin"):
        OrcaConfig(safety_margin=-0.1)
    for bad in (-1e-4, math.inf, math.nan, "0.1", True):
        with pytest.raises(ValueError, match="orca.perturbation"):
            OrcaConfig(perturbation=bad)


def circle_arrivals(config: OrcaConfig, steps: int) -> tuple[dict[int, int], np.ndarray]:
    """Outcomes of ORCA's first trials on `circle_transport` (20 agents, each to its antipode)
    in ``steps`` steps, and the positions after them."""
    world = World(builtin_scenarios()["circle_transport"], agent_count=20, seed=0)
    world.reset()
    policy, first = OrcaPolicy(config), {}
    for _ in range(steps):
        batch = world.step_velocities(policy.velocities(world))
        for record in batch.trials:
            first.setdefault(int(record["agent_id"]), int(record["outcome"]))
    return first, world.positions.copy()


def test_the_perturbation_breaks_the_symmetric_circle_deadlock():
    """Without it the 20 agents close into a ring of touching (r + margin) discs about the
    centre and stand there: nobody arrives. With the default, all 20 arrive within 300 steps
    (a straight crossing takes 160), none colliding; the same config gives the same walk."""
    stuck, _ = circle_arrivals(OrcaConfig(perturbation=0.0), 300)
    assert stuck == {}
    arrived, positions = circle_arrivals(OrcaConfig(), 300)
    assert arrived == dict.fromkeys(range(20), int(Outcome.ARRIVED))
    again, positions_again = circle_arrivals(OrcaConfig(), 300)
    assert again == arrived
    np.testing.assert_array_equal(positions_again, positions)


def test_a0_backed_by_orca_gets_round_the_circle_too():
    """``a0_mode: orca`` uses the default perturbation: every agent choosing a0 arrives."""
    circle = builtin_scenarios()["circle_transport"]
    world = World(circle, WorldConfig(a0_mode="orca"), agent_count=20, seed=0)
    batch, first = world.reset(), {}
    for _ in range(300):
        batch = world.step(navigate_policy(batch.observations, batch.action_mask))
        for record in batch.trials:
            first.setdefault(int(record["agent_id"]), int(record["outcome"]))
    assert first == dict.fromkeys(range(20), int(Outcome.ARRIVED))


def test_the_perturbation_is_a_deterministic_draw_of_centre_and_step():
    """Lengths within [0, P], angles all round, a new draw at each centre and step, the
    kernel's draw equal to its twin's."""
    rng = np.random.default_rng(0)
    count = 2000
    centres = np.repeat(rng.uniform(-100.0, 100.0, (4, 2)), count // 4, axis=0)
    steps = np.tile(np.arange(count // 4, dtype=np.int32), 4)
    shifts = orca_reference.perturbations(centres, steps, 1e-4)
    lengths = np.hypot(shifts[:, 0], shifts[:, 1])
    assert lengths.max() <= 1e-4 and lengths.mean() == pytest.approx(5e-5, rel=0.1)
    angles = np.arctan2(shifts[:, 1], shifts[:, 0])
    assert np.histogram(angles, bins=8, range=(-np.pi, np.pi))[0].min() > 150
    assert len(np.unique(shifts[:, 0])) == count
    targets = np.zeros((count, 1, 2))
    at_rest = (centres, centres, targets, np.zeros(count, np.int64), np.zeros(count, np.int64), 1.0, steps)
    np.testing.assert_allclose(orca.preferred_velocities(*at_rest, 1e-4), shifts, rtol=0, atol=1e-18)
    np.testing.assert_array_equal(orca.preferred_velocities(*at_rest, 0.0), np.zeros((count, 2)))

def static_contacts(config: OrcaConfig, steps: int = 150) -> int:
    """Static collisions of ORCA on `pillars` (80 agents, 2 worlds) in ``steps`` steps."""
    world = World(builtin_scenarios()["pillars"], agent_count=80, world_count=2, seed=3)
    world.reset()
    policy, hits = OrcaPolicy(config), 0
    for _ in range(steps):
        batch = world.step_velocities(policy.velocities(world))
        hits += int(np.sum(batch.outcomes == Outcome.COLLIDED_STATIC))
    return hits


def test_the_safety_margin_keeps_orca_off_the_walls():
    """Without a margin ORCA's answer sits on an obstacle's half-plane edge: the agent ends
    the step r from the wall, which rounding turns into a contact; the default margin clears it."""
    default = OrcaConfig()
    assert default.params(WorldConfig()).radius == WorldConfig().agent_radius + default.safety_margin
    assert static_contacts(OrcaConfig(safety_margin=0.0)) > 0
    assert static_contacts(default) == 0
