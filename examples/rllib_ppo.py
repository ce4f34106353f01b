"""RLlib's PPO (new API stack) on swarmnav with the paper's method: ``python examples/rllib_ppo.py
[--config examples/rllib_basic.yaml] [--iterations N] [--address RAY_ADDRESS] [--servers A,B]``.

Needs ``ray[rllib]`` and torch (docs/rllib.md). Prints one line per iteration: agent-steps
sampled, trials ended by outcome, mean reward of the ended episodes and PPO's losses; saves a
checkpoint to ``run.checkpoint_dir`` at the end.
"""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

import ray
import yaml
from swarmnav.rllib import POLICY_ID, TRIALS_KEY, ppo_config

SECTIONS = ("env", "model", "ppo", "runners", "fault_tolerance", "run")
DEFAULT_CONFIG = Path(__file__).resolve().parent / "rllib_basic.yaml"


def load(path: Path) -> dict[str, dict[str, Any]]:
    config = yaml.safe_load(path.read_text(encoding="utf-8")) or {}
    unknown = sorted(set(config) - set(SECTIONS))
    if unknown:
        raise SystemExit(f"{path}: unknown sections {unknown}; known: {list(SECTIONS)}")
    return {section: dict(config.get(section) or {}) for section in SECTIONS}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--config", type=Path, default=DEFAULT_CONFIG)
    parser.add_argument("--iterations", type=int, help="overrides run.iterations")
    parser.add_argument("--address", help="overrides run.address (a Ray cluster)")
    parser.add_argument("--servers", help="comma-separated server addresses; overrides env.servers")
    options = parser.parse_args()
    config = load(options.config)
    run = config["run"]
    if options.servers:
        config["env"]["servers"] = options.servers.split(",")
    model = dict(config["model"])
    frame_stack = model.pop("frame_stack", 3)
    algo_config = (
        ppo_config(config["env"], frame_stack=frame_stack, model=model)
        .env_runners(**config["runners"])
        .training(**config["ppo"])
        .fault_tolerance(**config["fault_tolerance"])
    )
    ray.init(address=options.address or run.get("address"), include_dashboard=False)
    algo = algo_config.build_algo()
    try:
        for iteration in range(options.iterations or run.get("iterations", 10)):
            result = algo.train()
            runners, losses = result["env_runners"], result["learners"][POLICY_ID]
            trials = {k: int(v) for k, v in sorted(runners.get(TRIALS_KEY, {}).items())}
            steps = runners.get("num_agent_steps_sampled_lifetime", {})  # per agent id: one per trial
            steps = int(sum(steps.values())) if isinstance(steps, dict) else steps
            print(f"iteration {iteration + 1}: agent-steps {steps}, "
                  f"trials {trials}, episode return {runners.get('episode_return_mean', float('nan')):.2f}, "
                  f"policy loss {losses['policy_loss']:.4f}, value loss {losses['vf_loss']:.4f}", flush=True)
        if run.get("checkpoint_dir"):
            print("checkpoint:", algo.save_to_path(str(Path(run["checkpoint_dir"]).resolve())))
    finally:
        algo.stop()
        ray.shutdown()


if __name__ == "__main__":
    main()
