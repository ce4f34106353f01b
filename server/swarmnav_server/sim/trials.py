"""Compiled re-initialisation of ended trials from pools of pre-drawn candidates.

Most steps end one or two trials. Drawing, checking and planning each new trial through
the general `Spawner.sample` path costs tens of µs of Python, more than the step itself,
so the World keeps, per region pair of its spawner, a pool of (start, goal) candidates
drawn ahead (`Spawner.draw_candidates`, uniform and already far enough apart) and lets
one compiled call take, for each ended agent, the first candidate of its pair that
keeps clear of every other agent and whose goal the navmesh reaches by a path of at
least ``min_trip_length``, plan that path and install the trial. Candidates are consumed
in order, so runs stay deterministic; a pool that runs dry is refilled from the World's
RNG and the call resumes.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple

import numba as nb
import numpy as np

from .navmesh import plan_compiled
from .spawning import Spawner
from .state import AgentState, Shared

POOL_SIZE = 256  # candidates drawn per refill
DONE, POOL_EMPTY, PATH_TOO_LONG = 0, 1, 2


@dataclass
class CandidatePools:
    """Pre-drawn candidates of each region pair, consumed in order."""

    starts: np.ndarray  # (P, POOL_SIZE, 2)
    goals: np.ndarray  # (P, POOL_SIZE, 2)
    length: np.ndarray  # (P,) int64: valid candidates in each row
    next: np.ndarray  # (P,) int64: the next candidate to offer

    @classmethod
    def empty(cls, pairs: int) -> CandidatePools:
        return cls(
            np.zeros((pairs, POOL_SIZE, 2)), np.zeros((pairs, POOL_SIZE, 2)),
            np.zeros(pairs, dtype=np.int64), np.zeros(pairs, dtype=np.int64),
        )  # fmt: skip

    def refill(self, spawner: Spawner, rng: np.random.Generator, pair: int) -> int:
        """Replace pair ``pair``'s candidates with fresh ones; returns how many."""
        starts, goals = spawner.draw_candidates(rng, pair, POOL_SIZE)
        count = len(starts)
        self.starts[pair, :count] = starts
        self.goals[pair, :count] = goals
        self.length[pair], self.next[pair] = count, 0
        return count


class RestartState(NamedTuple):
    """What `start_trials_from_pools` reads besides the agents: one world's pools and rules
    (shared by every chunk: only the single-world step kernel restarts trials itself)."""

    slot_pairs: Shared  # (N,) int64 region pair of each slot; empty: the step kernel leaves
    # restarts to Python (several worlds, or a spawner without fixed pairs)
    pool_starts: Shared  # `CandidatePools.starts`
    pool_goals: Shared
    pool_length: Shared
    pool_next: Shared
    pending: Shared  # (N,) bool: the world's slots that still wait for a start
    separation2: float  # squared distance a start keeps from every other agent
    min_trip_length: float
    arrival_radius: float
    planner: tuple  # `NavMesh.planner_arrays`

    @classmethod
    def of(
        cls, pools: CandidatePools, slot_pairs: np.ndarray, pending: np.ndarray, separation2: float,
        min_trip_length: float, arrival_radius: float, planner: tuple,
    ) -> RestartState:  # fmt: skip
        return cls(
            slot_pairs, pools.starts, pools.goals, pools.length, pools.next, pending, float(separation2),
            float(min_trip_length), float(arrival_radius), planner,
        )  # fmt: skip


@nb.njit(cache=True)
def install_trials(
    agents: np.ndarray,
    rows: np.ndarray,
    starts: np.ndarray,
    goals: np.ndarray,
    headings: np.ndarray,
    waypoints: np.ndarray,
    offsets: np.ndarray,
    lengths: np.ndarray,
    arrival_radius: float,
    state: AgentState,
) -> None:
    """Write fresh trials (start, goal, heading, path, zeroed counters) for ``agents``
    into the World's ``state``, from rows ``rows`` of a planned batch (CSR ``offsets``)."""
    for k in range(agents.shape[0]):
        a, i = agents[k], rows[k]
        state.positions[a] = starts[i]
        state.starts[a] = starts[i]
        state.goals[a] = goals[i]
        state.headings[a] = headings[i]
        state.shortest[a] = lengths[i] - arrival_radius
        state.travelled[a] = 0.0
        state.trial_steps[a] = 0
        state.velocity[a] = 0.0
        state.deviated[a] = False
        count = offsets[i + 1] - offsets[i]
        state.waypoints[a, :count] = waypoints[offsets[i] : offsets[i + 1]]
        state.waypoint_count[a] = count
        state.waypoint_next[a] = 1


@nb.njit(cache=True)
def start_trials_from_pools(
    agents: np.ndarray,
    pairs: np.ndarray,
    first_row: int,
    restart: RestartState,
    world_positions: np.ndarray,
    state: AgentState,
) -> tuple[int, int, int]:
    """Start a trial for ``agents[first_row:]`` (flat ids of one world, slot = id - base).

    ``world_positions`` is that world's (N, 2) view of ``state.positions``;
    ``restart.pending`` marks its slots that still wait for a start (their old positions
    do not block). Returns
    ``(DONE, k, 0)``, or ``(POOL_EMPTY, row, 0)`` when the pool of ``pairs[row]`` ran
    dry, or ``(PATH_TOO_LONG, row, waypoints_needed)`` when a path does not fit the
    waypoint buffer; then the caller refills or grows and calls again from ``row``.
    """
    waypoints, pending, pool_next = state.waypoints, restart.pending, restart.pool_next
    pool_starts, pool_goals, pool_length = restart.pool_starts, restart.pool_goals, restart.pool_length
    separation2, min_trip = restart.separation2, restart.min_trip_length
    n = world_positions.shape[0]
    base = agents[0] - (agents[0] % n)
    start, goal, heading = np.empty((1, 2)), np.empty((1, 2)), np.empty(1)
    agent, first = np.empty(1, dtype=np.int64), np.zeros(1, dtype=np.int64)
    for row in range(first_row, agents.shape[0]):
        a, p = agents[row], pairs[row]
        slot, agent[0] = a - base, a
        placed = False
        while not placed:
            c = pool_next[p]
            if c >= pool_length[p]:
                return POOL_EMPTY, row, 0
            sx, sy = pool_starts[p, c, 0], pool_starts[p, c, 1]
            free = True
            for j in range(n):
                if not pending[j]:
                    dx, dy = world_positions[j, 0] - sx, world_positions[j, 1] - sy
                    if dx * dx + dy * dy < separation2:
                        free = False
                        break
            if not free:
                pool_next[p] = c + 1
                continue
            start[0, 0], start[0, 1] = sx, sy
            goal[0, 0], goal[0, 1] = pool_goals[p, c, 0], pool_goals[p, c, 1]
            path, offsets, lengths = plan_compiled(start, goal, restart.planner)
            if not (np.isfinite(lengths[0]) and lengths[0] >= min_trip):
                pool_next[p] = c + 1
                continue
            count = offsets[1]
            if count > waypoints.shape[1]:
                return PATH_TOO_LONG, row, count
            pool_next[p] = c + 1
            heading[0] = np.arctan2(goal[0, 1] - sy, goal[0, 0] - sx)
            install_trials(
                agent, first, start, goal, heading, path, offsets, lengths, restart.arrival_radius, state
            )
            pending[slot] = False
            placed = True
    return DONE, agents.shape[0], 0
