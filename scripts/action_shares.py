"""The share of each action a checkpoint picks on a few maps: which of the six actions a
trained hybrid actually uses.

    .venv/bin/python scripts/action_shares.py checkpoints/general-orca-4fc.pt --temperature 0.3
"""

from __future__ import annotations

import argparse

import numpy as np
from swarmnav_server.sim.scenario import builtin_scenarios
from swarmnav_server.sim.world import World
from swarmnav_trainer.policies import checkpoint_policy

MAPS = (("basic", 80), ("procedural", 40), ("random_obstacle", 120), ("cross_road", 200))


def action_shares(path: str, temperature: float, steps: int, worlds: int, seed: int) -> dict[str, np.ndarray]:
    """Per map, the share of a0..a5 among the actions the policy took in ``steps`` steps."""
    loaded = checkpoint_policy(path, temperature=temperature, seed=seed)
    shares = {}
    for scenario, agents in MAPS:
        world = World(builtin_scenarios()[scenario], loaded.world_config, agent_count=agents,
                      world_count=worlds, seed=seed)  # fmt: skip
        batch, policy, counts = world.reset(), loaded.start(), np.zeros(6)
        for _ in range(steps):
            actions = policy(batch.observations, batch.action_mask)
            counts += np.bincount(actions, minlength=6)
            batch = world.step(actions)
            if len(batch.trials):
                policy.trials_ended(batch.trials["agent_id"])
        shares[f"{scenario} (N = {agents})"] = counts / counts.sum()
    return shares


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("checkpoint")
    p.add_argument("--temperature", type=float, default=0.0)
    p.add_argument("--steps", type=int, default=400)
    p.add_argument("--worlds", type=int, default=2)
    p.add_argument("--seed", type=int, default=7)
    args = p.parse_args()
    shares = action_shares(args.checkpoint, args.temperature, args.steps, args.worlds, args.seed)
    for name, share in shares.items():
        print(name, " ".join(f"a{i} {s:.3f}" for i, s in enumerate(share)))


if __name__ == "__main__":
    main()
