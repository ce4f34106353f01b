"""Procedural maps: a new set of obstacles drawn from the world's RNG at every reset.

The arena inside a border lane is cut into a grid of cells; each cell draws one kind
(`KINDS`) by weight and fills itself with obstacles:

* ``rooms``: the cell is a room walled on all four sides, one door per side, split by
  0, 1 or 2 partitions (each partition arm has a door);
* ``corridors``: parallel walls across the cell, open at both ends to the lanes, some
  with a door between neighbouring corridors, narrowed by bottleneck blocks;
* ``walls``: thin walls of random length and angle;
* ``pillars``: convex regular polygons of random size, corner count and rotation;
* ``open``: nothing.

Connectivity holds by construction: cells keep a lane of at least the largest door
width between each other and from the border; inside a cell, separate obstacles (walls,
pillars) keep at least the smallest door width apart, and every room, corridor and
bottleneck leaves a passage at least that wide. Callers check it anyway (`scenario`).

The map is returned as *units*, each a list of polygons admitted or dropped as a whole
by the caller (a room cell, a corridor cell, a single wall or pillar), so the fit rule
can thin a map without closing a passage.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np
import shapely

from .config import WorldConfig

KINDS = ("rooms", "corridors", "walls", "pillars", "open")
WALL_THICKNESS = 1.0  # of room, corridor and free-standing walls
WALLS_PER_CELL = 6  # free-standing walls in a `walls` cell at density 1
WALL_LENGTH = (0.3, 0.9)  # a free-standing wall's length, as a fraction of the cell's shorter side
PILLAR_COVER = 0.25  # fraction of a `pillars` cell that its pillars cover at density 1
PILLAR_CORNERS = (3, 8)  # a pillar is a regular polygon of this many corners (uniform)
BOTTLENECKS = 2  # bottleneck blocks per corridor at density 1
BOTTLENECK_LENGTH = (2.0, 6.0)  # along the corridor
MAX_PARTITIONS = 2  # room partitions at density 1
TRIES_PER_ELEMENT = 30  # failed draws in a row before a cell stops placing walls or pillars;
# a corridor draws at most this many per wanted bottleneck

Polygon = np.ndarray  # (K, 2) float64 vertices, counter-clockwise, not closed
Unit = list[Polygon]  # polygons admitted or dropped together
Box = tuple[float, float, float, float]  # xmin, ymin, xmax, ymax


@dataclass(frozen=True)
class Procedural:
    """The `procedural:` key of a scenario: how each reset's map is drawn."""

    kinds: tuple[float, ...] = (1.0, 1.0, 1.0, 1.0, 1.0)  # weights in the order of KINDS
    density: tuple[float, float] = (0.3, 0.8)
    cell_size: tuple[float, float] = (30.0, 50.0)
    door_width: tuple[float, float] = (5.0, 8.0)
    corridor_width: tuple[float, float] = (8.0, 14.0)
    pillar_size: tuple[float, float] = (2.0, 8.0)

    @property
    def lane(self) -> float:
        """Free width between cells and along the border."""
        return self.door_width[1]


def door_floor(config: WorldConfig) -> float:
    """Narrowest passage allowed: room for one agent's disc between two inflated edges."""
    return 2.0 * config.nav_inflation + config.collision_distance


def smallest_cell(spec: Procedural) -> float:
    """Least cell side: a cell's inside holds a partitioned room with its doors."""
    return spec.lane + 2.0 * (spec.door_width[1] + 3.0 * WALL_THICKNESS)


def spec_problem(spec: Procedural, arena_size: float, config: WorldConfig) -> tuple[str, str] | None:
    """(field, reason) when `spec` cannot draw maps in this arena for this config."""
    floor = door_floor(config)
    if spec.door_width[0] < floor:
        return "procedural.door_width", (
            f"doors narrower than {floor:g} (2 x nav_inflation + collision_distance) "
            "leave no room for an agent"
        )
    if spec.corridor_width[0] < spec.door_width[1]:
        return "procedural.corridor_width", f"must be at least door_width's largest {spec.door_width[1]:g}"
    least = smallest_cell(spec)
    if spec.cell_size[0] < least:
        return "procedural.cell_size", (
            f"cells smaller than {least:g} cannot hold a room (lane + 2 x (door_width max + 3 walls))"
        )
    inside = arena_size - spec.lane
    if spec.cell_size[1] > inside:
        return "procedural.cell_size", f"larger than the arena inside its border lane ({inside:g})"
    if spec.pillar_size[1] > spec.cell_size[0] - spec.lane:
        return "procedural.pillar_size", "larger than the smallest cell's inside"
    return None


def draw_units(spec: Procedural, rng: np.random.Generator, half_size: float) -> list[Unit]:
    """One map's obstacles, grouped into units (see the module docstring)."""
    density = rng.uniform(*spec.density)
    g = spec.lane / 2.0
    inner = 2.0 * (half_size - g)
    # floor: cells are never smaller than the side drawn (nor than cell_size's smallest)
    counts = [max(1, math.floor(inner / rng.uniform(*spec.cell_size))) for _ in range(2)]
    xs = np.linspace(-half_size + g, half_size - g, counts[0] + 1)
    ys = np.linspace(-half_size + g, half_size - g, counts[1] + 1)
    weights = np.asarray(spec.kinds, dtype=np.float64)
    kinds = rng.choice(len(KINDS), size=counts[0] * counts[1], p=weights / weights.sum())
    units: list[Unit] = []
    for cell, kind in enumerate(kinds.tolist()):
        i, j = divmod(cell, counts[1])
        inside = (xs[i] + g, ys[j] + g, xs[i + 1] - g, ys[j + 1] - g)
        units += _FILLERS[KINDS[kind]](spec, rng, inside, density)
    return units


# -- the kinds ------------------------------------------------------------------------------


def _rooms(spec: Procedural, rng: np.random.Generator, cell: Box, density: float) -> list[Unit]:
    """A walled room, one door per side, split by up to MAX_PARTITIONS partitions."""
    x0, y0, x1, y1 = cell
    t, reach = WALL_THICKNESS, spec.door_width[1] + 3.0 * WALL_THICKNESS
    axes = [0, 1]
    rng.shuffle(axes)
    splits: list[float | None] = [None, None]  # x of the vertical partition, y of the horizontal
    for axis in axes[: round(density * MAX_PARTITIONS)]:
        low, high = (x0, x1) if axis == 0 else (y0, y1)
        if high - low >= 2.0 * reach:
            splits[axis] = float(rng.uniform(low + reach, high - reach))
    sx, sy = splits
    walls: Unit = []
    # Outer sides: (fixed coordinate of the wall's band, axis it runs along, its span, the cut)
    for band, along, span, cut in (
        ((y0, y0 + t), 0, (x0, x1), sx),
        ((y1 - t, y1), 0, (x0, x1), sx),
        ((x0, x0 + t), 1, (y0, y1), sy),
        ((x1 - t, x1), 1, (y0, y1), sy),
    ):
        arms = _arms(span, cut)
        door_arm = int(rng.integers(len(arms)))
        for k, arm in enumerate(arms):
            walls += _wall(spec, rng, band, along, arm, door=k == door_arm)
    if sx is not None:
        for arm in _arms((y0, y1), sy):
            walls += _wall(spec, rng, (sx - t / 2, sx + t / 2), 1, arm, door=True)
    if sy is not None:
        for arm in _arms((x0, x1), sx):
            walls += _wall(spec, rng, (sy - t / 2, sy + t / 2), 0, arm, door=True)
    return [walls]


def _arms(span: tuple[float, float], cut: float | None) -> list[tuple[float, float]]:
    """A wall's span, cut in two where a partition meets it."""
    return [span] if cut is None else [(span[0], cut), (cut, span[1])]


def _wall(
    spec: Procedural,
    rng: np.random.Generator,
    band: tuple[float, float],
    along: int,
    span: tuple[float, float],
    door: bool,
) -> Unit:
    """An axis-aligned wall over `span` (along axis `along`) in `band`, with a door gap that
    keeps one wall thickness from each end (clear of the walls that meet it there)."""
    pieces = [span]
    if door:
        width = rng.uniform(*spec.door_width)
        low, high = span[0] + WALL_THICKNESS, span[1] - WALL_THICKNESS - width
        start = rng.uniform(low, high)
        pieces = [(span[0], start), (start + width, span[1])]
    return [_box(a, b, *band) if along == 0 else _box(*band, a, b) for a, b in pieces if b - a > 0]


def _corridors(spec: Procedural, rng: np.random.Generator, cell: Box, density: float) -> list[Unit]:
    """Parallel walls across the cell; corridors open at both ends, narrowed by bottlenecks."""
    t = WALL_THICKNESS
    along = int(rng.integers(2))  # 0: the walls run along x
    x0, y0, x1, y1 = cell if along == 0 else (cell[1], cell[0], cell[3], cell[2])
    walls: Unit = []
    position, previous = y0 + rng.uniform(*spec.corridor_width), None
    while position + t + spec.corridor_width[0] <= y1:
        band = (position, position + t)
        wall = _wall(spec, rng, band, 0, (x0, x1), door=bool(rng.random() < 0.5))
        doors = _gaps(wall, x0, x1)
        walls += wall
        if previous is not None:  # the corridor between the last wall and this one
            walls += _bottlenecks(spec, rng, (x0, previous[0][1], x1, band[0]), previous[1] + doors, density)
        previous = (band, doors)
        position += t + rng.uniform(*spec.corridor_width)
    if along == 1:
        walls = [np.ascontiguousarray(w[::-1, ::-1]) for w in walls]  # swap x and y, keep CCW
    return [walls]


def _gaps(wall: Unit, x0: float, x1: float) -> list[tuple[float, float]]:
    """The door gap of a wall made of pieces along x between `x0` and `x1`."""
    if len(wall) < 2:
        return []
    return [(float(wall[0][:, 0].max()), float(wall[1][:, 0].min()))]


def _bottlenecks(
    spec: Procedural,
    rng: np.random.Generator,
    corridor: Box,
    doors: list[tuple[float, float]],
    density: float,
) -> Unit:
    """Blocks on one side of a corridor, leaving a door width free, clear of its doors."""
    x0, y0, x1, y1 = corridor
    want = round(density * BOTTLENECKS)
    taken = [(a - spec.door_width[1], b + spec.door_width[1]) for a, b in doors]
    blocks: Unit = []
    for _ in range(want * TRIES_PER_ELEMENT):
        if len(blocks) == want:
            break
        free = rng.uniform(*spec.door_width)
        depth = (y1 - y0) - free
        length = rng.uniform(*BOTTLENECK_LENGTH)
        low, high = x0 + spec.door_width[1], x1 - spec.door_width[1] - length
        start = rng.uniform(low, max(low, high))
        if depth < WALL_THICKNESS or high < low or any(start < b and a < start + length for a, b in taken):
            continue
        low = bool(rng.random() < 0.5)  # attached to the lower or the upper wall
        end = start + length
        blocks.append(_box(start, end, y0, y0 + depth) if low else _box(start, end, y1 - depth, y1))
        taken.append((start - spec.door_width[1], start + length + spec.door_width[1]))
    return blocks


def _walls(spec: Procedural, rng: np.random.Generator, cell: Box, density: float) -> list[Unit]:
    """Thin walls of random length and angle, at least the smallest door width apart."""
    short = min(cell[2] - cell[0], cell[3] - cell[1])

    def wall() -> Polygon:
        length = rng.uniform(*WALL_LENGTH) * short
        angle = rng.uniform(0.0, math.pi)
        u = np.array([math.cos(angle), math.sin(angle)])
        n = np.array([-u[1], u[0]])
        centre = rng.uniform(cell[:2], cell[2:])
        a, b = u * length / 2.0, n * WALL_THICKNESS / 2.0
        return np.array([centre - a - b, centre + a - b, centre + a + b, centre - a + b])

    return _scatter(spec, cell, max(1, round(density * WALLS_PER_CELL)), math.inf, wall)


def _pillars(spec: Procedural, rng: np.random.Generator, cell: Box, density: float) -> list[Unit]:
    """Convex regular polygons covering about density x PILLAR_COVER of the cell."""

    def pillar() -> Polygon:
        radius = rng.uniform(*spec.pillar_size) / 2.0
        corners = int(rng.integers(PILLAR_CORNERS[0], PILLAR_CORNERS[1] + 1))
        angles = rng.uniform(0.0, 2.0 * math.pi) + np.arange(corners) * (2.0 * math.pi / corners)
        centre = rng.uniform(cell[:2], cell[2:])
        return centre + radius * np.column_stack([np.cos(angles), np.sin(angles)])

    area = (cell[2] - cell[0]) * (cell[3] - cell[1])
    mean = (sum(spec.pillar_size) / 4.0) ** 2 * 2.5  # about a hexagon's area at the mean size
    cover = density * PILLAR_COVER * area
    return _scatter(spec, cell, max(1, round(cover / mean)), cover, pillar)


def _scatter(
    spec: Procedural, cell: Box, count: int, cover: float, draw: Callable[[], Polygon]
) -> list[Unit]:
    """Up to `count` shapes from `draw` (until they cover `cover`), inside `cell` and at
    least the smallest door width from each other; each is a unit of its own. Stops after
    TRIES_PER_ELEMENT failed draws in a row."""
    placed: list[shapely.Polygon] = []
    units: list[Unit] = []
    covered, misses = 0.0, 0
    gap = spec.door_width[0]
    inside = shapely.box(*cell)
    while len(units) < count and covered < cover and misses < TRIES_PER_ELEMENT:
        vertices = draw()
        shape = shapely.Polygon(vertices)
        if not inside.covers(shape) or (placed and shapely.distance(shape, placed).min() < gap):
            misses += 1
            continue
        misses = 0
        placed.append(shape)
        units.append([vertices])
        covered += shape.area
    return units


def _open(spec: Procedural, rng: np.random.Generator, cell: Box, density: float) -> list[Unit]:
    return []


_FILLERS: dict[str, Callable[[Procedural, np.random.Generator, Box, float], list[Unit]]] = {
    "rooms": _rooms,
    "corridors": _corridors,
    "walls": _walls,
    "pillars": _pillars,
    "open": _open,
}


def _box(x0: float, x1: float, y0: float, y1: float) -> Polygon:
    """The rectangle [x0, x1] x [y0, y1], counter-clockwise."""
    return np.array([[x0, y0], [x1, y0], [x1, y1], [x0, y1]], dtype=np.float64)


def flatten(units: Sequence[Unit]) -> tuple[Polygon, ...]:
    """Every polygon of `units`, in order."""
    return tuple(polygon for unit in units for polygon in unit)
