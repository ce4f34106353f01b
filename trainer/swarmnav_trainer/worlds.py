"""The world a training run's sessions live in, from its config: sent with each reset and
rebuilt in-process to evaluate or validate its policy."""

from __future__ import annotations

from swarmnav_server.sim.config import WorldConfig

from .config import TrainConfig


def world_overrides(config: TrainConfig) -> dict:
    """The world config fields a run sends with each reset (pure RL also masks a0)."""
    overrides = dict(config.env.world)
    if config.run.method == "pure_rl":
        overrides["mask_a0"] = True
    return overrides


def trained_world_config(config: TrainConfig) -> WorldConfig:
    """The world a run of ``config`` trains in, for evaluating its policy in-process."""
    return WorldConfig.from_dict(world_overrides(config))
