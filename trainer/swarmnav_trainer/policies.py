"""Policies for in-process evaluation: a trained checkpoint, or a built-in one."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
from swarmnav_server.sim.config import WorldConfig
from swarmnav_server.sim.policies import Policy, make_policy


@dataclass(frozen=True)
class LoadedPolicy:
    """A policy with the world config it must be evaluated in."""

    name: str
    act: Policy
    world_config: WorldConfig
    progress: list[dict]  # learning curve rows of a checkpoint (empty for built-ins)


def builtin_policy(name: str, seed: int = 0) -> LoadedPolicy:
    return LoadedPolicy(name, make_policy(name, seed), WorldConfig(), [])


def checkpoint_policy(path: str | Path, greedy: bool = True, seed: int = 0) -> LoadedPolicy:
    """Load a trainer checkpoint (imports torch); greedy takes each agent's most probable action."""
    import torch

    from .checkpoint import load_model, read_checkpoint
    from .train import world_overrides

    payload = read_checkpoint(path)
    model, config = load_model(payload)
    generator = torch.Generator().manual_seed(seed)

    def act(observations: np.ndarray, action_mask: np.ndarray) -> np.ndarray:
        obs = torch.from_numpy(np.ascontiguousarray(observations, dtype=np.float32))
        mask = torch.from_numpy(np.array(action_mask, dtype=bool))
        with torch.no_grad():
            if greedy:
                return model.greedy(obs, mask).numpy()
            return model.act(obs, mask, generator)[0].numpy()

    name = f"{config.run.method} ({Path(path).name})"
    return LoadedPolicy(
        name, act, WorldConfig.from_dict(world_overrides(config)), payload.get("progress", [])
    )
