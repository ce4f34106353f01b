"""ORCA: Optimal Reciprocal Collision Avoidance (van den Berg, Guy, Lin, Manocha, 2011).

Each agent takes the velocity closest to its preferred one that lies in every ORCA
half-plane: one per neighbouring agent (the at most ``max_neighbours`` nearest whose
centres are closer than ``neighbour_distance``; each agent takes half the responsibility
for avoiding a collision within ``time_horizon``) and one per static edge near enough to
reach within ``time_horizon_obstacles`` (full responsibility), inside the disc of speed
``max_speed``. That is a 2-D linear program (incremental, randomised-free: constraints in
order of distance); when it has no solution, a 3-D one finds the velocity that violates
the agents' half-planes least, keeping the obstacles' (the paper's §5.2 fallback).

The algorithm follows the reference library's (RVO2, `Agent::computeNewVelocity`);
the code is ours. Every static edge is a two-sided segment (RVO2's two-vertex obstacle):
each agent sees the side it stands on. Everything is compiled with numba and runs over
every agent of every world in one call; `orca_reference` is its plain-numpy twin.

Lines are rows (px, py, dx, dy): the half-plane left of the directed line through p
along the unit vector d holds the allowed velocities.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

import numba as nb
import numpy as np

from .config import WorldConfig
from .spatial import bucket_agents, cell_index, static_range
from .state import StaticArrays

EPSILON = 1e-5  # RVO2's RVO_EPSILON: lines closer to parallel than this are parallel


class OrcaParams(NamedTuple):
    """ORCA's scalars as the kernel reads them."""

    radius: float  # the disc each agent keeps clear: r + safety margin
    max_speed: float  # v0
    neighbour_distance: float  # centres closer than this are neighbours
    max_neighbours: int  # k: at most this many (the nearest) neighbours
    time_horizon: float  # tau: agents avoid collisions with agents within this many steps
    time_horizon_obstacles: float  # tau_obst: the same for static edges
    time_step: float  # dt
    perturbation: float  # the largest vector added to a preferred velocity (`OrcaConfig`)


@dataclass(frozen=True)
class OrcaConfig:
    """ORCA's parameters; ``radius`` and ``max_speed`` default to the world's r and v0.

    ``safety_margin`` widens the disc ORCA keeps clear to r + margin (world units). ORCA's
    answer lies on the edge of its half-planes whenever it has to avoid something, so with
    no margin an agent ends a step exactly r from a wall (or 2r from another agent) and
    rounding makes that a contact; 0 is the reference library's rule.

    ``perturbation`` (world units per step) adds to each agent's preferred velocity, every
    step, a vector of angle uniform in [0, 2 pi) and length uniform in [0, perturbation],
    as the reference library's examples do ("to avoid deadlocks due to equilibria"): in a
    perfectly symmetric crowd (agents on a circle going to the antipodes) ORCA's answer is
    symmetric too, and the agents close into a ring of touching discs where every one's
    velocity decays to 0. The draw is a hash of the bits of the agent's centre and of its
    trial step, not a random generator: runs stay reproducible, and the `orca` policy and
    ``a0_mode: orca`` (in parallel chunks too) draw alike. 0 turns it off.
    """

    neighbour_distance: float = 15.0
    max_neighbours: int = 10
    time_horizon: float = 5.0
    time_horizon_obstacles: float = 5.0
    radius: float | None = None
    max_speed: float | None = None
    safety_margin: float = 0.1
    perturbation: float = 1e-4

    def __post_init__(self) -> None:
        for name in ("neighbour_distance", "time_horizon", "time_horizon_obstacles", "radius", "max_speed"):
            value = getattr(self, name)
            if value is None and name in ("radius", "max_speed"):
                continue
            if not (_is_number(value) and math.isfinite(value) and value > 0):
                raise ValueError(f"orca.{name}: must be a finite number > 0, got {value!r}")
        for name in ("safety_margin", "perturbation"):
            value = getattr(self, name)
            if not (_is_number(value) and math.isfinite(value) and value >= 0):
                raise ValueError(f"orca.{name}: must be a finite number >= 0, got {value!r}")
        if not isinstance(self.max_neighbours, int) or self.max_neighbours < 0:
            raise ValueError(f"orca.max_neighbours: must be an integer >= 0, got {self.max_neighbours!r}")

    def params(self, world: WorldConfig) -> OrcaParams:
        """The kernel's parameters in ``world`` (dt = 1 step)."""
        return OrcaParams(
            radius=float(world.agent_radius if self.radius is None else self.radius) + self.safety_margin,
            max_speed=float(world.speed if self.max_speed is None else self.max_speed),
            neighbour_distance=float(self.neighbour_distance),
            max_neighbours=int(self.max_neighbours),
            time_horizon=float(self.time_horizon),
            time_horizon_obstacles=float(self.time_horizon_obstacles),
            time_step=1.0,
            perturbation=float(self.perturbation),
        )


def _is_number(value: object) -> bool:
    return isinstance(value, int | float) and not isinstance(value, bool)


# ----------------------------------------------------------------- the linear programs


@nb.njit(cache=True, inline="always")
def _det(ax: float, ay: float, bx: float, by: float) -> float:
    return ax * by - ay * bx


@nb.njit(cache=True)
def _program1(
    lines: np.ndarray, line: int, radius: float, opt_x: float, opt_y: float, direction: bool
) -> tuple[bool, float, float]:
    """The best point on ``lines[line]`` inside the disc and lines 0..line-1: (found, x, y)."""
    px, py, dx, dy = lines[line, 0], lines[line, 1], lines[line, 2], lines[line, 3]
    dot = px * dx + py * dy
    discriminant = dot * dot + radius * radius - (px * px + py * py)
    if discriminant < 0.0:  # the speed disc lies wholly outside this line's half-plane
        return False, 0.0, 0.0
    root = math.sqrt(discriminant)
    t_left, t_right = -dot - root, -dot + root
    for i in range(line):
        denominator = _det(dx, dy, lines[i, 2], lines[i, 3])
        numerator = _det(lines[i, 2], lines[i, 3], px - lines[i, 0], py - lines[i, 1])
        if abs(denominator) <= EPSILON:  # (almost) parallel lines
            if numerator < 0.0:
                return False, 0.0, 0.0
            continue
        t = numerator / denominator
        if denominator >= 0.0:
            t_right = min(t_right, t)  # line i bounds this one on the right
        else:
            t_left = max(t_left, t)
        if t_left > t_right:
            return False, 0.0, 0.0
    if direction:  # the extreme point along the optimisation direction
        t = t_right if opt_x * dx + opt_y * dy > 0.0 else t_left
    else:  # the point closest to the optimisation velocity
        t = min(max(dx * (opt_x - px) + dy * (opt_y - py), t_left), t_right)
    return True, px + t * dx, py + t * dy


@nb.njit(cache=True)
def _program2(
    lines: np.ndarray, count: int, radius: float, opt_x: float, opt_y: float, direction: bool
) -> tuple[int, float, float]:
    """The 2-D program over ``lines[:count]`` and the disc: (the line it failed on, or
    ``count``; the best point found so far)."""
    if direction:  # opt is a unit vector here
        rx, ry = opt_x * radius, opt_y * radius
    elif opt_x * opt_x + opt_y * opt_y > radius * radius:
        norm = math.sqrt(opt_x * opt_x + opt_y * opt_y)
        rx, ry = opt_x / norm * radius, opt_y / norm * radius
    else:
        rx, ry = opt_x, opt_y
    for i in range(count):
        if _det(lines[i, 2], lines[i, 3], lines[i, 0] - rx, lines[i, 1] - ry) > 0.0:  # violated
            found, x, y = _program1(lines, i, radius, opt_x, opt_y, direction)
            if not found:
                return i, rx, ry
            rx, ry = x, y
    return count, rx, ry


@nb.njit(cache=True)
def _program3(
    lines: np.ndarray,
    count: int,
    obstacle_count: int,
    begin: int,
    radius: float,
    rx: float,
    ry: float,
    projected: np.ndarray,
) -> tuple[float, float]:
    """The 3-D fallback: from line ``begin`` on, the point that minimises the largest
    violation of the agents' lines while keeping the first ``obstacle_count`` (obstacles').
    ``projected`` is scratch room for ``count`` lines."""
    distance = 0.0
    for i in range(begin, count):
        ix, iy, idx, idy = lines[i, 0], lines[i, 1], lines[i, 2], lines[i, 3]
        if _det(idx, idy, ix - rx, iy - ry) <= distance:
            continue
        projected[:obstacle_count] = lines[:obstacle_count]
        k = obstacle_count
        for j in range(obstacle_count, i):
            jx, jy, jdx, jdy = lines[j, 0], lines[j, 1], lines[j, 2], lines[j, 3]
            determinant = _det(idx, idy, jdx, jdy)
            if abs(determinant) <= EPSILON:
                if idx * jdx + idy * jdy > 0.0:  # parallel, same direction
                    continue
                px, py = 0.5 * (ix + jx), 0.5 * (iy + jy)
            else:
                s = _det(jdx, jdy, ix - jx, iy - jy) / determinant
                px, py = ix + s * idx, iy + s * idy
            ux, uy = jdx - idx, jdy - idy
            norm = math.sqrt(ux * ux + uy * uy)
            projected[k, 0], projected[k, 1] = px, py
            projected[k, 2], projected[k, 3] = ux / norm, uy / norm
            k += 1
        # np.bool_ flags, not True/False: numba compiles a callee again for each literal argument
        failed, x, y = _program2(projected, k, radius, -idy, idx, np.bool_(True))
        if failed >= k:  # else rounding error: keep the current point
            rx, ry = x, y
        distance = _det(idx, idy, ix - rx, iy - ry)
    return rx, ry


@nb.njit(cache=True)
def _solve(
    lines: np.ndarray,
    count: int,
    obstacle_count: int,
    radius: float,
    pref_x: float,
    pref_y: float,
    projected: np.ndarray,
) -> tuple[float, float]:
    """The velocity closest to (pref_x, pref_y) in ``lines[:count]`` and the disc, or the
    3-D fallback's when there is none."""
    failed, rx, ry = _program2(lines, count, radius, pref_x, pref_y, np.bool_(False))  # as in _program3
    if failed < count:
        rx, ry = _program3(lines, count, obstacle_count, failed, radius, rx, ry, projected)
    return rx, ry


def linear_program(
    lines: np.ndarray, preferred: np.ndarray, radius: float, obstacle_count: int = 0
) -> np.ndarray:
    """The velocity ORCA picks for ORCA ``lines`` (k, 4) (the first ``obstacle_count`` are
    hard), preferred velocity ``preferred`` and speed limit ``radius``."""
    rows = np.ascontiguousarray(np.asarray(lines, dtype=np.float64).reshape(-1, 4))
    scratch = np.empty_like(rows)
    x, y = _solve(rows, rows.shape[0], int(obstacle_count), float(radius), *map(float, preferred), scratch)
    return np.array([x, y])


# ----------------------------------------------------------------- the half-planes


@nb.njit(cache=True)
def _add_line(lines: np.ndarray, k: int, px: float, py: float, dx: float, dy: float) -> int:
    lines[k, 0], lines[k, 1], lines[k, 2], lines[k, 3] = px, py, dx, dy
    return k + 1


@nb.njit(cache=True)
def _obstacle_line(
    lines: np.ndarray,
    k: int,
    segment: np.ndarray,
    x: float,
    y: float,
    vx: float,
    vy: float,
    params: OrcaParams,
) -> int:
    """Add the ORCA line of one static segment (x0 y0 x1 y1, directed so that the agent at
    (x, y) stands on its right) for an agent moving at (vx, vy); returns the line count."""
    r = params.radius
    inv = 1.0 / params.time_horizon_obstacles
    # Vertex 1 (p1, direction d, previous direction -d), vertex 2 (p2, -d, previous d):
    # a segment is a two-vertex obstacle, both vertices convex.
    p1x, p1y, p2x, p2y = segment[0], segment[1], segment[2], segment[3]
    ox, oy = p2x - p1x, p2y - p1y
    length = math.sqrt(ox * ox + oy * oy)
    dx, dy = ox / length, oy / length
    r1x, r1y, r2x, r2y = p1x - x, p1y - y, p2x - x, p2y - y
    for j in range(k):  # already covered by an earlier obstacle line?
        lx, ly, ldx, ldy = lines[j, 0], lines[j, 1], lines[j, 2], lines[j, 3]
        if (
            _det(inv * r1x - lx, inv * r1y - ly, ldx, ldy) - inv * r >= -EPSILON
            and _det(inv * r2x - lx, inv * r2y - ly, ldx, ldy) - inv * r >= -EPSILON
        ):
            return k
    d1, d2, rr = r1x * r1x + r1y * r1y, r2x * r2x + r2y * r2y, r * r
    s = (-r1x * ox - r1y * oy) / (length * length)
    ex, ey = -r1x - s * ox, -r1y - s * oy
    d_line = ex * ex + ey * ey
    if s < 0.0 and d1 <= rr:  # collision with vertex 1
        return _add_line(lines, k, 0.0, 0.0, -r1y / math.sqrt(d1), r1x / math.sqrt(d1)) if d1 > 0 else k
    if s > 1.0 and d2 <= rr:  # collision with vertex 2 (its direction is -d)
        if _det(r2x, r2y, -dx, -dy) >= 0.0 and d2 > 0:
            return _add_line(lines, k, 0.0, 0.0, -r2y / math.sqrt(d2), r2x / math.sqrt(d2))
        return k
    if 0.0 <= s <= 1.0 and d_line <= rr:  # collision with the segment
        return _add_line(lines, k, 0.0, 0.0, -dx, -dy)
    # The legs. o1 / o2: the vertices the velocity obstacle is cut off at (point, direction,
    # previous direction); viewed obliquely, both legs come from one vertex.
    if s < 0.0 and d_line <= rr:
        same, lx_, ly_, dist = True, r1x, r1y, d1
        o1 = (p1x, p1y, dx, dy, -dx, -dy)
        o2 = o1
    elif s > 1.0 and d_line <= rr:
        same, lx_, ly_, dist = True, r2x, r2y, d2
        o1 = (p2x, p2y, -dx, -dy, dx, dy)
        o2 = o1
    else:
        same, lx_, ly_, dist = False, r1x, r1y, d1
        o1 = (p1x, p1y, dx, dy, -dx, -dy)
        o2 = (p2x, p2y, -dx, -dy, dx, dy)
    leg = math.sqrt(dist - rr)
    left_x, left_y = (lx_ * leg - ly_ * r) / dist, (lx_ * r + ly_ * leg) / dist
    if same:
        right_x, right_y = (lx_ * leg + ly_ * r) / dist, (-lx_ * r + ly_ * leg) / dist
    else:
        leg2 = math.sqrt(d2 - rr)
        right_x, right_y = (r2x * leg2 + r2y * r) / d2, (-r2x * r + r2y * leg2) / d2
    # A leg never points into the neighbouring edge: take that edge's direction instead,
    # and add no line when the velocity projects onto such a "foreign" leg.
    left_foreign = _det(left_x, left_y, -o1[4], -o1[5]) >= 0.0
    if left_foreign:
        left_x, left_y = -o1[4], -o1[5]
    right_foreign = _det(right_x, right_y, o2[2], o2[3]) <= 0.0
    if right_foreign:
        right_x, right_y = o2[2], o2[3]
    lcx, lcy = inv * (o1[0] - x), inv * (o1[1] - y)  # the cut-off centres
    rcx, rcy = inv * (o2[0] - x), inv * (o2[1] - y)
    cx, cy = rcx - lcx, rcy - lcy
    t = 0.5 if same else ((vx - lcx) * cx + (vy - lcy) * cy) / (cx * cx + cy * cy)
    t_left = (vx - lcx) * left_x + (vy - lcy) * left_y
    t_right = (vx - rcx) * right_x + (vy - rcy) * right_y
    if (t < 0.0 and t_left < 0.0) or (same and t_left < 0.0 and t_right < 0.0):
        return _cutoff_circle_line(lines, k, vx - lcx, vy - lcy, lcx, lcy, r * inv)
    if t > 1.0 and t_right < 0.0:
        return _cutoff_circle_line(lines, k, vx - rcx, vy - rcy, rcx, rcy, r * inv)
    inf = np.inf
    d_cut = inf
    if not (t < 0.0 or t > 1.0 or same):
        ax, ay = vx - (lcx + t * cx), vy - (lcy + t * cy)
        d_cut = ax * ax + ay * ay
    d_left = inf
    if t_left >= 0.0:
        ax, ay = vx - (lcx + t_left * left_x), vy - (lcy + t_left * left_y)
        d_left = ax * ax + ay * ay
    d_right = inf
    if t_right >= 0.0:
        ax, ay = vx - (rcx + t_right * right_x), vy - (rcy + t_right * right_y)
        d_right = ax * ax + ay * ay
    if d_cut <= d_left and d_cut <= d_right:  # the cut-off line
        ldx, ldy = -o1[2], -o1[3]
        return _add_line(lines, k, lcx - r * inv * ldy, lcy + r * inv * ldx, ldx, ldy)
    if d_left <= d_right:
        if left_foreign:
            return k
        return _add_line(lines, k, lcx - r * inv * left_y, lcy + r * inv * left_x, left_x, left_y)
    if right_foreign:
        return k
    ldx, ldy = -right_x, -right_y
    return _add_line(lines, k, rcx - r * inv * ldy, rcy + r * inv * ldx, ldx, ldy)


@nb.njit(cache=True)
def _cutoff_circle_line(
    lines: np.ndarray, k: int, wx: float, wy: float, cx: float, cy: float, reach: float
) -> int:
    """The line tangent to the cut-off circle (centre c, radius ``reach``) facing w."""
    norm = math.sqrt(wx * wx + wy * wy)
    if norm == 0.0:
        return k
    ux, uy = wx / norm, wy / norm
    return _add_line(lines, k, cx + reach * ux, cy + reach * uy, uy, -ux)


@nb.njit(cache=True)
def _agent_line(
    lines: np.ndarray,
    k: int,
    rx: float,
    ry: float,
    vx: float,
    vy: float,
    velocity_x: float,
    velocity_y: float,
    params: OrcaParams,
    share: float,
) -> int:
    """Add the ORCA line for a neighbour at relative position (rx, ry) and relative
    velocity (vx, vy) = own - theirs, the agent moving at ``velocity``, taking ``share`` of
    the change (1/2 toward a neighbour that reciprocates, 1 toward one that does not);
    returns the count."""
    combined = 2.0 * params.radius
    cc = combined * combined
    dist = rx * rx + ry * ry
    if dist > cc:  # no collision yet
        inv = 1.0 / params.time_horizon
        wx, wy = vx - inv * rx, vy - inv * ry  # from the cut-off centre to the relative velocity
        w2 = wx * wx + wy * wy
        dot = wx * rx + wy * ry
        if dot < 0.0 and dot * dot > cc * w2:  # project on the cut-off circle
            w = math.sqrt(w2)
            ux, uy = wx / w, wy / w
            ldx, ldy = uy, -ux
            ux, uy = (combined * inv - w) * ux, (combined * inv - w) * uy
        else:  # project on a leg
            leg = math.sqrt(dist - cc)
            if _det(rx, ry, wx, wy) > 0.0:  # left leg
                ldx, ldy = (rx * leg - ry * combined) / dist, (rx * combined + ry * leg) / dist
            else:  # right leg
                ldx, ldy = -(rx * leg + ry * combined) / dist, -(-rx * combined + ry * leg) / dist
            along = vx * ldx + vy * ldy
            ux, uy = along * ldx - vx, along * ldy - vy
    else:  # already in contact: push apart within one time step
        inv = 1.0 / params.time_step
        wx, wy = vx - inv * rx, vy - inv * ry
        w = math.sqrt(wx * wx + wy * wy)
        if w == 0.0:
            return k
        ux, uy = wx / w, wy / w
        ldx, ldy = uy, -ux
        ux, uy = (combined * inv - w) * ux, (combined * inv - w) * uy
    return _add_line(lines, k, velocity_x + share * ux, velocity_y + share * uy, ldx, ldy)


# ----------------------------------------------------------------- every agent


@nb.njit(cache=True, inline="always")
def _insert(keys: np.ndarray, ids: np.ndarray, count: int, key: float, value: int) -> None:
    """Insert (key, value) into the sorted first ``count`` rows (room for one more)."""
    i = count
    while i > 0 and key < keys[i - 1]:
        keys[i], ids[i] = keys[i - 1], ids[i - 1]
        i -= 1
    keys[i], ids[i] = key, value


@nb.njit(cache=True, nogil=True)
def orca_velocities(
    positions: np.ndarray,
    velocities: np.ndarray,
    preferred: np.ndarray,
    static: StaticArrays,
    params: OrcaParams,
) -> np.ndarray:
    """ORCA's new velocity (A, 2) of every agent of every world (compiled).

    Args:
        positions: (W, N, 2) centres.
        velocities: (A, 2) the agents' current velocities (flat ids w * N + i).
        preferred: (A, 2) their preferred velocities.
        static: the worlds' static segments (`World.static`).
        params: `OrcaParams`.
    """
    everyone = np.ones(positions.shape[0] * positions.shape[1], np.bool_)
    return orca_velocities_of(positions, velocities, preferred, static, params, everyone)


@nb.njit(cache=True, nogil=True)
def orca_velocities_of(
    positions: np.ndarray,
    velocities: np.ndarray,
    preferred: np.ndarray,
    static: StaticArrays,
    params: OrcaParams,
    active: np.ndarray,
) -> np.ndarray:
    """`orca_velocities` for the ``active`` (A,) agents only (the others' rows are 0).

    Every agent is a neighbour, moving at its ``velocities`` row; an active agent takes half
    the responsibility toward an active neighbour (which runs ORCA too and reciprocates)
    and all of it toward an inactive one, which keeps its velocity (compiled).
    """
    n_worlds, n = positions.shape[0], positions.shape[1]
    out = np.zeros((n_worlds * n, 2))
    k_max = params.max_neighbours
    most_segments = 0
    for w in range(n_worlds):
        most_segments = max(most_segments, static.worlds[w, 1] - static.worlds[w, 0])
    lines = np.empty((most_segments + k_max, 4))
    projected = np.empty_like(lines)
    segment = np.empty(4)
    near_d = np.empty(most_segments + 1)
    near_id = np.empty(most_segments + 1, dtype=np.int64)  # segment id, negative: reversed
    agent_d = np.empty(k_max + 1)
    agent_id = np.empty(k_max + 1, dtype=np.int64)
    reach = params.time_horizon_obstacles * params.max_speed + params.radius
    frames, shapes, start, order = bucket_agents(positions, params.neighbour_distance)
    for w in range(n_worlds):
        for i in range(n):
            a = w * n + i
            if not active[a]:
                continue
            x, y = positions[w, i, 0], positions[w, i, 1]
            vx, vy = velocities[a, 0], velocities[a, 1]
            # Static segments within reach, nearest first, each seen from the agent's side.
            count = 0
            from_cells, lo, hi = static_range(
                static.worlds, static.origins, static.cell_start, static.cell_size, w, x, y, reach
            )
            for c in range(lo, hi):
                s = static.cell_segments[c] if from_cells else c
                row = static.segments[s]
                x0, y0, x1, y1 = row[0], row[1], row[2], row[3]
                side = _det(x0 - x, y0 - y, x1 - x0, y1 - y0)  # < 0: the agent is right of 0 -> 1
                if side == 0.0:
                    continue
                d2 = _segment_distance2(x0, y0, x1, y1, x, y)
                if d2 < reach * reach:
                    _insert(near_d, near_id, count, d2, s if side < 0.0 else -s - 1)
                    count += 1
            # np.int64(0), not 0: numba compiles a callee again for each literal argument (Literal[int](0))
            k = np.int64(0)
            for m in range(count):
                s = near_id[m]
                if s >= 0:
                    segment[:] = static.segments[s]
                else:
                    row = static.segments[-s - 1]
                    segment[0], segment[1], segment[2], segment[3] = row[2], row[3], row[0], row[1]
                k = _obstacle_line(lines, k, segment, x, y, vx, vy, params)
            obstacle_count = k
            # The nearest agents closer than the neighbour distance.
            found = 0
            range2 = params.neighbour_distance * params.neighbour_distance
            size, nx, ny = frames[w, 2], shapes[w, 1], shapes[w, 2]
            cx = cell_index(x, frames[w, 0], size, nx)
            cy = cell_index(y, frames[w, 1], size, ny)
            if k_max > 0:
                for gy in range(max(cy - 1, 0), min(cy + 2, ny)):
                    for gx in range(max(cx - 1, 0), min(cx + 2, nx)):
                        cell = shapes[w, 0] + gy * nx + gx
                        for q in range(start[cell], start[cell + 1]):
                            b = order[q]
                            if b == a:
                                continue
                            j = b - w * n
                            ddx, ddy = positions[w, j, 0] - x, positions[w, j, 1] - y
                            d2 = ddx * ddx + ddy * ddy
                            if d2 < range2:
                                _insert(agent_d, agent_id, min(found, k_max), d2, b)
                                found = min(found + 1, k_max)
                                if found == k_max:
                                    range2 = agent_d[k_max - 1]
            for m in range(found):
                b = agent_id[m]
                j = b - w * n
                k = _agent_line(
                    lines, k, positions[w, j, 0] - x, positions[w, j, 1] - y, vx - velocities[b, 0],
                    vy - velocities[b, 1], vx, vy, params, 0.5 if active[b] else 1.0,
                )  # fmt: skip
            out[a, 0], out[a, 1] = _solve(
                lines, k, obstacle_count, params.max_speed, preferred[a, 0], preferred[a, 1], projected
            )
    return out


@nb.njit(cache=True, inline="always")
def _segment_distance2(x0: float, y0: float, x1: float, y1: float, x: float, y: float) -> float:
    """Squared distance from (x, y) to the segment (x0, y0)-(x1, y1)."""
    ox, oy = x1 - x0, y1 - y0
    length2 = ox * ox + oy * oy
    t = 0.0 if length2 == 0.0 else ((x - x0) * ox + (y - y0) * oy) / length2
    t = min(max(t, 0.0), 1.0)
    ex, ey = x - (x0 + t * ox), y - (y0 + t * oy)
    return ex * ex + ey * ey


@nb.njit(cache=True, inline="always")
def _mix(z: np.uint64) -> np.uint64:
    """SplitMix64's finaliser: a well-spread 64-bit hash of ``z``."""
    z = (z ^ (z >> np.uint64(30))) * np.uint64(0xBF58476D1CE4E5B9)
    z = (z ^ (z >> np.uint64(27))) * np.uint64(0x94D049BB133111EB)
    return z ^ (z >> np.uint64(31))


GOLDEN = 0x9E3779B97F4A7C15  # SplitMix64's increment
UNIT = 2.0**-53  # a 53-bit integer times this is uniform in [0, 1)


@nb.njit(cache=True)
def preferred_velocities(
    positions: np.ndarray,
    goals: np.ndarray,
    waypoints: np.ndarray,
    waypoint_count: np.ndarray,
    waypoint_next: np.ndarray,
    speed: float,
    trial_steps: np.ndarray,
    perturbation: float,
) -> np.ndarray:
    """(A, 2): toward each agent's next waypoint (its goal once the path is done), at
    ``speed``, or shorter to stop on the waypoint when it is closer than that, plus the
    `OrcaConfig.perturbation` vector drawn from the bits of its centre and its
    ``trial_steps`` (compiled)."""
    total = positions.shape[0]
    out = np.zeros((total, 2))
    golden = np.uint64(GOLDEN)
    here = np.empty(2)  # one agent's centre, read as bits by `bits`
    bits = here.view(np.uint64)
    for a in range(total):
        k = waypoint_next[a]
        target = waypoints[a, k] if k < waypoint_count[a] else goals[a]
        tx, ty = target[0], target[1]
        dx, dy = tx - positions[a, 0], ty - positions[a, 1]
        gap = math.sqrt(dx * dx + dy * dy)
        scale = 1.0 if gap <= speed else speed / gap
        out[a, 0], out[a, 1] = dx * scale, dy * scale
        if perturbation > 0.0:
            here[0], here[1] = positions[a, 0], positions[a, 1]
            first = _mix(_mix(_mix(bits[0] * golden + golden) ^ bits[1]) ^ np.uint64(trial_steps[a]))
            second = _mix(first + golden)
            angle = 2.0 * math.pi * ((first >> np.uint64(11)) * UNIT)
            length = perturbation * (second >> np.uint64(11)) * UNIT
            out[a, 0] += length * math.cos(angle)
            out[a, 1] += length * math.sin(angle)
    return out
