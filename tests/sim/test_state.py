"""The kernels' named containers: every array field names its chunk axis, `chunk` follows it,
and the reward terms follow `RewardConfig`."""

from __future__ import annotations

import dataclasses
import typing

import numpy as np
import pytest
from swarmnav_server.sim import state
from swarmnav_server.sim.config import RewardConfig, WorldConfig
from swarmnav_server.sim.state import AgentState, Axis, StaticArrays, StepParams, chunk, field_axes
from swarmnav_server.sim.trials import RestartState

CONTAINERS = (
    state.AgentState, state.StepArrays, state.ClosedTrials, state.StaticArrays, state.StepParams,
    state.SenseParams, RestartState,
)  # fmt: skip


@pytest.mark.parametrize("container", CONTAINERS, ids=lambda c: c.__name__)
def test_every_array_field_names_its_axis(container):
    hints = typing.get_type_hints(container, include_extras=True)
    for name in container._fields:
        hint = hints[name]
        if hint is np.ndarray or typing.get_origin(hint) is typing.Annotated:
            assert any(isinstance(m, Axis) for m in getattr(hint, "__metadata__", ())), (container, name)


def test_chunk_takes_per_agent_rows_per_world_rows_and_shares_the_rest():
    n = 3
    agents = AgentState.zeros(4 * n)
    agents.positions[:] = np.arange(8 * n).reshape(4 * n, 2)
    part = chunk(agents, 1, 3, n)
    assert type(part) is AgentState
    for whole, piece in zip(agents, part, strict=True):
        assert np.shares_memory(whole, piece) and piece.shape[0] == 2 * n
    np.testing.assert_array_equal(part.positions, agents.positions[n : 3 * n])
    worlds = np.arange(8).reshape(4, 2)
    static = StaticArrays(np.zeros((5, 4)), worlds, np.zeros((4, 2)), np.arange(3), np.arange(2), 2.5)
    piece = chunk(static, 1, 3, n)
    assert piece.segments is static.segments and piece.cell_size == 2.5
    np.testing.assert_array_equal(piece.worlds, static.worlds[1:3])
    params = StepParams.from_config(WorldConfig(), n)
    assert chunk(params, 1, 3, n) == params


def test_reward_terms_are_reward_config_by_name():
    rewards = RewardConfig(navigation=0.5, crowding=-0.25)
    terms = StepParams.from_config(WorldConfig(rewards=rewards), 10).rewards
    assert terms._fields == tuple(f.name for f in dataclasses.fields(RewardConfig))
    assert terms == tuple(float(getattr(rewards, name)) for name in terms._fields)
    assert field_axes(type(terms)) == (Axis.SHARED,) * len(terms)
