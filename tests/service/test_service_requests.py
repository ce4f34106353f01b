"""Request validation: config overrides, reset parameters, actions (pure functions and a Session)."""

from __future__ import annotations

import math

import grpc
import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from swarmnav.tensors import to_tensor
from swarmnav.v1 import simulator_pb2 as pb
from swarmnav.v1 import tensor_pb2
from swarmnav_server.service import requests
from swarmnav_server.service.requests import ActionDecoder, RequestError
from swarmnav_server.service.sessions import Session
from swarmnav_server.service.spec import Limits
from swarmnav_server.sim.config import WorldConfig
from swarmnav_server.sim.scenario import builtin_scenarios

IDS = np.arange(5, dtype=np.int32)
MASK = np.ones((5, 6), dtype=bool)


def refusal(function, *args) -> RequestError:
    with pytest.raises(RequestError) as caught:
        function(*args)
    return caught.value


def actions(values, dtype=np.int32, ids=None) -> pb.ActionBatch:
    batch = pb.ActionBatch(actions=to_tensor(np.asarray(values, dtype=dtype)))
    if ids is not None:
        batch.agent_ids.CopyFrom(to_tensor(np.asarray(ids, dtype=np.int32)))
    return batch


# ------------------------------------------------------------------ config


def test_overrides_apply_over_the_base_and_keep_the_rest():
    base = WorldConfig(ray_count=30, rewards=WorldConfig().rewards.__class__(arrival=2.0))
    message = pb.WorldConfig(
        speed=0.5, turn_unit=pb.TURN_UNIT_RADIANS, mask_a0=True,
        observation=pb.OBSERVATION_PRESET_PAPER, rewards=pb.RewardConfig(step=-0.01),
    )  # fmt: skip
    config = requests.world_config_from_proto(message, base)
    assert (config.speed, config.turn_unit, config.mask_a0) == (0.5, "radians", True)
    assert config.observation == "paper"
    assert config.ray_count == 30
    assert (config.rewards.step, config.rewards.arrival) == (-0.01, 2.0)
    assert requests.world_config_from_proto(pb.WorldConfig(), base) is base


@pytest.mark.parametrize(
    ("message", "field"),
    [
        (pb.WorldConfig(speed=math.nan), "config.speed"),
        (pb.WorldConfig(ray_range=math.inf), "config.ray_range"),
        (pb.WorldConfig(turn_rate=-1.0), "config.turn_rate"),
        (pb.WorldConfig(safe_distance=-2.0), "config.safe_distance"),
        (pb.WorldConfig(max_trial_steps=0), "config.max_trial_steps"),
        (pb.WorldConfig(ray_count=1000), "config.ray_count"),
        (pb.WorldConfig(rewards=pb.RewardConfig(arrival=math.nan)), "config.rewards.arrival"),
        (pb.WorldConfig(turn_unit=7), "config.turn_unit"),
        (pb.WorldConfig(observation=9), "config.observation"),
    ],
)
def test_bad_config_values_are_refused_by_field(message, field):
    error = refusal(requests.world_config_from_proto, message, WorldConfig())
    assert error.code == grpc.StatusCode.INVALID_ARGUMENT
    assert error.message.startswith(field + ":"), error.message


# ------------------------------------------------------------------ reset parameters


@pytest.fixture(scope="module")
def scenarios():
    return builtin_scenarios()


def test_reset_params_defaults(scenarios):
    params = requests.reset_params(pb.ResetRequest(scenario_name="basic"), scenarios, WorldConfig(), Limits())
    assert params.agent_count == scenarios["basic"].agent_count
    assert params.world_count == 1
    assert params.observation_dtype == tensor_pb2.DATA_TYPE_FLOAT32
    assert params.scenario is scenarios["basic"]


@pytest.mark.parametrize(
    ("request_", "code", "field"),
    [
        (pb.ResetRequest(), "INVALID_ARGUMENT", "scenario"),
        (pb.ResetRequest(scenario_name="nope"), "INVALID_ARGUMENT", "scenario_name"),
        (pb.ResetRequest(inline_scenario="name: [unclosed"), "INVALID_ARGUMENT", "inline_scenario"),
        (pb.ResetRequest(inline_scenario="- a list"), "INVALID_ARGUMENT", "inline_scenario"),
        (pb.ResetRequest(inline_scenario="x" * (2 << 20)), "RESOURCE_EXHAUSTED", "inline_scenario"),
        (pb.ResetRequest(scenario_name="basic", arena_size=-1), "INVALID_ARGUMENT", "arena_size"),
        (pb.ResetRequest(scenario_name="basic", arena_size=math.nan), "INVALID_ARGUMENT", "arena_size"),
        (pb.ResetRequest(scenario_name="basic", observation_dtype=tensor_pb2.DATA_TYPE_INT32),
         "INVALID_ARGUMENT", "observation_dtype"),
        (pb.ResetRequest(scenario_name="basic", world_count=65), "RESOURCE_EXHAUSTED", "world_count"),
        (pb.ResetRequest(scenario_name="basic", agent_count=10_001), "RESOURCE_EXHAUSTED", "agent_count"),
    ],
)  # fmt: skip
def test_bad_reset_requests_are_refused_by_field(scenarios, request_, code, field):
    error = refusal(requests.reset_params, request_, scenarios, WorldConfig(), Limits())
    assert error.code == getattr(grpc.StatusCode, code)
    assert error.message.startswith(field), error.message


def test_a_batch_over_the_message_limit_is_refused_up_front(scenarios):
    limits = Limits(max_message_bytes=100_000)
    request = pb.ResetRequest(scenario_name="basic", agent_count=200)
    error = refusal(requests.reset_params, request, scenarios, WorldConfig(), limits)
    assert error.code == grpc.StatusCode.RESOURCE_EXHAUSTED
    assert "max_message_bytes" in error.message
    request.observation_dtype = tensor_pb2.DATA_TYPE_UINT8
    request.agent_count = 20
    assert requests.reset_params(request, scenarios, WorldConfig(), limits).agent_count == 20


# ------------------------------------------------------------------ actions


@pytest.mark.parametrize("dtype", [np.int8, np.uint8, np.int32, np.int64])
def test_actions_of_every_integer_dtype_decode(dtype):
    decoded = ActionDecoder(IDS, MASK)(actions([0, 1, 2, 3, 5], dtype))
    assert decoded.dtype == np.int64 and decoded.tolist() == [0, 1, 2, 3, 5]


@given(st.permutations(range(5)))
def test_permuted_ids_reorder_actions_into_id_order(order):
    decoded = ActionDecoder(IDS, MASK)(actions([10 * i % 6 for i in order], ids=order))
    assert decoded.tolist() == [10 * i % 6 for i in range(5)]


@pytest.mark.parametrize(
    ("batch", "field"),
    [
        (pb.ActionBatch(), "actions.actions:"),
        (actions([0, 0, 0, 0], np.int32), "actions.actions.shape"),
        (actions([[0] * 5], np.int32), "actions.actions.shape"),
        (actions([0.0] * 5, np.float32), "actions.actions.dtype"),
        (pb.ActionBatch(actions=tensor_pb2.Tensor(dtype=5, shape=[5], data=b"\0" * 7)),
         "actions.actions.data"),
        (actions([0] * 5, ids=[0, 1, 2, 3, 3]), "actions.agent_ids"),
        (actions([0] * 5, ids=[0, 1, 2, 3, 9]), "actions.agent_ids"),
        (actions([0] * 5, ids=[0, 1, 2, 3]), "actions.agent_ids.shape"),
    ],
)  # fmt: skip
def test_malformed_actions_are_refused_by_field(batch, field):
    error = refusal(ActionDecoder(IDS, MASK), batch)
    assert error.code == grpc.StatusCode.INVALID_ARGUMENT
    assert error.message.startswith(field), error.message


@pytest.mark.parametrize(
    ("batch", "field"),
    [
        (actions([0, 0, 6, 0, 0]), "actions.actions[2]: 6 is not an action index in [0, 6)"),
        (actions([0, -1, 0, 0, 0]), "actions.actions[1]: -1 is not"),
        (actions([0, 0, 0, 0, 200], np.uint8), "actions.actions[4]: 200 is not"),
        (actions([0, 9, 0, 0, 7], ids=[4, 3, 2, 1, 0]), "actions.actions[1]: 9 is not"),
    ],
)
def test_actions_out_of_range_are_explained_by_position(batch, field):
    decoder = ActionDecoder(IDS, MASK)
    error = decoder.refusal(batch, decoder(batch))
    assert error is not None and error.message.startswith(field), error


def test_masked_actions_are_explained_naming_the_position_and_agent():
    mask = MASK.copy()
    mask[:, 0] = False
    decoder = ActionDecoder(IDS, mask, reason=lambda row, action: f"row {row}")
    batch = actions([1, 1, 1, 0, 1], ids=[4, 3, 2, 1, 0])
    error = decoder.refusal(batch, decoder(batch))
    assert error is not None and error.message.startswith("actions.actions[3]:")
    assert error.message.endswith("action 0 (navigate) is masked for agent 1: row 1")
    assert decoder.refusal(actions([1] * 5), decoder(actions([1] * 5))) is None


def test_the_action_count_is_the_mask_width():
    decoder = ActionDecoder(IDS, np.ones((5, 8), bool))
    assert decoder.refusal(actions([7] * 5), decoder(actions([7] * 5))) is None
    error = decoder.refusal(actions([8] * 5), decoder(actions([8] * 5)))
    assert error is not None and "in [0, 8)" in error.message


@pytest.mark.parametrize(
    ("values", "field"),
    [([0, 0, 0, 6], "actions.actions[3]: 6 is not an action index"),
     ([1, 0, 1, 1], "actions.actions[1]: action 0 (navigate) is masked")],
)  # fmt: skip
def test_a_session_refuses_actions_the_world_refuses_and_stays_as_it_was(scenarios, values, field):
    config = pb.WorldConfig(mask_a0=True)
    request = pb.ResetRequest(scenario_name="basic", agent_count=4, seed=1, config=config)
    session = Session("s")
    first = pb.ResetResponse()
    session.reset(requests.reset_params(request, scenarios, WorldConfig(), Limits()), first)
    with pytest.raises(RequestError) as caught:
        session.step_response(actions(values))
    assert caught.value.code == grpc.StatusCode.INVALID_ARGUMENT
    assert caught.value.message.startswith(field), caught.value.message
    assert session.step_index == 0
    assert pb.StepResponse.FromString(session.step_response(actions([1] * 4))).batch.step_index == 1


def test_agent_count_and_arena_size_are_validated_together(scenarios):
    request = pb.ResetRequest(scenario_name="basic", agent_count=4, arena_size=20)
    params = requests.reset_params(request, scenarios, WorldConfig(), Limits())
    assert (params.scenario.arena_size, params.agent_count) == (20.0, 4)
    request.agent_count = 500
    error = refusal(requests.reset_params, request, scenarios, WorldConfig(), Limits())
    assert error.code == grpc.StatusCode.INVALID_ARGUMENT
    assert error.message.startswith("agent_count, arena_size: ") and "spawn" in error.message


