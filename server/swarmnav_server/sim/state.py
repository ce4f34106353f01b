"""Named containers of what the compiled step reads and writes, and how to chunk them.

Numba compiles `typing.NamedTuple`s in nopython mode (a kernel reads ``state.goals``,
``params.speed``), so the kernels take these instead of positional tuples: two arrays of
one dtype can no longer swap places unnoticed. Each array field says along which axis it
is split when `World(threads=k)` steps contiguous ranges of worlds in parallel:

- `PerAgent`: the first axis is the flat agent id ``world * N + slot``;
- `PerWorld`: the first axis is the world;
- `Shared` (and every scalar or nested container): the same for every chunk.

`chunk` reads those marks, so a new field is chunked right where it is declared.
"""

from __future__ import annotations

import dataclasses
import enum
import functools
import typing
from typing import Annotated, Any, NamedTuple

import numpy as np

from .config import RewardConfig, WorldConfig
from .metrics import TRIAL_DTYPE
from .spatial import StaticIndex


class Axis(enum.Enum):
    """How `chunk` splits a field."""

    AGENT = "agent"
    WORLD = "world"
    SHARED = "shared"


PerAgent = Annotated[np.ndarray, Axis.AGENT]
PerWorld = Annotated[np.ndarray, Axis.WORLD]
Shared = Annotated[np.ndarray, Axis.SHARED]

#: One float per `RewardConfig` term, by the same names: a new term reaches the kernels by itself.
RewardTerms = NamedTuple("RewardTerms", [(term.name, float) for term in dataclasses.fields(RewardConfig)])


def reward_terms(rewards: RewardConfig) -> RewardTerms:
    """``rewards`` as the kernels read it (``params.rewards.arrival``)."""
    return RewardTerms(*(float(getattr(rewards, name)) for name in RewardTerms._fields))


class AgentState(NamedTuple):
    """Every per-agent array of a World: the trial, the path and the last step's results."""

    positions: PerAgent  # (A, 2) float64 centres
    headings: PerAgent  # (A,) float64 radians
    starts: PerAgent  # (A, 2) float64: where the trial began
    goals: PerAgent  # (A, 2) float64
    shortest: PerAgent  # (A,) float64: navmesh length from the start to the arrival circle
    travelled: PerAgent  # (A,) float64: distance moved in this trial
    trial_steps: PerAgent  # (A,) int32
    velocity: PerAgent  # (A,) float64: signed speed of the last step
    deviated: PerAgent  # (A,) bool: left its path (a0 replans it)
    waypoints: PerAgent  # (A, K, 2) float64: the cached navmesh path
    waypoint_count: PerAgent  # (A,) int64
    waypoint_next: PerAgent  # (A,) int64: the waypoint a0 heads to
    previous: PerAgent  # (A, 2) float64: where the last step's swept motion began
    moved: PerAgent  # (A,) float64: distance of the last step
    step_rewards: PerAgent  # (A,) float32: rewards of the last step, before restarts
    outcomes: PerAgent  # (A,) int8: `Outcome` of the last step, 0 while the trial goes on

    @classmethod
    def zeros(cls, total: int, waypoint_capacity: int = 8) -> AgentState:
        """The state of ``total`` agents, all zero."""
        return cls(
            positions=np.zeros((total, 2)),
            headings=np.zeros(total),
            starts=np.zeros((total, 2)),
            goals=np.zeros((total, 2)),
            shortest=np.zeros(total),
            travelled=np.zeros(total),
            trial_steps=np.zeros(total, dtype=np.int32),
            velocity=np.zeros(total),
            deviated=np.zeros(total, dtype=bool),
            waypoints=np.zeros((total, waypoint_capacity, 2)),
            waypoint_count=np.zeros(total, dtype=np.int64),
            waypoint_next=np.zeros(total, dtype=np.int64),
            previous=np.zeros((total, 2)),
            moved=np.zeros(total),
            step_rewards=np.zeros(total, dtype=np.float32),
            outcomes=np.zeros(total, dtype=np.int8),
        )


class StepArrays(NamedTuple):
    """One step's inputs and outputs."""

    actions: PerAgent  # (A,) int64
    action_mask: PerAgent  # (A, 6) bool: the mask the actions must fit
    observations: PerAgent  # (A, D) float32, out
    seen: PerAgent  # (A,) int32, out: agents each agent's rays hit
    rewards: PerAgent  # (A,) float32, out: 0 for an agent whose trial restarted
    velocities: PerAgent  # (A, 2) float64: each agent's move in a velocity step (`World.step_velocities`)


class ClosedTrials(NamedTuple):
    """The first k rows hold the k trials that ended in a step (`world._close_trials`)."""

    records: PerAgent  # TRIAL_DTYPE
    agents: PerAgent  # int64 ids (local to the chunk)
    observations: PerAgent  # (A, D) float32: final observations
    seen: PerAgent  # int32: final seen counts
    rewards: PerAgent  # float32: last rewards
    outcomes: PerAgent  # int8 `Outcome`s

    @classmethod
    def empty(cls, total: int, observation_size: int) -> ClosedTrials:
        return cls(
            records=np.empty(total, dtype=TRIAL_DTYPE),
            agents=np.empty(total, dtype=np.int64),
            observations=np.empty((total, observation_size), dtype=np.float32),
            seen=np.empty(total, dtype=np.int32),
            rewards=np.empty(total, dtype=np.float32),
            outcomes=np.empty(total, dtype=np.int8),
        )


class StaticArrays(NamedTuple):
    """`spatial.StaticIndex` as the kernels read it."""

    segments: Shared  # (S, 4) float64, every world's
    worlds: PerWorld  # (W, 2) int64: each world's segment range (global offsets)
    origins: PerWorld  # (W, ...) each world's grid frame
    cell_start: Shared
    cell_segments: Shared
    cell_size: float

    @classmethod
    def from_index(cls, index: StaticIndex) -> StaticArrays:
        return cls(
            index.segments, index.worlds, index.origins, index.cell_start, index.cell_segments,
            float(index.cell_size),
        )  # fmt: skip


class StepParams(NamedTuple):
    """The scalars of kinematics, contacts, outcomes and rewards."""

    agent_count: int  # N per world
    speed: float  # v0
    turn_rate: float  # w0, radians
    collision_distance: float  # d_safe
    agent_radius: float  # r
    arrival_radius: float
    crowding_distance: float  # d_safe + 2 v0: `RewardConfig.crowding` applies within it
    max_trial_steps: int  # T
    rewards: RewardTerms

    @classmethod
    def from_config(cls, config: WorldConfig, agent_count: int) -> StepParams:
        return cls(
            agent_count=int(agent_count),
            speed=float(config.speed),
            turn_rate=float(config.turn_rate_radians),
            collision_distance=float(config.collision_distance),
            agent_radius=float(config.agent_radius),
            arrival_radius=float(config.arrival_radius),
            crowding_distance=float(config.collision_distance + 2 * config.speed),
            max_trial_steps=int(config.max_trial_steps),
            rewards=reward_terms(config.rewards),
        )


class SenseParams(NamedTuple):
    """What the sensors and the observation encoder read besides the agents' state."""

    agent_count: int  # N per world
    basis: Shared  # (R, 2) ray directions in the agent's frame
    agent_radius: float  # r
    ray_range: float
    arena_size: float  # side of the square arena
    speed: float  # v0
    with_goal: bool  # the ``default`` observation preset (goal, path and speed fields)

    @classmethod
    def from_config(
        cls, config: WorldConfig, agent_count: int, basis: np.ndarray, arena_size: float
    ) -> SenseParams:
        return cls(
            agent_count=int(agent_count),
            basis=basis,
            agent_radius=float(config.agent_radius),
            ray_range=float(config.ray_range),
            arena_size=float(arena_size),
            speed=float(config.speed),
            with_goal=config.observation == "default",
        )


@functools.cache
def field_axes(container: type) -> tuple[Axis, ...]:
    """The `Axis` of each field of a NamedTuple class (unmarked fields are shared)."""
    hints = typing.get_type_hints(container, include_extras=True)
    axes = []
    for name in container._fields:
        marks = [m for m in getattr(hints[name], "__metadata__", ()) if isinstance(m, Axis)]
        axes.append(marks[0] if marks else Axis.SHARED)
    return tuple(axes)


def chunk(container: Any, w0: int, w1: int, agent_count: int) -> Any:
    """The part of ``container`` (one of this module's NamedTuples) that covers worlds
    ``[w0, w1)``: views of its per-agent and per-world arrays, its shared fields as they are."""
    a0, a1 = w0 * agent_count, w1 * agent_count
    return type(container)._make(
        value[a0:a1] if axis is Axis.AGENT else value[w0:w1] if axis is Axis.WORLD else value
        for value, axis in zip(container, field_axes(type(container)), strict=True)
    )
