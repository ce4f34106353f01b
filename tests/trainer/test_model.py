"""The model's fast paths against the plain PyTorch they replace: tanh as 2·sigmoid(2x) − 1,
and log-probabilities / entropies without `torch.distributions`."""

from __future__ import annotations

import torch
from hypothesis import given, settings
from hypothesis import strategies as st
from swarmnav_trainer.config import ModelConfig
from swarmnav_trainer.model import ActorCritic, InplaceTanh


def test_inplace_tanh_is_torch_tanh_to_within_two_float_ulps_of_one():
    x = torch.cat([torch.linspace(-30, 30, 600_001), torch.tensor([0.0, -0.0, 1e-30, torch.inf, -torch.inf])])
    expected = torch.tanh(x.double())
    got = InplaceTanh()(x.clone())
    assert (got.double() - expected).abs().max().item() < 2.5e-7
    assert got[-2].item() == 1.0 and got[-1].item() == -1.0
    assert InplaceTanh()(torch.tensor([torch.nan])).isnan().all()


@settings(max_examples=30, deadline=None)
@given(st.lists(st.floats(-12, 12, width=32), min_size=1, max_size=64))
def test_its_gradient_is_tanh_s(values):
    x = torch.tensor(values, dtype=torch.float64, requires_grad=True)
    y = InplaceTanh()(x * 1.0)  # a non-leaf input, as a layer's output is
    (grad,) = torch.autograd.grad(y.sum(), x)
    reference = 1.0 - torch.tanh(x.detach()) ** 2
    assert torch.allclose(grad, reference, atol=1e-12)


def test_it_passes_gradcheck_in_double():
    x = torch.randn(20, dtype=torch.float64, requires_grad=True)
    assert torch.autograd.gradcheck(lambda t: InplaceTanh()(t * 1.0), (x,))


def test_it_overwrites_its_input_and_autograd_records_that():
    x = torch.randn(5)
    out = InplaceTanh()(x)
    assert out.data_ptr() == x.data_ptr()
    leaf = torch.randn(5, requires_grad=True)
    hidden = leaf * 2.0
    y = InplaceTanh()(hidden)
    y.sum().backward()  # the in-place op is recorded: autograd accepts it
    assert torch.allclose(leaf.grad, 2.0 * (1.0 - torch.tanh(leaf.detach() * 2.0) ** 2), atol=1e-6)


def _masked_model_and_inputs(seed: int) -> tuple[ActorCritic, torch.Tensor, torch.Tensor, torch.Tensor]:
    torch.manual_seed(seed)
    model = ActorCritic(12, 6, ModelConfig(hidden_units=32, layers=3, a0_prior=0.0))
    with torch.no_grad():
        model.actor[-1].weight *= 100  # logits of a trained policy, not the near-flat init
    obs = torch.randn(400, 12)
    mask = torch.rand(400, 6) < 0.6
    mask[torch.arange(400), torch.randint(0, 6, (400,))] = True  # at least one allowed
    actions = torch.multinomial(mask.float(), 1).squeeze(-1)
    return model, obs, mask, actions


def test_evaluate_matches_the_categorical_distribution():
    model, obs, mask, actions = _masked_model_and_inputs(0)
    log_probs, entropy, values = model.evaluate(obs, mask, actions)
    dist = model.distribution(obs, mask)
    assert torch.allclose(log_probs, dist.log_prob(actions), atol=1e-5)
    p_log_p = torch.where(mask, dist.probs * dist.logits, torch.zeros_like(dist.probs))
    assert torch.allclose(entropy, -p_log_p.sum(-1), atol=1e-5)
    assert torch.equal(values, model.value(obs))


def test_act_draws_from_the_categorical_distribution_and_reports_its_log_probabilities():
    model, obs, mask, _ = _masked_model_and_inputs(1)
    actions, log_probs, values = model.act(obs, mask, torch.Generator().manual_seed(3))
    dist = model.distribution(obs, mask)
    assert mask[torch.arange(400), actions].all()
    assert torch.allclose(log_probs, dist.log_prob(actions), atol=1e-5)
    reference = torch.multinomial(dist.probs, 1, generator=torch.Generator().manual_seed(3)).squeeze(-1)
    assert (actions == reference).float().mean() > 0.99  # the same draws, but for ties at float precision
    assert values.shape == (400,)
