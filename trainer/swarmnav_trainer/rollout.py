"""Collect experience from remote sessions into a step-major rollout.

Every agent of a session decides at every step (DecisionSteps lists all of them, in
agent-id order), so a rollout is T steps × S slots, a slot being one agent of one
session (the trainer collects ceil(``ppo.buffer_size`` / S) steps; S may change at a
reset, when a mixture draws another N). An agent whose trial ended is in both lists of
the same step: its TerminalSteps row closes the transition it was in (reward, done), its
DecisionSteps row starts the next trial. A timeout (``interrupted``) is not a real end: its transition gets
``γ·V(final observation)`` added to the reward, so cutting the bootstrap there is exact.
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
import torch
from swarmnav import TRIAL_DTYPE, Client, DecisionSteps, SwarmnavError, TerminalSteps

from .model import ActorCritic
from .ppo import Batch
from .stacking import ObservationStack


@dataclass
class Rollout:
    """T steps × S slots of experience."""

    obs: np.ndarray  # [T, S, D] float32
    action_mask: np.ndarray  # [T, S, 6] bool
    actions: np.ndarray  # [T, S] int64, or [T, S, V] float32 for a Gaussian head's velocities
    log_probs: np.ndarray  # [T, S] float32
    values: np.ndarray  # [T, S] float32
    rewards: np.ndarray  # [T, S] float32
    dones: np.ndarray  # [T, S] bool
    last_values: np.ndarray  # [S] float32, V after the last step

    @classmethod
    def empty(
        cls, steps: int, slots: int, observation_size: int, action_count: int, action_size: int = 0
    ) -> Rollout:
        """Zeros; ``action_count``: the mask's width; ``action_size`` > 0: each action is a
        float32 vector of that size (a Gaussian head's), else an int64 action id."""
        shape, dtype = (
            ((steps, slots, action_size), np.float32) if action_size else ((steps, slots), np.int64)
        )
        return cls(
            obs=np.zeros((steps, slots, observation_size), np.float32),
            action_mask=np.zeros((steps, slots, action_count), bool),
            actions=np.zeros(shape, dtype),
            log_probs=np.zeros((steps, slots), np.float32),
            values=np.zeros((steps, slots), np.float32),
            rewards=np.zeros((steps, slots), np.float32),
            dones=np.zeros((steps, slots), bool),
            last_values=np.zeros(slots, np.float32),
        )

    @property
    def steps(self) -> int:
        return self.actions.shape[0]

    @property
    def slots(self) -> int:
        return self.actions.shape[1]

    def batch(self, advantages: np.ndarray, returns: np.ndarray) -> Batch:
        """Flatten [T, S] into rows for the PPO update."""
        rows = self.steps * self.slots
        return Batch(
            obs=torch.from_numpy(self.obs.reshape(rows, -1)),
            action_mask=torch.from_numpy(self.action_mask.reshape(rows, -1)),
            actions=torch.from_numpy(self.actions.reshape(rows, *self.actions.shape[2:])),
            log_probs=torch.from_numpy(self.log_probs.reshape(rows)),
            advantages=torch.from_numpy(advantages.reshape(rows)),
            returns=torch.from_numpy(returns.reshape(rows)),
        )


def transition_results(
    decision: DecisionSteps,
    terminal: TerminalSteps,
    terminal_values: np.ndarray,
    gamma: float,
) -> tuple[np.ndarray, np.ndarray]:
    """Reward and done of each agent's last action, in ``decision``'s order.

    Args:
        decision: The step's DecisionSteps (every agent, ascending ids).
        terminal: Its TerminalSteps.
        terminal_values: [k], V of each TerminalSteps observation (used where
            ``interrupted``).
        gamma: Discount for the timeout bootstrap.
    """
    rewards = np.array(decision.reward, dtype=np.float32)
    dones = np.zeros(len(decision), dtype=bool)
    if len(terminal):
        rows = np.searchsorted(decision.agent_id, terminal.agent_id)
        rows = np.minimum(rows, len(decision) - 1)
        if not np.array_equal(decision.agent_id[rows], terminal.agent_id):
            missing = terminal.agent_id[decision.agent_id[rows] != terminal.agent_id][0]
            raise ValueError(f"TerminalSteps.agent_id: agent {missing} is not in DecisionSteps")
        bootstrap = np.where(terminal.interrupted, gamma * terminal_values, 0.0)
        rewards[rows] = terminal.reward + bootstrap
        dones[rows] = True
    return rewards, dones


class StepError(SwarmnavError):
    """A session's step failed (code and details are the client's); ``target`` is its server."""

    def __init__(self, target: str, error: SwarmnavError) -> None:
        super().__init__(error.code, error.details)
        self.target = target


@dataclass
class CollectStats:
    """What the environments reported during one collection."""

    trials: list[np.ndarray] = field(default_factory=list)  # swarmnav.TRIAL_DTYPE records
    trial_sessions: list[int] = field(default_factory=list)  # the session each of ``trials`` ended in
    trial_returns: list[np.ndarray] = field(default_factory=list)  # undiscounted reward of each ended trial
    reward_sum: float = 0.0
    agent_steps: int = 0
    wait_seconds: float = 0.0  # in Client.recv: waiting for replies (and decoding them)

    def all_trials(self) -> np.ndarray:
        return np.concatenate(self.trials) if self.trials else np.zeros(0, TRIAL_DTYPE)

    def all_returns(self) -> np.ndarray:
        return np.concatenate(self.trial_returns) if self.trial_returns else np.zeros(0, np.float32)


class Collector:
    """Steps several sessions in turn (EnvPool-style ``send``/``recv``).

    While one session's step is on the wire and in the server, the policy computes the
    next session's actions, so forward passes and round trips overlap. The policy's
    input is each agent's last ``frame_stack`` observations (see :mod:`.stacking`).
    """

    def __init__(
        self,
        clients: Sequence[Client],
        model: ActorCritic,
        gamma: float,
        generator: torch.Generator,
        frame_stack: int = 1,
    ) -> None:
        self.clients = list(clients)
        self.model = model
        self.gamma = gamma
        self.generator = generator
        self.frame_stack = frame_stack
        self.observation_size = self.clients[0].get_steps()[0].obs.shape[1]
        self.reset_state()

    def reset_state(self) -> None:
        """Take each session's current steps as the start (after a Reset).

        A session's agent count may differ from before the Reset (a mixture draws N): the
        slots are laid out afresh, and `slot_count` is the new total.
        """
        self._decisions = [client.get_steps()[0] for client in self.clients]
        for client, decision in zip(self.clients, self._decisions, strict=True):
            if decision.obs.shape[1] != self.observation_size:
                got, expected = decision.obs.shape[1], self.observation_size
                raise ValueError(
                    f"session {client.session_id}: observations of {got} values, the policy's of {expected}"
                )
        sizes = [len(d) for d in self._decisions]
        starts = np.cumsum([0, *sizes[:-1]]).tolist()
        self._slices = [slice(start, start + size) for start, size in zip(starts, sizes, strict=True)]
        self.slot_count = sum(sizes)
        self._stacks = [ObservationStack(size, self.observation_size, self.frame_stack) for size in sizes]
        self.input_size = self._stacks[0].size
        self.mask_width = self._decisions[0].action_mask.shape[1]  # 6; all allowed in velocity mode
        self._returns = np.zeros(self.slot_count, np.float32)  # reward of each slot's trial so far
        self._inputs = []
        for stack, decision in zip(self._stacks, self._decisions, strict=True):
            stack.restart(decision.obs)
            self._inputs.append(stack.current())

    def collect(self, rollout: Rollout) -> CollectStats:
        """Fill ``rollout`` with ``rollout.steps`` steps of every session.

        A failed step raises `StepError`; the collector is then unusable until every
        session is reset and :meth:`reset_state` is called.
        """
        stats = CollectStats()
        for t in range(rollout.steps):
            for index in range(len(self.clients)):
                if t > 0:
                    self._receive(index, rollout, t - 1, stats)
                self._act(index, rollout, t)
        for index in range(len(self.clients)):
            self._receive(index, rollout, rollout.steps - 1, stats)
            rollout.last_values[self._slices[index]] = self._value(self._inputs[index])
        return stats

    def _value(self, inputs: np.ndarray) -> np.ndarray:
        with torch.no_grad():
            return self.model.value(torch.from_numpy(inputs)).numpy()

    def _act(self, index: int, rollout: Rollout, t: int) -> None:
        decision, sl = self._decisions[index], self._slices[index]
        rollout.obs[t, sl] = self._inputs[index]
        rollout.action_mask[t, sl] = decision.action_mask
        actions, log_probs, values = self.model.act(
            torch.from_numpy(rollout.obs[t, sl]), torch.from_numpy(rollout.action_mask[t, sl]), self.generator
        )
        rollout.actions[t, sl] = actions.numpy()
        rollout.log_probs[t, sl] = log_probs.numpy()
        rollout.values[t, sl] = values.numpy()
        if self.model.continuous:  # the raw sample (its log-probability is kept); the world clips it
            self.clients[index].send(rollout.actions[t, sl])
        else:
            self.clients[index].send(rollout.actions[t, sl].astype(np.int32))

    def _receive(self, index: int, rollout: Rollout, t: int, stats: CollectStats) -> None:
        client, sl, stack = self.clients[index], self._slices[index], self._stacks[index]
        started = time.perf_counter()
        try:
            decision, terminal = client.recv()
        except SwarmnavError as error:
            raise StepError(client.target, error) from error
        stats.wait_seconds += time.perf_counter() - started
        if not np.array_equal(decision.agent_id, self._decisions[index].agent_id):
            raise RuntimeError(f"session {client.session_id}: the set of deciding agents changed")
        terminal_rows = np.searchsorted(decision.agent_id, terminal.agent_id)
        terminal_values = np.zeros(len(terminal), np.float32)
        if terminal.interrupted.any():
            timed_out = terminal.interrupted
            final = stack.peek(terminal_rows[timed_out], terminal.obs[timed_out])
            terminal_values[timed_out] = self._value(final)
        rewards, dones = transition_results(decision, terminal, terminal_values, self.gamma)
        rollout.rewards[t, sl] = rewards
        rollout.dones[t, sl] = dones
        self._inputs[index] = stack.push(decision.obs, restarted=dones)
        self._decisions[index] = decision
        self._count(sl, decision, terminal, terminal_rows, stats)
        if len(client.trials):
            stats.trials.append(np.array(client.trials))
            stats.trial_sessions.append(index)

    def _count(
        self,
        sl: slice,
        decision: DecisionSteps,
        terminal: TerminalSteps,
        terminal_rows: np.ndarray,
        stats: CollectStats,
    ) -> None:
        """Undiscounted rewards: per step, and per trial when one ends."""
        returns = self._returns[sl]
        returns += decision.reward  # 0 for agents just re-initialised
        if len(terminal):
            returns[terminal_rows] += terminal.reward
            stats.trial_returns.append(returns[terminal_rows].copy())
            returns[terminal_rows] = 0.0
        stats.reward_sum += float(decision.reward.sum()) + float(terminal.reward.sum())
        stats.agent_steps += len(decision)
