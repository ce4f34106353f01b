"""`SwarmnavPPOModule`: the paper's policy as an RLlib RLModule for PPO (new API stack).

As the trainer's ``ActorCritic`` with its categorical head: separate policy and value MLPs
over an agent's stacked observation (`FrameStack`), the actor's logits masked by the
observation's ``action_mask`` (a masked action gets probability 0), and the a0 prior: the
initial bias of a0's logit (a0 = navigate, the first action), so that training starts near
the navigate policy.
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np
import torch
from ray.rllib.core.columns import Columns
from ray.rllib.core.rl_module.apis.value_function_api import ValueFunctionAPI
from ray.rllib.core.rl_module.torch.torch_rl_module import TorchRLModule
from torch import nn

from .env import MASK_KEY, OBS_KEY

__all__ = ["MODEL_DEFAULTS", "SwarmnavPPOModule"]

#: ``model_config`` keys and their defaults (the trainer's ``model`` section).
MODEL_DEFAULTS: dict[str, Any] = {"hidden_units": 256, "layers": 4, "activation": "tanh", "a0_prior": 3.0}
_ACTIVATIONS = {"tanh": nn.Tanh, "relu": nn.ReLU}


def _mlp(
    inputs: int, outputs: int, units: int, layers: int, activation: str, head_gain: float
) -> nn.Sequential:
    """``layers`` fully connected layers of ``units`` (orthogonal init, gain √2), then a linear head."""
    modules: list[nn.Module] = []
    width = inputs
    for _ in range(layers):
        modules += [_init(nn.Linear(width, units), float(np.sqrt(2))), _ACTIVATIONS[activation]()]
        width = units
    modules.append(_init(nn.Linear(width, outputs), head_gain))
    return nn.Sequential(*modules)


def _init(layer: nn.Linear, gain: float) -> nn.Linear:
    nn.init.orthogonal_(layer.weight, gain)
    nn.init.zeros_(layer.bias)
    return layer


def model_settings(model_config: Any, *, strict: bool = True) -> dict[str, Any]:
    """`MODEL_DEFAULTS` overridden by ``model_config``; ValueError naming a bad key or value
    (with ``strict=False`` other keys are left out: RLlib adds its own, e.g. vf_share_layers)."""
    given = dict(model_config or {})
    unknown = sorted(set(given) - set(MODEL_DEFAULTS))
    if not strict:
        given = {key: value for key, value in given.items() if key in MODEL_DEFAULTS}
    elif unknown:
        raise ValueError(f"model_config: unknown keys {unknown}; known: {sorted(MODEL_DEFAULTS)}")
    settings = {**MODEL_DEFAULTS, **given}
    for key in ("hidden_units", "layers"):
        value = settings[key]
        least = 1 if key == "hidden_units" else 0
        if isinstance(value, bool) or not isinstance(value, int) or value < least:
            raise ValueError(f"model_config.{key}: must be an integer >= {least}, got {value!r}")
    if settings["activation"] not in _ACTIVATIONS:
        raise ValueError(f"model_config.activation: expected one of {sorted(_ACTIVATIONS)}, "
                         f"got {settings['activation']!r}")  # fmt: skip
    if isinstance(settings["a0_prior"], bool) or not np.isfinite(settings["a0_prior"]):
        raise ValueError(f"model_config.a0_prior: must be a finite number, got {settings['a0_prior']!r}")
    return settings


class SwarmnavPPOModule(TorchRLModule, ValueFunctionAPI):
    """Masked categorical actor and value critic over ``{observations, action_mask}``.

    ``model_config``: ``hidden_units``, ``layers``, ``activation`` (tanh or relu) and
    ``a0_prior`` (`MODEL_DEFAULTS`). The action space must be ``Discrete`` (the session's
    discrete action mode).
    """

    def setup(self) -> None:
        space = self.observation_space
        if not isinstance(space, gym.spaces.Dict) or {OBS_KEY, MASK_KEY} - set(space.spaces):
            raise ValueError(f"observation_space: expected a Dict of {OBS_KEY!r}, {MASK_KEY!r}; got {space}")
        if not isinstance(self.action_space, gym.spaces.Discrete):
            raise ValueError(f"action_space: SwarmnavPPOModule needs Discrete actions (the discrete "
                             f"action mode), got {self.action_space}")  # fmt: skip
        settings = model_settings(self.model_config, strict=False)
        inputs, actions = int(space[OBS_KEY].shape[-1]), int(self.action_space.n)
        shape = (settings["hidden_units"], settings["layers"], settings["activation"])
        self.actor = _mlp(inputs, actions, *shape, head_gain=0.01)
        with torch.no_grad():
            self.actor[-1].bias[0] = float(settings["a0_prior"])  # a0 = navigate, the first action
        self.critic = _mlp(inputs, 1, *shape, head_gain=1.0)

    def _forward(self, batch: dict[str, Any], **kwargs: Any) -> dict[str, Any]:
        obs = batch[Columns.OBS]
        logits = self.actor(obs[OBS_KEY])
        allowed = obs[MASK_KEY] > 0.5
        return {Columns.ACTION_DIST_INPUTS: logits.masked_fill(~allowed, torch.finfo(logits.dtype).min)}

    def compute_values(self, batch: dict[str, Any], embeddings: Any = None) -> torch.Tensor:
        return self.critic(batch[Columns.OBS][OBS_KEY]).squeeze(-1)
