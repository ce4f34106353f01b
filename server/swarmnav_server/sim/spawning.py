"""Start and goal samplers: where a (re)initialised agent starts, and where it goes.

Guarantees, for every start and goal returned (`config` is the world's WorldConfig):

* starts and goals are at least ``config.nav_inflation + SPAWN_CLEARANCE_MARGIN`` from every
  obstacle and the border;
* a start is at least ``config.collision_distance + SPAWN_SEPARATION_MARGIN`` from every
  occupied centre and from the other starts of the same call;
* start and goal are at least ``config.min_trip_length`` apart (straight line);
* the result depends only on the arguments and the state of `rng`.

`draw_candidates` serves callers that keep pools of candidates drawn ahead (the World's
compiled re-initialisation): uniform (start, goal) pairs that already satisfy the trip
length, left for the caller to check against the agents.

Areas are sampled exactly: the free part of each spawn region is triangulated once, and a
candidate is a uniform point of a triangle chosen by area. Only agent separation and trip
length are left to vectorised rejection sampling.
"""

from __future__ import annotations

import math

import numpy as np
import shapely
from shapely.geometry import box
from shapely.geometry.base import BaseGeometry

from .config import WorldConfig
from .layout import Layout
from .scenario import (
    CircleSpawn,
    GroupsSpawn,
    OppositeEdgesSpawn,
    Rect,
    Scenario,
    UniformSpawn,
    clear_space,
    spawn_clearance,
    spawn_separation,
)

FIRST_BLOCK = 4  # candidates per slot in the first round; doubled each round
MAX_BLOCK = 1024  # ... up to this
MAX_ROUNDS = 24  # then SpawnError (about 17,000 candidates per slot)
SLOT_CHUNK = 256  # slots placed together (their pairwise distances are compared at once)
CIRCLE_STEP = 0.05  # arc length between the points tried along the circle
_DISTANCE_CHUNK = 1 << 20  # most candidate-agent pairs measured at once


class SpawnError(RuntimeError):
    """No valid start could be found within the attempt budget (the world is too crowded)."""


class Spawner:
    """Draws starts, goals and headings for agent slots of one world."""

    def __init__(self, scenario: Scenario, layout: Layout, config: WorldConfig, agent_count: int) -> None:
        """Raises ScenarioError (file and field) when `agent_count` agents cannot fit."""
        if layout.half_size != scenario.half_size:
            raise ValueError(f"layout half size {layout.half_size} is not {scenario.name}'s")
        scenario.check_fit(layout, config, agent_count)
        self._name, self._count = scenario.name, agent_count
        self._separation2 = spawn_separation(config) ** 2
        spawn = scenario.spawn
        if isinstance(spawn, CircleSpawn):
            self._circle: _CircleStarts | None = _CircleStarts(spawn.radius, agent_count)
            return
        self._circle = None
        self._trip2 = config.min_trip_length**2
        pairs, self._slot_pair = _region_pairs(scenario, agent_count)
        rects = sorted({rect for pair in pairs for rect in pair})
        clear = clear_space(layout, spawn_clearance(config))
        self._areas = _TriangleAreas([clear.intersection(box(*rect)) for rect in rects])
        self._pair_areas = np.array([[rects.index(s), rects.index(g)] for s, g in pairs])

    def sample(
        self, rng: np.random.Generator, slots: np.ndarray, occupied: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Starts (k, 2), goals (k, 2) and headings (k,) facing the goal for `slots`.

        `slots` are agent indices 0..N-1 to (re)initialise; `occupied` (m, 2) are the
        centres of the other agents now in the world.
        """
        slots = np.asarray(slots, dtype=np.int64).reshape(-1)
        if slots.size and (slots.min() < 0 or slots.max() >= self._count):
            raise ValueError(f"slots must be in [0, {self._count}), got {slots.tolist()}")
        occupied = np.asarray(occupied, dtype=np.float64).reshape(-1, 2)
        if self._circle is not None:
            starts = self._circle.starts(slots, occupied, self._separation2)
            goals = -starts
        else:
            starts, goals = self._sample_areas(rng, slots, occupied)
        delta = goals - starts
        return starts, goals, np.arctan2(delta[:, 1], delta[:, 0])

    @property
    def pair_count(self) -> int:
        """Number of (start region, goal region) pairs; 0 for the circle rule."""
        return 0 if self._circle is not None else len(self._pair_areas)

    @property
    def slot_pairs(self) -> np.ndarray | None:
        """(N,) int64 region pair of each slot; None when `pairs_for` draws them at random."""
        return None if self._circle is not None else self._slot_pair

    def pairs_for(self, rng: np.random.Generator, slots: np.ndarray) -> np.ndarray:
        """The region pair each of ``slots`` draws from (random for opposite edges)."""
        if self._slot_pair is None:
            return rng.integers(len(self._pair_areas), size=len(slots))
        return self._slot_pair[slots]

    def draw_candidates(
        self, rng: np.random.Generator, pair: int, count: int
    ) -> tuple[np.ndarray, np.ndarray]:
        """Up to ``count`` uniform (start, goal) candidates of region pair ``pair`` that
        keep the trip length; agent separation is left to the caller."""
        drawn = self._areas.draw(rng, self._pair_areas[pair], count)
        starts, goals = drawn[0], drawn[1]
        d = goals - starts
        keep = (d * d).sum(axis=-1) >= self._trip2
        return starts[keep], goals[keep]

    @property
    def separation(self) -> float:
        """Least distance from a new start to any other agent's centre."""
        return float(np.sqrt(self._separation2))

    def _sample_areas(
        self, rng: np.random.Generator, slots: np.ndarray, occupied: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        k = slots.size
        pairs = (
            rng.integers(len(self._pair_areas), size=k) if self._slot_pair is None else self._slot_pair[slots]
        )
        areas = self._pair_areas[pairs]  # (k, 2): start area, goal area
        if k <= SLOT_CHUNK:
            return self._place(rng, slots, areas, occupied)
        starts, goals = np.zeros((k, 2)), np.zeros((k, 2))
        for i in range(0, k, SLOT_CHUNK):
            part = slice(i, i + SLOT_CHUNK)
            others = np.vstack([occupied, starts[:i]]) if i else occupied
            starts[part], goals[part] = self._place(rng, slots[part], areas[part], others)
        return starts, goals

    def _place(
        self, rng: np.random.Generator, slots: np.ndarray, areas: np.ndarray, occupied: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        """Rejection sampling in rounds of `block` candidates per slot still unplaced."""
        k = slots.size
        starts, goals = np.zeros((k, 2)), np.zeros((k, 2))
        placed = np.zeros(k, dtype=bool)
        pending, block, tried = np.arange(k), FIRST_BLOCK, 0
        for _ in range(MAX_ROUNDS):
            drawn = self._areas.draw(rng, (areas[pending] if tried else areas).ravel(), block)
            s, g = drawn[0::2], drawn[1::2]
            d = g - s
            others = np.vstack([occupied, starts[placed]]) if tried else occupied
            good = ((d * d).sum(axis=-1) >= self._trip2) & _far_from(s, others, self._separation2)
            tried += block
            self._choose(pending, s, g, good, starts, goals, placed)
            if placed.all():
                return starts, goals
            pending = np.flatnonzero(~placed)
            block = min(2 * block, MAX_BLOCK)
        raise SpawnError(
            f"{self._name}: no valid start for slots {slots[pending].tolist()} after {tried} "
            "candidates each: the spawn region is too crowded"
        )

    def _choose(
        self,
        pending: np.ndarray,
        s: np.ndarray,
        g: np.ndarray,
        good: np.ndarray,
        starts: np.ndarray,
        goals: np.ndarray,
        placed: np.ndarray,
    ) -> None:
        """Place each pending slot at its first good candidate that keeps clear of the others.

        Every row's first good candidate is taken at once unless it is too close to an
        earlier row's; those rows then choose one by one among the places still free.
        """
        rows = np.arange(len(pending))
        first = good.argmax(axis=1)
        has = good[rows, first]
        pick = s[rows, first]
        clean = has
        if len(rows) > 1:
            gap = pick[:, None, :] - pick[None, :, :]
            near = (gap * gap).sum(axis=-1) < self._separation2  # the diagonal is near
            if near.sum() > len(rows):
                clean = has & ~(near & has[:, None] & (rows[:, None] < rows)).any(axis=0)
        if clean.all():
            starts[pending], goals[pending], placed[pending] = pick, g[rows, first], True
            return
        slots = pending[clean]
        starts[slots], goals[slots] = pick[clean], g[rows[clean], first[clean]]
        placed[slots] = True
        for row in np.flatnonzero(has & ~clean):
            ok = good[row] & _far_from(s[row], starts[placed], self._separation2)
            if ok.any():
                i, slot = int(ok.argmax()), pending[row]
                starts[slot], goals[slot], placed[slot] = s[row, i], g[row, i], True


def _region_pairs(scenario: Scenario, agent_count: int) -> tuple[list[tuple[Rect, Rect]], np.ndarray | None]:
    """(start rect, goal rect) choices, and each slot's choice (None: uniformly at random)."""
    spawn, arena = scenario.spawn, scenario.arena_rect
    if isinstance(spawn, UniformSpawn):
        pair = (spawn.region or arena, spawn.goal_region or arena)
        return [pair], np.zeros(agent_count, dtype=np.int64)
    if isinstance(spawn, OppositeEdgesSpawn):
        bands = spawn.bands(scenario.half_size)
        return [(bands[e], bands[(e + 2) % 4]) for e in range(4)], None
    assert isinstance(spawn, GroupsSpawn)
    counts = scenario.group_counts(agent_count)
    pairs = [(group.region, group.goal_region) for group in spawn.groups]
    return pairs, np.repeat(np.arange(len(pairs)), counts)


def _far_from(points: np.ndarray, others: np.ndarray, separation2: float) -> np.ndarray:
    """Whether each of `points` (..., 2) is at least sqrt(separation2) from all `others`."""
    if len(others) == 0:
        return np.ones(points.shape[:-1], dtype=bool)
    rows = _DISTANCE_CHUNK // len(others)
    if points.size > 2 * rows:  # keep the (points, others) distance table small
        flat = points.reshape(-1, 2)
        parts = [_far_from(flat[i : i + rows], others, separation2) for i in range(0, len(flat), rows)]
        return np.concatenate(parts).reshape(points.shape[:-1])
    dx = points[..., 0, None] - others[:, 0]
    dy = points[..., 1, None] - others[:, 1]
    return (dx * dx + dy * dy >= separation2).all(axis=-1)


class _TriangleAreas:
    """Uniform points in planar areas, each triangulated once."""

    def __init__(self, areas: list[BaseGeometry]) -> None:
        triangles = [_triangles(area) for area in areas]
        tri = np.concatenate(triangles)
        u, v = tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]
        self._tri = np.hstack([tri[:, 0], u, v])  # origin, edge u, edge v: (T, 6)
        weight = 0.5 * np.abs(u[:, 0] * v[:, 1] - u[:, 1] * v[:, 0])
        self._cumulative = np.concatenate([[0.0], np.cumsum(weight)])
        ends = np.cumsum([len(t) for t in triangles])
        self._last = ends - 1
        low = self._cumulative[ends - [len(t) for t in triangles]]
        self._range = np.column_stack([low, self._cumulative[ends] - low])  # (areas, 2)

    def draw(self, rng: np.random.Generator, area: np.ndarray, count: int) -> np.ndarray:
        """`count` uniform points in each of the areas `area` (p,): shape (p, count, 2)."""
        u = rng.random((len(area), count, 3))
        low_span = self._range[area]
        where = low_span[:, :1] + u[..., 0] * low_span[:, 1:]
        tri = self._cumulative.searchsorted(where, side="right") - 1
        np.minimum(tri, self._last[area][:, None], out=tri)
        t = self._tri.take(tri, axis=0)
        root = np.sqrt(u[..., 1:2])  # (1 - root, root - b, b): uniform barycentric weights
        b = root * u[..., 2:3]
        return t[..., 0:2] + (root - b) * t[..., 2:4] + b * t[..., 4:6]


def _triangles(area: BaseGeometry) -> np.ndarray:
    """A constrained Delaunay triangulation of the polygons of `area`: (T, 3, 2)."""
    parts = [p for p in shapely.get_parts(area) if p.geom_type == "Polygon" and not p.is_empty]
    if not parts:
        return np.empty((0, 3, 2))
    coords = shapely.get_coordinates(shapely.constrained_delaunay_triangles(parts))
    return coords.reshape(-1, 4, 2)[:, :3]


class _CircleStarts:
    """Slot i's start at angle 2πi/N, or the nearest free point along the circle."""

    def __init__(self, radius: float, agent_count: int) -> None:
        self._radius, self._count = radius, agent_count
        steps = np.arange(1, math.ceil(math.pi * radius / CIRCLE_STEP) + 1)
        nearest_first = np.column_stack([steps, -steps]).ravel() * (CIRCLE_STEP / radius)
        self._offsets = np.concatenate([[0.0], nearest_first])

    def starts(self, slots: np.ndarray, occupied: np.ndarray, separation2: float) -> np.ndarray:
        base = 2.0 * np.pi * slots / self._count
        starts = self._point(base)
        kept = _far_from(starts, occupied, separation2)
        if len(slots) > 1:  # a slot asked for twice, or a neighbour moved aside: keep the first
            gap = starts[:, None, :] - starts[None, :, :]
            order = np.arange(len(slots))
            clash = ((gap * gap).sum(axis=-1) < separation2) & (order[:, None] < order)
            kept &= ~(clash & kept[:, None]).any(axis=0)
        for j in np.flatnonzero(~kept):
            others = np.vstack([occupied, starts[kept]])
            for i in range(0, len(self._offsets), 256):
                points = self._point(base[j] + self._offsets[i : i + 256])
                ok = _far_from(points, others, separation2)
                if ok.any():
                    starts[j], kept[j] = points[ok.argmax()], True
                    break
            else:
                raise SpawnError(f"circle: no free point on the circle for slot {slots[j]}")
        return starts

    def _point(self, angle: np.ndarray) -> np.ndarray:
        return self._radius * np.column_stack([np.cos(angle), np.sin(angle)])
