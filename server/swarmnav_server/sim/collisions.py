"""Contact detection: agents too close to each other, and agents sweeping into static edges;
the moves that would sweep into an edge, and those that could bring two agents into contact."""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from .spatial import StaticIndex, bucket_agents, cell_index, static_range


def agent_contacts(positions: np.ndarray, collision_distance: float) -> np.ndarray:
    """(W, N) bool: another agent's centre in the same world is closer than collision_distance.

    Args:
        positions: (W, N, 2) float64 agent centres.
        collision_distance: d_safe.
    """
    _check_positions(positions)
    return _agent_contacts(positions, float(collision_distance))


def agent_contacts_reference(positions: np.ndarray, collision_distance: float) -> np.ndarray:
    """`agent_contacts` by brute force over all pairs, in plain numpy."""
    _check_positions(positions)
    dx = positions[:, :, None, 0] - positions[:, None, :, 0]
    dy = positions[:, :, None, 1] - positions[:, None, :, 1]
    close = dx * dx + dy * dy < collision_distance * collision_distance
    close &= ~np.eye(positions.shape[1], dtype=bool)
    return close.any(axis=2)


def static_contacts(
    previous: np.ndarray, positions: np.ndarray, static: StaticIndex, agent_radius: float
) -> np.ndarray:
    """(W, N) bool: the disc swept from ``previous`` to ``positions`` touched a static edge.

    A contact is a distance below ``agent_radius`` between the motion segment of the centre
    and an edge, so a fast agent cannot tunnel through a thin wall.

    Args:
        previous: (W, N, 2) float64 centres before the move.
        positions: (W, N, 2) float64 centres after it.
        static: the worlds' static segments.
        agent_radius: r.
    """
    _check_motion(previous, positions, static)
    return _static_contacts(
        previous,
        positions,
        float(agent_radius),
        static.segments,
        static.worlds,
        static.origins,
        static.cell_start,
        static.cell_segments,
        static.cell_size,
    )


def static_contacts_reference(
    previous: np.ndarray, positions: np.ndarray, static: StaticIndex, agent_radius: float
) -> np.ndarray:
    """`static_contacts` by brute force over every agent and every segment, in plain numpy."""
    _check_motion(previous, positions, static)
    segs = static.padded_segments()  # NaN rows are never near
    a = previous[:, :, None, :]  # (W, N, 1, 2)
    b = positions[:, :, None, :]
    c, d = segs[:, None, :, 0:2], segs[:, None, :, 2:4]  # (W, 1, S, 2)
    o1, o2 = _orientation(a, b, c), _orientation(a, b, d)
    o3, o4 = _orientation(c, d, a), _orientation(c, d, b)
    crossing = (((o1 > 0) & (o2 < 0)) | ((o1 < 0) & (o2 > 0))) & (
        ((o3 > 0) & (o4 < 0)) | ((o3 < 0) & (o4 > 0))
    )
    nearest = np.minimum.reduce(
        [
            _point_segment_distance2(a, c, d),
            _point_segment_distance2(b, c, d),
            _point_segment_distance2(c, a, b),
            _point_segment_distance2(d, a, b),
        ]
    )
    return (crossing | (nearest < agent_radius * agent_radius)).any(axis=2)


def blocked_moves(
    positions: np.ndarray, headings: np.ndarray, static: StaticIndex, agent_radius: float, speed: float
) -> np.ndarray:
    """(W, N, 2) bool: moving ``speed`` forward (column 0, a2) or backward (column 1, a5)
    along the heading would sweep the disc into a static edge, so that move would collide.

    Args:
        positions: (W, N, 2) float64 agent centres.
        headings: (W, N) float64 headings in radians.
        static: the worlds' static segments.
        agent_radius: r.
        speed: v0.
    """
    _check_positions(positions)
    if headings.shape != positions.shape[:2]:
        raise ValueError(f"headings: expected shape {positions.shape[:2]}, got {headings.shape}")
    _check_motion(positions, positions, static)
    return _blocked_moves(
        positions, headings, float(agent_radius), float(speed), static.segments, static.worlds,
        static.origins, static.cell_start, static.cell_segments, static.cell_size,
    )  # fmt: skip


def blocked_moves_reference(
    positions: np.ndarray, headings: np.ndarray, static: StaticIndex, agent_radius: float, speed: float
) -> np.ndarray:
    """`blocked_moves` from `static_contacts_reference`, in plain numpy."""
    step = speed * np.stack([np.cos(headings), np.sin(headings)], axis=-1)
    return np.stack(
        [
            static_contacts_reference(positions, positions + step, static, agent_radius),
            static_contacts_reference(positions, positions - step, static, agent_radius),
        ],
        axis=-1,
    )


def contact_moves(
    positions: np.ndarray, ends: np.ndarray, collision_distance: float, speed: float
) -> np.ndarray:
    """(W, N, M) bool: move m of agent i (ending at ``ends[w, i, m]``) heads toward another
    agent j (a positive component along ``p_j - p_i``) and ends closer than
    ``collision_distance + speed`` to j's centre now.

    Masking these moves for every agent rules agent contacts out: j moves at most
    ``speed``, so a move that ends that far from j's centre stays ``collision_distance``
    clear of wherever j goes, and two agents that both keep from heading toward each other
    do not get closer. Staying and turning are never masked.

    Args:
        positions: (W, N, 2) float64 agent centres.
        ends: (W, N, M, 2) float64 centres after each move (`kinematics.move_ends`).
        collision_distance: d_safe.
        speed: v0, the farthest any agent moves in a step.
    """
    _check_positions(positions)
    if ends.ndim != 4 or ends.shape[:2] != positions.shape[:2] or ends.shape[3] != 2:
        raise ValueError(f"ends: expected shape {positions.shape[:2] + (-1, 2)}, got {ends.shape}")
    return _contact_moves(positions, ends, float(collision_distance), float(speed))


def contact_moves_reference(
    positions: np.ndarray, ends: np.ndarray, collision_distance: float, speed: float
) -> np.ndarray:
    """`contact_moves` by brute force over all pairs, in plain numpy."""
    _check_positions(positions)
    step = ends - positions[:, :, None, :]  # (W, N, M, 2)
    to_other = positions[:, None, :, :] - positions[:, :, None, :]  # (W, N, N, 2): i to j
    toward = np.einsum("wimd,wijd->wimj", step, to_other) > 0
    gap = ends[:, :, :, None, :] - positions[:, None, None, :, :]  # (W, N, M, N, 2)
    near = (gap * gap).sum(axis=-1) < _contact_reach(collision_distance, speed) ** 2
    others = ~np.eye(positions.shape[1], dtype=bool)[None, :, None, :]
    return (toward & near & others).any(axis=3)


def _contact_reach(collision_distance: float, speed: float) -> float:
    """How far from another centre a move toward it must end; a hair over
    ``collision_distance + speed`` so rounding cannot undo the guarantee."""
    return (collision_distance + speed) * (1.0 + 1e-9)


def _orientation(a: np.ndarray, b: np.ndarray, c: np.ndarray) -> np.ndarray:
    return (b[..., 0] - a[..., 0]) * (c[..., 1] - a[..., 1]) - (b[..., 1] - a[..., 1]) * (
        c[..., 0] - a[..., 0]
    )


def _point_segment_distance2(p: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    ex, ey = b[..., 0] - a[..., 0], b[..., 1] - a[..., 1]
    length2 = ex * ex + ey * ey
    dot = (p[..., 0] - a[..., 0]) * ex + (p[..., 1] - a[..., 1]) * ey
    with np.errstate(all="ignore"):
        t = np.clip(np.where(length2 > 0, dot / length2, 0.0), 0.0, 1.0)
    qx, qy = a[..., 0] + t * ex - p[..., 0], a[..., 1] + t * ey - p[..., 1]
    return qx * qx + qy * qy


def _check_positions(positions: np.ndarray) -> None:
    if positions.ndim != 3 or positions.shape[2] != 2:
        raise ValueError(f"positions: expected shape (W, N, 2), got {positions.shape}")


def _check_motion(previous: np.ndarray, positions: np.ndarray, static: StaticIndex) -> None:
    _check_positions(positions)
    if previous.shape != positions.shape:
        raise ValueError(f"previous: expected shape {positions.shape}, got {previous.shape}")
    if static.world_count != positions.shape[0]:
        raise ValueError(
            f"static: indexes {static.world_count} worlds, positions hold {positions.shape[0]}"
        )


@njit(cache=True)
def _agent_contacts(positions, collision_distance):
    n_worlds, n_agents = positions.shape[0], positions.shape[1]
    frames, shapes, start, order = bucket_agents(positions, collision_distance)
    contact = np.zeros((n_worlds, n_agents), dtype=np.bool_)
    limit2 = collision_distance * collision_distance
    reach_box = collision_distance * (1.0 + 1e-9) + 1e-9
    for w in range(n_worlds):
        n_x, n_y = shapes[w, 1], shapes[w, 2]
        for i in range(n_agents):
            if contact[w, i]:
                continue
            px, py = positions[w, i, 0], positions[w, i, 1]
            x0, x1, y0, y1 = _cell_box(px, py, reach_box, frames[w], n_x, n_y)
            for cy in range(y0, y1 + 1):
                for cx in range(x0, x1 + 1):
                    c = shapes[w, 0] + cy * n_x + cx
                    for k in range(start[c], start[c + 1]):
                        j = order[k] - w * n_agents
                        dx = positions[w, j, 0] - px
                        dy = positions[w, j, 1] - py
                        if j != i and dx * dx + dy * dy < limit2:
                            contact[w, i] = contact[w, j] = True
    return contact


@njit(cache=True)
def _static_contacts(
    previous, positions, radius, segments, worlds, origins, cell_start, cell_segments, cell_size
):
    n_worlds, n_agents = positions.shape[0], positions.shape[1]
    contact = np.zeros((n_worlds, n_agents), dtype=np.bool_)
    r2 = radius * radius
    margin = radius * (1.0 + 1e-9)
    for w in range(n_worlds):
        for i in range(n_agents):
            ax, ay = previous[w, i, 0], previous[w, i, 1]
            bx, by = positions[w, i, 0], positions[w, i, 1]
            sweep = math.sqrt((bx - ax) ** 2 + (by - ay) ** 2) + radius
            from_cells, lo, hi = static_range(
                worlds, origins, cell_start, cell_size, w, ax, ay, sweep
            )
            for k in range(lo, hi):
                s = cell_segments[k] if from_cells else k
                cx, cy, dx, dy = segments[s, 0], segments[s, 1], segments[s, 2], segments[s, 3]
                if (
                    min(cx, dx) - max(ax, bx) > margin
                    or min(ax, bx) - max(cx, dx) > margin
                    or min(cy, dy) - max(ay, by) > margin
                    or min(ay, by) - max(cy, dy) > margin
                ):
                    continue
                if _segment_distance2(ax, ay, bx, by, cx, cy, dx, dy) < r2:
                    contact[w, i] = True
                    break
    return contact


@njit(cache=True, nogil=True)
def _blocked_moves(
    positions, headings, radius, speed, segments, worlds, origins, cell_start, cell_segments, cell_size
):
    step = np.empty_like(positions)
    step[..., 0] = speed * np.cos(headings)
    step[..., 1] = speed * np.sin(headings)
    blocked = np.empty(positions.shape[:2] + (2,), dtype=np.bool_)
    static = (segments, worlds, origins, cell_start, cell_segments, cell_size)
    blocked[..., 0] = _static_contacts(positions, positions + step, radius, *static)
    blocked[..., 1] = _static_contacts(positions, positions - step, radius, *static)
    return blocked


@njit(cache=True, nogil=True)
def _contact_moves(positions, ends, collision_distance, speed):
    n_worlds, n_agents, n_moves = ends.shape[0], ends.shape[1], ends.shape[2]
    reach = (collision_distance + speed) * (1.0 + 1e-9)  # as `_contact_reach`
    near = reach + speed  # the farthest a masked move's agent can stand from the other
    frames, shapes, start, order = bucket_agents(positions, near)
    masked = np.zeros((n_worlds, n_agents, n_moves), dtype=np.bool_)
    reach2 = reach * reach
    reach_box = near * (1.0 + 1e-9) + 1e-9
    for w in range(n_worlds):
        n_x, n_y = shapes[w, 1], shapes[w, 2]
        for i in range(n_agents):
            px, py = positions[w, i, 0], positions[w, i, 1]
            x0, x1, y0, y1 = _cell_box(px, py, reach_box, frames[w], n_x, n_y)
            for cy in range(y0, y1 + 1):
                for cx in range(x0, x1 + 1):
                    c = shapes[w, 0] + cy * n_x + cx
                    for k in range(start[c], start[c + 1]):
                        j = order[k] - w * n_agents
                        if j == i:
                            continue
                        qx, qy = positions[w, j, 0], positions[w, j, 1]
                        for m in range(n_moves):
                            ex, ey = ends[w, i, m, 0], ends[w, i, m, 1]
                            toward = (ex - px) * (qx - px) + (ey - py) * (qy - py) > 0.0
                            if toward and (ex - qx) ** 2 + (ey - qy) ** 2 < reach2:
                                masked[w, i, m] = True
    return masked


@njit(cache=True, inline="always")
def _cell_box(px, py, reach_box, frame, n_x, n_y):
    """First and last cell columns and rows of a world's agent grid (`bucket_agents`
    ``frame``: origin x, origin y, cell size) within ``reach_box`` of (px, py)."""
    return (
        cell_index(px - reach_box, frame[0], frame[2], n_x),
        cell_index(px + reach_box, frame[0], frame[2], n_x),
        cell_index(py - reach_box, frame[1], frame[2], n_y),
        cell_index(py + reach_box, frame[1], frame[2], n_y),
    )

@njit(cache=True, inline="always")
def _segment_distance2(ax, ay, bx, by, cx, cy, dx, dy):
    """Squared distance between segments ab and cd."""
    o1 = (bx - ax) * (cy - ay) - (by - ay) * (cx - ax)
    o2 = (bx - ax) * (dy - ay) - (by - ay) * (dx - ax)
    o3 = (dx - cx) * (ay - cy) - (dy - cy) * (ax - cx)
    o4 = (dx - cx) * (by - cy) - (dy - cy) * (bx - cx)
    if ((o1 > 0 and o2 < 0) or (o1 < 0 and o2 > 0)) and (
        (o3 > 0 and o4 < 0) or (o3 < 0 and o4 > 0)
    ):
        return 0.0
    return min(
        _point_segment_distance2_at(ax, ay, cx, cy, dx, dy),
        _point_segment_distance2_at(bx, by, cx, cy, dx, dy),
        _point_segment_distance2_at(cx, cy, ax, ay, bx, by),
        _point_segment_distance2_at(dx, dy, ax, ay, bx, by),
    )


@njit(cache=True, inline="always")
def _point_segment_distance2_at(px, py, ax, ay, bx, by):
    """Squared distance from point p to segment ab (a point when a == b)."""
    ex, ey = bx - ax, by - ay
    length2 = ex * ex + ey * ey
    t = 0.0
    if length2 > 0.0:
        t = min(max(((px - ax) * ex + (py - ay) * ey) / length2, 0.0), 1.0)
    qx, qy = ax + t * ex - px, ay + t * ey - py
    return qx * qx + qy * qy
