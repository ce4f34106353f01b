"""The observation layout and the encoder's values."""

from __future__ import annotations

import math

import numpy as np
import pytest
from swarmnav_server.sim.config import WorldConfig
from swarmnav_server.sim.observation import encode_observations, observation_layout, observation_size
from swarmnav_server.sim.sensors import ray_basis
from swarmnav_server.sim.state import AgentState, SenseParams


def test_layouts_tile_the_vector():
    for preset, size in (("paper", 90), ("default", 96)):
        config = WorldConfig(observation=preset)
        fields = observation_layout(config)
        assert observation_size(config) == size
        offsets = [f.offset for f in fields]
        assert offsets == sorted(offsets) and offsets[0] == 0
        assert all(a.offset + a.size == b.offset for a, b in zip(fields, fields[1:], strict=False))
    names = [f.name for f in observation_layout(WorldConfig())]
    assert names == ["ray_distance", "ray_type", "goal_direction", "goal_distance", "path_direction", "speed"]


def encode(with_goal: bool, heading: float) -> np.ndarray:
    rays = 4
    distance = np.array([[20.0, 5.0, 10.0, 0.0]], dtype=np.float32)
    hit = np.array([[-1, -2, 3, 0]], dtype=np.int32)
    state = AgentState.zeros(1, waypoint_capacity=3)._replace(
        positions=np.array([[1.0, 1.0]]), headings=np.array([heading]), goals=np.array([[11.0, 1.0]]),
        waypoints=np.array([[[1.0, 1.0], [1.0, 5.0], [9.0, 9.0]]]), waypoint_count=np.array([3]),
        waypoint_next=np.array([1]), velocity=np.array([-1.0]),
    )  # fmt: skip
    params = SenseParams(
        agent_count=1, basis=ray_basis(rays), agent_radius=1.0, ray_range=20.0, arena_size=200.0, speed=1.0,
        with_goal=with_goal,
    )  # fmt: skip
    out = np.zeros((1, 2 * rays + (6 if with_goal else 0)), dtype=np.float32)
    encode_observations(distance, hit, np.array([0]), state, params, out)
    return out[0]


def test_rays_are_normalised_and_typed():
    obs = encode(False, 0.0)
    np.testing.assert_allclose(obs[:4], [1.0, 0.25, 0.5, 0.0])
    np.testing.assert_array_equal(obs[4:], [0, 0, 1, 1])


def test_goal_and_path_directions_are_in_the_agent_frame():
    obs = encode(True, math.pi / 2)  # facing +y: the goal (+x) is to the right
    goal_direction, goal_distance = obs[8:10], obs[10]
    path_direction, speed = obs[11:13], obs[13]
    np.testing.assert_allclose(goal_direction, [0.0, -1.0], atol=1e-6)
    assert goal_distance == pytest.approx(10.0 / 200.0)
    np.testing.assert_allclose(path_direction, [1.0, 0.0], atol=1e-6)  # waypoint straight ahead
    assert speed == pytest.approx(-1.0)
