"""`ppo_config`: RLlib's PPO on `SwarmnavMultiAgentEnv` with the paper's method wired in."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from ray.rllib.algorithms.ppo import PPOConfig
from ray.rllib.core.rl_module.multi_rl_module import MultiRLModuleSpec
from ray.rllib.core.rl_module.rl_module import RLModuleSpec

from .callbacks import TrialMetrics
from .connectors import FrameStack
from .env import SwarmnavMultiAgentEnv
from .module import SwarmnavPPOModule, model_settings

__all__ = ["POLICY_ID", "ppo_config"]

#: The one policy every agent maps to.
POLICY_ID = "shared"


def shared_policy(agent_id: Any, episode: Any = None, **kwargs: Any) -> str:
    """Every agent, whatever its slot or trial, acts with `POLICY_ID`."""
    return POLICY_ID


def ppo_config(
    env_config: Mapping[str, Any],
    *,
    frame_stack: int = 3,
    model: Mapping[str, Any] | None = None,
) -> PPOConfig:
    """A ``PPOConfig`` (new API stack) for swarmnav; set runners, batch sizes and PPO's
    hyper-parameters on the result as usual (``.env_runners(...)``, ``.training(...)``).

    Args:
        env_config: `SwarmnavMultiAgentEnv`'s env config (servers, scenario, agents, ...).
        frame_stack: k, the last k observations of each trial as the input (`FrameStack`).
        model: `SwarmnavPPOModule`'s model config (hidden_units, layers, activation, a0_prior).
    """
    FrameStack(frames=frame_stack)  # a bad k fails here, not in every env runner
    model_config = model_settings(model)
    spec = MultiRLModuleSpec(
        rl_module_specs={POLICY_ID: RLModuleSpec(module_class=SwarmnavPPOModule, model_config=model_config)}
    )
    return (
        PPOConfig()
        # No unsquashing or clipping of actions: RLlib's piece for it looks each agent's
        # space up by id in the env's action space, which holds only the ``t0`` ids (each
        # later trial is a new id); discrete actions need neither.
        .environment(SwarmnavMultiAgentEnv, env_config=dict(env_config), normalize_actions=False,
                     clip_actions=False)  # fmt: skip
        .multi_agent(policies={POLICY_ID}, policy_mapping_fn=shared_policy)
        .rl_module(rl_module_spec=spec)
        .env_runners(env_to_module_connector=lambda env=None, spaces=None, device=None: FrameStack(
            frames=frame_stack))  # fmt: skip
        .callbacks(TrialMetrics)
    )
