"""The Gaussian action head (``model.action_head: gaussian``), in-process: its distribution
against torch.distributions, PPO on a toy problem, rollouts, checkpoints, evaluation."""

from __future__ import annotations

import numpy as np
import pytest
import torch
from swarmnav_server.sim.scenario import builtin_scenarios
from swarmnav_trainer.advantages import gae
from swarmnav_trainer.checkpoint import (
    TrainState,
    export_policy,
    load_model,
    read_checkpoint,
    save_checkpoint,
)
from swarmnav_trainer.config import ConfigError, ModelConfig, PPOConfig, TrainConfig
from swarmnav_trainer.model import VELOCITY_SIZE, ActorCritic, action_size
from swarmnav_trainer.policies import VelocityCheckpointPolicy, checkpoint_policy, evaluate_policy
from swarmnav_trainer.ppo import Batch, ppo_update
from swarmnav_trainer.rollout import Rollout
from torch.distributions import Independent, Normal

GAUSSIAN = ModelConfig(hidden_units=16, layers=2, frame_stack=1, action_head="gaussian")


def gaussian_model(inputs: int = 5, seed: int = 0) -> ActorCritic:
    torch.manual_seed(seed)
    model = ActorCritic(inputs, VELOCITY_SIZE, GAUSSIAN)
    with torch.no_grad():
        model.log_std.copy_(torch.tensor([-0.3, 0.4]))
    return model


def test_the_head_is_a_state_independent_log_std_beside_a_mean_mlp():
    model = gaussian_model()
    assert model.continuous and action_size(GAUSSIAN) == VELOCITY_SIZE == 2
    assert model.log_std.shape == (2,) and model.log_std.requires_grad
    categorical = ActorCritic(5, 6, ModelConfig(hidden_units=16, layers=2))
    assert not categorical.continuous and action_size(categorical_config := ModelConfig()) == 0
    assert categorical_config.action_head == "categorical"
    assert not any(name == "log_std" for name, _ in categorical.named_parameters())


def test_log_probs_and_entropies_are_torch_distributions_summed_over_the_two_dimensions():
    model = gaussian_model()
    obs, actions = torch.randn(50, 5), torch.randn(50, 2) * 2
    mask = torch.ones(50, 6, dtype=torch.bool)
    log_probs, entropy, values = model.evaluate(obs, mask, actions)
    reference = Independent(Normal(model.actor(obs), model.log_std.exp()), 1)
    torch.testing.assert_close(log_probs, reference.log_prob(actions))
    torch.testing.assert_close(entropy, reference.entropy())
    torch.testing.assert_close(values, model.critic(obs).squeeze(-1))
    sampled, sampled_log_probs, _ = model.act(obs, mask, torch.Generator().manual_seed(1))
    assert sampled.shape == (50, 2) and sampled.dtype == torch.float32
    torch.testing.assert_close(sampled_log_probs, reference.log_prob(sampled))
    again, _, _ = model.act(obs, mask, torch.Generator().manual_seed(1))
    assert torch.equal(sampled, again)  # the generator fixes the draws


def test_greedy_is_the_mean_and_temperature_scales_the_std():
    model = gaussian_model()
    obs, mask = torch.randn(4000, 5), torch.ones(4000, 6, dtype=torch.bool)
    mean = model.actor(obs).detach()
    torch.testing.assert_close(model.greedy(obs, mask), mean)
    torch.testing.assert_close(model.sample(obs, mask, 0.0), mean)
    spread = (model.sample(obs, mask, 0.5, torch.Generator().manual_seed(2)) - mean).std(0)
    torch.testing.assert_close(spread, 0.5 * model.log_std.exp().detach(), rtol=0.06, atol=0.0)


def test_ppo_moves_the_mean_toward_rewarded_velocities_on_a_toy_problem():
    """A contextual bandit: reward -|a - target(obs)|²; a few PPO updates raise the reward."""
    model = gaussian_model(seed=3)
    optimizer = torch.optim.Adam(model.parameters(), lr=3e-3, eps=1e-5)
    config = PPOConfig(buffer_size=512, batch_size=128, epochs=4, entropy_coef=0.0, clip=0.2)
    generator = torch.Generator().manual_seed(0)
    weights = torch.tensor([[1.0, -0.5], [0.0, 0.8], [0.3, 0.0], [0.0, 0.0], [-0.6, 0.2]])
    means = []
    for _ in range(25):
        obs = torch.randn(512, 5, generator=generator)
        mask = torch.ones(512, 6, dtype=torch.bool)
        actions, log_probs, values = model.act(obs, mask, generator)
        rewards = -((actions - obs @ weights) ** 2).sum(-1)
        means.append(rewards.mean().item())
        advantages = rewards - values
        batch = Batch(obs, mask, actions, log_probs, advantages, rewards)
        stats = ppo_update(model, optimizer, batch, config, generator)
        assert np.isfinite(stats.entropy) and np.isfinite(stats.approx_kl)
    assert np.mean(means[-5:]) > np.mean(means[:5]) + 0.5, means
    assert model.log_std.detach().max() < -0.3  # the std shrank once the mean fits


def test_a_rollout_of_velocities_flattens_into_a_batch_and_gae_is_unchanged():
    rollout = Rollout.empty(7, 3, 5, 6, action_size=VELOCITY_SIZE)
    assert rollout.actions.shape == (7, 3, 2) and rollout.actions.dtype == np.float32
    assert (rollout.steps, rollout.slots) == (7, 3)
    rollout.actions[:] = np.arange(42, dtype=np.float32).reshape(7, 3, 2)
    rollout.rewards[:] = 1.0
    advantages, returns = gae(rollout.rewards, rollout.values, rollout.dones, rollout.last_values, 0.9, 0.9)
    batch = rollout.batch(advantages, returns)
    assert batch.actions.shape == (21, 2) and len(batch) == 21
    torch.testing.assert_close(batch.actions[4], torch.tensor([8.0, 9.0]))
    assert Rollout.empty(7, 3, 5, 6).actions.shape == (7, 3)  # the discrete one as before


def tiny_gaussian_config() -> TrainConfig:
    return TrainConfig.from_dict(
        {
            "env": {"agents": 4, "arena_size": 30.0},
            "model": {"hidden_units": 16, "layers": 2, "frame_stack": 2, "action_head": "gaussian"},
        }
    )


def test_a_checkpoint_keeps_the_head_and_its_export_evaluates_in_process(tmp_path):
    config = tiny_gaussian_config()
    torch.manual_seed(0)
    model = ActorCritic(2 * 96, VELOCITY_SIZE, config.model)  # 2 stacked observations of basic
    optimizer = torch.optim.Adam(model.parameters())
    state = TrainState(model, optimizer, torch.Generator().manual_seed(0))
    save_checkpoint(tmp_path / "last.pt", state, config, {})
    loaded, loaded_config = load_model(read_checkpoint(tmp_path / "last.pt"))
    assert loaded.continuous and loaded_config.model.action_head == "gaussian"
    for name, tensor in model.state_dict().items():
        assert torch.equal(tensor, loaded.state_dict()[name]), name
    export_policy(tmp_path / "last.pt", tmp_path / "policy.pt")
    policy = checkpoint_policy(tmp_path / "policy.pt")
    assert isinstance(policy.start(), VelocityCheckpointPolicy)
    result = evaluate_policy(policy, builtin_scenarios()["basic"], 4, trials=3, max_steps=300)
    assert result.steps > 0 and result.summary.trials <= 3


def test_the_velocity_policy_moves_agents_by_the_mean_in_their_own_frame_clipped_to_v0():
    """In process as on the wire: the model's (vx, vy) are in each agent's frame, so the
    policy's walk is the velocity-mode world's walk under the same means."""
    from swarmnav_server.sim.config import WorldConfig
    from swarmnav_server.sim.world import World

    torch.manual_seed(0)
    model = ActorCritic(96, VELOCITY_SIZE, GAUSSIAN)
    with torch.no_grad():
        model.actor[-1].bias.copy_(torch.tensor([3.0, 4.0]))  # |mean| ~ 5: clipped to v0 = 1
        model.actor[-1].weight.zero_()
    scenario = builtin_scenarios()["basic"]
    world = World(scenario, agent_count=3, seed=0)
    wire = World(scenario, WorldConfig(action_mode="velocity"), agent_count=3, seed=0)
    batch, _ = world.reset(), wire.reset()
    before = world.positions.copy()
    policy = VelocityCheckpointPolicy(model, 1, 0.0, 0)
    world.step_velocities(policy.velocities(world, batch))
    wire.step(np.tile(np.float32([3.0, 4.0]), (3, 1)))
    np.testing.assert_allclose(world.positions, wire.positions, atol=1e-6)
    np.testing.assert_allclose(np.hypot(*(world.positions - before).reshape(-1, 2).T), 1.0, atol=1e-6)
    with pytest.raises(ValueError, match="batch"):
        policy.velocities(world)


def test_the_head_must_fit_the_worlds_action_mode_and_bad_heads_are_refused_by_name():
    with pytest.raises(ConfigError, match="model.action_head: must be one of 'categorical', 'gaussian'"):
        TrainConfig.from_dict({"model": {"action_head": "beta"}})
    with pytest.raises(ConfigError, match="model.action_head: 'categorical' does not act in .* 'velocity'"):
        TrainConfig.from_dict({"env": {"world": {"action_mode": "velocity"}}})
    with pytest.raises(ConfigError, match="model.action_head: 'gaussian' does not act in .* 'discrete'"):
        TrainConfig.from_dict(
            {"env": {"world": {"action_mode": "discrete"}}, "model": {"action_head": "gaussian"}}
        )


def test_two_updates_in_velocity_mode_on_the_local_server_then_validation_in_process(tmp_path):
    """The Gaussian head end to end: the trainer sends velocities over gRPC to a session in
    velocity mode, learns, validates and evaluates its checkpoint in process."""
    from swarmnav_trainer.config import load_config
    from swarmnav_trainer.reporting import PROGRESS_NAME, read_progress
    from swarmnav_trainer.train import BEST_NAME, train

    overrides = {
        "env.agents": 4, "env.worlds": 1, "env.sessions": 1, "env.arena_size": 30.0,
        "env.world": {"action_mode": "velocity"}, "model.action_head": "gaussian",
        "model.hidden_units": 16, "model.layers": 1, "model.frame_stack": 1,
        "ppo.buffer_size": 64, "ppo.batch_size": 64, "ppo.epochs": 1,
        "validation.every": 1, "validation.scenarios": {"basic": 4}, "validation.trials": 4,
        "validation.max_steps": 50, "validation.worlds": 1,
    }  # fmt: skip
    config = load_config(None, overrides)
    result = train(config, tmp_path, progress=False, max_updates=2)
    assert result.updates == 2
    rows = read_progress(tmp_path / PROGRESS_NAME)
    assert [row["update"] for row in rows] == [1, 2]
    assert all(np.isfinite(row["losses/policy_loss"]) for row in rows), rows[-1]
    assert all(np.isfinite(row["validation/score"]) for row in rows)
    policy = checkpoint_policy(tmp_path / BEST_NAME)
    assert policy.world_config.action_mode == "velocity"
    assert isinstance(policy.start(), VelocityCheckpointPolicy)


def test_a_head_that_does_not_fit_the_sessions_action_mode_is_refused_by_name(tmp_path):
    """With no ``env.world.action_mode`` the config cannot check the head; the trainer checks
    it against the session's behaviour spec (discrete here: the world's default)."""
    from swarmnav_trainer.config import load_config
    from swarmnav_trainer.train import train

    overrides = {
        "env.agents": 4, "env.worlds": 1, "env.sessions": 1, "env.arena_size": 30.0,
        "model.action_head": "gaussian", "model.hidden_units": 16, "model.layers": 1,
        "model.frame_stack": 1, "ppo.buffer_size": 64, "ppo.batch_size": 64,
    }  # fmt: skip
    with pytest.raises(ValueError, match="model.action_head: 'gaussian' does not fit the session's discrete"):
        train(load_config(None, overrides), tmp_path, progress=False, max_updates=1)
    assert not (tmp_path / "checkpoint.pt").exists()
