"""The clipped surrogate by hand, the masked policy, and one update on real tensors."""

from __future__ import annotations

import math

import pytest
import torch
from swarmnav_trainer.config import ModelConfig, PPOConfig
from swarmnav_trainer.model import ActorCritic
from swarmnav_trainer.ppo import Batch, clipped_surrogate, ppo_update


def test_clipped_surrogate_matches_hand_computed_values():
    old = torch.zeros(3)
    new = torch.log(torch.tensor([1.5, 0.5, 1.05]))
    advantages = torch.tensor([1.0, 1.0, -1.0])
    loss, clip_fraction = clipped_surrogate(new, old, advantages, clip=0.1)
    # max(-A r, -A clip(r)): r=1.5 → max(-1.5, -1.1) = -1.1; r=0.5 → max(-0.5, -0.9) = -0.5;
    # r=1.05, A=-1 → 1.05 (inside the clip range)
    assert loss.item() == pytest.approx((-1.1 - 0.5 + 1.05) / 3, rel=1e-5)
    assert clip_fraction.item() == pytest.approx(2 / 3)


def test_masked_actions_are_never_chosen_and_have_no_entropy():
    torch.manual_seed(0)
    model = ActorCritic(4, 6, ModelConfig(hidden_units=8, layers=2, a0_prior=0.0))
    obs = torch.randn(500, 4)
    mask = torch.ones(500, 6, dtype=torch.bool)
    mask[:, 0] = False  # pure RL: a0 is not offered
    actions, log_probs, values = model.act(obs, mask)
    assert (actions != 0).all() and values.shape == (500,)
    assert (model.greedy(obs, mask) != 0).all()
    _, entropy, _ = model.evaluate(obs, mask, actions)
    assert (entropy <= math.log(5) + 1e-5).all()  # at most uniform over the 5 allowed
    assert torch.isfinite(log_probs).all()


def test_an_update_raises_the_probability_of_advantaged_actions():
    torch.manual_seed(0)
    model = ActorCritic(4, 6, ModelConfig(hidden_units=16, layers=2, a0_prior=0.0))
    optimizer = torch.optim.Adam(model.parameters(), lr=1e-2)
    obs = torch.randn(256, 4)
    mask = torch.ones(256, 6, dtype=torch.bool)
    actions = torch.randint(0, 6, (256,))
    with torch.no_grad():
        old_log_probs, _, _ = model.evaluate(obs, mask, actions)
    advantages = (actions == 2).float() * 2 - 1  # action 2 is good, the rest bad
    batch = Batch(obs, mask, actions, old_log_probs, advantages, torch.zeros(256))
    config = PPOConfig(batch_size=64, buffer_size=256, epochs=4)
    stats = ppo_update(model, optimizer, batch, config, torch.Generator().manual_seed(0))
    with torch.no_grad():
        probability = model.distribution(obs, mask).probs[:, 2].mean().item()
    assert probability > 1 / 6 + 0.05
    assert stats.clip_fraction >= 0 and math.isfinite(stats.policy_loss)


def test_a0_prior_starts_the_policy_near_navigate():
    torch.manual_seed(0)
    model = ActorCritic(4, 6, ModelConfig(hidden_units=16, layers=2, a0_prior=3.0))
    probs = model.distribution(torch.randn(100, 4), torch.ones(100, 6, dtype=torch.bool)).probs
    expected = math.exp(3.0) / (math.exp(3.0) + 5)  # the head's other logits start near 0
    assert probs[:, 0].mean().item() == pytest.approx(expected, abs=0.02)


def test_sampling_at_a_temperature_spans_greedy_to_the_trained_distribution():
    torch.manual_seed(0)
    model = ActorCritic(4, 6, ModelConfig(hidden_units=8, layers=2, a0_prior=0.0))
    with torch.no_grad():
        model.actor[-1].weight *= 300  # spread the logits as training does (the init is ~flat)
    obs = torch.randn(2000, 4)
    mask = torch.ones(2000, 6, dtype=torch.bool)
    mask[:, 1] = False
    greedy = model.greedy(obs, mask)
    assert torch.equal(model.sample(obs, mask, 0.0), greedy)
    assert torch.equal(model.sample(obs, mask, 1e-3, torch.Generator().manual_seed(1)), greedy)
    warm = model.sample(obs, mask, 1.0, torch.Generator().manual_seed(1))
    assert 0.05 < (warm != greedy).float().mean() < 0.95
    hot = model.sample(obs, mask, 1e4, torch.Generator().manual_seed(1))
    assert (hot != 1).all()  # a masked action stays impossible at any temperature
    assert len(hot.unique()) == 5  # nearly uniform over the 5 allowed
    # temperature 1 draws the trained distribution: the same draws as act() from one seed
    one = model.sample(obs, mask, 1.0, torch.Generator().manual_seed(2))
    acted = model.act(obs, mask, torch.Generator().manual_seed(2))[0]
    assert (one == acted).float().mean() > 0.99
