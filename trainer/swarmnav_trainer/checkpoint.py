"""Checkpoints: everything a run needs to continue exactly, written atomically.

A save goes to a temporary file that is renamed over the checkpoint once complete, so a
process killed mid-save leaves the previous checkpoint intact (and a stray ``*.tmp``,
removed by the next run in that directory).
"""

from __future__ import annotations

import glob
import os
import random
import tempfile
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import torch

from .config import TrainConfig
from .device import to_cpu
from .model import ActorCritic

FORMAT_VERSION = 1
#: What a policy export keeps: the model, how it was trained, and its learning curve.
POLICY_KEYS = (
    "format_version",
    "config",
    "observation_size",
    "action_count",
    "model",
    "update",
    "agent_steps",
    "progress",
)


@dataclass
class TrainState:
    """The learner between two updates."""

    model: ActorCritic
    optimizer: torch.optim.Optimizer
    generator: torch.Generator  # action sampling and minibatch shuffling
    update: int = 0  # updates done
    agent_steps: int = 0  # agent-steps collected
    elapsed_s: float = 0.0  # wall time of the run so far, over every session (--resume adds to it)


def save_checkpoint(path: str | Path, state: TrainState, config: TrainConfig, extra: dict[str, Any]) -> None:
    """Write to a temporary file beside ``path``, then rename it over ``path``; its tensors are
    on the CPU whatever the learner's device."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    payload = {
        "format_version": FORMAT_VERSION,
        "config": config.to_dict(),
        "observation_size": state.model.observation_size,
        "action_count": state.model.action_count,
        "model": to_cpu(state.model.state_dict()),
        "optimizer": to_cpu(state.optimizer.state_dict()),
        "generator": state.generator.get_state(),
        "torch_rng": torch.get_rng_state(),
        "numpy_rng": np.random.get_state(),
        "python_rng": random.getstate(),
        "update": state.update,
        "agent_steps": state.agent_steps,
        "elapsed_s": state.elapsed_s,
        **extra,
    }
    handle, temporary = tempfile.mkstemp(prefix=path.name + ".", suffix=".tmp", dir=path.parent)
    try:
        with os.fdopen(handle, "wb") as file:
            torch.save(payload, file)
            file.flush()
            os.fsync(file.fileno())
        _publish(temporary, path)
    except BaseException:
        Path(temporary).unlink(missing_ok=True)
        raise


def remove_partial_writes(path: str | Path) -> None:
    """Delete the temporary files that a process killed while saving ``path`` left beside it."""
    path = Path(path)
    for temporary in path.parent.glob(f"{glob.escape(path.name)}.*.tmp"):
        temporary.unlink(missing_ok=True)


def read_checkpoint(path: str | Path) -> dict[str, Any]:
    """The raw payload; raises ValueError naming the file when it is not a checkpoint."""
    try:
        payload = torch.load(Path(path), map_location="cpu", weights_only=False)
    except FileNotFoundError:
        raise ValueError(f"--checkpoint: no such file: {path}") from None
    except Exception as error:  # torch raises many types for a corrupt file
        raise ValueError(f"--checkpoint: {path} is not a swarmnav checkpoint ({error})") from None
    if not isinstance(payload, dict) or payload.get("format_version") != FORMAT_VERSION:
        raise ValueError(f"--checkpoint: {path} is not a swarmnav checkpoint of format {FORMAT_VERSION}")
    return payload


def load_model(payload: dict[str, Any]) -> tuple[ActorCritic, TrainConfig]:
    """The trained model (eval mode) and the config it was trained with."""
    config = TrainConfig.from_dict(payload["config"], "checkpoint config")
    model = ActorCritic(payload["observation_size"], payload["action_count"], config.model)
    model.load_state_dict(payload["model"])
    model.eval()
    return model, config


def export_policy(source: str | Path, target: str | Path) -> None:
    """Copy a checkpoint without the optimiser and RNG states: enough to evaluate, not to resume."""
    payload = read_checkpoint(source)
    kept = {key: payload[key] for key in POLICY_KEYS if key in payload}
    target = Path(target)
    target.parent.mkdir(parents=True, exist_ok=True)
    handle, temporary = tempfile.mkstemp(prefix=target.name + ".", suffix=".tmp", dir=target.parent)
    with os.fdopen(handle, "wb") as file:
        torch.save(kept, file)
    _publish(temporary, target)


def _publish(temporary: str, path: Path) -> None:
    """Give the temporary file the usual permissions (mkstemp makes it 0600), then rename it."""
    umask = os.umask(0)
    os.umask(umask)
    os.chmod(temporary, 0o666 & ~umask)
    os.replace(temporary, path)


def restore_state(payload: dict[str, Any], state: TrainState) -> None:
    """Load weights, optimiser, RNGs and counters into ``state``."""
    if "optimizer" not in payload:
        raise ValueError("--resume: this file is a policy export (no optimiser state); it cannot be resumed")
    state.model.load_state_dict(payload["model"])
    state.optimizer.load_state_dict(payload["optimizer"])
    state.generator.set_state(payload["generator"])
    torch.set_rng_state(payload["torch_rng"])
    np.random.set_state(payload["numpy_rng"])
    random.setstate(payload["python_rng"])
    state.update = int(payload["update"])
    state.agent_steps = int(payload["agent_steps"])
    state.elapsed_s = float(payload.get("elapsed_s", 0.0))  # checkpoints before it kept no wall time
