"""Agent kinematics: the paper's six actions applied to every agent at once.

Actions (paper, Table "List of Actions"):

====  =========================================================================
a0    follow the cached navmesh path: move ``speed`` along the polyline (turning
      at waypoints within the step) and face the direction of travel
a1    stay
a2    move forward ``speed`` along the heading
a3    turn left (counter-clockwise) by the turn rate, no motion
a4    turn right (clockwise) by the turn rate, no motion
a5    move backward ``speed`` (against the heading), heading unchanged
====  =========================================================================

Arrays are flat over all agents of all worlds: ``positions`` (A, 2), ``headings`` (A,),
paths as ``waypoints`` (A, K, 2) with ``waypoint_count`` (A,) and the index of the next
waypoint to reach, ``waypoint_next`` (A,).
"""

from __future__ import annotations

import numba as nb
import numpy as np

ACTION_COUNT = 6
NAVIGATE, STAY, FORWARD, TURN_LEFT, TURN_RIGHT, BACKWARD = range(ACTION_COUNT)
ACTION_NAMES = ("navigate", "stay", "forward", "turn_left", "turn_right", "backward")


@nb.njit(cache=True, inline="always")
def _wrap(angle: float) -> float:
    """Angle in [-pi, pi)."""
    return (angle + np.pi) % (2.0 * np.pi) - np.pi


def agent_frame_to_world(velocities: np.ndarray, headings: np.ndarray) -> np.ndarray:
    """(A, 2) velocities in each agent's frame (x ahead, y to its left; the frame of the
    observations' goal and path directions) turned into the world's, by (A,) headings."""
    c, s = np.cos(headings), np.sin(headings)
    v = velocities
    return np.stack((c * v[:, 0] - s * v[:, 1], s * v[:, 0] + c * v[:, 1]), axis=1)


@nb.njit(cache=True)
def apply_actions(
    positions: np.ndarray,
    headings: np.ndarray,
    actions: np.ndarray,
    waypoints: np.ndarray,
    waypoint_count: np.ndarray,
    waypoint_next: np.ndarray,
    speed: float,
    turn: float,
    moved: np.ndarray,
    velocity: np.ndarray,
    deviated: np.ndarray,
) -> None:
    """Apply one step of actions in place (compiled).

    Writes the distance each agent travelled into ``moved``, its signed speed along
    the heading into ``velocity`` (negative when backing up) and marks agents that left
    their path (a2, a5) in ``deviated``.
    """
    for a in range(positions.shape[0]):
        act = actions[a]
        moved[a] = 0.0
        velocity[a] = 0.0
        if act == NAVIGATE:
            remaining = speed
            k = waypoint_next[a]
            while remaining > 0.0 and k < waypoint_count[a]:
                dx = waypoints[a, k, 0] - positions[a, 0]
                dy = waypoints[a, k, 1] - positions[a, 1]
                gap = np.sqrt(dx * dx + dy * dy)
                if gap > 0.0:
                    headings[a] = np.arctan2(dy, dx)
                if gap <= remaining:
                    positions[a, 0] = waypoints[a, k, 0]
                    positions[a, 1] = waypoints[a, k, 1]
                    remaining -= gap
                    moved[a] += gap
                    k += 1
                else:
                    positions[a, 0] += dx / gap * remaining
                    positions[a, 1] += dy / gap * remaining
                    moved[a] += remaining
                    remaining = 0.0
            waypoint_next[a] = k
            velocity[a] = moved[a]
        elif act == FORWARD or act == BACKWARD:
            sign = 1.0 if act == FORWARD else -1.0
            positions[a, 0] += sign * speed * np.cos(headings[a])
            positions[a, 1] += sign * speed * np.sin(headings[a])
            moved[a] = speed
            velocity[a] = sign * speed
            deviated[a] = True
        elif act == TURN_LEFT:
            headings[a] = _wrap(headings[a] + turn)
        elif act == TURN_RIGHT:
            headings[a] = _wrap(headings[a] - turn)


@nb.njit(cache=True)
def apply_velocities(
    positions: np.ndarray,
    headings: np.ndarray,
    velocities: np.ndarray,
    waypoints: np.ndarray,
    waypoint_count: np.ndarray,
    waypoint_next: np.ndarray,
    speed: float,
    moved: np.ndarray,
    velocity: np.ndarray,
    deviated: np.ndarray,
) -> None:
    """Move every agent by its (A, 2) velocity, already at most ``speed`` long (compiled).

    A moving agent faces the direction it moved and is marked in ``deviated``; its next
    waypoint advances while it stands within ``speed`` of it (never past the path's last
    waypoint). ``moved`` and ``velocity`` get the distance moved, as for a0.
    """
    for a in range(positions.shape[0]):
        if move_by_velocity(
            a, positions, headings, velocities, waypoints, waypoint_count, waypoint_next, speed, moved,
            velocity,
        ):  # fmt: skip
            deviated[a] = True


@nb.njit(cache=True, inline="always")
def move_by_velocity(
    a: int,
    positions: np.ndarray,
    headings: np.ndarray,
    velocities: np.ndarray,
    waypoints: np.ndarray,
    waypoint_count: np.ndarray,
    waypoint_next: np.ndarray,
    speed: float,
    moved: np.ndarray,
    velocity: np.ndarray,
) -> bool:
    """`apply_velocities` for agent ``a`` alone, without marking it deviated; returns
    whether it moved."""
    vx, vy = velocities[a, 0], velocities[a, 1]
    length = np.sqrt(vx * vx + vy * vy)
    positions[a, 0] += vx
    positions[a, 1] += vy
    moved[a] = length
    velocity[a] = length
    if length > 0.0:
        headings[a] = np.arctan2(vy, vx)
    k = waypoint_next[a]
    while k < waypoint_count[a] - 1:
        dx = waypoints[a, k, 0] - positions[a, 0]
        dy = waypoints[a, k, 1] - positions[a, 1]
        if dx * dx + dy * dy > speed * speed:
            break
        k += 1
    waypoint_next[a] = k
    return length > 0.0


@nb.njit(cache=True)
def current_velocities(
    headings: np.ndarray, velocity: np.ndarray, actions: np.ndarray, speed: float
) -> np.ndarray:
    """(A, 2): each agent's current velocity as a step with ORCA-backed a0 reads it (compiled).

    An agent that chose a0 moves at its last step's velocity, ``velocity`` along its
    heading (as `policies.OrcaPolicy` reads it); any other agent at the displacement its
    action makes this step: ``speed`` along its heading for a2, against it for a5, 0 for
    a1, a3 and a4.
    """
    out = np.zeros((headings.shape[0], 2))
    for a in range(headings.shape[0]):
        act = actions[a]
        if act == NAVIGATE:
            v = velocity[a]
        elif act == FORWARD:
            v = speed
        elif act == BACKWARD:
            v = -speed
        else:
            continue
        out[a, 0], out[a, 1] = v * np.cos(headings[a]), v * np.sin(headings[a])
    return out


MOVES = (NAVIGATE, FORWARD, BACKWARD)  # the actions that change an agent's position


def move_ends(
    positions: np.ndarray,
    headings: np.ndarray,
    waypoints: np.ndarray,
    waypoint_count: np.ndarray,
    waypoint_next: np.ndarray,
    speed: float,
) -> np.ndarray:
    """(A, 3, 2): where each of `MOVES` (a0, a2, a5) would put every agent this step.

    Computed by `apply_actions` on copies, so it is exactly where the step would put them
    (a0 on the path as it is now: a deviated agent replans first, see `World`).
    """
    count = len(positions)
    ends = np.empty((count, len(MOVES), 2))
    moved, velocity = np.empty(count), np.empty(count)
    deviated = np.zeros(count, dtype=np.bool_)
    for m, action in enumerate(MOVES):
        end = positions.copy()
        apply_actions(
            end, headings.copy(), np.full(count, action, dtype=np.int64), waypoints, waypoint_count,
            waypoint_next.copy(), float(speed), 0.0, moved, velocity, deviated,
        )  # fmt: skip
        ends[:, m] = end
    return ends


def apply_actions_reference(
    positions: np.ndarray,
    headings: np.ndarray,
    actions: np.ndarray,
    waypoints: np.ndarray,
    waypoint_count: np.ndarray,
    waypoint_next: np.ndarray,
    speed: float,
    turn: float,
    moved: np.ndarray,
    velocity: np.ndarray,
    deviated: np.ndarray,
) -> None:
    """Plain-numpy twin of :func:`apply_actions` (same arguments, same effects)."""
    moved[:] = 0.0
    velocity[:] = 0.0
    cos, sin = np.cos(headings), np.sin(headings)
    for act, sign in ((FORWARD, 1.0), (BACKWARD, -1.0)):
        sel = actions == act
        positions[sel, 0] += sign * speed * cos[sel]
        positions[sel, 1] += sign * speed * sin[sel]
        moved[sel] = speed
        velocity[sel] = sign * speed
        deviated[sel] = True
    left, right = actions == TURN_LEFT, actions == TURN_RIGHT
    headings[left] = (headings[left] + turn + np.pi) % (2 * np.pi) - np.pi
    headings[right] = (headings[right] - turn + np.pi) % (2 * np.pi) - np.pi

    remaining = np.where(actions == NAVIGATE, speed, 0.0)
    while True:
        active = np.flatnonzero((remaining > 0) & (waypoint_next < waypoint_count))
        if active.size == 0:
            break
        target = waypoints[active, waypoint_next[active]]
        delta = target - positions[active]
        gap = np.hypot(delta[:, 0], delta[:, 1])
        turning = gap > 0
        headings[active[turning]] = np.arctan2(delta[turning, 1], delta[turning, 0])
        reach = gap <= remaining[active]
        step = np.where(reach, gap, remaining[active])
        with np.errstate(invalid="ignore", divide="ignore"):
            unit = np.where(turning[:, None], delta / gap[:, None], 0.0)
        positions[active] = np.where(reach[:, None], target, positions[active] + unit * step[:, None])
        moved[active] += step
        remaining[active] -= step
        waypoint_next[active[reach]] += 1
    nav = actions == NAVIGATE
    velocity[nav] = moved[nav]
