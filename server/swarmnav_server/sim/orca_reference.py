"""Plain-numpy twin of `orca` (same arguments, same results), for the tests.

Written apart from the compiled kernel: neighbours by brute force over every pair,
half-planes as (point, direction) vector pairs, the linear programs over Python lists.
"""

from __future__ import annotations

import numpy as np

from .orca import EPSILON, GOLDEN, UNIT, OrcaParams
from .state import StaticArrays

Line = tuple[np.ndarray, np.ndarray]  # (point, unit direction): allowed velocities lie left of it


def _cross(a: np.ndarray, b: np.ndarray) -> float:
    return float(a[0] * b[1] - a[1] * b[0])


def _unit(v: np.ndarray) -> np.ndarray:
    return v / np.hypot(v[0], v[1])


def _left_normal(v: np.ndarray) -> np.ndarray:
    return np.array([-v[1], v[0]])


def program1(lines: list[Line], i: int, radius: float, opt: np.ndarray, direction: bool) -> np.ndarray | None:
    """The best point on line ``i`` inside the disc and lines before it, or None."""
    point, d = lines[i]
    dot = float(point @ d)
    discriminant = dot * dot + radius * radius - float(point @ point)
    if discriminant < 0:
        return None
    t_left, t_right = -dot - np.sqrt(discriminant), -dot + np.sqrt(discriminant)
    for other_point, other_d in lines[:i]:
        denominator = _cross(d, other_d)
        numerator = _cross(other_d, point - other_point)
        if abs(denominator) <= EPSILON:
            if numerator < 0:
                return None
            continue
        if denominator >= 0:
            t_right = min(t_right, numerator / denominator)
        else:
            t_left = max(t_left, numerator / denominator)
        if t_left > t_right:
            return None
    if direction:
        t = t_right if opt @ d > 0 else t_left
    else:
        t = float(np.clip(d @ (opt - point), t_left, t_right))
    return point + t * d


def program2(lines: list[Line], radius: float, opt: np.ndarray, direction: bool) -> tuple[int, np.ndarray]:
    """(index of the line it failed on, or len(lines); the best point so far)."""
    norm = np.hypot(opt[0], opt[1])
    result = opt * radius if direction else (opt / norm * radius if norm > radius else opt.copy())
    for i, (point, d) in enumerate(lines):
        if _cross(d, point - result) > 0:
            better = program1(lines, i, radius, opt, direction)
            if better is None:
                return i, result
            result = better
    return len(lines), result


def program3(
    lines: list[Line], obstacle_count: int, begin: int, radius: float, result: np.ndarray
) -> np.ndarray:
    """The 3-D fallback: least largest violation of the agents' lines, obstacles' kept."""
    distance = 0.0
    for i in range(begin, len(lines)):
        point, d = lines[i]
        if _cross(d, point - result) <= distance:
            continue
        projected = list(lines[:obstacle_count])
        for other_point, other_d in lines[obstacle_count:i]:
            determinant = _cross(d, other_d)
            if abs(determinant) <= EPSILON:
                if d @ other_d > 0:
                    continue
                where = 0.5 * (point + other_point)
            else:
                where = point + (_cross(other_d, point - other_point) / determinant) * d
            projected.append((where, _unit(other_d - d)))
        failed, candidate = program2(projected, radius, _left_normal(d), True)
        if failed >= len(projected):
            result = candidate
        distance = _cross(d, point - result)
    return result


def linear_program(
    lines: np.ndarray, preferred: np.ndarray, radius: float, obstacle_count: int = 0
) -> np.ndarray:
    """As `orca.linear_program`."""
    rows = [(np.array(row[:2], float), np.array(row[2:], float)) for row in np.asarray(lines).reshape(-1, 4)]
    return _solve(rows, obstacle_count, radius, np.asarray(preferred, float))


def _solve(lines: list[Line], obstacle_count: int, radius: float, preferred: np.ndarray) -> np.ndarray:
    failed, result = program2(lines, radius, preferred, False)
    if failed < len(lines):
        result = program3(lines, obstacle_count, failed, radius, result)
    return result


def _cutoff_circle(w: np.ndarray, centre: np.ndarray, reach: float) -> Line | None:
    norm = np.hypot(w[0], w[1])
    if norm == 0:
        return None
    unit = w / norm
    return centre + reach * unit, np.array([unit[1], -unit[0]])


def obstacle_line(
    lines: list[Line], p1: np.ndarray, p2: np.ndarray, position: np.ndarray, velocity: np.ndarray,
    params: OrcaParams,
) -> Line | None:  # fmt: skip
    """The ORCA line of the segment p1 -> p2 (the agent on its right), or None."""
    r, inv = params.radius, 1.0 / params.time_horizon_obstacles
    rel1, rel2 = p1 - position, p2 - position
    for point, d in lines:
        if min(_cross(inv * rel1 - point, d), _cross(inv * rel2 - point, d)) - inv * r >= -EPSILON:
            return None
    vector = p2 - p1
    unit = _unit(vector)
    s = float(-rel1 @ vector) / float(vector @ vector)
    d_line = float(np.sum((-rel1 - s * vector) ** 2))
    d1, d2, rr = float(rel1 @ rel1), float(rel2 @ rel2), r * r
    origin = np.zeros(2)
    if s < 0 and d1 <= rr:
        return (origin, _unit(_left_normal(rel1))) if d1 > 0 else None
    if s > 1 and d2 <= rr:
        return (origin, _unit(_left_normal(rel2))) if _cross(rel2, -unit) >= 0 and d2 > 0 else None
    if 0 <= s <= 1 and d_line <= rr:
        return origin, -unit
    # vertices: (point, direction, previous direction)
    v1, v2 = (p1, unit, -unit), (p2, -unit, unit)
    if s < 0 and d_line <= rr:
        o1 = o2 = v1
    elif s > 1 and d_line <= rr:
        o1 = o2 = v2
    else:
        o1, o2 = v1, v2
    same = o1 is o2

    def legs(rel: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        dist = float(rel @ rel)
        leg = np.sqrt(dist - rr)
        left = np.array([rel[0] * leg - rel[1] * r, rel[0] * r + rel[1] * leg]) / dist
        right = np.array([rel[0] * leg + rel[1] * r, -rel[0] * r + rel[1] * leg]) / dist
        return left, right

    left, right = legs(o1[0] - position)
    if not same:
        right = legs(o2[0] - position)[1]
    left_foreign = _cross(left, -o1[2]) >= 0
    if left_foreign:
        left = -o1[2]
    right_foreign = _cross(right, o2[1]) <= 0
    if right_foreign:
        right = o2[1]
    left_cut, right_cut = inv * (o1[0] - position), inv * (o2[0] - position)
    cut = right_cut - left_cut
    t = 0.5 if same else float((velocity - left_cut) @ cut) / float(cut @ cut)
    t_left, t_right = float((velocity - left_cut) @ left), float((velocity - right_cut) @ right)
    if (t < 0 and t_left < 0) or (same and t_left < 0 and t_right < 0):
        return _cutoff_circle(velocity - left_cut, left_cut, r * inv)
    if t > 1 and t_right < 0:
        return _cutoff_circle(velocity - right_cut, right_cut, r * inv)
    d_cut = np.inf if (t < 0 or t > 1 or same) else float(np.sum((velocity - (left_cut + t * cut)) ** 2))
    d_left = np.inf if t_left < 0 else float(np.sum((velocity - (left_cut + t_left * left)) ** 2))
    d_right = np.inf if t_right < 0 else float(np.sum((velocity - (right_cut + t_right * right)) ** 2))
    if d_cut <= d_left and d_cut <= d_right:
        d = -o1[1]
        return left_cut + r * inv * _left_normal(d), d
    if d_left <= d_right:
        return None if left_foreign else (left_cut + r * inv * _left_normal(left), left)
    return None if right_foreign else (right_cut + r * inv * _left_normal(-right), -right)


def agent_line(
    rel: np.ndarray, rel_velocity: np.ndarray, velocity: np.ndarray, params: OrcaParams
) -> Line | None:
    """The ORCA line for a neighbour at ``rel`` moving so that own - theirs = ``rel_velocity``."""
    combined = 2.0 * params.radius
    dist = float(rel @ rel)
    if dist > combined * combined:
        inv = 1.0 / params.time_horizon
        w = rel_velocity - inv * rel
        dot = float(w @ rel)
        if dot < 0 and dot * dot > combined * combined * float(w @ w):
            length = np.hypot(w[0], w[1])
            unit = w / length
            d, u = np.array([unit[1], -unit[0]]), (combined * inv - length) * unit
        else:
            leg = np.sqrt(dist - combined * combined)
            if _cross(rel, w) > 0:
                d = np.array([rel[0] * leg - rel[1] * combined, rel[0] * combined + rel[1] * leg]) / dist
            else:
                d = -np.array([rel[0] * leg + rel[1] * combined, -rel[0] * combined + rel[1] * leg]) / dist
            u = (rel_velocity @ d) * d - rel_velocity
    else:
        inv = 1.0 / params.time_step
        w = rel_velocity - inv * rel
        length = np.hypot(w[0], w[1])
        if length == 0:
            return None
        unit = w / length
        d, u = np.array([unit[1], -unit[0]]), (combined * inv - length) * unit
    return velocity + 0.5 * u, d


def _segment_distance2(segments: np.ndarray, point: np.ndarray) -> np.ndarray:
    a, b = segments[:, :2], segments[:, 2:]
    ab = b - a
    t = np.clip(np.einsum("ij,ij->i", point - a, ab) / np.einsum("ij,ij->i", ab, ab), 0.0, 1.0)
    gap = point - (a + t[:, None] * ab)
    return np.einsum("ij,ij->i", gap, gap)


def orca_velocities(
    positions: np.ndarray, velocities: np.ndarray, preferred: np.ndarray, static: StaticArrays,
    params: OrcaParams,
) -> np.ndarray:  # fmt: skip
    """As `orca.orca_velocities`."""
    n_worlds, n = positions.shape[:2]
    out = np.empty((n_worlds * n, 2))
    reach = params.time_horizon_obstacles * params.max_speed + params.radius
    for w in range(n_worlds):
        segments = static.segments[static.worlds[w, 0] : static.worlds[w, 1]]
        gaps = positions[w][:, None, :] - positions[w][None, :, :]
        pair_d2 = np.einsum("ijk,ijk->ij", gaps, gaps)
        for i in range(n):
            a = w * n + i
            position, velocity = positions[w, i], velocities[a]
            lines: list[Line] = []
            if len(segments):
                side = (segments[:, 0] - position[0]) * (segments[:, 3] - segments[:, 1]) - (
                    segments[:, 1] - position[1]
                ) * (segments[:, 2] - segments[:, 0])
                d2 = _segment_distance2(segments, position)
                near = np.flatnonzero((side != 0) & (d2 < reach * reach))
                for s in near[np.argsort(d2[near], kind="stable")]:
                    p1, p2 = segments[s, :2], segments[s, 2:]
                    if side[s] > 0:
                        p1, p2 = p2, p1
                    line = obstacle_line(lines, p1, p2, position, velocity, params)
                    if line is not None:
                        lines.append(line)
            obstacle_count = len(lines)
            d2 = pair_d2[i].copy()
            d2[i] = np.inf
            near = np.flatnonzero(d2 < params.neighbour_distance**2)
            near = near[np.argsort(d2[near], kind="stable")][: params.max_neighbours]
            for j in near:
                b = w * n + j
                line = agent_line(positions[w, j] - position, velocity - velocities[b], velocity, params)
                if line is not None:
                    lines.append(line)
            out[a] = _solve(lines, obstacle_count, params.max_speed, preferred[a].astype(float))
    return out


def _mix(z: np.ndarray) -> np.ndarray:
    z = (z ^ (z >> np.uint64(30))) * np.uint64(0xBF58476D1CE4E5B9)
    z = (z ^ (z >> np.uint64(27))) * np.uint64(0x94D049BB133111EB)
    return z ^ (z >> np.uint64(31))


def perturbations(positions: np.ndarray, trial_steps: np.ndarray, perturbation: float) -> np.ndarray:
    """(A, 2): the vectors `orca.preferred_velocities` adds (uint64 arrays wrap silently)."""
    golden = np.uint64(GOLDEN)
    bits = np.ascontiguousarray(positions, dtype=np.float64).view(np.uint64)
    first = _mix(_mix(_mix(bits[:, 0] * golden + golden) ^ bits[:, 1]) ^ trial_steps.astype(np.uint64))
    second = _mix(first + golden)
    angle = 2.0 * np.pi * ((first >> np.uint64(11)).astype(np.float64) * UNIT)
    length = perturbation * ((second >> np.uint64(11)).astype(np.float64) * UNIT)
    return np.stack([length * np.cos(angle), length * np.sin(angle)], axis=1)


def preferred_velocities(
    positions: np.ndarray, goals: np.ndarray, waypoints: np.ndarray, waypoint_count: np.ndarray,
    waypoint_next: np.ndarray, speed: float, trial_steps: np.ndarray, perturbation: float,
) -> np.ndarray:  # fmt: skip
    """As `orca.preferred_velocities`."""
    rows = np.arange(len(positions))
    on_path = waypoint_next < waypoint_count
    next_waypoint = waypoints[rows, np.minimum(waypoint_next, waypoints.shape[1] - 1)]
    target = np.where(on_path[:, None], next_waypoint, goals)
    delta = target - positions
    gap = np.hypot(delta[:, 0], delta[:, 1])
    scale = np.where(gap <= speed, 1.0, speed / np.where(gap > 0, gap, 1.0))
    preferred = delta * scale[:, None]
    return preferred + perturbations(positions, trial_steps, perturbation) if perturbation > 0 else preferred
