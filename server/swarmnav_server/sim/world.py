"""`World`: W independent worlds of N agents each, stepped together.

One `step` applies every agent's action, then, in this order (paper §3.2, §4.1):

1. kinematics (a0 follows the agent's cached navmesh path, see `kinematics`; with
   ``a0_mode: orca`` it moves by ORCA's velocity toward the path's next waypoint instead,
   see `_advance_a0_orca` and docs/orca.md);
2. contacts: centres of two agents closer than d_safe → both COLLIDED_AGENT; a disc
   swept closer than r to a static edge → COLLIDED_STATIC (static wins if both). The
   sweep covers the last straight piece of the step's motion: all of it for a2 / a5
   (and an ORCA-backed a0), and for an a0 move that turned at waypoints the piece from
   the last waypoint (the earlier pieces lie on the navmesh path, which keeps clear of
   obstacles);
3. arrival: centre within ``arrival_radius`` of the goal, and no collision → ARRIVED;
4. timeout: the trial reached T steps without ending otherwise → TIMEOUT (interrupted);
5. rewards: the step penalty, r0 for choosing a0, the arrival or collision term, and
   the crowding term (off by default) for an agent whose centre ends the step within
   d_safe + 2 v0 of another agent's, close enough that one move of each could touch;
6. every agent whose trial ended is observed once more (its final observation), its
   trial record is written, and it is re-initialised at once with a fresh start, goal
   and path; then every agent is observed;
7. with ``mask_blocked_moves``, the action mask is recomputed: a2 / a5 are masked for
   an agent whose move would sweep it into a static edge (`collisions.blocked_moves`);
   with ``mask_contact_moves``, a0 / a2 / a5 are masked for an agent whose move heads
   toward another agent and ends within d_safe + v of it (`collisions.contact_moves`;
   a deviated agent's a0 is judged on the path it would replan). With every agent
   masked so, no two agents can collide.

Agents are indexed flat, ``agent_id = world * N + slot``, and keep their id across
trials, as ML-Agents agents do.
"""

from __future__ import annotations

import math
import threading
from collections.abc import Callable, Iterator
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from typing import Any

import numba as nb
import numpy as np

from .collisions import _agent_contacts, _blocked_moves, _contact_moves, _static_contacts
from .config import WorldConfig
from .kinematics import (
    ACTION_COUNT,
    ACTION_NAMES,
    BACKWARD,
    FORWARD,
    MOVES,
    NAVIGATE,
    STAY,
    agent_frame_to_world,
    apply_actions,
    apply_velocities,
    current_velocities,
    move_by_velocity,
    move_ends,
)
from .layout import Layout
from .metrics import TRIAL_DTYPE, Outcome
from .navmesh import NavMesh
from .observation import ObservationField, encode_observations, observation_layout, observation_size
from .orca import OrcaConfig, OrcaParams, orca_velocities_of, preferred_velocities
from .scenario import Scenario
from .sensors import _cast_rays, ray_basis
from .spatial import StaticIndex
from .spawning import Spawner, SpawnError
from .state import AgentState, ClosedTrials, SenseParams, StaticArrays, StepArrays, StepParams, chunk
from .trials import (
    DONE,
    POOL_EMPTY,
    CandidatePools,
    RestartState,
    install_trials,
    start_trials_from_pools,
)

_MAX_SPAWN_ROUNDS = 100
_TIMEOUT = np.int8(Outcome.TIMEOUT)
_POOLED_SLOTS = 16  # re-initialisations of at most this many agents of a world use the pools
_MAX_REFILLS = 4  # pool refills one such call may make before the general path takes over
INVALID_ACTIONS, REPLAN = -1, -2  # `_step_kernel` codes: it changed nothing
MASKED_BY_LAST_STEP = "the action mask of the last step"  # `World.mask_reason` when no option names it
NOT_RESTARTED = -1  # `_step_kernel` status: the ended trials wait for the caller
_MAX_POOL_THREADS = 15  # helper threads shared by every World that steps its worlds in parallel
_pool: ThreadPoolExecutor | None = None
_pool_lock = threading.Lock()


def _helpers() -> ThreadPoolExecutor:
    """The process-wide pool that runs the chunks of parallel steps beside the caller."""
    global _pool
    with _pool_lock:
        if _pool is None:
            _pool = ThreadPoolExecutor(_MAX_POOL_THREADS, thread_name_prefix="swarmnav-world")
        return _pool


@dataclass(frozen=True)
class WorldSpec:
    """Shapes and names a client needs before its first step."""

    scenario: str
    world_count: int
    agent_count: int  # per world
    observation_fields: tuple[ObservationField, ...]
    observation_size: int
    action_names: tuple[str, ...]

    @property
    def total_agents(self) -> int:
        return self.world_count * self.agent_count


@dataclass(slots=True)
class StepBatch:
    """The outcome of a reset or a step, in the shape of ML-Agents' step lists.

    Decision fields cover every agent (all agents decide every step), in id order.
    Terminal fields cover the agents whose trial ended in this step; those agents have
    already been re-initialised and also appear in the decision fields, where their
    reward is 0 (the new trial has earned nothing yet).
    """

    decision_agents: np.ndarray  # int32 (A,)
    observations: np.ndarray  # float32 (A, D)
    rewards: np.ndarray  # float32 (A,)
    action_mask: np.ndarray  # bool (A, 6): True = the action may be chosen
    terminal_agents: np.ndarray  # int32 (k,)
    terminal_observations: np.ndarray  # float32 (k, D)
    terminal_rewards: np.ndarray  # float32 (k,)
    outcomes: np.ndarray  # int8 (k,), `Outcome` values
    interrupted: np.ndarray  # bool (k,): True for timeouts
    trials: np.ndarray  # TRIAL_DTYPE (k,): the records of the trials that ended
    seen_agents: np.ndarray  # int32 (A,): agents each agent's rays hit (crowdedness)


@dataclass(frozen=True)
class _NoTerminal:
    """The (read-only, shared) terminal fields of a step in which no trial ended."""

    ids: np.ndarray
    obs: np.ndarray
    rewards: np.ndarray
    outcomes: np.ndarray
    interrupted: np.ndarray
    trials: np.ndarray


def _copy_records(raw: np.ndarray) -> np.ndarray:
    """TRIAL_DTYPE records copied from ``raw``, their bytes as (k, itemsize) uint8 rows:
    numpy's field-by-field copy of this dtype costs several times more."""
    return np.ndarray(raw.shape[0], TRIAL_DTYPE, raw.copy())


def _frozen(array: np.ndarray) -> np.ndarray:
    array.flags.writeable = False
    return array


@nb.njit(cache=True)
def _advance(state: AgentState, actions: np.ndarray, static: StaticArrays, params: StepParams) -> int:
    """Steps 1-5 of the module docstring for every agent (compiled); returns trials ended.

    Writes ``state.step_rewards`` and ``state.outcomes`` (0 while a trial goes on).
    """
    total = state.headings.size
    previous, waypoints, waypoint_next = state.previous, state.waypoints, state.waypoint_next
    previous[:] = state.positions
    next_before = waypoint_next.copy()
    apply_actions(
        state.positions, state.headings, actions, waypoints, state.waypoint_count, waypoint_next,
        params.speed, params.turn_rate, state.moved, state.velocity, state.deviated,
    )  # fmt: skip
    # An a0 move that turned at waypoints is swept from the last waypoint it reached: the
    # pieces before lie on the navmesh path, and a chord across them would cut corners.
    for a in range(total):
        if waypoint_next[a] > next_before[a]:
            previous[a] = waypoints[a, waypoint_next[a] - 1]
    return _judge(state, actions, static, params)


@nb.njit(cache=True)
def _advance_by_velocity(
    state: AgentState, step: StepArrays, static: StaticArrays, params: StepParams
) -> int:
    """`_advance` with every agent moved by ``step.velocities`` (straight, swept whole)."""
    state.previous[:] = state.positions
    apply_velocities(
        state.positions, state.headings, step.velocities, state.waypoints, state.waypoint_count,
        state.waypoint_next, params.speed, state.moved, state.velocity, state.deviated,
    )  # fmt: skip
    return _judge(state, step.actions, static, params)


@nb.njit(cache=True)
def _advance_a0_orca(
    state: AgentState, step: StepArrays, static: StaticArrays, params: StepParams, orca: OrcaParams
) -> int:
    """`_advance` with ``a0_mode: orca``: the agents that chose a0 move by ORCA's velocity
    toward their next waypoint (clipped to |v| <= v0, moved and swept straight, as
    `step_velocities` moves them, but still on their path), avoiding every other agent at
    its `kinematics.current_velocities` and the static edges; the other actions as ever."""
    total = state.headings.size
    n = params.agent_count
    actions = step.actions
    navigating = actions == NAVIGATE
    positions = state.positions
    current = current_velocities(state.headings, state.velocity, actions, params.speed)
    preferred = preferred_velocities(
        positions, state.goals, state.waypoints, state.waypoint_count, state.waypoint_next, orca.max_speed,
        state.trial_steps, orca.perturbation,
    )  # fmt: skip
    chosen = orca_velocities_of(
        positions.reshape(total // n, n, 2), current, preferred, static, orca, navigating
    )
    velocities = step.velocities
    for a in range(total):  # clipped as `World._as_velocities` clips
        norm = math.hypot(chosen[a, 0], chosen[a, 1])
        scale = params.speed / norm if norm > params.speed else 1.0
        velocities[a, 0], velocities[a, 1] = chosen[a, 0] * scale, chosen[a, 1] * scale
    state.previous[:] = positions
    apply_actions(
        positions, state.headings, np.where(navigating, STAY, actions), state.waypoints, state.waypoint_count,
        state.waypoint_next, params.speed, params.turn_rate, state.moved, state.velocity, state.deviated,
    )  # fmt: skip
    for a in range(total):
        if navigating[a]:
            move_by_velocity(
                a, positions, state.headings, velocities, state.waypoints, state.waypoint_count,
                state.waypoint_next, params.speed, state.moved, state.velocity,
            )  # fmt: skip
    return _judge(state, actions, static, params)


@nb.njit(cache=True)
def _judge(state: AgentState, actions: np.ndarray, static: StaticArrays, params: StepParams) -> int:
    """Steps 2-5 after the kinematics moved every agent from ``state.previous``; returns
    trials ended."""
    total = state.headings.size
    n = params.agent_count
    positions = state.positions.reshape(total // n, n, 2)
    hit_agent = _agent_contacts(positions, params.collision_distance).reshape(total)
    hit_static = _static_contacts(
        state.previous.reshape(positions.shape), positions, params.agent_radius, static.segments,
        static.worlds, static.origins, static.cell_start, static.cell_segments, static.cell_size,
    ).reshape(total)  # fmt: skip
    ended = _settle(state, actions, hit_agent, hit_static, params)
    crowding = params.rewards.crowding
    if crowding != 0.0:
        crowded = _agent_contacts(positions, params.crowding_distance).reshape(total)
        for a in range(total):
            if crowded[a]:
                state.step_rewards[a] += crowding
    return ended


@nb.njit(cache=True)
def _settle(
    state: AgentState, actions: np.ndarray, hit_agent: np.ndarray, hit_static: np.ndarray, params: StepParams
) -> int:
    """Outcomes and rewards of one step for every agent; returns how many trials ended."""
    ended = 0
    terms = params.rewards
    r2 = params.arrival_radius * params.arrival_radius
    positions, goals, trial_steps = state.positions, state.goals, state.trial_steps
    for a in range(positions.shape[0]):
        trial_steps[a] += 1
        state.travelled[a] += state.moved[a]
        reward = terms.step
        if actions[a] == NAVIGATE:
            reward += terms.navigation
        dx = positions[a, 0] - goals[a, 0]
        dy = positions[a, 1] - goals[a, 1]
        outcome = 0
        if hit_static[a]:
            outcome = Outcome.COLLIDED_STATIC
        elif hit_agent[a]:
            outcome = Outcome.COLLIDED_AGENT
        elif dx * dx + dy * dy <= r2:
            outcome = Outcome.ARRIVED
        elif trial_steps[a] >= params.max_trial_steps:
            outcome = Outcome.TIMEOUT
        if outcome == Outcome.ARRIVED:
            reward += terms.arrival
        elif outcome == Outcome.COLLIDED_AGENT or outcome == Outcome.COLLIDED_STATIC:
            reward += terms.collision
        state.step_rewards[a] = reward
        state.outcomes[a] = outcome
        if outcome != 0:
            ended += 1
    return ended


@nb.njit(cache=True, nogil=True)
def _sense(
    agents: np.ndarray,
    state: AgentState,
    static: StaticArrays,
    params: SenseParams,
    observations: np.ndarray,
    seen: np.ndarray,
) -> None:
    """Observations of ``agents`` and how many distinct agents each one's rays hit (compiled)."""
    total = state.headings.size
    n = params.agent_count
    distance, hit = _cast_rays(
        state.positions.reshape(total // n, n, 2), state.headings.reshape(total // n, n), params.basis,
        params.agent_radius, params.ray_range, agents, static.segments, static.worlds, static.origins,
        static.cell_start, static.cell_segments, static.cell_size,
    )  # fmt: skip
    encode_observations(distance, hit, agents, state, params, observations)
    stamp = np.full(n, -1, dtype=np.int64)
    for row in range(agents.shape[0]):
        count = 0
        for j in range(hit.shape[1]):
            other = hit[row, j]
            if other >= 0 and stamp[other] != row:
                stamp[other] = row
                count += 1
        seen[row] = count


@nb.njit(cache=True)
def _check_actions(actions: np.ndarray, deviated: np.ndarray, action_mask: np.ndarray) -> int:
    """`_step_kernel`'s checks alone: `INVALID_ACTIONS`, `REPLAN` or 0 (compiled)."""
    replan = False
    for a in range(actions.shape[0]):
        act = actions[a]
        if act < 0 or act >= ACTION_COUNT or not action_mask[a, act]:
            return INVALID_ACTIONS
        replan |= deviated[a] and act == NAVIGATE
    return REPLAN if replan else 0


@nb.njit(cache=True, nogil=True)
def _step_kernel(
    state: AgentState,
    step: StepArrays,
    closed: ClosedTrials,
    static: StaticArrays,
    params: StepParams,
    sense: SenseParams,
    restart: RestartState,
    status: np.ndarray,
) -> int:
    """One whole step in one compiled call, when it can; returns trials ended.

    First the actions are checked, changing nothing: `INVALID_ACTIONS` when one is out of
    range or masked, `REPLAN` when a deviated agent chose a0 (the caller replans it and
    calls again). Then `_advance` and the step's rewards. When no trial ended, every agent
    is observed. Else `_close_trials`, then, for one world whose slots have fixed region
    pairs (``restart.slot_pairs``) and at most `_POOLED_SLOTS` ended agents,
    `trials.start_trials_from_pools` and, once it is DONE, every agent is observed.
    ``status`` gets that call's (code, row, needed), or `NOT_RESTARTED` when it was not
    made: the caller finishes the step.
    """
    code = _check_actions(step.actions, state.deviated, step.action_mask)
    if code != 0:
        return code
    ended = _advance(state, step.actions, static, params)
    return _finish_step(ended, state, step, closed, static, params, sense, restart, status)


@nb.njit(cache=True, nogil=True)
def _velocity_step_kernel(
    state: AgentState,
    step: StepArrays,
    closed: ClosedTrials,
    static: StaticArrays,
    params: StepParams,
    sense: SenseParams,
    restart: RestartState,
    status: np.ndarray,
) -> int:
    """`_step_kernel` with every agent moved by ``step.velocities`` instead of its action
    (`kinematics.apply_velocities`); ``step.actions`` (all a1) only keeps r0 out of the
    rewards. Nothing to check or replan: returns trials ended."""
    ended = _advance_by_velocity(state, step, static, params)
    return _finish_step(ended, state, step, closed, static, params, sense, restart, status)


@nb.njit(cache=True, nogil=True)
def _a0_orca_step_kernel(
    state: AgentState,
    step: StepArrays,
    closed: ClosedTrials,
    static: StaticArrays,
    params: StepParams,
    sense: SenseParams,
    restart: RestartState,
    status: np.ndarray,
    orca: OrcaParams,
) -> int:
    """`_step_kernel` with ``a0_mode: orca`` (`_advance_a0_orca`); ``orca``: ORCA's parameters."""
    code = _check_actions(step.actions, state.deviated, step.action_mask)
    if code != 0:
        return code
    ended = _advance_a0_orca(state, step, static, params, orca)
    return _finish_step(ended, state, step, closed, static, params, sense, restart, status)


@nb.njit(cache=True)
def _finish_step(
    ended: int,
    state: AgentState,
    step: StepArrays,
    closed: ClosedTrials,
    static: StaticArrays,
    params: StepParams,
    sense: SenseParams,
    restart: RestartState,
    status: np.ndarray,
) -> int:
    """The step kernels' part after the kinematics: rewards, observations, closed trials and
    pooled restarts (see `_step_kernel`); returns ``ended``."""
    step.rewards[:] = state.step_rewards
    everyone = np.arange(state.headings.size)
    if ended == 0:
        _sense(everyone, state, static, sense, step.observations, step.seen)
        return 0
    _close_trials(ended, state, step.rewards, closed, static, sense)
    status[0] = NOT_RESTARTED
    if restart.slot_pairs.shape[0] == 0 or ended > _POOLED_SLOTS:
        return ended
    ids = closed.agents[:ended]
    for a in ids:
        restart.pending[a] = True
    # np.int64(0), not 0: numba compiles a callee again for each literal argument (Literal[int](0))
    status[0], status[1], status[2] = start_trials_from_pools(
        ids, restart.slot_pairs[ids], np.int64(0), restart, state.positions[: params.agent_count], state
    )
    if status[0] == DONE:
        _sense(everyone, state, static, sense, step.observations, step.seen)
    return ended


@nb.njit(cache=True)
def _close_trials(
    count: int,
    state: AgentState,
    rewards: np.ndarray,
    closed: ClosedTrials,
    static: StaticArrays,
    sense: SenseParams,
) -> None:
    """Step 6's first half for the ``count`` ended agents (compiled), into the first
    ``count`` rows of ``closed``: their ids, final observations, last rewards and
    outcomes, and trial records; the new trial's zero reward into ``rewards``."""
    k = 0
    for a in range(state.outcomes.shape[0]):
        if state.outcomes[a] != 0:
            closed.agents[k] = a
            k += 1
    ids = closed.agents[:count]
    _sense(ids, state, static, sense, closed.observations, closed.seen)
    _fill_records(closed.records, ids, state)
    for i in range(count):
        a = ids[i]
        closed.rewards[i] = state.step_rewards[a]
        closed.outcomes[i] = state.outcomes[a]
        rewards[a] = 0.0


@nb.njit(cache=True)
def _start_trials_and_sense(
    agents: np.ndarray,
    pairs: np.ndarray,
    first_row: int,
    restart: RestartState,
    world_positions: np.ndarray,
    state: AgentState,
    static: StaticArrays,
    sense: SenseParams,
    observations: np.ndarray,
    seen: np.ndarray,
) -> tuple[int, int, int]:
    """`trials.start_trials_from_pools` (its arguments first), then, once it is DONE,
    the `_sense` of every agent in the same call."""
    code, row, needed = start_trials_from_pools(agents, pairs, first_row, restart, world_positions, state)
    if code == DONE:
        _sense(np.arange(state.headings.size), state, static, sense, observations, seen)
    return code, row, needed


@nb.njit(cache=True)
def _fill_records(records: np.ndarray, ended: np.ndarray, state: AgentState) -> None:
    """Write the TRIAL_DTYPE record of each ended agent's trial."""
    for k in range(ended.shape[0]):
        a, record = ended[k], records[k]
        record.agent_id = a
        record.start[0], record.start[1] = state.starts[a, 0], state.starts[a, 1]
        record.goal[0], record.goal[1] = state.goals[a, 0], state.goals[a, 1]
        record.shortest_length = state.shortest[a]
        record.travelled_distance = state.travelled[a]
        record.step_count = state.trial_steps[a]
        record.outcome = state.outcomes[a]


class _AgentField:
    """A `World` attribute that reads the field of the same name of its `AgentState`."""

    def __set_name__(self, owner: type, name: str) -> None:
        self.name = name

    def __get__(self, world: World, owner: type | None = None) -> np.ndarray:
        return getattr(world._agents, self.name)


def _resolve(kernel: Any, args: tuple) -> Callable[..., Any]:
    """The overload of compiled ``kernel`` for the types of ``args``, to be called directly.

    A numba dispatcher types every argument on every call; for the step kernel's named
    containers, some 50 arrays, that is a sizeable part of a step of 80 agents. `World`
    builds every array it passes to the step kernel (their dtypes, layouts and flags are
    fixed by construction; the caller's actions are copied into an int64 buffer), so the
    overload found for the first step after a reset fits every later one. ``compile``
    loads it from numba's cache, or compiles it, as a plain call would.
    """
    return kernel.compile(tuple(kernel.typeof_pyval(arg) for arg in args))


def _run_parallel(kernels: list[Callable[..., Any]], calls: list[tuple]) -> list:
    """``kernels[i](*calls[i])`` for every i, the first on this thread and the others on helpers."""
    if len(calls) == 1:
        return [kernels[0](*calls[0])]
    pool = _helpers()
    futures = [pool.submit(kernel, *call) for kernel, call in zip(kernels[1:], calls[1:], strict=True)]
    first = kernels[0](*calls[0])
    return [first, *(future.result() for future in futures)]


class World:
    """W worlds × N agents of one scenario, vectorised over all agents.

    Args:
        scenario: the map and the start/goal rule.
        config: physical, sensing and reward parameters.
        agent_count: N per world (default: the scenario's).
        world_count: W.
        seed: fixes every random draw (obstacles, starts, goals).
        threads: how many threads step the worlds (at most W). With more than one, the
            worlds are split into that many contiguous chunks whose kinematics, contacts
            and sensing run in parallel (the kernels release the GIL); ended trials are
            re-initialised in world order on the calling thread, so the results are
            bit-identical for every thread count. Serial by default: on a machine with few
            cores, busy with other work, two threads can be slower than one
            (docs/benchmarks.md).
    """

    # Flat (A, ...) per-agent arrays, views of the `AgentState` (rebuilt by each reset).
    starts = _AgentField()
    goals = _AgentField()
    shortest = _AgentField()
    travelled = _AgentField()
    trial_steps = _AgentField()
    velocity = _AgentField()
    waypoints = _AgentField()
    waypoint_count = _AgentField()
    waypoint_next = _AgentField()

    def __init__(
        self,
        scenario: Scenario,
        config: WorldConfig | None = None,
        agent_count: int | None = None,
        world_count: int = 1,
        seed: int = 0,
        threads: int = 1,
    ) -> None:
        self.scenario = scenario
        self.config = config or WorldConfig()
        self.agent_count = int(agent_count if agent_count is not None else scenario.agent_count)
        self.world_count = int(world_count)
        if self.agent_count < 1:
            raise ValueError(f"agent_count: must be >= 1, got {agent_count}")
        if self.world_count < 1:
            raise ValueError(f"world_count: must be >= 1, got {world_count}")
        threads = int(threads)
        if threads < 1:
            raise ValueError(f"threads: must be >= 1, got {threads}")
        chunk_count = min(threads, self.world_count)
        # World ranges [w0, w1) of the chunks stepped in parallel; one chunk: the serial path.
        self._chunk_bounds = [
            (c * self.world_count // chunk_count, (c + 1) * self.world_count // chunk_count)
            for c in range(chunk_count)
        ]
        self.seed = seed
        fields = observation_layout(self.config)
        self.spec = WorldSpec(
            scenario=scenario.name,
            world_count=self.world_count,
            agent_count=self.agent_count,
            observation_fields=fields,
            observation_size=observation_size(self.config),
            action_names=ACTION_NAMES,
        )
        total = self.world_count * self.agent_count
        self._ids = np.arange(total, dtype=np.int32)
        self._all = np.arange(total, dtype=np.int64)
        self._step_params = StepParams.from_config(self.config, self.agent_count)
        mask = np.ones((total, ACTION_COUNT), dtype=bool)
        if self.config.mask_a0:
            mask[:, NAVIGATE] = False
        self._action_mask = _frozen(mask)  # without blocked moves
        self._mask = self._action_mask  # the last batch's mask: the next actions must fit it
        self._contact: np.ndarray | None = None  # (A, 3): MOVES masked by mask_contact_moves
        #: Paths `_move_ends` planned for the deviated agents from their current poses
        #: (None: unreachable from there), reused by the next `_replan`.
        self._planned: dict[int, np.ndarray | None] = {}
        self._no_terminal = _NoTerminal(
            ids=_frozen(np.zeros(0, dtype=np.int32)),
            obs=_frozen(np.zeros((0, self.spec.observation_size), dtype=np.float32)),
            rewards=_frozen(np.zeros(0, dtype=np.float32)),
            outcomes=_frozen(np.zeros(0, dtype=np.int8)),
            interrupted=_frozen(np.zeros(0, dtype=bool)),
            trials=_frozen(np.zeros(0, dtype=TRIAL_DTYPE)),
        )
        self._closed = ClosedTrials.empty(total, self.spec.observation_size)
        self._closed_raw = self._closed.records.view(np.uint8).reshape(total, TRIAL_DTYPE.itemsize)
        self._pending = np.zeros(self.agent_count, dtype=bool)  # `start_trials_from_pools`
        self._restart_status = np.zeros(3, dtype=np.int64)
        self._actions = np.zeros(total, dtype=np.int64)  # the step's actions, as the kernels read them
        self._velocities = np.zeros((total, 2))  # the step's velocities (`step_velocities`)
        self._still = np.full(total, STAY, dtype=np.int64)  # the actions of a velocity step
        #: The kernel of `step` and what it takes after the common arguments: ORCA's
        #: parameters (the `OrcaConfig` defaults) with ``a0_mode: orca``.
        self._action_kernel: Any = _step_kernel
        self._extra_args: dict[Any, tuple] = {}
        if self.config.a0_mode == "orca":
            self._action_kernel = _a0_orca_step_kernel
            self._extra_args[_a0_orca_step_kernel] = (OrcaConfig().params(self.config),)
        #: `_resolve(kernel, ...)` of each step kernel used since the last reset or new waypoint
        #: buffer, and the same per chunk.
        self._step_calls: dict[Any, Callable[..., int]] = {}
        self._chunk_calls: dict[Any, list[Callable[..., int]]] = {}
        self._ready = False

    # ----------------------------------------------------------------- life cycle

    def reset(self, seed: int | None = None) -> StepBatch:
        """Draw new layouts and start a fresh trial for every agent."""
        if seed is not None:
            self.seed = seed
        self._rng = np.random.default_rng(self.seed)
        cfg, w_count, n = self.config, self.world_count, self.agent_count
        total = w_count * n
        self.layouts: list[Layout] = []
        self._navmeshes: list[NavMesh] = []
        self._spawners: list[Spawner] = []
        self._pools: list[CandidatePools] = []
        shared = not self.scenario.redraws_layout
        for w in range(w_count):
            if shared and w > 0:
                self.layouts.append(self.layouts[0])
                self._navmeshes.append(self._navmeshes[0])
                self._spawners.append(self._spawners[0])
                self._pools.append(self._pools[0])
                continue
            layout = self.scenario.layout(self._rng, cfg, agent_count=n)
            self.layouts.append(layout)
            self._navmeshes.append(NavMesh.build(layout, cfg.nav_inflation))
            self._spawners.append(Spawner(self.scenario, layout, cfg, n))
            self._pools.append(CandidatePools.empty(self._spawners[-1].pair_count))
        self.arena_size = self.layouts[0].size
        self._separation2 = [spawner.separation**2 for spawner in self._spawners]
        self._planners = [navmesh.planner_arrays for navmesh in self._navmeshes]
        spawner = self._spawners[0]
        slot_pairs = spawner.slot_pairs
        if w_count > 1 or not spawner.pair_count or slot_pairs is None:
            slot_pairs = np.zeros(0, dtype=np.int64)  # the step kernel leaves restarts to Python
        # One world's pools and rules per world; the step kernel's also has the slots' pairs.
        self._restarts = [
            RestartState.of(
                self._pools[w],
                np.zeros(0, dtype=np.int64),
                self._pending,
                self._separation2[w],
                cfg.min_trip_length,
                cfg.arrival_radius,
                self._planners[w],
            )  # fmt: skip
            for w in range(w_count)
        ]
        self._restart = self._restarts[0]._replace(slot_pairs=slot_pairs)
        static = StaticIndex.build(
            [layout.segments() for layout in self.layouts],
            np.array([layout.half_size for layout in self.layouts]),
            cfg.ray_range + cfg.agent_radius,
        )
        # Its per-world rows hold global segment and cell offsets: a chunk's index is its worlds' rows.
        self._static = StaticArrays.from_index(static)
        self._sense_params = SenseParams.from_config(cfg, n, ray_basis(cfg.ray_count), self.arena_size)
        self._agents = AgentState.zeros(total)
        self._step_calls, self._chunk_calls = {}, {}
        for w in range(w_count):
            self._start_trials(w, np.arange(n))
        self._ready = True
        return self._batch(np.zeros(total, dtype=np.float32), *self._observe(self._all))

    @property
    def positions(self) -> np.ndarray:
        """(W, N, 2) agent centres, a view of the flat `AgentState.positions`."""
        return self._agents.positions.reshape(self.world_count, self.agent_count, 2)

    @property
    def headings(self) -> np.ndarray:
        """(W, N) headings in radians, a view of the flat `AgentState.headings`."""
        return self._agents.headings.reshape(self.world_count, self.agent_count)

    @property
    def static(self) -> StaticArrays:
        """Every world's static segments and their grid, as the kernels read them (rebuilt by
        each reset; never mutated)."""
        return self._static

    def navmesh(self, world: int) -> NavMesh:
        """The navmesh world ``world`` plans on (rebuilt by each reset; never mutated)."""
        return self._navmeshes[world]

    def step(self, actions: np.ndarray) -> StepBatch:
        """Advance every world by one step; ``actions`` holds one int per agent id, or, in
        velocity mode (``config.action_mode``), one velocity per agent in its own frame:
        (A, 2) or (W, N, 2), x ahead and y to its left (the frame of the observations'
        goal and path directions), moved as by `step_velocities` once turned into the
        world's frame."""
        if not self._ready:
            raise RuntimeError("step() called before reset()")
        if self.config.action_mode == "velocity":
            self._as_velocities(actions, frame=self._agents.headings)
            return self._step_with(_velocity_step_kernel, self._still)
        return self._step_with(self._action_kernel, self._as_actions(actions))

    def step_velocities(self, velocities: np.ndarray) -> StepBatch:
        """Advance every world by one step in which each agent moves by its own velocity.

        ``velocities``: (A, 2) or (W, N, 2) finite floats, world units per step, in agent id
        order; a vector longer than v0 is scaled down to v0. Each agent moves straight by
        its vector and faces the direction it moved (a zero vector: it stays, heading kept);
        its next waypoint advances when it ends within v0 of it (never past the last one),
        and it counts as having left its path (a later a0 replans). Contacts, arrivals,
        timeouts, rewards (no r0: nobody chose a0), restarts and observations are those of
        `step`. The action mask is neither read nor changed.

        Raises:
            ValueError: the shape is wrong or a value is not finite (nothing changes).
        """
        if not self._ready:
            raise RuntimeError("step_velocities() called before reset()")
        self._as_velocities(velocities)
        return self._step_with(_velocity_step_kernel, self._still)

    def _step_with(self, kernel: Any, acts: np.ndarray) -> StepBatch:
        """One step by ``kernel`` (`_step_kernel`, `_a0_orca_step_kernel` or
        `_velocity_step_kernel`) on ``acts``."""
        if len(self._chunk_bounds) > 1:
            return self._step_chunks(kernel, acts)
        total = len(self._all)
        obs = np.empty((total, self.spec.observation_size), dtype=np.float32)
        seen = np.empty(total, dtype=np.int32)
        rewards = np.empty(total, dtype=np.float32)
        status = self._restart_status
        step = StepArrays(acts, self._mask, obs, seen, rewards, self._velocities)
        while True:
            args = (
                self._agents, step, self._closed, self._static, self._step_params, self._sense_params,
                self._restart, status, *self._extra_args.get(kernel, ()),
            )  # fmt: skip
            call = self._step_calls.get(kernel)
            if call is None:  # after a reset, or a new waypoint buffer
                call = self._step_calls[kernel] = _resolve(kernel, args)
            ended_count = call(*args)
            if ended_count == INVALID_ACTIONS:
                raise self._action_error(acts)
            if ended_count != REPLAN:
                break
            self._replan(np.flatnonzero(self._agents.deviated & (acts == NAVIGATE)))
        if ended_count == 0:
            return self._batch(rewards, obs, seen)
        closed = self._closed
        ended = closed.agents[:ended_count]
        outcomes = closed.outcomes[:ended_count].copy()
        terminal = (
            ended.astype(np.int32), closed.observations[:ended_count].copy(),
            closed.rewards[:ended_count].copy(), outcomes, outcomes == _TIMEOUT,
            _copy_records(self._closed_raw[:ended_count]),
        )  # fmt: skip
        if status[0] == DONE:  # the kernel restarted the trials and observed every agent
            sensed = True
        elif status[0] != NOT_RESTARTED:  # it stopped halfway: resume from its row
            first = (int(status[0]), int(status[1]), int(status[2]))
            left = self._start_pooled_trials(0, ended, (obs, seen), first)
            if left.size:
                self._start_sampled_trials(0, left)
            sensed = left.size == 0
        elif self.world_count == 1:
            sensed = self._start_trials(0, ended, (obs, seen))
        else:
            worlds = ended // self.agent_count
            chosen = np.unique(worlds)
            for w in chosen:
                out = (obs, seen) if w == chosen[-1] else None
                sensed = self._start_trials(int(w), ended[worlds == w] % self.agent_count, out)
        if not sensed:
            self._sense_into(self._all, obs, seen)
        return StepBatch(self._ids, obs, rewards, self._update_mask(), *terminal, seen)

    def _step_chunks(self, kernel: Any, acts: np.ndarray) -> StepBatch:
        """`step` with the worlds split into chunks stepped in parallel (same results).

        The actions are checked for every world first, so a refused step changes nothing;
        then each chunk runs `_step_kernel` on views of its agents and worlds
        (`state.chunk`; it senses its agents when none of its trials ended); ended trials
        are re-initialised in world order, as `step` does; then the chunks that had ended
        trials are sensed in parallel.
        """
        n, total = self.agent_count, len(self._all)
        obs = np.empty((total, self.spec.observation_size), dtype=np.float32)
        seen = np.empty(total, dtype=np.int32)
        rewards = np.empty(total, dtype=np.float32)
        while kernel is not _velocity_step_kernel:
            code = _check_actions(acts, self._agents.deviated, self._mask)
            if code == INVALID_ACTIONS:
                raise self._action_error(acts)
            if code != REPLAN:
                break
            self._replan(np.flatnonzero(self._agents.deviated & (acts == NAVIGATE)))
        step = StepArrays(acts, self._mask, obs, seen, rewards, self._velocities)
        calls = [
            (
                chunk(self._agents, w0, w1, n),
                chunk(step, w0, w1, n),
                chunk(self._closed, w0, w1, n),
                chunk(self._static, w0, w1, n),
                self._step_params,
                self._sense_params,
                self._restart,
                np.zeros(3, np.int64),
                *self._extra_args.get(kernel, ()),
            )  # fmt: skip
            for w0, w1 in self._chunk_bounds
        ]
        if kernel not in self._chunk_calls:  # after a reset, or a new waypoint buffer
            self._chunk_calls[kernel] = [_resolve(kernel, call) for call in calls]
        counts = _run_parallel(self._chunk_calls[kernel], calls)
        if not any(counts):
            return self._batch(rewards, obs, seen)
        closed = self._closed
        parts: list[list[np.ndarray]] = [[], [], [], [], []]
        for (w0, _), count in zip(self._chunk_bounds, counts, strict=True):
            if count:
                rows = slice(w0 * n, w0 * n + count)
                chunk_records = _copy_records(self._closed_raw[rows])
                chunk_records["agent_id"] += w0 * n
                for part, value in zip(parts, (
                    closed.agents[rows] + w0 * n, closed.observations[rows], closed.rewards[rows],
                    closed.outcomes[rows], chunk_records,
                ), strict=True):  # fmt: skip
                    part.append(value)
        ended, final, last, outcomes, trials = (np.concatenate(part) for part in parts)
        terminal = (ended.astype(np.int32), final, last, outcomes, outcomes == _TIMEOUT, trials)
        worlds = ended // n
        for w in np.unique(worlds):
            self._start_trials(int(w), ended[worlds == w] % n)
        calls = [
            (
                self._all[: (w1 - w0) * n],
                chunk(self._agents, w0, w1, n),
                chunk(self._static, w0, w1, n),
                self._sense_params,
                obs[w0 * n : w1 * n],
                seen[w0 * n : w1 * n],
            )  # fmt: skip
            for (w0, w1), count in zip(self._chunk_bounds, counts, strict=True)
            if count
        ]
        _run_parallel([_sense] * len(calls), calls)
        return StepBatch(self._ids, obs, rewards, self._update_mask(), *terminal, seen)

    def place(
        self, agent_id: int, position: np.ndarray, goal: np.ndarray, heading: float | None = None
    ) -> None:
        """Start a new trial for one agent from ``position`` to ``goal`` (scripted setups).

        The path is planned on the agent's navmesh; ``heading`` defaults to facing the
        goal. Observations refresh at the next step.

        Raises:
            ValueError: the agent id is unknown or the goal cannot be reached.
        """
        if not self._ready:
            raise RuntimeError("place() called before reset()")
        if not 0 <= agent_id < len(self._ids):
            raise ValueError(f"agent_id: {agent_id} is not in [0, {len(self._ids)})")
        start = np.asarray(position, dtype=np.float64).reshape(2)
        target = np.asarray(goal, dtype=np.float64).reshape(2)
        navmesh = self._navmeshes[agent_id // self.agent_count]
        waypoints, offsets, lengths = navmesh.plan_paths(start[None], target[None])
        if not np.isfinite(lengths[0]):
            raise ValueError(f"goal: {target.tolist()} is not reachable from {start.tolist()}")
        heading = np.arctan2(*(target - start)[::-1]) if heading is None else heading
        self._begin_trials(
            np.array([agent_id]), np.array([0]), start[None], target[None], np.array([heading]),
            waypoints, offsets, lengths,
        )  # fmt: skip
        self._update_mask()

    # ----------------------------------------------------------------- internals

    def _as_actions(self, actions: np.ndarray) -> np.ndarray:
        """``actions`` as flat int64 ids in the World's buffer; their values are checked by
        `_step_kernel`."""
        acts = np.asarray(actions)
        total = self.world_count * self.agent_count
        if acts.shape not in ((total,), (self.world_count, self.agent_count)):
            raise ValueError(f"actions: expected shape ({total},), got {acts.shape}")
        if acts.dtype.kind not in "iu":
            raise ValueError(f"actions: expected an integer dtype, got {acts.dtype}")
        self._actions[:] = acts.reshape(total)
        return self._actions

    def _as_velocities(self, velocities: np.ndarray, frame: np.ndarray | None = None) -> None:
        """Check ``velocities`` and write them, clipped to |v| <= v0, into the World's buffer;
        given ``frame`` (A,) headings, each is turned from its agent's frame into the world's."""
        total = self.world_count * self.agent_count
        v = np.asarray(velocities)
        if v.shape not in ((total, 2), (self.world_count, self.agent_count, 2)):
            raise ValueError(f"velocities: expected shape ({total}, 2), got {v.shape}")
        if v.dtype.kind not in "iuf":
            raise ValueError(f"velocities: expected a number dtype, got {v.dtype}")
        v = v.reshape(total, 2).astype(np.float64)
        finite = np.isfinite(v).all(axis=1)
        if not finite.all():
            bad = int(np.flatnonzero(~finite)[0])
            raise ValueError(f"velocities[{bad}]: {v[bad].tolist()} is not finite")
        if frame is not None:
            v = agent_frame_to_world(v, frame)
        norm = np.hypot(v[:, 0], v[:, 1])
        speed = self.config.speed
        scale = np.where(norm > speed, speed / np.where(norm > 0, norm, 1.0), 1.0)
        np.multiply(v, scale[:, None], out=self._velocities)

    def _action_error(self, acts: np.ndarray) -> ValueError:
        """The error for the first action `_step_kernel` rejected."""
        bad = np.flatnonzero((acts < 0) | (acts >= ACTION_COUNT))
        if bad.size:
            return ValueError(f"actions[{bad[0]}]: {acts[bad[0]]} is not in [0, {ACTION_COUNT})")
        a = int(np.flatnonzero(~self._mask[self._all, acts])[0])
        act = int(acts[a])
        name = ACTION_NAMES[act]
        reason = self.mask_reason(a, act)
        return ValueError(f"actions[{a}]: action {act} ({name}) is masked for this agent: {reason}")

    def mask_reason(self, agent: int, action: int) -> str:
        """Why the current action mask rules ``action`` out for agent index ``agent``."""
        if not self._action_mask[agent, action]:
            return "mask_a0 is on in this world"
        if self._contact is not None and action in MOVES and self._contact[agent, MOVES.index(action)]:
            return "the move could end in contact with another agent (mask_contact_moves)"
        if self.config.mask_blocked_moves and action in (FORWARD, BACKWARD):
            return "the move would hit a static obstacle (mask_blocked_moves)"
        return MASKED_BY_LAST_STEP

    def _update_mask(self) -> np.ndarray:
        """The action mask for the agents' current poses (a new read-only array when
        ``mask_blocked_moves`` is on: a2 / a5 are masked where they would hit a static edge;
        and when ``mask_contact_moves`` is on: a0 / a2 / a5 where they could end in contact
        with another agent, `collisions.contact_moves`)."""
        cfg = self.config
        self._planned = {}  # the poses it was planned from are gone
        if not (cfg.mask_blocked_moves or cfg.mask_contact_moves):
            return self._mask
        mask = self._action_mask.copy()
        if cfg.mask_blocked_moves:
            static = self._static
            blocked = _blocked_moves(
                self.positions, self.headings, cfg.agent_radius, cfg.speed, static.segments, static.worlds,
                static.origins, static.cell_start, static.cell_segments, static.cell_size,
            ).reshape(-1, 2)  # fmt: skip
            mask[:, FORWARD] &= ~blocked[:, 0]
            mask[:, BACKWARD] &= ~blocked[:, 1]
        if cfg.mask_contact_moves:
            ends = self._move_ends().reshape(self.world_count, self.agent_count, len(MOVES), 2)
            self._contact = _contact_moves(self.positions, ends, cfg.collision_distance, cfg.speed).reshape(
                -1, len(MOVES)
            )
            mask[:, list(MOVES)] &= ~self._contact
        self._mask = _frozen(mask)
        return self._mask

    def _move_ends(self) -> np.ndarray:
        """(A, 3, 2): where a0, a2 and a5 would put each agent this step. A deviated agent's
        a0 follows the path it would replan before moving (`_replan`), planned here on copies."""
        cfg = self.config
        agent = self._agents
        ends = move_ends(
            agent.positions, agent.headings, agent.waypoints, agent.waypoint_count, agent.waypoint_next,
            cfg.speed,
        )  # fmt: skip
        if cfg.mask_a0:
            return ends
        deviated = np.flatnonzero(self._agents.deviated)
        plans = list(self._plans(deviated))
        self._planned = dict.fromkeys(deviated.tolist()) | dict(plans)
        if plans:
            agents = np.array([agent for agent, _ in plans])
            longest = max(len(path) for _, path in plans)
            waypoints = np.zeros((len(plans), longest, 2))
            for row, (_, path) in enumerate(plans):
                waypoints[row, : len(path)] = path
            count = np.array([len(path) for _, path in plans], dtype=np.int64)
            first = np.ones(len(plans), dtype=np.int64)  # as `_set_path`
            replanned = move_ends(
                agent.positions[agents], agent.headings[agents], waypoints, count, first, cfg.speed
            )
            ends[agents, 0] = replanned[:, 0]
        return ends

    def _observe(self, agents: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Observations of ``agents`` (int64 ids) and the agents each one's rays hit."""
        obs = np.empty((len(agents), self.spec.observation_size), dtype=np.float32)
        seen = np.empty(len(agents), dtype=np.int32)
        self._sense_into(agents, obs, seen)
        return obs, seen

    def _sense_into(self, agents: np.ndarray, obs: np.ndarray, seen: np.ndarray) -> None:
        _sense(agents, self._agents, self._static, self._sense_params, obs, seen)

    def _batch(self, rewards: np.ndarray, obs: np.ndarray, seen: np.ndarray) -> StepBatch:
        """The batch of a step (or reset) in which no trial ended."""
        e = self._no_terminal
        return StepBatch(
            self._ids, obs, rewards, self._update_mask(), e.ids, e.obs, e.rewards, e.outcomes,
            e.interrupted, e.trials, seen,
        )  # fmt: skip

    def _start_trials(
        self, world: int, slots: np.ndarray, sense_into: tuple[np.ndarray, np.ndarray] | None = None
    ) -> bool:
        """Fresh start, goal and path for ``slots`` of ``world`` (re-initialisation).

        With ``sense_into`` = (observations, seen), the compiled path may also observe
        every agent into those arrays once the trials start; returns whether it did.
        """
        spawner = self._spawners[world]
        if spawner.pair_count and len(slots) <= _POOLED_SLOTS:
            slots = self._start_pooled_trials(world, np.asarray(slots, dtype=np.int64), sense_into)
            if slots.size == 0:
                return sense_into is not None
        self._start_sampled_trials(world, slots)
        return False

    def _start_pooled_trials(
        self,
        world: int,
        slots: np.ndarray,
        sense_into: tuple[np.ndarray, np.ndarray] | None,
        first: tuple[int, int, int] | None = None,
    ) -> np.ndarray:
        """The compiled path (`trials`); returns the slots it could not place.

        ``first``: the (code, row, needed) of a call the step kernel already made for
        these slots (it marked them pending); the loop resumes from there.
        """
        n = self.agent_count
        spawner, pools, pending = self._spawners[world], self._pools[world], self._pending
        pairs = spawner.pairs_for(self._rng, slots)
        agents, refills = slots + world * n if world else slots, 0
        if first is None:
            pending[slots] = True
            code, row, needed = self._pooled_call(world, agents, pairs, 0, sense_into)
        else:
            code, row, needed = first
        while code != DONE:
            if code == POOL_EMPTY:
                refills += 1
                if refills > _MAX_REFILLS or pools.refill(spawner, self._rng, int(pairs[row])) == 0:
                    left = np.flatnonzero(pending)
                    pending[:] = False
                    return left
            else:
                self._grow_waypoints(needed)
            code, row, needed = self._pooled_call(world, agents, pairs, row, sense_into)
        return slots[:0]

    def _pooled_call(
        self,
        world: int,
        agents: np.ndarray,
        pairs: np.ndarray,
        row: int,
        sense_into: tuple[np.ndarray, np.ndarray] | None,
    ) -> tuple[int, int, int]:
        """One `start_trials_from_pools` call from ``row``, observing every agent after it
        when it is DONE and ``sense_into`` is given."""
        n = self.agent_count
        world_positions = self._agents.positions[world * n : (world + 1) * n]
        call = (agents, pairs, row, self._restarts[world], world_positions)
        if sense_into is None:
            return start_trials_from_pools(*call, self._agents)
        return _start_trials_and_sense(*call, self._agents, self._static, self._sense_params, *sense_into)

    def _start_sampled_trials(self, world: int, slots: np.ndarray) -> None:
        """The general path: `Spawner.sample`, then plan, until every slot has a trial."""
        n, cfg = self.agent_count, self.config
        others = np.ones(n, dtype=bool)
        others[slots] = False
        occupied = self.positions[world][others]
        pending = np.asarray(slots, dtype=np.int64)
        navmesh, spawner = self._navmeshes[world], self._spawners[world]
        for _ in range(_MAX_SPAWN_ROUNDS):
            starts, goals, headings = spawner.sample(self._rng, pending, occupied)
            waypoints, offsets, lengths = navmesh.plan_paths(starts, goals)
            ok = np.isfinite(lengths) & (lengths >= cfg.min_trip_length)
            keep = np.flatnonzero(ok)
            self._begin_trials(
                world * n + pending[keep], keep, starts, goals, headings, waypoints, offsets, lengths
            )
            if keep.size == pending.size:
                return
            occupied = np.vstack([occupied, starts[keep]])
            pending = pending[~ok]
        raise SpawnError(
            f"{self.scenario.source}: spawn: no reachable goal found for slots "
            f"{pending.tolist()} after {_MAX_SPAWN_ROUNDS} rounds"
        )

    def _begin_trials(
        self,
        agents: np.ndarray,
        rows: np.ndarray,
        starts: np.ndarray,
        goals: np.ndarray,
        headings: np.ndarray,
        waypoints: np.ndarray,
        offsets: np.ndarray,
        lengths: np.ndarray,
    ) -> None:
        """Install trial ``rows[i]`` of a planned batch (CSR ``offsets``) for ``agents[i]``."""
        if len(waypoints) > self.waypoints.shape[1]:  # some path may not fit: grow
            self._grow_waypoints(int(np.diff(offsets).max()))
        install_trials(
            agents, rows, starts, goals, headings, waypoints, offsets, lengths,
            self.config.arrival_radius, self._agents,
        )  # fmt: skip

    def _replan(self, agents: np.ndarray) -> None:
        """New paths from where deviated agents stand now (they chose a0 again); those
        `_move_ends` planned from these poses are taken from it, not planned again."""
        cached = [a for a in agents.tolist() if a in self._planned]
        fresh = np.setdiff1d(agents, cached) if cached else agents
        for agent in cached:
            path = self._planned.pop(agent)
            if path is not None:
                self._set_path(agent, path)
        for agent, path in self._plans(fresh):
            self._set_path(agent, path)
        self._agents.deviated[agents] = False

    def _plans(self, agents: np.ndarray) -> Iterator[tuple[int, np.ndarray]]:
        """(agent, waypoints) of a new path from where each of ``agents`` stands to its goal;
        an agent whose goal cannot be reached from there keeps its path and is left out."""
        worlds = agents // self.agent_count
        for w in np.unique(worlds):
            chosen = agents[worlds == w]
            waypoints, offsets, lengths = self._navmeshes[w].plan_paths(
                self._agents.positions[chosen], self.goals[chosen]
            )
            for i, a in enumerate(chosen):
                if np.isfinite(lengths[i]):
                    yield int(a), waypoints[offsets[i] : offsets[i + 1]]

    def _grow_waypoints(self, needed: int) -> None:
        """Make room for paths of ``needed`` waypoints."""
        if needed > self.waypoints.shape[1]:
            grown = np.zeros((len(self.waypoints), 2 * needed, 2))
            grown[:, : self.waypoints.shape[1]] = self.waypoints
            self._agents = self._agents._replace(waypoints=grown)
            self._step_calls, self._chunk_calls = {}, {}

    def _set_path(self, agent: int, path: np.ndarray) -> None:
        self._grow_waypoints(len(path))
        self.waypoints[agent, : len(path)] = path
        self.waypoint_count[agent] = len(path)
        self.waypoint_next[agent] = 1
