"""Observation layout and encoding: the one place that defines what an agent sees.

Every observation is a float32 vector made of named fields, in this order:

=================  ====  ===========  ==================================================
field              size  range        meaning
=================  ====  ===========  ==================================================
ray_distance       R     [0, 1]       distance from the agent's centre to the first hit
                                      along ray j, divided by ``ray_range``; 1 when
                                      nothing is in range. Ray j points at
                                      heading + 2πj/R (j = 0 straight ahead, counter-
                                      clockwise).
ray_type           R     {0, 1}       what ray j hit: 1 another agent, 0 a static edge
                                      (border or obstacle) or nothing in range (then the
                                      distance reads 1)
goal_direction     2     [-1, 1]      unit vector to the goal in the agent's frame
                                      (x ahead, y to the left)
goal_distance      1     [0, √2]      straight-line distance to the goal / arena side
path_direction     2     [-1, 1]      unit vector, in the agent's frame, to the next
                                      waypoint of the cached path: where a0 heads now;
                                      (0, 0) once the path is used up
speed              1     [-1, 1]      signed speed of the last step / v0 (negative: a5)
=================  ====  ===========  ==================================================

The ``paper`` preset is the paper's state (§3.3.1): ``ray_distance`` and ``ray_type``
alone. The ``default`` preset adds the last four fields, which a policy needs to know
where its goal is when it does not follow a0.
"""

from __future__ import annotations

from dataclasses import dataclass

import numba as nb
import numpy as np

from .config import WorldConfig
from .state import AgentState, SenseParams


@dataclass(frozen=True)
class ObservationField:
    """A named slice of the observation vector."""

    name: str
    offset: int
    size: int
    low: float
    high: float
    description: str


def observation_layout(config: WorldConfig) -> tuple[ObservationField, ...]:
    """The fields of the observation vector for ``config.observation``."""
    rays = config.ray_count
    entries = [
        ("ray_distance", rays, 0.0, 1.0, "distance to the first hit along each ray / ray_range"),
        ("ray_type", rays, 0.0, 1.0, "1 = the ray hit an agent, 0 = a static edge or nothing"),
    ]
    if config.observation == "default":
        entries += [
            ("goal_direction", 2, -1.0, 1.0, "unit vector to the goal, agent frame"),
            ("goal_distance", 1, 0.0, float(np.sqrt(2.0)), "distance to the goal / arena side"),
            ("path_direction", 2, -1.0, 1.0, "unit vector to the next waypoint, agent frame"),
            ("speed", 1, -1.0, 1.0, "signed speed of the last step / v0"),
        ]
    fields, offset = [], 0
    for name, size, low, high, description in entries:
        fields.append(ObservationField(name, offset, size, low, high, description))
        offset += size
    return tuple(fields)


def observation_size(config: WorldConfig) -> int:
    last = observation_layout(config)[-1]
    return last.offset + last.size


@nb.njit(cache=True)
def encode_observations(
    distance: np.ndarray,
    hit: np.ndarray,
    agents: np.ndarray,
    state: AgentState,
    params: SenseParams,
    out: np.ndarray,
) -> None:
    """Fill ``out[i]`` with the observation of flat agent ``agents[i]`` (compiled).

    ``distance`` and ``hit`` are the sensor rows of those agents, in the same order.
    """
    positions, goals, waypoints = state.positions, state.goals, state.waypoints
    rays = distance.shape[1]
    ray_range = params.ray_range
    for i in range(agents.shape[0]):
        a = agents[i]
        # One loop per field over row views: the compiler vectorises these, not a fused loop.
        row, row_distance, row_hit = out[i], distance[i], hit[i]
        for j in range(rays):
            row[j] = row_distance[j] / ray_range
        for j in range(rays):
            row[rays + j] = 1.0 if row_hit[j] >= 0 else 0.0
        if not params.with_goal:
            continue
        c, s = np.cos(state.headings[a]), np.sin(state.headings[a])
        base = 2 * rays
        dx, dy = goals[a, 0] - positions[a, 0], goals[a, 1] - positions[a, 1]
        gap = np.sqrt(dx * dx + dy * dy)
        if gap > 0.0:
            out[i, base] = (c * dx + s * dy) / gap
            out[i, base + 1] = (c * dy - s * dx) / gap
        else:
            out[i, base] = 0.0
            out[i, base + 1] = 0.0
        out[i, base + 2] = gap / params.arena_size
        out[i, base + 3] = 0.0
        out[i, base + 4] = 0.0
        k = state.waypoint_next[a]
        if k < state.waypoint_count[a]:
            dx = waypoints[a, k, 0] - positions[a, 0]
            dy = waypoints[a, k, 1] - positions[a, 1]
            gap = np.sqrt(dx * dx + dy * dy)
            if gap > 0.0:
                out[i, base + 3] = (c * dx + s * dy) / gap
                out[i, base + 4] = (c * dy - s * dx) / gap
        out[i, base + 5] = state.velocity[a] / params.speed
