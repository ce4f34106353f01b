"""`swarmnav-bench train`: trainer throughput (collection + learning) in agent-steps/s."""

from __future__ import annotations

import copy
import tempfile
from collections.abc import Sequence
from pathlib import Path

from .addresses import expand_addresses
from .config import TrainConfig
from .reporting import PROGRESS_NAME, read_progress
from .train import train


def measure_training(
    config: TrainConfig, addresses: Sequence[str] = (), updates: int = 20, warmup: int = 3
) -> dict:
    """Run ``warmup + updates`` PPO updates; figures are over the last ``updates``."""
    config = copy.deepcopy(config)
    addresses = expand_addresses(addresses)
    config.run.total_steps = max(config.run.total_steps, (updates + warmup + 1) * config.ppo.buffer_size * 2)
    config.run.checkpoint_every = 10**9
    with tempfile.TemporaryDirectory(prefix="swarmnav-bench-train-") as run_dir:
        result = train(config, run_dir, addresses, progress=False, max_updates=updates + warmup)
        rows = _progress_rows(run_dir)[warmup:]
    steps = sum(r["steps"] for r in rows)
    collect = sum(r["collect"] for r in rows)
    update = sum(r["update"] for r in rows)
    return {
        "agent_steps_per_s": steps / (collect + update),
        "collect_agent_steps_per_s": steps / collect,
        "update_agent_steps_per_s": steps / update,
        "collect_share": collect / (collect + update),
        "updates": len(rows),
        "agent_steps": steps,
        "sessions": config.env.sessions * max(len(addresses), 1),
        "agents_per_session": config.env.agents * config.env.worlds,
        "layers": config.model.layers,
        "hidden_units": config.model.hidden_units,
        "buffer_size": config.ppo.buffer_size,
        "epochs": config.ppo.epochs,
        "total_updates": result.updates,
    }


def _progress_rows(run_dir: str) -> list[dict]:
    rows = read_progress(Path(run_dir) / PROGRESS_NAME)
    previous = 0.0
    out = []
    for row in rows:
        out.append(
            {
                "steps": row["agent_steps"] - previous,
                "collect": row["charts/collect_seconds"],
                "update": row["charts/update_seconds"],
            }
        )
        previous = row["agent_steps"]
    return out


def report(result: dict) -> str:
    return (
        f"train: {result['agent_steps_per_s']:,.0f} agent-steps/s (collection + learning) over "
        f"{result['updates']} updates of {result['buffer_size']} agent-steps, {result['epochs']} epochs, "
        f"{result['layers']}x{result['hidden_units']} MLPs, {result['sessions']} sessions of "
        f"{result['agents_per_session']} agents\n"
        f"  collection alone {result['collect_agent_steps_per_s']:,.0f} agent-steps/s, "
        f"learning alone {result['update_agent_steps_per_s']:,.0f}; collection takes "
        f"{result['collect_share']:.0%} of the time"
    )
