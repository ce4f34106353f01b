"""PettingZoo adapter: one session as a :class:`pettingzoo.ParallelEnv`.

Needs the ``pettingzoo`` extra (``pip install 'swarmnav[pettingzoo]'``).
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np
from gymnasium import spaces
from pettingzoo import ParallelEnv

from .client import Client
from .gymnasium import action_space
from .steps import Outcome

__all__ = ["SwarmnavParallelEnv"]


class SwarmnavParallelEnv(ParallelEnv):
    """A swarmnav session of W worlds × N agents, agents named ``agent_{id}``.

    Episode semantics. The simulator never removes an agent: when an agent's trial
    ends (arrival, collision or timeout) it is re-initialised in the same step with a
    new start and goal and keeps acting. A PettingZoo episode is therefore a run of
    ``max_cycles`` steps of the whole session:

    - ``agents`` is every agent of ``possible_agents`` from reset until the episode
      ends; at step ``max_cycles`` every agent is truncated and ``agents`` empties.
      Before that ``terminations`` and ``truncations`` are all False: in PettingZoo a
      terminated agent must leave ``agents`` for good, which no swarmnav agent does.
    - The trials that end inside the episode are reported per agent in ``infos``:
      ``trial_terminated`` (arrived or collided) and ``trial_truncated`` (timeout) are
      always present; in the step a trial ends, the agent's info also holds
      ``outcome`` (:class:`swarmnav.Outcome`), ``final_observation`` (the ended trial's
      last observation) and ``trial`` (its ``TRIAL_DTYPE`` record), while its
      ``observations`` entry is already the new trial's first observation and its
      ``rewards`` entry the ended trial's last reward (with the arrival or collision
      term).
    - ``infos[agent]["action_mask"]`` (bool [action count]) is always present.

    In velocity mode (``config={"action_mode": "velocity"}``) each agent's action is a
    float32 (vx, vy) in ``Box(-v0, v0, (2,))`` (v0 = ``behavior_spec.max_speed``; a vector
    longer than v0 is scaled down to it) and its ``action_mask`` is all True.

    ``reset(seed=s)`` uses server seed ``s`` (the same world as ``Client.reset(seed=s)``);
    ``reset()`` draws one from a generator seeded by the last seed. ``options`` is
    accepted and ignored: the session's parameters are fixed by the constructor.

    Args:
        target: ``host:port`` of the server.
        max_cycles: Steps per episode; None for an episode that never ends.
        timeout, retries, streaming: as for :class:`swarmnav.Client`.
        client_options: the other keyword arguments of :class:`swarmnav.Client`:
            ``token``, ``token_file``, ``tls_ca``, ``tls_server_name``, ``backoff``.
        **reset_args: parameters of :meth:`swarmnav.Client.reset` other than ``seed``.
    """

    metadata: dict[str, Any] = {
        "name": "swarmnav_v1",
        "render_modes": [],
        "is_parallelizable": True,
    }

    def __init__(
        self,
        target: str = "127.0.0.1:50051",
        *,
        max_cycles: int | None = 1000,
        timeout: float | None = 10.0,
        retries: int = 3,
        streaming: bool = False,
        client_options: Mapping[str, Any] | None = None,
        **reset_args: Any,
    ) -> None:
        if "seed" in reset_args:
            raise TypeError("seed: pass it to reset(seed=...), not to the constructor")
        if max_cycles is not None and (not isinstance(max_cycles, int) or max_cycles < 1):
            raise ValueError(f"max_cycles: must be an integer >= 1 or None, got {max_cycles!r}")
        self.max_cycles = max_cycles
        self.client = Client(
            target, timeout=timeout, retries=retries, streaming=streaming, **(client_options or {})
        )
        self._reset_args = reset_args
        try:
            self.client.reset(seed=0, **reset_args)
        except BaseException:
            self.client.close()
            raise
        spec = self.client.behavior_spec
        decision, _ = self.client.get_steps()
        if not np.array_equal(decision.agent_id, np.arange(len(decision))):
            raise RuntimeError("the server's DecisionSteps are not every agent in id order")
        self.possible_agents = [f"agent_{agent_id}" for agent_id in decision.agent_id.tolist()]
        self._index = {name: index for index, name in enumerate(self.possible_agents)}
        self.agents: list[str] = []
        dtype = spec.observation_dtype
        low, high = spec.observation_low.astype(dtype), spec.observation_high.astype(dtype)
        self._observation_spaces = {
            name: spaces.Box(low, high, dtype=dtype) for name in self.possible_agents
        }
        self._action_spaces = {name: action_space(spec) for name in self.possible_agents}
        self._clip = (low, high) if spec.wire_dtype == np.uint8 else None
        self._rng = np.random.default_rng()
        self._cycles = 0

    def observation_space(self, agent: str) -> spaces.Box:
        return self._observation_spaces[agent]

    def action_space(self, agent: str) -> spaces.Discrete | spaces.Box:
        return self._action_spaces[agent]

    def reset(
        self, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[dict[str, np.ndarray], dict[str, dict[str, Any]]]:
        """Re-initialise every agent and start an episode of ``max_cycles`` steps."""
        if seed is not None:
            self._rng = np.random.default_rng(seed)
        server_seed = seed if seed is not None else int(self._rng.integers(2**32))
        self.client.reset(seed=server_seed, **self._reset_args)
        self.agents = self.possible_agents[:]
        self._cycles = 0
        decision, _ = self.client.get_steps()
        obs = self._observations(decision.obs)
        infos = {
            name: {"action_mask": mask, "trial_terminated": False, "trial_truncated": False}
            for name, mask in zip(self.agents, decision.action_mask, strict=True)
        }
        return dict(zip(self.agents, obs, strict=True)), infos

    def step(self, actions: dict[str, Any]) -> tuple[
        dict[str, np.ndarray],
        dict[str, float],
        dict[str, bool],
        dict[str, bool],
        dict[str, dict[str, Any]],
    ]:  # fmt: skip
        """Apply one action per agent (every agent in ``agents``) and advance a step."""
        if not self.agents:
            raise RuntimeError("the episode is over: call reset()")
        self.client.set_actions(self._action_array(actions))
        decision, terminal = self.client.step()
        self._cycles += 1
        agents = self.agents
        obs = self._observations(decision.obs)
        reward = np.array(decision.reward)
        reward[terminal.agent_id] = terminal.reward
        infos = {
            name: {"action_mask": mask, "trial_terminated": False, "trial_truncated": False}
            for name, mask in zip(agents, decision.action_mask, strict=True)
        }
        final_obs = terminal.obs.copy()
        for row, record in enumerate(self.client.trials):
            info = infos[self.possible_agents[record["agent_id"]]]
            interrupted = bool(terminal.interrupted[row])
            info.update(
                trial_terminated=not interrupted,
                trial_truncated=interrupted,
                outcome=Outcome(int(record["outcome"])),
                final_observation=final_obs[row],
                trial=record,
            )
        over = self.max_cycles is not None and self._cycles >= self.max_cycles
        terminations = dict.fromkeys(agents, False)
        truncations = dict.fromkeys(agents, over)
        if over:
            self.agents = []
        return (
            dict(zip(agents, obs, strict=True)),
            dict(zip(agents, reward.tolist(), strict=True)),
            terminations,
            truncations,
            infos,
        )

    def close(self) -> None:
        self.client.close()

    def _action_array(self, actions: dict[str, Any]) -> np.ndarray:
        try:
            values = [actions[name] for name in self.agents]
        except KeyError as error:
            raise ValueError(f"actions: no action for {error.args[0]!r}") from None
        if len(actions) != len(values):
            unknown = sorted(set(actions) - set(self.agents))
            raise ValueError(f"actions: unknown agents {unknown[:5]}")
        return np.asarray(values)

    def _observations(self, obs: np.ndarray) -> np.ndarray:
        """A fresh copy (the client's arrays are read-only views), clipped if quantised."""
        return obs.copy() if self._clip is None else np.clip(obs, *self._clip)
