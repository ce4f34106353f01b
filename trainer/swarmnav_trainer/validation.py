"""Validation during training: the current policy, in-process, on held-out worlds,
greedily or at the temperature it will be evaluated at.

Training success is measured with sampled actions on the training scenario, so it
says little about how a checkpoint acts greedily elsewhere (a policy that waits when
crowded does well on basic and deadlocks wherever agents start packed). The validator
scores each checkpoint the way the tables will, and the trainer keeps the best one.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import partial

import numpy as np
from swarmnav_server.sim.config import WorldConfig
from swarmnav_server.sim.metrics import Outcome, summarize
from swarmnav_server.sim.scenario import Scenario, resolve_scenario

from .config import ConfigError, TrainConfig
from .model import ActorCritic
from .policies import LoadedPolicy, evaluate_policy, trained_policy

SCORE = "validation/score"
EDP = "validation/edp"  # the mean over scenarios of each one's EDP mean: breaks ties of SCORE
TARGET_FIGURES = ("success_rate", "collision_rate", "unfinished_rate", "edp_mean")  # per scenario


def is_better(score: float, edp: float, best_score: float, best_edp: float) -> bool:
    """Whether a validation (``score``, ``edp``) beats the best so far: a higher score, or
    the same score with less detour (as when every trial arrives, in a world with the
    safety masks). NaN never beats; a NaN EDP (no arrival) ties last."""
    if math.isnan(score):
        return False
    if score != best_score:
        return score > best_score
    return _edp_key(edp) < _edp_key(best_edp)


def _edp_key(edp: float) -> float:
    return math.inf if math.isnan(edp) else edp


@dataclass(frozen=True)
class ValidationTarget:
    """One scenario the policy is validated on, with its N."""

    label: str  # the key in validation.scenarios
    scenario: Scenario
    agents: int


class Validator:
    """Runs `ValidationConfig`'s protocol on a model and returns its figures.

    Figures, per scenario label S: ``validation/S/success_rate``, ``collision_rate`` and
    ``unfinished_rate`` (trials still running after ``max_steps``), all over the
    ``trials`` asked for, and ``edp_mean`` over the arrived ones (NaN if none);
    ``validation/score``, the mean success rate, and ``validation/edp``, the mean EDP.
    """

    def __init__(self, config: TrainConfig, world_config: WorldConfig) -> None:
        self.settings = config.validation
        self.frame_stack = config.model.frame_stack
        self.world_config = world_config
        self.targets: list[ValidationTarget] = []
        for label, agents in self.settings.scenarios.items():
            try:
                scenario = resolve_scenario(label)
            except (ValueError, OSError) as error:
                raise ConfigError(f"validation.scenarios.{label}: {error}") from None
            self.targets.append(ValidationTarget(label, scenario, agents))

    def figure_names(self) -> list[str]:
        names = [SCORE, EDP]
        for target in self.targets:
            names += [f"validation/{target.label}/{k}" for k in TARGET_FIGURES]
        return names

    def __call__(self, model: ActorCritic) -> dict[str, float]:
        s = self.settings
        figures: dict[str, float] = {}
        successes, edps = [], []
        start = partial(trained_policy, model, self.frame_stack, temperature=s.temperature, seed=s.seed)
        policy = LoadedPolicy("validation", start, self.world_config, progress=[])
        for target in self.targets:
            result = evaluate_policy(
                policy, target.scenario, target.agents, s.trials, s.worlds, s.seed, s.max_steps
            )
            outcomes = result.trials["outcome"]
            success = float(np.sum(outcomes == Outcome.ARRIVED)) / s.trials
            collided = np.isin(outcomes, (Outcome.COLLIDED_AGENT, Outcome.COLLIDED_STATIC))
            prefix = f"validation/{target.label}"
            figures[f"{prefix}/success_rate"] = success
            figures[f"{prefix}/collision_rate"] = float(np.sum(collided)) / s.trials
            figures[f"{prefix}/unfinished_rate"] = (s.trials - len(outcomes)) / s.trials
            edp = summarize(result.trials).edp_mean  # over the arrived trials; NaN if none
            figures[f"{prefix}/edp_mean"] = edp
            successes.append(success)
            edps.append(edp)
        figures[SCORE] = float(np.mean(successes))
        figures[EDP] = float(np.mean(edps))  # NaN if any scenario had no arrival
        return figures
