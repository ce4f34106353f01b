"""The static geometry of one world: a square arena and obstacle polygons."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Layout:
    """A square arena ``[-half_size, half_size]²`` whose border is a static obstacle.

    ``obstacles`` are simple polygons, each an ``(K, 2)`` float64 array of vertices in
    counter-clockwise order, not closed (the last vertex is not repeated).
    """

    half_size: float
    obstacles: tuple[np.ndarray, ...] = ()

    @property
    def size(self) -> float:
        return 2.0 * self.half_size

    def border(self) -> np.ndarray:
        """The arena's corners, counter-clockwise, as a ``(4, 2)`` array."""
        h = self.half_size
        return np.array([[-h, -h], [h, -h], [h, h], [-h, h]], dtype=np.float64)

    def segments(self) -> np.ndarray:
        """Every static edge (border first, then obstacles) as ``(S, 4)`` rows x0 y0 x1 y1."""
        rings = (self.border(), *self.obstacles)
        parts = [np.hstack([ring, np.roll(ring, -1, axis=0)]) for ring in rings]
        return np.ascontiguousarray(np.vstack(parts), dtype=np.float64)
