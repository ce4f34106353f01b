"""Trial records and the paper's metrics (§4.3).

Definitions:

- success rate = arrived trials / ended trials; collision rate = trials that ended in a
  collision (with an agent or a static obstacle) / ended trials; timeout rate likewise.
- EDP (extra distance percentage) of a successful trial = (d - l) / l, where d is the
  distance the agent travelled and l the shortest path length from its start to the
  arrival circle: the navmesh's shortest start-to-goal length minus the arrival radius.
  A straight unobstructed run therefore scores EDP >= 0, close to 0 (it stops within one
  step past the circle's edge). Reported as mean and standard deviation over successes.
- crowdedness: per agent and step, the number of distinct agents its rays hit; the
  histogram counts agent-steps per value.
"""

from __future__ import annotations

import enum
from dataclasses import dataclass, field

import numpy as np


class Outcome(enum.IntEnum):
    """How a trial ended (the values are the wire enum's)."""

    ARRIVED = 1
    COLLIDED_AGENT = 2
    COLLIDED_STATIC = 3
    TIMEOUT = 4


TRIAL_DTYPE = np.dtype(
    [
        ("agent_id", np.int32),  # flat: world * N + slot
        ("start", np.float64, (2,)),
        ("goal", np.float64, (2,)),
        ("shortest_length", np.float64),  # l, to the arrival circle
        ("travelled_distance", np.float64),  # d
        ("step_count", np.uint32),
        ("outcome", np.int8),  # `Outcome`
    ]
)


def empty_trials(count: int = 0) -> np.ndarray:
    return np.zeros(count, dtype=TRIAL_DTYPE)


@dataclass(frozen=True)
class Summary:
    """The paper's table row for a set of trials."""

    trials: int
    success_rate: float
    collision_rate: float
    timeout_rate: float
    edp_mean: float
    edp_std: float
    static_collision_rate: float  # the part of collision_rate that hit a static obstacle

    def as_dict(self) -> dict[str, float | int]:
        return dict(self.__dict__)


def extra_distance(trials: np.ndarray) -> np.ndarray:
    """EDP of each record, (d - l) / l."""
    return (trials["travelled_distance"] - trials["shortest_length"]) / trials["shortest_length"]


def summarize(trials: np.ndarray) -> Summary:
    """Success, collision and timeout rates and EDP statistics of ``trials``."""
    count = len(trials)
    outcome = trials["outcome"]
    if count == 0:
        nan = float("nan")
        return Summary(0, nan, nan, nan, nan, nan, nan)
    arrived = trials[outcome == Outcome.ARRIVED]
    collided = np.isin(outcome, (Outcome.COLLIDED_AGENT, Outcome.COLLIDED_STATIC))
    edp = extra_distance(arrived)
    return Summary(
        trials=count,
        success_rate=len(arrived) / count,
        collision_rate=float(collided.sum()) / count,
        timeout_rate=float((outcome == Outcome.TIMEOUT).sum()) / count,
        edp_mean=float(edp.mean()) if len(edp) else float("nan"),
        edp_std=float(edp.std()) if len(edp) else float("nan"),
        static_collision_rate=float((outcome == Outcome.COLLIDED_STATIC).sum()) / count,
    )


@dataclass
class MetricsRecorder:
    """Accumulates trial records and the crowdedness histogram over many steps."""

    trials: list[np.ndarray] = field(default_factory=list)
    crowdedness: np.ndarray = field(default_factory=lambda: np.zeros(1, dtype=np.int64))

    def add(self, trials: np.ndarray, seen_agents: np.ndarray) -> None:
        if len(trials):
            self.trials.append(trials)
        counts = np.bincount(seen_agents, minlength=len(self.crowdedness))
        if len(counts) > len(self.crowdedness):
            self.crowdedness = np.pad(self.crowdedness, (0, len(counts) - len(self.crowdedness)))
        self.crowdedness[: len(counts)] += counts

    def all_trials(self) -> np.ndarray:
        return np.concatenate(self.trials) if self.trials else empty_trials()

    @property
    def trial_count(self) -> int:
        return sum(len(t) for t in self.trials)

    def summary(self) -> Summary:
        return summarize(self.all_trials())
