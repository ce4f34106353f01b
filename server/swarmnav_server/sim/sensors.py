"""Range sensors: R rays around each agent that stop at static edges and other agents' discs.

Ray j of an agent points at ``heading + 2*pi*j/R`` (j = 0 straight ahead) and starts at
its centre. A ray hits a segment where the two cross (a ray parallel to a segment never
hits it) and a disc where it first enters it; a ray that starts inside another disc hits
it at distance 0. The agent's own disc is ignored, agents of other worlds are invisible.
"""

from __future__ import annotations

import math
from functools import cache

import numpy as np
from numba import njit

from .spatial import StaticIndex, bucket_agents, cell_index, static_range

NOTHING = -1  # hit code: nothing within range
STATIC = -2  # hit code: a static edge

# Angular windows are padded by _ANGLE_PAD radians, far above `_direction`'s 1.2e-5 error.
_ANGLE_PAD = 1e-3
_NEAR = 1e-4  # closer than this to a segment's end, its window is not trusted: test every ray
# atan(x) on [0, 1] to 1e-5 (Abramowitz & Stegun 4.4.49)
_ATAN = (0.9998660, -0.3302995, 0.1801410, -0.0851330, 0.0208351)


@cache
def ray_basis(ray_count: int) -> np.ndarray:
    """(R, 2) unit directions of the rays in the agent's frame (heading 0), read-only."""
    angles = 2.0 * np.pi * np.arange(ray_count) / ray_count
    basis = np.stack([np.cos(angles), np.sin(angles)], axis=1)
    basis.flags.writeable = False
    return basis


def cast_rays(
    positions: np.ndarray,
    headings: np.ndarray,
    static: StaticIndex,
    agent_radius: float,
    ray_count: int,
    ray_range: float,
    query: np.ndarray | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """Cast every agent's rays (compiled, grid-accelerated).

    Args:
        positions: (W, N, 2) float64 agent centres.
        headings: (W, N) float64 radians, counter-clockwise from +x.
        static: the worlds' static segments.
        agent_radius: r of every agent's disc.
        ray_count: R.
        ray_range: reach of a ray from the agent's centre.
        query: int64 flat agent ids ``w * N + i`` to cast for; None casts for all, in order.

    Returns:
        distance: (k, R) float32 from the centre to the first hit, ``ray_range`` if none.
        hit: (k, R) int32: NOTHING, STATIC, or the index 0..N-1 of the agent hit.
    """
    _check_batch(positions, headings, static)
    if query is not None:
        query = np.asarray(query, dtype=np.int64)
        if query.ndim != 1:
            raise ValueError(f"query: expected a 1-D array of agent ids, got shape {query.shape}")
    return _cast_rays(
        positions,
        headings,
        ray_basis(ray_count),
        float(agent_radius),
        float(ray_range),
        query,
        static.segments,
        static.worlds,
        static.origins,
        static.cell_start,
        static.cell_segments,
        static.cell_size,
    )


def cast_rays_reference(
    positions: np.ndarray,
    headings: np.ndarray,
    static: StaticIndex,
    agent_radius: float,
    ray_count: int,
    ray_range: float,
    query: np.ndarray | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """`cast_rays` by brute force in plain numpy: every ray against every disc and segment."""
    _check_batch(positions, headings, static)
    n_worlds, n_agents = headings.shape
    flat = np.arange(n_worlds * n_agents) if query is None else np.asarray(query, np.int64)
    if flat.size and not (0 <= flat.min() and flat.max() < n_worlds * n_agents):
        raise IndexError(f"query: ids must lie in [0, {n_worlds * n_agents})")
    w, i = np.divmod(flat, max(n_agents, 1))
    px, py = positions[w, i, 0][:, None, None], positions[w, i, 1][:, None, None]
    ch, sh = np.cos(headings[w, i])[:, None, None], np.sin(headings[w, i])[:, None, None]
    bx, by = ray_basis(ray_count).T[:, None, :, None]
    ux, uy = ch * bx - sh * by, sh * bx + ch * by  # (k, R, 1)

    mx, my = positions[w, :, 0][:, None, :] - px, positions[w, :, 1][:, None, :] - py
    r = float(agent_radius)
    c2 = mx * mx + my * my - r * r  # (k, 1, N)
    b = mx * ux + my * uy  # (k, R, N)
    disc = b * b - c2
    with np.errstate(all="ignore"):
        t_agent = np.where((b > 0) & (disc >= 0), c2 / (b + np.sqrt(np.maximum(disc, 0))), np.inf)
    t_agent = np.where(c2 <= 0, 0.0, t_agent)
    t_agent[np.arange(flat.size), :, i] = np.inf

    segs = static.padded_segments()[w]  # (k, S, 4); NaN rows never hit
    wx, wy = segs[:, None, :, 0] - px, segs[:, None, :, 1] - py
    ex, ey = segs[:, None, :, 2] - segs[:, None, :, 0], segs[:, None, :, 3] - segs[:, None, :, 1]
    denom = ux * ey - uy * ex
    with np.errstate(all="ignore"):
        t = (wx * ey - wy * ex) / denom
        s = (wx * uy - wy * ux) / denom
        t_static = np.where((denom != 0) & (t >= 0) & (s >= 0) & (s <= 1), t, np.inf)

    t_all = np.concatenate([t_static.min(axis=2, initial=np.inf)[..., None], t_agent], axis=2)
    nearest = t_all.argmin(axis=2)
    t_min = t_all.min(axis=2)
    in_range = t_min < ray_range
    distance = np.where(in_range, t_min, ray_range).astype(np.float32)
    hit = np.where(in_range, np.where(nearest == 0, STATIC, nearest - 1), NOTHING)
    return distance, hit.astype(np.int32)


def count_seen_agents(hit: np.ndarray) -> np.ndarray:
    """(k, R) hit codes -> (k,) int64 number of distinct agents hit by any ray ("crowdedness")."""
    ordered = np.sort(hit, axis=1)
    fresh = np.ones(ordered.shape, dtype=bool)
    fresh[:, 1:] = ordered[:, 1:] != ordered[:, :-1]
    return np.count_nonzero(fresh & (ordered >= 0), axis=1).astype(np.int64)


def _check_batch(positions: np.ndarray, headings: np.ndarray, static: StaticIndex) -> None:
    if positions.ndim != 3 or positions.shape[2] != 2:
        raise ValueError(f"positions: expected shape (W, N, 2), got {positions.shape}")
    if headings.shape != positions.shape[:2]:
        raise ValueError(f"headings: expected shape {positions.shape[:2]}, got {headings.shape}")
    if static.world_count != positions.shape[0]:
        raise ValueError(
            f"static: indexes {static.world_count} worlds, positions hold {positions.shape[0]}"
        )


@njit(cache=True, error_model="numpy")
def _cast_rays(
    positions,
    headings,
    basis,
    radius,
    ray_range,
    query,
    segments,
    worlds,
    origins,
    cell_start,
    cell_segments,
    cell_size,
):
    n_worlds, n_agents = positions.shape[0], positions.shape[1]
    n_rays = basis.shape[0]
    total = n_worlds * n_agents
    if query is None:
        count = total
    else:
        count = query.shape[0]
        for row in range(count):
            if not 0 <= query[row] < total:
                raise IndexError("query: ids must lie in [0, W * N)")
    reach = ray_range + radius
    reach_box = reach * (1.0 + 1e-9) + 1e-9
    frames, shapes, start, order = bucket_agents(positions, reach)
    distance = np.empty((count, n_rays), dtype=np.float32)
    hit = np.empty((count, n_rays), dtype=np.int32)
    best = np.empty(n_rays)
    who = np.empty(n_rays, dtype=np.int32)
    sorted_xy = np.empty((total, 2))  # agent centres in `order`
    for k in range(total):
        w = order[k] // n_agents
        i = order[k] - w * n_agents
        sorted_xy[k, 0], sorted_xy[k, 1] = positions[w, i, 0], positions[w, i, 1]
    near = np.empty(total + 1, dtype=np.int64)  # candidates within reach, as ranks in `order`
    for row in range(count):
        q = row if query is None else query[row]
        w = q // n_agents
        i = q - w * n_agents
        px, py = positions[w, i, 0], positions[w, i, 1]
        ch, sh = math.cos(headings[w, i]), math.sin(headings[w, i])
        best[:] = ray_range
        who[:] = NOTHING
        from_cells, lo, hi = static_range(
            worlds, origins, cell_start, cell_size, w, px, py, ray_range
        )
        for k in range(lo, hi):
            s = cell_segments[k] if from_cells else k
            _rays_vs_segment(px, py, ch, sh, segments[s], basis, ray_range, best, who)
        # Agents of the cells around (px, py): each row of cells is one run of `order`.
        n_x, n_y = shapes[w, 1], shapes[w, 2]
        x0 = cell_index(px - reach_box, frames[w, 0], frames[w, 2], n_x)
        x1 = cell_index(px + reach_box, frames[w, 0], frames[w, 2], n_x)
        y0 = cell_index(py - reach_box, frames[w, 1], frames[w, 2], n_y)
        y1 = cell_index(py + reach_box, frames[w, 1], frames[w, 2], n_y)
        found = 0
        for cy in range(y0, y1 + 1):
            c = shapes[w, 0] + cy * n_x
            for k in range(start[c + x0], start[c + x1 + 1]):
                mx, my = sorted_xy[k, 0] - px, sorted_xy[k, 1] - py
                near[found] = k
                found += (mx * mx + my * my < reach * reach) & (order[k] != q)
        for m in range(found):
            k = near[m]
            other = order[k] - w * n_agents
            mx, my = sorted_xy[k, 0] - px, sorted_xy[k, 1] - py
            _rays_vs_disc(mx, my, ch, sh, radius, other, basis, best, who)
        for j in range(n_rays):
            distance[row, j] = best[j]
            hit[row, j] = who[j]
    return distance, hit


@njit(cache=True, inline="always")
def _rays_vs_segment(px, py, ch, sh, seg, basis, ray_range, best, who):
    """Offer segment ``seg`` to the rays of the agent at (px, py) that can reach it."""
    wx, wy = seg[0] - px, seg[1] - py
    ex, ey = seg[2] - seg[0], seg[3] - seg[1]
    # Clip the segment to the disc of radius ray_range around the agent: s in [s0, s1].
    clip = ray_range * (1.0 + 1e-9)  # a hair beyond range: rounding never loses a hit
    a = ex * ex + ey * ey
    b = wx * ex + wy * ey
    disc = b * b - a * (wx * wx + wy * wy - clip * clip)
    if a == 0.0 or disc < 0.0:  # a point segment is parallel to every ray
        return
    root = math.sqrt(disc)
    s0, s1 = max((-b - root) / a, 0.0), min((-b + root) / a, 1.0)
    if s0 > s1:
        return
    # The rays that cross the clipped part lie in its angular span seen from the agent.
    ax, ay = wx + s0 * ex, wy + s0 * ey
    bx, by = wx + s1 * ex, wy + s1 * ey
    phi_a = _direction(ch * ax + sh * ay, ch * ay - sh * ax)
    phi_b = _direction(ch * bx + sh * by, ch * by - sh * bx)
    span = phi_b - phi_a
    if span > math.pi:
        span -= 2.0 * math.pi
    elif span < -math.pi:
        span += 2.0 * math.pi
    first, count = _window(phi_a + min(span, 0.0), abs(span), basis.shape[0])
    # Next to an end or nearly on the segment the span is not trusted: test every ray.
    if min(ax * ax + ay * ay, bx * bx + by * by) < _NEAR * _NEAR or abs(span) > math.pi - 0.01:
        first, count = 0, basis.shape[0]
    num_t = wx * ey - wy * ex
    for step in range(count):
        j = _wrap(first + step, basis.shape[0])
        ux = ch * basis[j, 0] - sh * basis[j, 1]
        uy = sh * basis[j, 0] + ch * basis[j, 1]
        denom = ux * ey - uy * ex
        if denom != 0.0:
            t = num_t / denom
            if t >= 0.0 and t < best[j] and _on_segment(wx * uy - wy * ux, denom):
                best[j] = t
                who[j] = STATIC


@njit(cache=True, inline="always")
def _on_segment(num_s, denom):
    """Whether ``0 <= num_s / denom <= 1``, dividing only where the signs leave it open."""
    if 0.0 <= num_s <= denom or denom <= num_s <= 0.0:
        return True  # exact: the rounded quotient of such values lies in [0, 1]
    s = num_s / denom
    return 0.0 <= s <= 1.0


@njit(cache=True, inline="always")
def _rays_vs_disc(mx, my, ch, sh, radius, other, basis, best, who):
    """Offer the disc of agent ``other``, at offset (mx, my), to the rays that can enter it."""
    n_rays = basis.shape[0]
    c2 = mx * mx + my * my - radius * radius
    if c2 <= 0.0:  # the rays start inside this disc
        for j in range(n_rays):
            if 0.0 < best[j]:
                best[j] = 0.0
                who[j] = other
        return
    phi = _direction(ch * mx + sh * my, ch * my - sh * mx)
    half = _direction(math.sqrt(c2), radius)  # asin(r / d): tangent rays
    first, count = _window(phi - half, 2.0 * half, n_rays)
    for step in range(count):
        j = _wrap(first + step, n_rays)
        ux = ch * basis[j, 0] - sh * basis[j, 1]
        uy = sh * basis[j, 0] + ch * basis[j, 1]
        b = mx * ux + my * uy
        disc = b * b - c2
        if b > 0.0 and disc >= 0.0:
            t = c2 / (b + math.sqrt(disc))
            if t < best[j]:
                best[j] = t
                who[j] = other


@njit(cache=True, inline="always")
def _window(lo, width, n_rays):
    """(first ray, ray count) of the rays at angles in [lo, lo + width], padded, agent frame."""
    per_radian = n_rays / (2.0 * math.pi)
    first = math.ceil((lo - _ANGLE_PAD) * per_radian)
    last = math.floor((lo + width + _ANGLE_PAD) * per_radian)
    return _wrap(first, n_rays), max(min(last - first + 1, n_rays), 0)


@njit(cache=True, inline="always")
def _wrap(j, n):
    """Ray index j modulo n for j in [-n, 2n)."""
    return j - n if j >= n else (j + n if j < 0 else j)


@njit(cache=True, inline="always")
def _direction(x, y):
    """atan2(y, x) to within 1.2e-5 radians, far cheaper than libm's."""
    ax, ay = abs(x), abs(y)
    lo, hi = min(ax, ay), max(ax, ay)
    ratio = lo / hi if hi > 0.0 else 0.0  # atan2(0, 0) = 0
    s = ratio * ratio
    angle = ratio * (_ATAN[0] + s * (_ATAN[1] + s * (_ATAN[2] + s * (_ATAN[3] + s * _ATAN[4]))))
    # Plain selects, no branches: the octant is a coin flip for the discs around an agent.
    angle = 0.5 * math.pi - angle if ay > ax else angle
    angle = math.pi - angle if x < 0.0 else angle
    return -angle if y < 0.0 else angle
