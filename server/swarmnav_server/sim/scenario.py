"""Scenario files: the schema, loading and validation, and realising a world's Layout.

The schema is documented in ``scenarios/README.md``. Every refusal is a `ScenarioError`
whose message reads ``"<file>: <field path>: <reason>"``.
"""

from __future__ import annotations

import dataclasses
import math
import os
import re
import reprlib
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import shapely
import yaml
from shapely.geometry import LinearRing, Polygon, box
from shapely.geometry.base import BaseGeometry

from .config import MAX_LENGTH, WorldConfig
from .layout import Layout
from .procedural import KINDS, Procedural, draw_units, flatten, spec_problem

Rect = tuple[float, float, float, float]  # xmin, ymin, xmax, ymax
Vertices = tuple[tuple[float, float], ...]  # a simple polygon, counter-clockwise, not closed

SPAWN_CLEARANCE_MARGIN = 0.05  # starts and goals keep nav_inflation + this from static edges
SPAWN_SEPARATION_MARGIN = 0.5  # starts keep d_safe + this from every other agent
MAX_FILL = 0.25  # most of a spawn region's free area that N discs of radius d_safe/2 may cover

MAX_FILE_BYTES = 1 << 20
MAX_AGENTS = 10_000
MAX_ARENA_SIZE = MAX_LENGTH
MAX_OBSTACLES = 1_000
MAX_VERTICES = 10_000  # over all fixed obstacles
MAX_RANDOM_OBSTACLES = 1_000
MAX_LIST = 100  # groups, keep_clear regions
MAX_DESCRIPTION = 10_000
MAX_RANDOM_DRAWS = 5_000  # rectangle draws per layout before giving up
MAX_PROCEDURAL_DRAWS = 20  # procedural maps drawn per layout before giving up
MAX_KIND_WEIGHT = 1e6

_NAME = re.compile(r"[A-Za-z0-9_.-]{1,64}")
_KEY = re.compile(r"\w{1,64}")
# libyaml's safe loader where PyYAML has it: ~5x faster than the pure-Python one (0.4 s
# for 256 KiB of hostile YAML, 2 s without), and it refuses deep nesting by itself.
_YAML_LOADER = getattr(yaml, "CSafeLoader", yaml.SafeLoader)
_QUAD_SEGS = 8
_EPS = 1e-9
_SPAWN_KINDS = ("uniform", "opposite_edges", "groups", "circle")


class ScenarioError(ValueError):
    """A scenario is malformed or infeasible; the message names the file and the field."""


def _error(source: str, path: str, reason: str) -> ScenarioError:
    return ScenarioError(f"{source}: {path or '<top level>'}: {reason}")


@dataclass(frozen=True)
class RandomObstacles:
    """Axis-aligned rectangles drawn from the world's RNG at each layout."""

    count: int
    size: tuple[float, float]  # smallest and largest side length
    keep_clear: tuple[Rect, ...] = ()  # no rectangle overlaps these


@dataclass(frozen=True)
class UniformSpawn:
    """Start anywhere in `region`, goal anywhere in `goal_region` (None: the whole arena)."""

    region: Rect | None = None
    goal_region: Rect | None = None


@dataclass(frozen=True)
class OppositeEdgesSpawn:
    """Start in the band of `depth` along a random edge, goal in the opposite edge's band."""

    depth: float = 5.0

    def bands(self, half_size: float) -> tuple[Rect, Rect, Rect, Rect]:
        """The bands along the bottom, right, top and left edges; band e faces band (e+2) % 4."""
        h, d = half_size, self.depth
        return ((-h, -h, h, -h + d), (h - d, -h, h, h), (-h, h - d, h, h), (-h, -h, -h + d, h))


@dataclass(frozen=True)
class SpawnGroup:
    """Agents that start in `region` and go to `goal_region`; `count` None: a share of the rest."""

    region: Rect
    goal_region: Rect
    count: int | None = None


@dataclass(frozen=True)
class GroupsSpawn:
    """Agent slots are assigned to the groups in order."""

    groups: tuple[SpawnGroup, ...]


@dataclass(frozen=True)
class CircleSpawn:
    """Slot i of N starts at angle 2πi/N on a circle about the origin; its goal is the antipode."""

    radius: float = 80.0


SpawnSpec = UniformSpawn | OppositeEdgesSpawn | GroupsSpawn | CircleSpawn


@dataclass(frozen=True)
class Room:
    """Rectangles whose free part must hold `count` starts, and at least one agent's disc."""

    field: str
    rects: tuple[Rect, ...]
    count: int
    goal: bool


@dataclass(frozen=True)
class Scenario:
    """A validated map and start/goal rule; construction (and `with_arena_size`) re-validates."""

    name: str
    description: str
    source: str  # the file it came from, or "<inline>"
    arena_size: float = 200.0
    agent_count: int = 80
    obstacles: tuple[Vertices, ...] = ()
    random_obstacles: RandomObstacles | None = None
    spawn: SpawnSpec = UniformSpawn()
    procedural: Procedural | None = None

    def __post_init__(self) -> None:
        self._validate()

    @property
    def half_size(self) -> float:
        return self.arena_size / 2.0

    @property
    def arena_rect(self) -> Rect:
        h = self.half_size
        return (-h, -h, h, h)

    @property
    def redraws_layout(self) -> bool:
        """Whether each reset draws a new layout per world (random obstacles or a procedural map)."""
        return self.random_obstacles is not None or self.procedural is not None

    def with_arena_size(self, size: float) -> Scenario:
        """The same scenario in an arena of side `size`; "whole arena" regions follow it."""
        size = _Reader(self.source).number(size, "arena.size", positive=True, most=MAX_ARENA_SIZE)
        return dataclasses.replace(self, arena_size=size)

    def fixed_layout(self) -> Layout:
        """The arena with the fixed obstacles only."""
        return Layout(self.half_size, tuple(np.array(v, dtype=np.float64) for v in self.obstacles))

    def layout(self, rng: np.random.Generator, config: WorldConfig, agent_count: int | None = None) -> Layout:
        """The fixed obstacles plus this reset's random rectangles, or its procedural map.

        Rectangles overlapping a ``keep_clear`` region, or leaving a spawn or goal region
        without room for `agent_count` agents (default: the scenario's), are redrawn.
        """
        fixed = self.fixed_layout()
        n = self.agent_count if agent_count is None else agent_count
        guard = _RoomGuard(self, fixed, config, n)
        guard.raise_problem()
        if self.procedural is not None:
            return self._procedural_layout(rng, config, n)
        spec = self.random_obstacles
        if spec is None or spec.count == 0:
            return fixed
        h, (low, high) = self.half_size, spec.size
        keep = np.array(spec.keep_clear, dtype=np.float64).reshape(-1, 4)
        rects: list[np.ndarray] = []
        for _ in range(MAX_RANDOM_DRAWS):
            w, d = rng.uniform(low, high, size=2)
            cx, cy = rng.uniform([-h + w / 2, -h + d / 2], [h - w / 2, h - d / 2])
            rect = (cx - w / 2, cy - d / 2, cx + w / 2, cy + d / 2)
            if _overlapping(rect, keep).any():
                continue
            x0, y0, x1, y1 = rect
            vertices = np.array([[x0, y0], [x1, y0], [x1, y1], [x0, y1]], dtype=np.float64)
            if not guard.admit([vertices]):
                continue
            rects.append(vertices)
            if len(rects) == spec.count:
                return Layout(h, fixed.obstacles + tuple(rects))
        raise _error(
            self.source,
            "random_obstacles.count",
            f"placed only {len(rects)} of {spec.count} rectangles clear of keep_clear and of "
            f"the spawn and goal regions in {MAX_RANDOM_DRAWS} draws",
        )

    def _procedural_layout(self, rng: np.random.Generator, config: WorldConfig, n: int) -> Layout:
        """A procedural map whose free space is one piece and leaves room for `n` agents.

        Units (a room or corridor cell, a wall, a pillar) are offered to the fit rule in a
        random order and dropped whole when they would leave a room too crowded.
        """
        assert self.procedural is not None
        problem = spec_problem(self.procedural, self.arena_size, config)
        if problem is not None:
            raise self._fail(*problem)
        fixed, clearance = self.fixed_layout(), spawn_clearance(config)
        for _ in range(MAX_PROCEDURAL_DRAWS):
            units = draw_units(self.procedural, rng, self.half_size)
            guard = _RoomGuard(self, fixed, config, n)
            kept = [units[i] for i in rng.permutation(len(units)).tolist() if guard.admit(units[i])]
            layout = Layout(self.half_size, fixed.obstacles + flatten(kept))
            if _pieces(clear_space(layout, clearance)) <= 1:
                return layout
        raise self._fail(
            "procedural", f"no map in {MAX_PROCEDURAL_DRAWS} draws left the free space in one piece"
        )

    def group_counts(self, agent_count: int) -> tuple[int, ...]:
        """Agents per group: the given counts; groups without one share the rest evenly."""
        assert isinstance(self.spawn, GroupsSpawn)
        given = [g.count for g in self.spawn.groups]
        fixed = sum(c for c in given if c is not None)
        open_groups = given.count(None)
        if (open_groups == 0 and fixed != agent_count) or fixed > agent_count:
            raise _error(
                self.source,
                "spawn.groups",
                f"group counts sum to {fixed} but the world has {agent_count} agents",
            )
        share, extra = divmod(agent_count - fixed, max(open_groups, 1))
        counts, seen = [], 0
        for c in given:
            if c is None:
                c, seen = share + (seen < extra), seen + 1
            counts.append(c)
        return tuple(counts)

    def rooms(self, agent_count: int) -> tuple[Room, ...]:
        """The regions starts and goals are drawn from (none for a circle)."""
        spawn, arena = self.spawn, self.arena_rect
        if isinstance(spawn, UniformSpawn):
            return (
                Room("spawn.region", (spawn.region or arena,), agent_count, False),
                Room("spawn.goal_region", (spawn.goal_region or arena,), 0, True),
            )
        if isinstance(spawn, OppositeEdgesSpawn):
            bands = spawn.bands(self.half_size)
            goals = tuple(Room("spawn.depth", (band,), 0, True) for band in bands)
            return (Room("spawn.depth", bands, agent_count, False), *goals)
        if isinstance(spawn, GroupsSpawn):
            counts = self.group_counts(agent_count)
            rooms: list[Room] = []
            for i, (group, count) in enumerate(zip(spawn.groups, counts, strict=True)):
                path = f"spawn.groups[{i}]"
                rooms.append(Room(f"{path}.region", (group.region,), count, False))
                rooms.append(Room(f"{path}.goal_region", (group.goal_region,), 0, True))
            return tuple(rooms)
        return ()

    def check_fit(self, layout: Layout, config: WorldConfig, agent_count: int) -> None:
        """Raise ScenarioError unless `agent_count` agents fit this scenario on `layout`."""
        _RoomGuard(self, layout, config, agent_count).raise_problem()

    def _validate(self) -> None:
        h, fail = self.half_size, self._fail
        arena = box(-h, -h, h, h)
        for i, vertices in enumerate(self.obstacles):
            if not arena.covers(Polygon(vertices)):
                raise fail(f"obstacles[{i}]", f"outside the arena {_show_rect(self.arena_rect)}")
        for path, rect in self._regions():
            if not _rect_inside(rect, h):
                raise fail(path, f"outside the arena {_show_rect(self.arena_rect)}")
        spec = self.random_obstacles
        if spec is not None and spec.size[1] > self.arena_size:
            raise fail("random_obstacles.size", f"longer than the arena side {self.arena_size:g}")
        if isinstance(self.spawn, OppositeEdgesSpawn) and self.spawn.depth > h:
            raise fail("spawn.depth", f"deeper than half the arena ({h:g})")
        if self.procedural is not None:
            for other in ("obstacles", "random_obstacles"):
                if getattr(self, other):
                    raise fail("procedural", f"cannot be combined with {other}")
            problem = spec_problem(self.procedural, self.arena_size, WorldConfig())
            if problem is not None:
                raise fail(*problem)
        self.check_fit(self.fixed_layout(), WorldConfig(), self.agent_count)

    def _regions(self) -> list[tuple[str, Rect]]:
        spawn, found = self.spawn, []
        if isinstance(spawn, UniformSpawn):
            found = [("spawn.region", spawn.region), ("spawn.goal_region", spawn.goal_region)]
        elif isinstance(spawn, GroupsSpawn):
            for i, g in enumerate(spawn.groups):
                found += [(f"spawn.groups[{i}].region", g.region)]
                found += [(f"spawn.groups[{i}].goal_region", g.goal_region)]
        if self.random_obstacles is not None:
            keep = self.random_obstacles.keep_clear
            found += [(f"random_obstacles.keep_clear[{i}]", r) for i, r in enumerate(keep)]
        return [(path, rect) for path, rect in found if rect is not None]

    def _fail(self, path: str, reason: str) -> ScenarioError:
        return _error(self.source, path, reason)


def spawn_clearance(config: WorldConfig) -> float:
    """How far starts and goals keep from obstacles and the border."""
    return config.nav_inflation + SPAWN_CLEARANCE_MARGIN


def spawn_separation(config: WorldConfig) -> float:
    """How far a new start keeps from every other agent's centre."""
    return config.collision_distance + SPAWN_SEPARATION_MARGIN


def clear_space(layout: Layout, clearance: float) -> BaseGeometry:
    """The points at least `clearance` from every obstacle and the border (conservative)."""
    h = layout.half_size - clearance - _EPS
    if h <= 0:
        return Polygon()
    inner = box(-h, -h, h, h)
    if not layout.obstacles:
        return inner
    return inner.difference(shapely.union_all(_grow(layout.obstacles, clearance)))


def _pieces(area: BaseGeometry) -> int:
    """How many polygons of positive area make up `area`."""
    return sum(1 for p in shapely.get_parts(area) if p.geom_type == "Polygon" and p.area > _EPS)


def _grow(polygons: Sequence[Any], clearance: float) -> np.ndarray:
    """Buffers of `polygons` (vertex arrays) that contain every point within `clearance`.

    Round joins are polygons inscribed in the true arcs, so the distance is widened until
    they circumscribe them.
    """
    reach = clearance / math.cos(math.pi / (4 * _QUAD_SEGS)) + _EPS
    return shapely.buffer([Polygon(v) for v in polygons], reach, quad_segs=_QUAD_SEGS)


def _circle_outline(radius: float) -> LinearRing:
    """A polygon circumscribing the circle of `radius` about the origin."""
    count = 512
    angles = np.linspace(0.0, 2.0 * np.pi, count, endpoint=False)
    reach = radius / math.cos(math.pi / count)
    return LinearRing(np.column_stack([np.cos(angles), np.sin(angles)]) * reach)


class _RoomGuard:
    """The free area of each spawn and goal room, kept roomy while rectangles are added.

    A room's free area is its rectangles' part of `clear_space`. An added rectangle takes
    away the part of its grown outline that no earlier grown rectangle near it had taken,
    so each test is local however many rectangles there are.
    """

    def __init__(self, scenario: Scenario, layout: Layout, config: WorldConfig, n: int) -> None:
        self._scenario, self._n = scenario, n
        self._clearance = spawn_clearance(config)
        self._disc = math.pi * (config.collision_distance / 2.0) ** 2
        clear = clear_space(layout, self._clearance)
        self._rooms = scenario.rooms(n)
        self._space = [
            clear.intersection(shapely.union_all([box(*r) for r in room.rects])) for room in self._rooms
        ]
        self._areas = [space.area for space in self._space]
        self._grown: list[BaseGeometry] = []
        self._bounds = np.empty((0, 4))
        self._ring: LinearRing | None = None
        self._static_problem = None
        if isinstance(scenario.spawn, CircleSpawn):
            self._ring = _circle_outline(scenario.spawn.radius)
            self._static_problem = self._circle_problem(scenario.spawn.radius, clear, config)

    def raise_problem(self) -> None:
        problem = self._static_problem or self._room_problem(self._areas)
        if problem is not None:
            raise _error(self._scenario.source, *problem)

    def admit(self, polygons: Sequence[Any]) -> bool:
        """Take the obstacles `polygons` (vertex arrays) into account together, unless
        they would make a room infeasible."""
        parts = _grow(polygons, self._clearance)
        grown = parts[0] if len(parts) == 1 else shapely.union_all(parts)
        if self._ring is not None and grown.intersects(self._ring):
            return False
        near = [self._grown[i] for i in np.flatnonzero(_overlapping(grown.bounds, self._bounds))]
        fresh = grown.difference(shapely.union_all(near)) if near else grown
        areas = [
            area - space.intersection(fresh).area if space.intersects(fresh) else area
            for space, area in zip(self._space, self._areas, strict=True)
        ]
        if self._room_problem(areas) is not None:
            return False
        self._areas = areas
        self._grown.append(grown)
        self._bounds = np.vstack([self._bounds, grown.bounds])
        return True

    def _room_problem(self, areas: list[float]) -> tuple[str, str] | None:
        for room, area in zip(self._rooms, areas, strict=True):
            if area < self._disc:
                what = "goal" if room.goal else "spawn"
                return room.field, (
                    f"{what} region inside an obstacle: the part of it {self._clearance:g} "
                    f"clear of the obstacles and the border has area {max(area, 0.0):.3g}, "
                    f"less than one agent's {self._disc:.3g}"
                )
            fill = room.count * self._disc / area
            if fill > MAX_FILL:
                return room.field, (
                    f"{room.count} agents cannot fit: they would cover {fill:.2%} of the "
                    f"free area {area:.1f}, more than {MAX_FILL:.0%}"
                )
        return None

    def _circle_problem(
        self, radius: float, clear: BaseGeometry, config: WorldConfig
    ) -> tuple[str, str] | None:
        n, separation = self._n, spawn_separation(config)
        if n > 1 and 2.0 * radius * math.sin(math.pi / n) < separation:
            return "spawn.radius", (
                f"{n} slots on a circle of radius {radius:g} are closer than {separation:g}"
            )
        if 2.0 * radius < config.min_trip_length:
            shortest = config.min_trip_length
            return "spawn.radius", f"diameter shorter than min_trip_length {shortest:g}"
        if not clear.covers(self._ring):
            return "spawn.radius", f"circle passes within {self._clearance:g} of an obstacle or the border"
        return None


def _overlapping(rect: Rect, others: np.ndarray) -> np.ndarray:
    """Which rows of `others` (m, 4) overlap `rect` with positive area."""
    x0, y0, x1, y1 = rect
    return (x0 < others[:, 2]) & (others[:, 0] < x1) & (y0 < others[:, 3]) & (others[:, 1] < y1)


def _rect_inside(rect: Rect, h: float) -> bool:
    return -h <= rect[0] and -h <= rect[1] and rect[2] <= h and rect[3] <= h


def _show_rect(rect: Rect) -> str:
    return f"[{rect[0]:g}, {rect[2]:g}] x [{rect[1]:g}, {rect[3]:g}]"


# -- reading plain data ---------------------------------------------------------------------


def load_scenario(path: str | Path) -> Scenario:
    """Read and validate a YAML scenario file."""
    source = str(path)
    with open(path, "rb") as f:
        raw = f.read(MAX_FILE_BYTES + 1)
    if len(raw) > MAX_FILE_BYTES:
        raise _error(source, "", f"file larger than {MAX_FILE_BYTES} bytes")
    return parse_scenario(load_yaml(raw, source), source)


def load_yaml(text: str | bytes, source: str) -> Any:
    """Plain data from YAML text; every failure is a ScenarioError. (On hostile input
    PyYAML's parser raises RecursionError, its constructors ValueError, KeyError, ...)"""
    try:
        return yaml.load(text, Loader=_YAML_LOADER)
    except yaml.YAMLError as exc:
        raise _error(source, "", f"invalid YAML: {exc}") from None
    except RecursionError:
        raise _error(source, "", "invalid YAML: nested too deeply") from None
    except Exception as exc:
        raise _error(source, "", f"invalid YAML: {type(exc).__name__}: {str(exc)[:200]}") from None


def parse_scenario(data: Mapping[str, Any], source: str = "<inline>") -> Scenario:
    """Validate plain data (as YAML or JSON gives it) into a Scenario; safe on hostile input."""
    return _Reader(source).scenario(data)


def scenarios_dir() -> Path:
    """Where builtin scenarios live: $SWARMNAV_SCENARIOS, else the copy an installed
    package carries (``swarmnav_server/scenarios``), else ``<repo>/scenarios``."""
    env = os.environ.get("SWARMNAV_SCENARIOS")
    if env:
        return Path(env)
    here = Path(__file__).resolve()
    installed = here.parents[1] / "scenarios"
    return installed if installed.is_dir() else here.parents[3] / "scenarios"


def builtin_scenarios() -> dict[str, Scenario]:
    """Every ``*.yaml`` in `scenarios_dir()`, by scenario name."""
    directory = scenarios_dir()
    if not directory.is_dir():
        raise FileNotFoundError(
            f"no scenarios directory at {directory}; set SWARMNAV_SCENARIOS to the folder"
        )
    found: dict[str, Scenario] = {}
    for path in sorted(directory.glob("*.yaml")):
        scenario = load_scenario(path)
        if scenario.name in found:
            raise _error(str(path), "name", f"{scenario.name!r} is also used by another file")
        found[scenario.name] = scenario
    return found


def _join(path: str, key: str) -> str:
    return f"{path}.{key}" if path else key


def _describe(value: Any) -> str:
    """A short repr; a stand-in for ints too long for str() (YAML reads 0x followed by 5000 digits)."""
    try:
        return reprlib.repr(value)
    except ValueError:
        what = "an integer" if isinstance(value, int) else f"a {type(value).__name__} holding an integer"
        return f"{what} too long to show"


class _Reader:
    """Turns plain data into scenario values, naming the field of each refusal."""

    def __init__(self, source: str) -> None:
        self.source = source
        self.vertices = 0

    def fail(self, path: str, reason: str) -> ScenarioError:
        return _error(self.source, path, reason)

    def mapping(self, value: Any, path: str, known: Sequence[str]) -> Mapping[str, Any]:
        if not isinstance(value, Mapping):
            raise self.fail(path, f"must be a mapping, got {_describe(value)}")
        for key in value:
            if key not in known:
                plain = isinstance(key, str) and _KEY.fullmatch(key)  # else quoted: no stray ":"
                field = _join(path, key if plain else _describe(key))
                raise self.fail(field, f"unknown key (known: {', '.join(known)})")
        return value

    def sequence(self, value: Any, path: str, most: int, least: int = 0) -> Sequence[Any]:
        if not isinstance(value, list | tuple):
            raise self.fail(path, f"must be a list, got {_describe(value)}")
        if not least <= len(value) <= most:
            raise self.fail(path, f"must have {least} to {most} entries, got {len(value)}")
        return value

    def number(self, value: Any, path: str, *, positive: bool = False, most: float = math.inf) -> float:
        """A finite number, > 0 when `positive`, at most `most`."""
        if isinstance(value, bool) or not isinstance(value, int | float):
            raise self.fail(path, f"must be a number, got {_describe(value)}")
        try:
            number = float(value)
        except OverflowError:
            number = math.inf
        if not math.isfinite(number):
            raise self.fail(path, f"must be finite, got {_describe(value)}")
        if positive and number <= 0:
            raise self.fail(path, f"must be > 0, got {number:g}")
        if number > most:
            raise self.fail(path, f"must be at most {most:g}, got {number:g}")
        return number

    def integer(self, value: Any, path: str, low: int, high: int) -> int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise self.fail(path, f"must be an integer, got {_describe(value)}")
        if not low <= value <= high:
            raise self.fail(path, f"must be in [{low}, {high}], got {_describe(value)}")
        return value

    def text(self, value: Any, path: str, most: int) -> str:
        if not isinstance(value, str):
            raise self.fail(path, f"must be a string, got {_describe(value)}")
        if len(value) > most:
            raise self.fail(path, f"longer than {most} characters")
        return value

    def rect(self, value: Any, path: str) -> Rect:
        items = self.sequence(value, path, 4, 4)
        x0, y0, x1, y1 = (self.number(v, f"{path}[{i}]") for i, v in enumerate(items))
        if not (x0 < x1 and y0 < y1):
            raise self.fail(path, "must be [xmin, ymin, xmax, ymax] with xmin < xmax, ymin < ymax")
        return (x0, y0, x1, y1)

    def polygon(self, value: Any, path: str) -> Vertices:
        items = self.sequence(value, path, MAX_VERTICES)
        self.vertices += len(items)
        if self.vertices > MAX_VERTICES:
            raise self.fail(path, f"obstacles have more than {MAX_VERTICES} vertices in all")
        points = []
        for i, item in enumerate(items):
            x, y = self.sequence(item, f"{path}[{i}]", 2, 2)
            points.append((self.number(x, f"{path}[{i}][0]"), self.number(y, f"{path}[{i}][1]")))
        if len(points) > 1 and points[0] == points[-1]:
            points.pop()
        if len(points) < 3:
            raise self.fail(path, f"polygon needs at least 3 vertices, got {len(points)}")
        for i, point in enumerate(points):
            if point == points[i - 1]:
                raise self.fail(f"{path}[{i}]", "repeated vertex")
        shape = Polygon(points)
        if not shape.is_valid:
            reason = shapely.is_valid_reason(shape)
            if "Self-intersection" in reason:
                raise self.fail(path, f"self-intersecting polygon ({reason})")
            raise self.fail(path, f"invalid polygon ({reason})")
        return tuple(points if shape.exterior.is_ccw else points[::-1])

    def scenario(self, data: Any) -> Scenario:
        known = (
            "name", "description", "arena", "agents", "obstacles", "random_obstacles", "spawn", "procedural",
        )  # fmt: skip
        top = self.mapping(data, "", known)
        if "name" not in top:
            raise self.fail("name", "missing")
        name = self.text(top["name"], "name", 64)
        if not _NAME.fullmatch(name):
            raise self.fail("name", "use 1 to 64 letters, digits, '_', '.' or '-'")
        arena = self.mapping(top.get("arena", {}), "arena", ("size",))
        return Scenario(
            name=name,
            description=self.text(top.get("description", ""), "description", MAX_DESCRIPTION),
            source=self.source,
            arena_size=self.number(
                arena.get("size", 200.0), "arena.size", positive=True, most=MAX_ARENA_SIZE
            ),
            agent_count=self.integer(top.get("agents", 80), "agents", 1, MAX_AGENTS),
            obstacles=self.obstacles(top.get("obstacles", [])),
            random_obstacles=self.random(top["random_obstacles"]) if "random_obstacles" in top else None,
            spawn=self.spawn(top.get("spawn", {"kind": "uniform"})),
            procedural=self.procedural(top["procedural"]) if "procedural" in top else None,
        )

    def obstacles(self, value: Any) -> tuple[Vertices, ...]:
        found = []
        for i, item in enumerate(self.sequence(value, "obstacles", MAX_OBSTACLES)):
            path = f"obstacles[{i}]"
            entry = self.mapping(item, path, ("polygon", "rect"))
            if len(entry) != 1:
                raise self.fail(path, "give exactly one of polygon, rect")
            if "rect" in entry:
                x0, y0, x1, y1 = self.rect(entry["rect"], f"{path}.rect")
                found.append(((x0, y0), (x1, y0), (x1, y1), (x0, y1)))
            else:
                found.append(self.polygon(entry["polygon"], f"{path}.polygon"))
        return tuple(found)

    def random(self, value: Any) -> RandomObstacles:
        path = "random_obstacles"
        spec = self.mapping(value, path, ("count", "size", "keep_clear"))
        for key in ("count", "size"):
            if key not in spec:
                raise self.fail(f"{path}.{key}", "missing")
        size = self.span(spec["size"], f"{path}.size")
        keep = self.sequence(spec.get("keep_clear", []), f"{path}.keep_clear", MAX_LIST)
        return RandomObstacles(
            count=self.integer(spec["count"], f"{path}.count", 0, MAX_RANDOM_OBSTACLES),
            size=size,
            keep_clear=tuple(self.rect(r, f"{path}.keep_clear[{i}]") for i, r in enumerate(keep)),
        )

    def span(
        self, value: Any, path: str, *, positive: bool = True, most: float = math.inf
    ) -> tuple[float, float]:
        """``[min, max]`` of two numbers (> 0 when `positive`, else >= 0; at most `most`)."""
        low, high = self.sequence(value, path, 2, 2)
        found = (
            self.number(low, f"{path}[0]", positive=positive, most=most),
            self.number(high, f"{path}[1]", positive=positive, most=most),
        )
        if found[0] < 0:
            raise self.fail(f"{path}[0]", f"must be >= 0, got {found[0]:g}")
        if found[0] > found[1]:
            raise self.fail(path, "must be [min, max] with min <= max")
        return found

    def procedural(self, value: Any) -> Procedural:
        path, default = "procedural", Procedural()
        spans = ("density", "cell_size", "door_width", "corridor_width", "pillar_size")
        spec = self.mapping(value, path, ("kinds", *spans))
        kinds = default.kinds
        if "kinds" in spec:
            given = self.mapping(spec["kinds"], f"{path}.kinds", KINDS)
            kinds = tuple(
                self.number(given.get(k, 0), f"{path}.kinds.{k}", most=MAX_KIND_WEIGHT) for k in KINDS
            )
            for kind, weight in zip(KINDS, kinds, strict=True):
                if weight < 0:
                    raise self.fail(f"{path}.kinds.{kind}", f"must be >= 0, got {weight:g}")
            if sum(kinds) <= 0:
                raise self.fail(f"{path}.kinds", "give at least one kind a weight > 0")
        found = {
            key: self.span(
                spec.get(key, getattr(default, key)),
                f"{path}.{key}",
                positive=key != "density",
                most=1.0 if key == "density" else MAX_ARENA_SIZE,
            )
            for key in spans
        }
        return Procedural(kinds=kinds, **found)

    def spawn(self, value: Any) -> SpawnSpec:
        if not isinstance(value, Mapping):
            raise self.fail("spawn", f"must be a mapping, got {_describe(value)}")
        if "kind" not in value:
            raise self.fail("spawn.kind", f"missing (one of {', '.join(_SPAWN_KINDS)})")
        kind = value["kind"]
        if not isinstance(kind, str) or kind not in _SPAWN_KINDS:
            raise self.fail("spawn.kind", f"must be one of {', '.join(_SPAWN_KINDS)}, got {_describe(kind)}")
        if kind == "uniform":
            spec = self.mapping(value, "spawn", ("kind", "region", "goal_region"))
            region, goal = spec.get("region"), spec.get("goal_region")
            return UniformSpawn(
                region=None if region is None else self.rect(region, "spawn.region"),
                goal_region=None if goal is None else self.rect(goal, "spawn.goal_region"),
            )
        if kind == "opposite_edges":
            spec = self.mapping(value, "spawn", ("kind", "depth"))
            depth = self.number(spec.get("depth", 5.0), "spawn.depth", positive=True)
            return OppositeEdgesSpawn(depth)
        if kind == "circle":
            spec = self.mapping(value, "spawn", ("kind", "radius"))
            return CircleSpawn(self.number(spec.get("radius", 80.0), "spawn.radius", positive=True))
        spec = self.mapping(value, "spawn", ("kind", "groups"))
        if "groups" not in spec:
            raise self.fail("spawn.groups", "missing")
        groups = []
        for i, item in enumerate(self.sequence(spec["groups"], "spawn.groups", MAX_LIST, 1)):
            path = f"spawn.groups[{i}]"
            entry = self.mapping(item, path, ("count", "region", "goal_region"))
            for key in ("region", "goal_region"):
                if key not in entry:
                    raise self.fail(f"{path}.{key}", "missing")
            count = entry.get("count")
            if "count" in entry:
                count = self.integer(count, f"{path}.count", 1, MAX_AGENTS)
            groups.append(
                SpawnGroup(
                    region=self.rect(entry["region"], f"{path}.region"),
                    goal_region=self.rect(entry["goal_region"], f"{path}.goal_region"),
                    count=count,
                )
            )
        return GroupsSpawn(tuple(groups))


def resolve_scenario(name: str) -> Scenario:
    """A built-in scenario by name (`builtin_scenarios`), else the YAML file at path ``name``.

    Raises:
        ScenarioError: ``name`` is neither a built-in scenario nor a file (the message lists
            the built-in names), or the file is not a valid scenario.
        OSError: the file exists but cannot be read.
    """
    scenarios = builtin_scenarios()
    if name in scenarios:
        return scenarios[name]
    if not Path(name).is_file():
        known = ", ".join(sorted(scenarios))
        raise ScenarioError(f"unknown scenario {name!r}: not a built-in one (known: {known}) nor a file")
    return load_scenario(name)
