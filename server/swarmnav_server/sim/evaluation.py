"""Run a policy in-process until enough trials have ended, and tabulate the metrics."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from .config import WorldConfig
from .metrics import MetricsRecorder, Summary, summarize
from .policies import AnyPolicy, step_policy
from .scenario import Scenario
from .world import World


@dataclass(frozen=True)
class EvaluationResult:
    agent_count: int
    steps: int
    summary: Summary
    trials: np.ndarray
    crowdedness: np.ndarray  # agent-steps per number of agents seen


def evaluate(
    policy: AnyPolicy,
    scenario: Scenario,
    agent_count: int,
    trials: int,
    config: WorldConfig | None = None,
    world_count: int = 1,
    seed: int = 0,
    max_steps: int = 1_000_000,
    trials_ended: Callable[[np.ndarray], None] | None = None,
) -> EvaluationResult:
    """Step ``policy`` until ``trials`` trials have ended (or ``max_steps``); the first
    ``trials`` records, in the order they ended, make the summary.

    ``trials_ended``, if given, is told after each step the rows (world · N + agent) of
    the agents whose trial just ended, for policies that keep per-agent state.
    """
    world = World(scenario, config, agent_count=agent_count, world_count=world_count, seed=seed)
    batch = world.reset()
    recorder = MetricsRecorder()
    steps = 0
    while recorder.trial_count < trials and steps < max_steps:
        batch = step_policy(world, policy, batch)
        recorder.add(batch.trials, batch.seen_agents)
        if trials_ended is not None and len(batch.trials):
            trials_ended(batch.trials["agent_id"])
        steps += 1
    records = recorder.all_trials()[:trials]
    return EvaluationResult(agent_count, steps, summarize(records), records, recorder.crowdedness)


def markdown_table(results: list[EvaluationResult]) -> str:
    """The paper's table: one row per N."""
    lines = [
        "| N | trials | success rate | collision rate | timeout rate | EDP mean | EDP std "
        "| static collision rate |",
        "|---:|---:|---:|---:|---:|---:|---:|---:|",
    ]
    for r in results:
        s = r.summary
        lines.append(
            f"| {r.agent_count} | {s.trials} | {s.success_rate:.3f} | {s.collision_rate:.3f} | "
            f"{s.timeout_rate:.3f} | {s.edp_mean:.3f} | {s.edp_std:.3f} | {s.static_collision_rate:.3f} |"
        )
    return "\n".join(lines)
