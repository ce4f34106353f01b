"""Configs shared by the trainer tests."""

from __future__ import annotations

from swarmnav_trainer.config import TrainConfig


def tiny_config(**run) -> TrainConfig:
    """Four agents in a 30 × 30 arena, short trials, small networks: learns in seconds."""
    return TrainConfig.from_dict(
        {
            "env": {
                "scenario": "basic",
                "agents": 4,
                "worlds": 2,
                "sessions": 2,
                "arena_size": 30.0,
                "world": {"max_trial_steps": 100},
            },
            "model": {"hidden_units": 32, "layers": 2, "frame_stack": 1, "a0_prior": 0.0},
            "ppo": {
                "buffer_size": 512,
                "batch_size": 128,
                "epochs": 4,
                "learning_rate": 3e-3,
                "entropy_coef": 0.0,
            },
            "run": {"total_steps": 40 * 512, "checkpoint_every": 10, **run},
        }
    )
