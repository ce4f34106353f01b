"""Uniform grids for neighbour queries.

`StaticIndex` buckets each world's static segments once per layout set. Agents move, so
the kernels bucket them afresh on every call with `bucket_agents` (a counting sort).

numba's on-disk cache does not notice edits to the helpers here when it reuses a kernel
of another module that calls them: clear ``__pycache__`` after changing one.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import shapely
from numba import njit

# Relative slack on distances compared against a cell's reach, far above rounding error.
_SLACK = 1e-9
_MAX_CELLS_PER_SIDE = 2048


@dataclass(frozen=True, eq=False)
class StaticIndex:
    """Static segments of W worlds bucketed in a uniform grid (CSR arrays), built once per layout set.

    World ``w`` has a grid of ``nx × ny`` square cells of side ``cell_size`` whose lower-left
    corner is ``origins[w]``. A cell lists every segment of its world whose distance to the
    cell's square is at most ``cell_size``, so a point inside the cell finds in that one
    list every segment within ``cell_size`` of it. Queries that reach further, or start
    outside the grid, scan the world's whole segment range instead.

    Attributes:
        segments: (S, 4) float64 rows x0 y0 x1 y1, the worlds' segments one after another.
        worlds: (W, 5) int64 rows: first segment, end segment, first cell, nx, ny.
        origins: (W, 2) float64 lower-left corner of each world's grid.
        cell_start: (C + 1,) int64 CSR offsets of each cell (all worlds) into ``cell_segments``.
        cell_segments: (M,) int64 ids of rows of ``segments``.
        cell_size: side of a cell, also the reach of its segment list.
    """

    segments: np.ndarray
    worlds: np.ndarray
    origins: np.ndarray
    cell_start: np.ndarray
    cell_segments: np.ndarray
    cell_size: float

    @property
    def world_count(self) -> int:
        return self.worlds.shape[0]

    def world_segments(self, w: int) -> np.ndarray:
        """The (S_w, 4) segments of world ``w``."""
        return self.segments[self.worlds[w, 0] : self.worlds[w, 1]]

    def padded_segments(self) -> np.ndarray:
        """(W, max S_w, 4) segments of each world, padded with rows of NaN."""
        counts = self.worlds[:, 1] - self.worlds[:, 0]
        padded = np.full((self.world_count, max(counts.max(initial=0), 1), 4), np.nan)
        for w, count in enumerate(counts):
            padded[w, :count] = self.world_segments(w)
        return padded

    @classmethod
    def build(
        cls, segments_per_world: list[np.ndarray], half_sizes: np.ndarray, cell_size: float
    ) -> StaticIndex:
        """Index the segments of each world (e.g. ``Layout.segments()``).

        Args:
            segments_per_world: one (S_w, 4) array per world.
            half_sizes: (W,) arena half sizes; world ``w``'s grid covers its arena.
            cell_size: cell side and reach; pick at least the longest query (e.g. ray_range + r).
        """
        half_sizes = np.asarray(half_sizes, dtype=np.float64).reshape(-1)
        if not segments_per_world:
            raise ValueError("segments_per_world: need at least one world")
        if len(segments_per_world) != half_sizes.shape[0]:
            raise ValueError(
                f"half_sizes: expected {len(segments_per_world)} values, got {half_sizes.shape[0]}"
            )
        if not (math.isfinite(cell_size) and cell_size > 0):
            raise ValueError(f"cell_size: must be a finite number > 0, got {cell_size!r}")
        worlds = np.zeros((half_sizes.shape[0], 5), dtype=np.int64)
        origins = np.empty((half_sizes.shape[0], 2), dtype=np.float64)
        parts, pairs = [], []
        first_segment = first_cell = 0
        for w, (segs, half) in enumerate(zip(segments_per_world, half_sizes, strict=True)):
            segs = np.asarray(segs, dtype=np.float64).reshape(-1, 4)
            if not (np.isfinite(segs).all() and math.isfinite(half) and half > 0):
                raise ValueError(f"world {w}: segments and half size must be finite, half > 0")
            n = int(2.0 * half // cell_size) + 1
            if n > _MAX_CELLS_PER_SIDE:
                raise ValueError(
                    f"cell_size: {cell_size} gives a {n}x{n} grid for world {w}; "
                    f"at most {_MAX_CELLS_PER_SIDE} cells per side"
                )
            origins[w] = -half
            worlds[w] = first_segment, first_segment + len(segs), first_cell, n, n
            cells, ids = _cells_within_reach(segs, origins[w], n, cell_size)
            pairs.append((first_cell + cells, first_segment + ids))
            parts.append(segs)
            first_segment += len(segs)
            first_cell += n * n
        cells = np.concatenate([c for c, _ in pairs]).astype(np.int64)
        ids = np.concatenate([i for _, i in pairs]).astype(np.int64)
        order = np.argsort(cells, kind="stable")
        cell_start = np.zeros(first_cell + 1, dtype=np.int64)
        np.cumsum(np.bincount(cells, minlength=first_cell), out=cell_start[1:])
        segments = np.vstack(parts) if parts else np.empty((0, 4))
        return cls(
            segments=np.ascontiguousarray(segments, dtype=np.float64),
            worlds=worlds,
            origins=origins,
            cell_start=cell_start,
            cell_segments=np.ascontiguousarray(ids[order]),
            cell_size=float(cell_size),
        )


def _cells_within_reach(
    segs: np.ndarray, origin: np.ndarray, n: int, cell_size: float
) -> tuple[np.ndarray, np.ndarray]:
    """(cell, segment) pairs, ids local to the world, with distance <= cell_size (+ slack)."""
    reach = cell_size * (1.0 + _SLACK) + _SLACK
    # Candidates: the cells overlapping each segment's bounding box grown by reach.
    lo = np.floor((np.minimum(segs[:, :2], segs[:, 2:]) - reach - origin) / cell_size)
    hi = np.floor((np.maximum(segs[:, :2], segs[:, 2:]) + reach - origin) / cell_size)
    lo, hi = np.clip(lo, 0, n - 1).astype(np.int64), np.clip(hi, 0, n - 1).astype(np.int64)
    span = hi - lo + 1
    counts = span[:, 0] * span[:, 1]
    ids = np.repeat(np.arange(len(segs)), counts)
    rank = np.arange(counts.sum()) - np.repeat(np.cumsum(counts) - counts, counts)
    ix = lo[ids, 0] + rank % span[ids, 0]
    iy = lo[ids, 1] + rank // span[ids, 0]
    corner_x, corner_y = origin[0] + ix * cell_size, origin[1] + iy * cell_size
    boxes = shapely.box(corner_x, corner_y, corner_x + cell_size, corner_y + cell_size)
    lines = shapely.linestrings(segs[ids].reshape(-1, 2, 2))
    with np.errstate(all="ignore"):  # minute segments: GEOS may answer NaN, kept as near
        near = ~(shapely.distance(lines, boxes) > reach)
    return (iy * n + ix)[near], ids[near]


@njit(cache=True, inline="always")
def static_range(worlds, origins, cell_start, cell_size, w, x, y, reach):
    """Where to find world ``w``'s segments within ``reach`` of point (x, y).

    Returns (from_cells, lo, hi): ids are ``cell_segments[lo:hi]`` when from_cells, else
    the plain segment ids ``lo..hi-1`` (the whole world).
    """
    nx, ny = worlds[w, 3], worlds[w, 4]
    fx = math.floor((x - origins[w, 0]) / cell_size)
    fy = math.floor((y - origins[w, 1]) / cell_size)
    if reach <= cell_size and 0 <= fx < nx and 0 <= fy < ny:
        c = worlds[w, 2] + fy * nx + fx
        return True, cell_start[c], cell_start[c + 1]
    return False, worlds[w, 0], worlds[w, 1]


@njit(cache=True)
def bucket_agents(positions, reach):
    """Bucket the (W, N, 2) agents of each world into a grid of cells at least ``reach`` wide.

    Each world's grid spans its agents' bounding box with about one agent per cell or
    fewer. Returns:
        frames: (W, 3) float64 rows: origin x, origin y, cell size.
        shapes: (W, 3) int64 rows: first cell, nx, ny.
        start: (C + 1,) int64 CSR offsets of each cell into ``order``.
        order: (W * N,) int64 flat agent ids (w * N + i) sorted by cell.
    """
    n_worlds, n_agents = positions.shape[0], positions.shape[1]
    frames = np.empty((n_worlds, 3))
    shapes = np.empty((n_worlds, 3), dtype=np.int64)
    cells = 0
    for w in range(n_worlds):
        lo_x = lo_y = np.inf
        hi_x = hi_y = -np.inf
        for i in range(n_agents):
            lo_x, hi_x = min(lo_x, positions[w, i, 0]), max(hi_x, positions[w, i, 0])
            lo_y, hi_y = min(lo_y, positions[w, i, 1]), max(hi_y, positions[w, i, 1])
        ex, ey = hi_x - lo_x, hi_y - lo_y
        nx = ny = 1
        size = reach
        if n_agents > 0 and math.isfinite(ex * ey):
            size = max(reach, math.sqrt(ex * ey / n_agents), max(ex, ey) / n_agents)
            nx, ny = int(ex / size) + 1, int(ey / size) + 1
        frames[w, 0], frames[w, 1], frames[w, 2] = lo_x, lo_y, size
        shapes[w, 0], shapes[w, 1], shapes[w, 2] = cells, nx, ny
        cells += nx * ny
    cell_of = np.empty(n_worlds * n_agents, dtype=np.int64)
    start = np.zeros(cells + 1, dtype=np.int64)
    for w in range(n_worlds):
        for i in range(n_agents):
            ix = cell_index(positions[w, i, 0], frames[w, 0], frames[w, 2], shapes[w, 1])
            iy = cell_index(positions[w, i, 1], frames[w, 1], frames[w, 2], shapes[w, 2])
            c = shapes[w, 0] + iy * shapes[w, 1] + ix
            cell_of[w * n_agents + i] = c
            start[c + 1] += 1
    for c in range(cells):
        start[c + 1] += start[c]
    fill = start[:-1].copy()
    order = np.empty(n_worlds * n_agents, dtype=np.int64)
    for a in range(n_worlds * n_agents):
        order[fill[cell_of[a]]] = a
        fill[cell_of[a]] += 1
    return frames, shapes, start, order


@njit(cache=True, inline="always")
def cell_index(v, origin, size, n):
    """The cell along one axis holding coordinate ``v``, clamped to ``0..n-1``."""
    k = int((v - origin) / size)  # truncation is floor here: negatives clamp to 0
    return min(max(k, 0), n - 1)
