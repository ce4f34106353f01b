"""Stacked observations: the last k observations of each agent as one input vector.

A single observation shows where other agents are, not where they are going; stacking
the previous ones (ML-Agents' ``stacked_vectors``) lets the policy see motion. At the
start of a trial every frame of the stack is that trial's first observation.
"""

from __future__ import annotations

import numpy as np


class ObservationStack:
    """Per-row history of the last ``depth`` observations, newest last."""

    def __init__(self, rows: int, observation_size: int, depth: int) -> None:
        if depth < 1:
            raise ValueError(f"frame_stack: must be >= 1, got {depth}")
        self.depth = depth
        self._frames = np.zeros((rows, depth, observation_size), np.float32)

    @property
    def size(self) -> int:
        """Length of one stacked vector."""
        return self._frames.shape[1] * self._frames.shape[2]

    def restart(self, obs: np.ndarray, rows: np.ndarray | slice = slice(None)) -> None:
        """Fill every frame of ``rows`` with ``obs`` (trial starts)."""
        self._frames[rows] = np.asarray(obs, np.float32)[:, None, :]

    def push(self, obs: np.ndarray, restarted: np.ndarray | None = None) -> np.ndarray:
        """Append ``obs`` (one per row); rows where ``restarted`` is True start over.

        Returns the stacked vectors [rows, depth · D] (a copy).
        """
        self._frames[:, :-1] = self._frames[:, 1:]
        self._frames[:, -1] = obs
        if restarted is not None and restarted.any():
            self.restart(np.asarray(obs)[restarted], restarted)
        return self.current()

    def current(self) -> np.ndarray:
        return self._frames.reshape(len(self._frames), -1).copy()

    def peek(self, rows: np.ndarray, obs: np.ndarray) -> np.ndarray:
        """What the stacks of ``rows`` would be after ``obs``, without changing them."""
        frames = np.concatenate([self._frames[rows, 1:], np.asarray(obs, np.float32)[:, None, :]], axis=1)
        return frames.reshape(len(rows), -1)
