"""``run.device``: where the learner runs, and checkpoints that load on any machine.

The model and the PPO update run on the device; rollouts are gathered on the CPU (by a
CPU copy of the model when the learner is elsewhere) and each update's batch is moved
to the device. Checkpoints hold CPU tensors only (`to_cpu`), so a run trained on a GPU
is evaluated, exported or resumed on a machine without one.
"""

from __future__ import annotations

import copy
from typing import Any

import torch

from .config import ConfigError

CPU = torch.device("cpu")


def resolve_device(spec: str, source: str = "run.device") -> torch.device:
    """``auto`` / ``cpu`` / ``cuda`` / ``cuda:K`` (`config.DEVICE_PATTERN`) as a torch device:
    ``auto`` is CUDA when available, else the CPU.

    Raises:
        ConfigError: naming ``source``, when CUDA (or device K) is asked for and not there.
    """
    if spec == "auto":
        return torch.device("cuda") if torch.cuda.is_available() else CPU
    if spec == "cpu":
        return CPU
    if not torch.cuda.is_available():
        built = torch.version.cuda or "none: a CPU-only build"
        raise ConfigError(
            f"{source}: {spec!r}, but CUDA is not available here (torch {torch.__version__}, CUDA "
            f"{built}); use cpu or auto (--run.device cpu)"
        )
    device = torch.device(spec)
    count = torch.cuda.device_count()
    if device.index is not None and device.index >= count:
        have = f"{count} CUDA device(s): cuda:0..cuda:{count - 1}"
        raise ConfigError(f"{source}: {spec!r}, but this machine has {have}")
    return device


def to_cpu(value: Any) -> Any:
    """``value`` with every tensor in it (nested in dicts, lists, tuples) on the CPU.

    What holds no tensor off the CPU is returned as it is, the very object, so that a CPU
    learner's checkpoints are what they were; a copy keeps its container's type and
    attributes (a state dict's ``_metadata``).
    """
    if isinstance(value, torch.Tensor):
        return value.cpu()
    if isinstance(value, dict):
        moved = {key: to_cpu(item) for key, item in value.items()}
        if all(moved[key] is item for key, item in value.items()):
            return value
        result = copy.copy(value)
        result.update(moved)
        return result
    if isinstance(value, (list, tuple)):
        items = [to_cpu(item) for item in value]
        if all(new is old for new, old in zip(items, value, strict=True)):
            return value
        return type(value)(items) if not hasattr(value, "_fields") else type(value)(*items)
    return value
