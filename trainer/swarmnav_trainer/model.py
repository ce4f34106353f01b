"""The policy shared by every agent: an actor (a masked categorical head over the six
actions, or a diagonal Gaussian head over a velocity) and a value critic."""

from __future__ import annotations

import numpy as np
import torch
from torch import nn
from torch.distributions import Categorical, Normal

from .config import ModelConfig


class _SigmoidTanh(torch.autograd.Function):
    """tanh(x) = 2·sigmoid(2x) − 1 in place, with tanh's own backward, grad · (1 − y²)."""

    @staticmethod
    def forward(ctx: torch.autograd.function.FunctionCtx, x: torch.Tensor) -> torch.Tensor:
        ctx.mark_dirty(x)
        y = _sigmoid_tanh_(x)
        ctx.save_for_backward(y)
        return y

    @staticmethod
    def backward(ctx: torch.autograd.function.FunctionCtx, grad: torch.Tensor) -> torch.Tensor:
        (y,) = ctx.saved_tensors
        return torch.ops.aten.tanh_backward(grad, y)


def _sigmoid_tanh_(x: torch.Tensor) -> torch.Tensor:
    return x.mul_(2.0).sigmoid_().mul_(2.0).sub_(1.0)


class InplaceTanh(nn.Module):
    """tanh that overwrites its input (as ``nn.ReLU(inplace=True)``; `mlp` feeds it a
    fresh layer output), computed as 2·sigmoid(2x) − 1: within 2.5e-7 of ``torch.tanh`` and
    about twice as fast on AVX2 CPUs, where ATen's float tanh costs half a 256-unit matmul."""

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        if torch.is_grad_enabled() and x.requires_grad:
            return _SigmoidTanh.apply(x)
        return _sigmoid_tanh_(x)


_ACTIVATIONS = {"tanh": InplaceTanh, "relu": lambda: nn.ReLU(inplace=True)}


def mlp(inputs: int, outputs: int, config: ModelConfig, head_gain: float) -> nn.Sequential:
    """``config.layers`` fully connected layers of ``hidden_units``, then a linear head."""
    layers: list[nn.Module] = []
    width = inputs
    for _ in range(config.layers):
        layers += [
            _init(nn.Linear(width, config.hidden_units), np.sqrt(2)),
            _ACTIVATIONS[config.activation](),
        ]
        width = config.hidden_units
    layers.append(_init(nn.Linear(width, outputs), head_gain))
    return nn.Sequential(*layers)


def _init(layer: nn.Linear, gain: float) -> nn.Linear:
    nn.init.orthogonal_(layer.weight, gain)
    nn.init.zeros_(layer.bias)
    return layer


ACTION_HEADS = ("categorical", "gaussian")
VELOCITY_SIZE = 2  # a Gaussian head's action: the velocity (vx, vy)


def action_size(config: ModelConfig) -> int:
    """The length of one action vector for ``config``'s head: `VELOCITY_SIZE` for a Gaussian
    head, 0 (action ids) for a categorical one. The trainer refuses a head whose size is
    not the session's (the behaviour spec's ``continuous_size``)."""
    return VELOCITY_SIZE if config.action_head == "gaussian" else 0


class ActorCritic(nn.Module):
    """Separate policy and value MLPs over one agent's observation.

    With ``config.action_head`` = ``categorical`` (the paper's) the actor gives one logit per
    action (``action_count`` of them; a0 first, its bias ``a0_prior``) and actions are
    int64 ids. With ``gaussian`` it gives the mean of a diagonal Gaussian over an
    ``action_count``-vector (a velocity: `VELOCITY_SIZE`), whose log-std is one learned
    parameter per dimension, the same for every observation (as CleanRL's
    ``ppo_continuous_action.py`` and ML-Agents); actions are float32 rows, the action mask
    is not read, and the world clips them to |v| <= v0.
    """

    def __init__(self, observation_size: int, action_count: int, config: ModelConfig) -> None:
        super().__init__()
        self.observation_size = observation_size
        self.action_count = action_count
        self.action_head = config.action_head
        self.continuous = config.action_head == "gaussian"
        self.actor = mlp(observation_size, action_count, config, head_gain=0.01)
        if not self.continuous:
            with torch.no_grad():
                self.actor[-1].bias[0] = config.a0_prior  # a0 = NAVIGATE, the first action
        self.critic = mlp(observation_size, 1, config, head_gain=1.0)
        if self.continuous:
            self.log_std = nn.Parameter(torch.zeros(action_count))

    def value(self, obs: torch.Tensor) -> torch.Tensor:
        return self.critic(obs).squeeze(-1)

    def distribution(self, obs: torch.Tensor, action_mask: torch.Tensor) -> Categorical | Normal:
        """Categorical over the allowed actions (masked ones get probability 0), or the
        Gaussian head's Normal (one per dimension: sum its log-probabilities and entropies)."""
        if self.continuous:
            return self._normal(obs)
        return Categorical(logits=self._masked_logits(obs, action_mask))

    def _normal(self, obs: torch.Tensor) -> Normal:
        mean = self.actor(obs)
        return Normal(mean, self.log_std.exp().expand_as(mean))

    def _masked_logits(self, obs: torch.Tensor, action_mask: torch.Tensor) -> torch.Tensor:
        logits = self.actor(obs)
        return logits.masked_fill(~action_mask, torch.finfo(logits.dtype).min)

    def _log_policy(self, obs: torch.Tensor, action_mask: torch.Tensor) -> torch.Tensor:
        """[B, A] log-probabilities of every action (the `distribution`'s, without its
        per-call overhead, which dominates at one session's batch)."""
        return torch.log_softmax(self._masked_logits(obs, action_mask), -1)

    @torch.no_grad()
    def act(
        self, obs: torch.Tensor, action_mask: torch.Tensor, generator: torch.Generator | None = None
    ) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        """Sample actions; returns (actions, log-probabilities, values)."""
        if self.continuous:
            normal = self._normal(obs)
            noise = torch.randn(normal.loc.shape, generator=generator, dtype=normal.loc.dtype)
            actions = normal.loc + normal.scale * noise
            return actions, normal.log_prob(actions).sum(-1), self.value(obs)
        log_policy = self._log_policy(obs, action_mask)
        actions = torch.multinomial(log_policy.exp(), 1, generator=generator)
        return actions.squeeze(-1), log_policy.gather(-1, actions).squeeze(-1), self.value(obs)

    @torch.no_grad()
    def greedy(self, obs: torch.Tensor, action_mask: torch.Tensor) -> torch.Tensor:
        """The most probable allowed action of each agent (the Gaussian head's mean)."""
        if self.continuous:
            return self.actor(obs)
        logits = self.actor(obs).masked_fill(~action_mask, -torch.inf)
        return logits.argmax(-1)

    @torch.no_grad()
    def sample(
        self,
        obs: torch.Tensor,
        action_mask: torch.Tensor,
        temperature: float,
        generator: torch.Generator | None = None,
    ) -> torch.Tensor:
        """Actions drawn from softmax(logits / temperature) over the allowed ones (the Gaussian
        head: from its Normal with the std times ``temperature``); 0 = `greedy`, 1 = the
        trained distribution (as `act`)."""
        if temperature == 0:
            return self.greedy(obs, action_mask)
        if self.continuous:
            normal = self._normal(obs)
            noise = torch.randn(normal.loc.shape, generator=generator, dtype=normal.loc.dtype)
            return normal.loc + temperature * normal.scale * noise
        logits = self.actor(obs).masked_fill(~action_mask, -torch.inf) / temperature
        return torch.multinomial(torch.softmax(logits, -1), 1, generator=generator).squeeze(-1)

    def evaluate(
        self, obs: torch.Tensor, action_mask: torch.Tensor, actions: torch.Tensor
    ) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        """Log-probabilities of ``actions``, entropies and values, with gradients (the
        Gaussian head's summed over the action's dimensions)."""
        if self.continuous:
            normal = self._normal(obs)
            return normal.log_prob(actions).sum(-1), normal.entropy().sum(-1), self.value(obs)
        log_policy = self._log_policy(obs, action_mask)
        log_probs = log_policy.gather(-1, actions.unsqueeze(-1)).squeeze(-1)
        return log_probs, masked_entropy(log_policy, action_mask), self.value(obs)


def masked_entropy(log_policy: torch.Tensor, action_mask: torch.Tensor) -> torch.Tensor:
    """Entropy over the allowed actions only (masked log-probabilities would give 0 · -inf)."""
    p_log_p = torch.where(action_mask, log_policy.exp() * log_policy, torch.zeros_like(log_policy))
    return -p_log_p.sum(-1)
