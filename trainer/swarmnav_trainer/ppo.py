"""The PPO update: clipped surrogate, value loss, entropy bonus, minibatch epochs."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import torch
from torch import nn

from .config import PPOConfig
from .model import ActorCritic


@dataclass(frozen=True)
class Batch:
    """Flat training data, one row per agent-step."""

    obs: torch.Tensor  # [B, D] float32
    action_mask: torch.Tensor  # [B, 6] bool
    actions: torch.Tensor  # [B] int64, or [B, V] float32 (a Gaussian head's)
    log_probs: torch.Tensor  # [B], under the policy that collected them
    advantages: torch.Tensor  # [B]
    returns: torch.Tensor  # [B]

    def __len__(self) -> int:
        return len(self.actions)

    def rows(self, index: torch.Tensor) -> Batch:
        return Batch(*(getattr(self, f)[index] for f in Batch.__dataclass_fields__))

    def to(self, device: torch.device) -> Batch:
        """The batch on ``device`` (itself, its very tensors, when already there)."""
        return Batch(*(getattr(self, f).to(device) for f in Batch.__dataclass_fields__))


def clipped_surrogate(
    new_log_probs: torch.Tensor, old_log_probs: torch.Tensor, advantages: torch.Tensor, clip: float
) -> tuple[torch.Tensor, torch.Tensor]:
    """PPO's policy loss ``E[max(-A r, -A clip(r, 1-ε, 1+ε))]`` and the fraction clipped."""
    ratio = torch.exp(new_log_probs - old_log_probs)
    unclipped = -advantages * ratio
    clipped = -advantages * torch.clamp(ratio, 1.0 - clip, 1.0 + clip)
    clip_fraction = ((ratio - 1.0).abs() > clip).float().mean()
    return torch.max(unclipped, clipped).mean(), clip_fraction


@dataclass(frozen=True)
class UpdateStats:
    policy_loss: float
    value_loss: float
    entropy: float
    approx_kl: float
    clip_fraction: float
    explained_variance: float

    def as_dict(self) -> dict[str, float]:
        return dict(self.__dict__)


def ppo_update(
    model: ActorCritic,
    optimizer: torch.optim.Optimizer,
    batch: Batch,
    config: PPOConfig,
    generator: torch.Generator,
) -> UpdateStats:
    """``config.epochs`` passes over ``batch`` in shuffled minibatches of ``batch_size``."""
    totals = np.zeros(5)
    count = 0
    for _ in range(config.epochs):
        # Drawn on the CPU generator whatever the device: a GPU learner shuffles as a CPU one.
        order = torch.randperm(len(batch), generator=generator).to(batch.obs.device)
        for start in range(0, len(batch), config.batch_size):
            mb = batch.rows(order[start : start + config.batch_size])
            new_log_probs, entropy, values = model.evaluate(mb.obs, mb.action_mask, mb.actions)
            advantages = mb.advantages
            if config.normalize_advantages and len(mb) > 1:
                advantages = (advantages - advantages.mean()) / (advantages.std() + 1e-8)
            policy_loss, clip_fraction = clipped_surrogate(
                new_log_probs, mb.log_probs, advantages, config.clip
            )
            value_loss = 0.5 * (values - mb.returns).pow(2).mean()
            entropy_mean = entropy.mean()
            loss = policy_loss + config.value_coef * value_loss - config.entropy_coef * entropy_mean
            optimizer.zero_grad(set_to_none=True)
            loss.backward()
            if config.max_grad_norm > 0:
                nn.utils.clip_grad_norm_(model.parameters(), config.max_grad_norm)
            optimizer.step()
            with torch.no_grad():
                log_ratio = new_log_probs - mb.log_probs
                approx_kl = ((log_ratio.exp() - 1.0) - log_ratio).mean()
            totals += [
                policy_loss.item(),
                value_loss.item(),
                entropy_mean.item(),
                approx_kl.item(),
                clip_fraction.item(),
            ]
            count += 1
    means = totals / max(count, 1)
    return UpdateStats(*means.tolist(), explained_variance=explained_variance(batch))


def explained_variance(batch: Batch) -> float:
    """1 - Var[returns - values] / Var[returns], values = returns - advantages."""
    returns = batch.returns
    variance = returns.var().item() if len(returns) > 1 else 0.0
    if variance == 0.0:
        return float("nan")
    values = returns - batch.advantages
    return 1.0 - (returns - values).var().item() / variance
