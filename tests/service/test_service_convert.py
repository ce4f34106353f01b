"""The pure conversion functions: config overrides, action decoding, batch encoding."""

from __future__ import annotations

import dataclasses
import math

import grpc
import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from swarmnav.tensors import from_tensor, to_tensor
from swarmnav.v1 import simulator_pb2 as pb
from swarmnav.v1 import tensor_pb2
from swarmnav_server.service import convert
from swarmnav_server.service.convert import Limits, RequestError
from swarmnav_server.sim.config import RewardConfig, WorldConfig
from swarmnav_server.sim.metrics import TRIAL_DTYPE
from swarmnav_server.sim.observation import observation_layout
from swarmnav_server.sim.scenario import builtin_scenarios
from swarmnav_server.sim.world import StepBatch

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


def test_default_config_round_trips_with_every_field_set():
    message = convert.world_config_to_proto(WorldConfig())
    for name in convert._SCALAR_CONFIG_FIELDS:
        assert message.HasField(name), name
    assert message.turn_unit == pb.TURN_UNIT_DEGREES
    assert message.observation == pb.OBSERVATION_PRESET_DEFAULT
    for term in convert._REWARD_TERMS:
        assert message.rewards.HasField(term)
    assert set(convert._REWARD_TERMS) == {f.name for f in dataclasses.fields(RewardConfig)}
    back = convert.world_config_from_proto(message, WorldConfig())
    assert back.replace(safe_distance=None) == WorldConfig()
    assert back.collision_distance == WorldConfig().collision_distance


def test_overrides_apply_over_the_base_and_keep_the_rest():
    base = WorldConfig(ray_count=30, rewards=WorldConfig().rewards.__class__(arrival=2.0))
    message = pb.WorldConfig(
        speed=0.5, turn_unit=pb.TURN_UNIT_RADIANS, mask_a0=True,
        observation=pb.OBSERVATION_PRESET_PAPER, rewards=pb.RewardConfig(step=-0.01),
    )  # fmt: skip
    config = convert.world_config_from_proto(message, base)
    assert (config.speed, config.turn_unit, config.mask_a0) == (0.5, "radians", True)
    assert config.observation == "paper"
    assert config.ray_count == 30
    assert (config.rewards.step, config.rewards.arrival) == (-0.01, 2.0)
    assert convert.world_config_from_proto(pb.WorldConfig(), base) is base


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
    error = refusal(convert.world_config_from_proto, message, WorldConfig())
    assert error.code == grpc.StatusCode.INVALID_ARGUMENT
    assert error.message.startswith(field + ":"), error.message


# ------------------------------------------------------------------ reset parameters


@pytest.fixture(scope="module")
def scenarios():
    return builtin_scenarios()


def test_reset_params_defaults(scenarios):
    params = convert.reset_params(pb.ResetRequest(scenario_name="basic"), scenarios, WorldConfig(), Limits())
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
    error = refusal(convert.reset_params, request_, scenarios, WorldConfig(), Limits())
    assert error.code == getattr(grpc.StatusCode, code)
    assert error.message.startswith(field), error.message


def test_a_batch_over_the_message_limit_is_refused_up_front(scenarios):
    limits = Limits(max_message_bytes=100_000)
    request = pb.ResetRequest(scenario_name="basic", agent_count=200)
    error = refusal(convert.reset_params, request, scenarios, WorldConfig(), limits)
    assert error.code == grpc.StatusCode.RESOURCE_EXHAUSTED
    assert "max_message_bytes" in error.message
    request.observation_dtype = tensor_pb2.DATA_TYPE_UINT8
    request.agent_count = 20
    assert convert.reset_params(request, scenarios, WorldConfig(), limits).agent_count == 20


# ------------------------------------------------------------------ actions


@pytest.mark.parametrize("dtype", [np.int8, np.uint8, np.int32, np.int64])
def test_actions_of_every_integer_dtype_decode(dtype):
    decoded = convert.decode_actions(actions([0, 1, 2, 3, 5], dtype), IDS, MASK)
    assert decoded.dtype == np.int64 and decoded.tolist() == [0, 1, 2, 3, 5]


@given(st.permutations(range(5)))
def test_permuted_ids_reorder_actions_into_id_order(order):
    decoded = convert.decode_actions(actions([10 * i % 6 for i in order], ids=order), IDS, MASK)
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
        (actions([0, 0, 6, 0, 0]), "actions.actions[2]"),
        (actions([0, -1, 0, 0, 0]), "actions.actions[1]"),
        (actions([0] * 5, ids=[0, 1, 2, 3, 3]), "actions.agent_ids"),
        (actions([0] * 5, ids=[0, 1, 2, 3, 9]), "actions.agent_ids"),
        (actions([0] * 5, ids=[0, 1, 2, 3]), "actions.agent_ids.shape"),
    ],
)  # fmt: skip
def test_bad_actions_are_refused_by_field(batch, field):
    error = refusal(convert.decode_actions, batch, IDS, MASK)
    assert error.code == grpc.StatusCode.INVALID_ARGUMENT
    assert error.message.startswith(field), error.message


def test_masked_actions_are_refused_naming_the_position_and_agent():
    mask = MASK.copy()
    mask[:, 0] = False
    error = refusal(convert.decode_actions, actions([1, 1, 1, 0, 1], ids=[4, 3, 2, 1, 0]), IDS, mask)
    assert error.message.startswith("actions.actions[3]:")
    assert "agent 1" in error.message and "navigate" in error.message


# ------------------------------------------------------------------ step batches


def sim_batch(obs: np.ndarray, terminal: int = 0) -> StepBatch:
    count = len(obs)
    trials = np.zeros(terminal, dtype=TRIAL_DTYPE)
    trials["agent_id"] = 3 + np.arange(terminal)  # world 1 of 3 agents each
    trials["outcome"] = 4
    return StepBatch(
        decision_agents=np.arange(count, dtype=np.int32),
        observations=obs,
        rewards=np.full(count, 0.5, np.float32),
        action_mask=np.ones((count, 6), bool),
        terminal_agents=np.arange(terminal, dtype=np.int32),
        terminal_observations=obs[:terminal],
        terminal_rewards=np.ones(terminal, np.float32),
        outcomes=np.full(terminal, 4, np.int8),
        interrupted=np.ones(terminal, bool),
        trials=trials,
        seen_agents=np.arange(count, dtype=np.int32),
    )


@pytest.mark.parametrize(
    ("dtype", "tolerance"),
    [(tensor_pb2.DATA_TYPE_FLOAT32, 0.0), (tensor_pb2.DATA_TYPE_FLOAT16, 1e-3),
     (tensor_pb2.DATA_TYPE_UINT8, None)],
)  # fmt: skip
def test_observations_decode_back_within_the_dtype_precision(dtype, tolerance):
    fields = observation_layout(WorldConfig())
    encoder = convert.BatchEncoder(fields, dtype, agent_count=3)
    rng = np.random.default_rng(0)
    obs = rng.uniform(encoder.low, encoder.high, size=(3, len(encoder.low))).astype(np.float32)
    message = pb.StepBatch()
    encoder.write(sim_batch(obs, terminal=2), 7, message)
    assert message.decision_steps.observations.dtype == dtype
    decoded = from_tensor(message.decision_steps.observations).astype(np.float32)
    bound = (encoder.high - encoder.low) / 255 / 2 + 1e-6 if tolerance is None else tolerance
    assert decoded.shape == obs.shape
    assert np.all(np.abs(decoded - obs) <= bound)
    terminal = from_tensor(message.terminal_steps.observations).astype(np.float32)
    assert np.all(np.abs(terminal - obs[:2]) <= bound)
    assert message.step_index == 7
    assert list(message.terminal_steps.interrupted) == [True, True]
    assert list(message.terminal_steps.outcomes) == [pb.OUTCOME_TIMEOUT] * 2
    assert [t.agent_id for t in message.trials] == [3, 4]


def test_constant_tensors_are_encoded_once_and_copied():
    fields = observation_layout(WorldConfig())
    encoder = convert.BatchEncoder(fields, tensor_pb2.DATA_TYPE_FLOAT32, agent_count=4)
    batch = sim_batch(np.zeros((4, len(encoder.low)), np.float32))
    first, second = pb.StepBatch(), pb.StepBatch()
    encoder.write(batch, 1, first)
    cached = encoder._constants["action_mask"][1]
    encoder.write(batch, 2, second)
    assert encoder._constants["action_mask"][1] is cached
    assert first.decision_steps.action_mask == second.decision_steps.action_mask
    assert from_tensor(second.decision_steps.action_mask).shape == (4, 6)
    assert from_tensor(second.decision_steps.agent_ids).tolist() == [0, 1, 2, 3]


def test_agent_count_and_arena_size_are_validated_together(scenarios):
    request = pb.ResetRequest(scenario_name="basic", agent_count=4, arena_size=20)
    params = convert.reset_params(request, scenarios, WorldConfig(), Limits())
    assert (params.scenario.arena_size, params.agent_count) == (20.0, 4)
    request.agent_count = 500
    error = refusal(convert.reset_params, request, scenarios, WorldConfig(), Limits())
    assert error.code == grpc.StatusCode.INVALID_ARGUMENT
    assert error.message.startswith("agent_count, arena_size: ") and "spawn" in error.message


@pytest.mark.parametrize("dtype", convert.OBSERVATION_DTYPES)
@pytest.mark.parametrize(("terminal", "step_index"), [(0, 0), (0, 5), (2, 7)])
def test_encoded_response_is_the_serialized_message(dtype, terminal, step_index):
    fields = observation_layout(WorldConfig())
    encoder = convert.BatchEncoder(fields, dtype, agent_count=3)
    rng = np.random.default_rng(1)
    obs = rng.uniform(encoder.low - 0.1, encoder.high + 0.1, size=(6, len(encoder.low)))
    batch = sim_batch(obs.astype(np.float32), terminal=terminal)
    for _ in range(2):  # the second time from the encoder's caches
        message = pb.StepResponse()
        encoder.write(batch, step_index, message.batch)
        data = encoder.encode_response(batch, step_index)
        assert data == message.SerializeToString()
        assert pb.StreamStepsResponse.FromString(data).batch == message.batch
