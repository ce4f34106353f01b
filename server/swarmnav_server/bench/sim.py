"""Simulator throughput: the whole step (kinematics, contacts, sensors, rewards, resets)."""

from __future__ import annotations

import time

from ..sim.config import WorldConfig
from ..sim.policies import VelocityPolicy, make_policy, step_policy
from ..sim.scenario import Scenario
from ..sim.world import World


def time_steps(
    scenario: Scenario,
    agents: int,
    worlds: int = 1,
    policy: str = "navigate",
    min_seconds: float = 1.0,
    seed: int = 0,
) -> dict[str, float]:
    """Step one World for at least ``min_seconds`` after a warm-up; return its pace."""
    world = World(scenario, WorldConfig(), agent_count=agents, world_count=worlds, seed=seed)
    act = make_policy(policy, seed)
    batch = world.reset()
    for _ in range(20):  # warm-up: JIT caches, first re-initialisations
        batch = step_policy(world, act, batch)
    steps, start = 0, time.perf_counter()
    while True:
        batch = step_policy(world, act, batch)
        steps += 1
        elapsed = time.perf_counter() - start
        if elapsed >= min_seconds and steps >= 100:
            break
    return {
        "agents": agents,
        "worlds": worlds,
        "arena": scenario.arena_size,
        "steps": steps,
        "seconds_per_step": elapsed / steps,
        "agent_steps_per_s": steps * agents * worlds / elapsed,
    }


def scaling(scenario: Scenario, policy: str = "navigate", min_seconds: float = 1.0) -> dict[str, float]:
    """Cost growth at constant density: N=1000 on a 632 arena vs N=100 on a 200 arena."""
    small = time_steps(scenario.with_arena_size(200.0), 100, policy=policy, min_seconds=min_seconds)
    large = time_steps(scenario.with_arena_size(632.0), 1000, policy=policy, min_seconds=min_seconds)
    return {
        "small": small,
        "large": large,
        "time_ratio": large["seconds_per_step"] / small["seconds_per_step"],
    }


def time_orca(scenario: Scenario, agents: int, min_seconds: float = 1.0, seed: int = 0) -> dict[str, float]:
    """ORCA on one World of ``agents`` (one thread): the whole step (ORCA's velocities, then
    `World.step_velocities`) and ORCA's velocities alone, in agent-steps per second of the
    thread's CPU time (``time.thread_time``: on a shared machine, wall time counts the
    other processes' turns too)."""
    world = World(scenario, WorldConfig(), agent_count=agents, seed=seed)
    policy = make_policy("orca", seed)
    assert isinstance(policy, VelocityPolicy)
    world.reset()
    for _ in range(20):  # warm-up: JIT caches, first re-initialisations
        world.step_velocities(policy.velocities(world))
    steps, in_orca, start = 0, 0.0, time.thread_time()
    while True:
        began = time.thread_time()
        velocities = policy.velocities(world)
        in_orca += time.thread_time() - began
        world.step_velocities(velocities)
        steps += 1
        elapsed = time.thread_time() - start
        if elapsed >= min_seconds and steps >= 100:
            break
    return {
        "agents": agents,
        "steps": steps,
        "seconds_per_step": elapsed / steps,
        "agent_steps_per_s": steps * agents / elapsed,
        "orca_agent_steps_per_s": steps * agents / in_orca,
    }
