"""Gymnasium adapter: one session as a :class:`gymnasium.vector.VectorEnv`.

Needs the ``gymnasium`` extra (``pip install 'swarmnav[gymnasium]'``).
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import gymnasium
import numpy as np
from gymnasium import spaces
from gymnasium.vector import AutoresetMode
from gymnasium.vector.utils import batch_space

from .client import Client
from .steps import BehaviorSpec, DecisionSteps, TerminalSteps

__all__ = ["SwarmnavVectorEnv", "action_space"]

#: Trial-record columns given in ``info["final_info"]``.
FINAL_INFO_FIELDS = ("outcome", "shortest_length", "travelled_distance", "step_count")


def action_space(spec: BehaviorSpec) -> spaces.Discrete | spaces.Box:
    """One agent's action space: ``Discrete(action count)``, or in velocity mode
    ``Box(-max_speed, max_speed, (2,), float32)``."""
    if spec.continuous_size:
        bound = np.float32(spec.max_speed)
        return spaces.Box(-bound, bound, shape=(spec.continuous_size,), dtype=np.float32)
    return spaces.Discrete(spec.action_count)


class SwarmnavVectorEnv(gymnasium.vector.VectorEnv):
    """A swarmnav session of W worlds × N agents: one sub-environment per agent slot.

    ``num_envs = W * N``; sub-environment ``i`` is the agent with id ``i``. Every agent
    acts every step: ``step(actions)`` takes an int array ``[num_envs]`` of action
    indices (``single_action_space = Discrete(n)``, n the behaviour spec's action count;
    a0 = navigate) and returns
    ``(obs, reward, terminated, truncated, info)``. ``single_observation_space`` is a
    ``Box`` whose bounds come from the session's observation fields.

    In velocity mode (``config={"action_mode": "velocity"}``) ``step`` takes float32
    ``[num_envs, 2]`` instead, one (vx, vy) per agent: ``single_action_space`` is
    ``Box(-v0, v0, (2,))`` (v0 = ``behavior_spec.max_speed``), and a vector longer than
    v0 is scaled down to v0 by the server. ``info["action_mask"]`` is then all True.

    Autoreset mode is ``AutoresetMode.SAME_STEP`` (``metadata["autoreset_mode"]``): the
    simulator re-initialises an agent in the step its trial ends, so for such an agent

    - ``obs[i]`` is already the *new* trial's first observation;
    - ``reward[i]``, ``terminated[i]`` (arrival or collision) and ``truncated[i]``
      (timeout at ``max_trial_steps``) belong to the trial that ended;
    - ``info["final_obs"][i]`` is the ended trial's last observation (an object array,
      ``None`` elsewhere; ``info["_final_obs"]`` marks the ended agents), and
      ``info["final_info"]`` holds its record: ``outcome`` (:class:`swarmnav.Outcome`
      values), ``shortest_length``, ``travelled_distance``, ``step_count``, each with
      its ``_key`` mask. These keys are present only in steps where a trial ended.

    ``info["action_mask"]`` (bool ``[num_envs, action count]``) is always present.

    ``reset(seed=s)`` re-initialises the session with server seed ``s`` (the same world
    as ``Client.reset(seed=s)``); ``reset()`` draws the server seed from ``np_random``.
    ``options`` is accepted and ignored: the session's parameters are fixed by the
    constructor.

    Args:
        target: ``host:port`` of the server.
        timeout, retries, streaming: as for :class:`swarmnav.Client`.
        client_options: the other keyword arguments of :class:`swarmnav.Client`:
            ``token``, ``token_file``, ``tls_ca``, ``tls_server_name``, ``backoff``.
        **reset_args: parameters of :meth:`swarmnav.Client.reset` other than ``seed``
            (``scenario``, ``agent_count``, ``world_count``, ``config``, ...).
    """

    metadata: dict[str, Any] = {"autoreset_mode": AutoresetMode.SAME_STEP, "render_modes": []}

    def __init__(
        self,
        target: str = "127.0.0.1:50051",
        *,
        timeout: float | None = 10.0,
        retries: int = 3,
        streaming: bool = False,
        client_options: Mapping[str, Any] | None = None,
        **reset_args: Any,
    ) -> None:
        if "seed" in reset_args:
            raise TypeError("seed: pass it to reset(seed=...), not to the constructor")
        self.client = Client(
            target, timeout=timeout, retries=retries, streaming=streaming, **(client_options or {})
        )
        self._reset_args: Mapping[str, Any] = reset_args
        try:
            self.client.reset(seed=0, **reset_args)
        except BaseException:
            self.client.close()
            raise
        spec = self.client.behavior_spec
        decision, _ = self.client.get_steps()
        self.num_envs = len(decision)
        if not np.array_equal(decision.agent_id, np.arange(self.num_envs)):
            raise RuntimeError("the server's DecisionSteps are not every agent in id order")
        dtype = spec.observation_dtype
        self.single_observation_space = spaces.Box(
            spec.observation_low.astype(dtype), spec.observation_high.astype(dtype), dtype=dtype
        )
        self.single_action_space = action_space(spec)
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)
        self.action_space = batch_space(self.single_action_space, self.num_envs)
        self._clip = spec.wire_dtype == np.uint8  # dequantised values may round past a bound

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        """Re-initialise every agent; returns ``(obs, info)`` (info: ``action_mask``)."""
        super().reset(seed=seed)
        server_seed = seed if seed is not None else int(self.np_random.integers(2**32))
        self.client.reset(seed=server_seed, **self._reset_args)
        decision, _ = self.client.get_steps()
        return self._observations(decision), {"action_mask": decision.action_mask}

    def step(
        self, actions: Any
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, dict[str, Any]]:
        """Advance every agent one step (see the class docstring for SAME_STEP)."""
        self.client.set_actions(actions)
        decision, terminal = self.client.step()
        obs = self._observations(decision)
        reward = np.array(decision.reward)
        terminated = np.zeros(self.num_envs, dtype=bool)
        truncated = np.zeros(self.num_envs, dtype=bool)
        info: dict[str, Any] = {"action_mask": decision.action_mask}
        if len(terminal):
            self._add_final(info, terminal, reward, terminated, truncated)
        return obs, reward, terminated, truncated, info

    def close_extras(self, **kwargs: Any) -> None:
        self.client.close()

    def _observations(self, decision: DecisionSteps) -> np.ndarray:
        """A fresh copy (the client's arrays are read-only views), clipped if quantised."""
        if self._clip:
            space = self.single_observation_space
            return np.clip(decision.obs, space.low, space.high)
        return decision.obs.copy()

    def _add_final(
        self,
        info: dict[str, Any],
        terminal: TerminalSteps,
        reward: np.ndarray,
        terminated: np.ndarray,
        truncated: np.ndarray,
    ) -> None:
        ids = terminal.agent_id
        reward[ids] = terminal.reward
        terminated[ids] = ~terminal.interrupted
        truncated[ids] = terminal.interrupted
        ended = np.zeros(self.num_envs, dtype=bool)
        ended[ids] = True
        final_obs = np.full(self.num_envs, None, dtype=object)
        final_obs[ids] = list(terminal.obs.copy())
        final_info: dict[str, Any] = {}
        trials = self.client.trials
        for name in FINAL_INFO_FIELDS:
            column = np.zeros(self.num_envs, dtype=trials.dtype[name])
            column[trials["agent_id"]] = trials[name]
            final_info[name], final_info[f"_{name}"] = column, ended.copy()
        info.update(final_obs=final_obs, _final_obs=ended, final_info=final_info,
                    _final_info=ended.copy())  # fmt: skip
