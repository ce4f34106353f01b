"""The policy shared by every agent: a masked categorical actor and a value critic."""

from __future__ import annotations

import numpy as np
import torch
from torch import nn
from torch.distributions import Categorical

from .config import ModelConfig

_ACTIVATIONS = {"tanh": nn.Tanh, "relu": nn.ReLU}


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


class ActorCritic(nn.Module):
    """Separate policy and value MLPs over one agent's observation."""

    def __init__(self, observation_size: int, action_count: int, config: ModelConfig) -> None:
        super().__init__()
        self.observation_size = observation_size
        self.action_count = action_count
        self.actor = mlp(observation_size, action_count, config, head_gain=0.01)
        with torch.no_grad():
            self.actor[-1].bias[0] = config.a0_prior  # a0 = NAVIGATE, the first action
        self.critic = mlp(observation_size, 1, config, head_gain=1.0)

    def value(self, obs: torch.Tensor) -> torch.Tensor:
        return self.critic(obs).squeeze(-1)

    def distribution(self, obs: torch.Tensor, action_mask: torch.Tensor) -> Categorical:
        """Categorical over the allowed actions; masked ones get probability 0."""
        logits = self.actor(obs)
        logits = logits.masked_fill(~action_mask, torch.finfo(logits.dtype).min)
        return Categorical(logits=logits)

    @torch.no_grad()
    def act(
        self, obs: torch.Tensor, action_mask: torch.Tensor, generator: torch.Generator | None = None
    ) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        """Sample actions; returns (actions, log-probabilities, values)."""
        dist = self.distribution(obs, action_mask)
        actions = torch.multinomial(dist.probs, 1, generator=generator).squeeze(-1)
        return actions, dist.log_prob(actions), self.value(obs)

    @torch.no_grad()
    def greedy(self, obs: torch.Tensor, action_mask: torch.Tensor) -> torch.Tensor:
        """The most probable allowed action of each agent."""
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
        """Actions drawn from softmax(logits / temperature) over the allowed ones; 0 = `greedy`,
        1 = the trained distribution (as `act`)."""
        if temperature == 0:
            return self.greedy(obs, action_mask)
        logits = self.actor(obs).masked_fill(~action_mask, -torch.inf) / temperature
        return torch.multinomial(torch.softmax(logits, -1), 1, generator=generator).squeeze(-1)

    def evaluate(
        self, obs: torch.Tensor, action_mask: torch.Tensor, actions: torch.Tensor
    ) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        """Log-probabilities of ``actions``, entropies and values, with gradients."""
        dist = self.distribution(obs, action_mask)
        return dist.log_prob(actions), masked_entropy(dist, action_mask), self.value(obs)


def masked_entropy(dist: Categorical, action_mask: torch.Tensor) -> torch.Tensor:
    """Entropy over the allowed actions only (masked logits would give 0 · -inf)."""
    p_log_p = torch.where(action_mask, dist.probs * dist.logits, torch.zeros_like(dist.probs))
    return -p_log_p.sum(-1)
