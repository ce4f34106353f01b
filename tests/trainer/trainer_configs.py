"""Configs and helpers shared by the trainer tests."""

from __future__ import annotations

from pathlib import Path

from swarmnav_trainer.config import TrainConfig
from swarmnav_trainer.reporting import PROGRESS_NAME, read_progress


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


def rows_done(run_dir: Path) -> int:
    """Updates a run has logged to ``progress.csv`` so far (0 before the file exists)."""
    try:
        return len((run_dir / PROGRESS_NAME).read_text(encoding="utf-8").splitlines()) - 1
    except FileNotFoundError:
        return 0


def logged_updates(run_dir: Path) -> list[int]:
    """The update number of each ``progress.csv`` row, in order."""
    return [row["update"] for row in read_progress(run_dir / PROGRESS_NAME)]
