"""End to end over a real server on loopback: every rpc, its answers and its refusals."""

from __future__ import annotations

import json
import math
import queue
from importlib import metadata
from pathlib import Path

import grpc
import numpy as np
import pytest
import yaml
from swarmnav.tensors import from_tensor, to_tensor
from swarmnav.v1 import simulator_pb2 as pb
from swarmnav.v1 import tensor_pb2
from swarmnav_server.sim.kinematics import ACTION_NAMES

pytestmark = pytest.mark.timeout(120)

ROOT = Path(__file__).resolve().parents[2]
DEADLINE_S = 30.0
SMALL = {"scenario_name": "basic", "agent_count": 6, "arena_size": 40.0, "seed": 11}
INLINE_YAML = """
name: tiny
description: six agents in a 30 x 30 square
arena: {size: 30}
agents: 6
obstacles:
  - rect: [-2, -2, 2, 2]
"""


def reset(stub, **fields) -> pb.ResetResponse:
    return stub.Reset(pb.ResetRequest(**fields), timeout=DEADLINE_S)


def step_request(session_id: str, actions, dtype=np.int32, ids=None) -> pb.StepRequest:
    batch = pb.ActionBatch(actions=to_tensor(np.asarray(actions, dtype=dtype)))
    if ids is not None:
        batch.agent_ids.CopyFrom(to_tensor(np.asarray(ids, dtype=np.int32)))
    return pb.StepRequest(session_id=session_id, actions=batch)


def step(stub, session_id: str, actions, **kwargs) -> pb.StepResponse:
    return stub.Step(step_request(session_id, actions, **kwargs), timeout=DEADLINE_S)


def refused(call, request, code: grpc.StatusCode, field: str) -> str:
    """Assert that ``call(request)`` fails with ``code`` and a message naming ``field``."""
    with pytest.raises(grpc.RpcError) as caught:
        call(request, timeout=DEADLINE_S)
    error = caught.value
    assert error.code() == code, error.details()
    assert field in error.details(), error.details()
    return error.details()


# ------------------------------------------------------------------ spec and scenarios


def test_get_spec(stub, server):
    spec = stub.GetSpec(pb.GetSpecRequest(), timeout=DEADLINE_S)
    assert spec.protocol_version == 2
    assert spec.server_version == metadata.version("swarmnav")
    behavior = spec.default_behavior_spec
    assert list(behavior.action.action_names) == list(ACTION_NAMES)
    obs = behavior.observation
    assert obs.dtype == tensor_pb2.DATA_TYPE_FLOAT32
    offset = 0
    for field in obs.fields:
        assert field.offset == offset and field.low <= field.high
        offset += field.size
    assert offset == obs.size == 2 * 45 + 6
    assert list(spec.scenario_names) == sorted(spec.scenario_names)
    assert {"basic", "cross_road", "four_wall", "random_obstacle", "circle_transport"} <= set(
        spec.scenario_names
    )
    limits = server.options.limits
    assert spec.limits.max_sessions == limits.max_sessions
    assert spec.limits.max_message_bytes == limits.max_message_bytes
    assert spec.limits.session_idle_timeout_seconds == limits.session_idle_timeout_seconds
    config = spec.default_config
    for name in ("agent_radius", "speed", "turn_rate", "max_trial_steps", "safe_distance",
                 "arrival_radius", "ray_count", "ray_range", "mask_a0", "nav_margin",
                 "min_trip_length", "rewards", "mask_blocked_moves", "mask_contact_moves"):  # fmt: skip
        assert config.HasField(name), name
    assert config.turn_unit == pb.TURN_UNIT_DEGREES
    assert config.observation == pb.OBSERVATION_PRESET_DEFAULT
    assert (config.ray_count, config.safe_distance, config.rewards.arrival) == (45, 2.0, 1.0)


def test_list_scenarios(stub):
    listing = stub.ListScenarios(pb.ListScenariosRequest(), timeout=DEADLINE_S).scenarios
    names = [s.name for s in listing]
    assert names == sorted(names) and "basic" in names
    basic = listing[names.index("basic")]
    assert (basic.default_agent_count, basic.arena_size) == (80, 200.0)
    assert basic.description
    assert basic.definition == (ROOT / "scenarios" / "basic.yaml").read_text()
    for info in listing:
        assert yaml.safe_load(info.definition)["name"] == info.name


# ------------------------------------------------------------------ reset


def test_reset_named_scenario_returns_spec_and_first_batch(stub):
    response = reset(stub, scenario_name="basic", agent_count=10, world_count=2, seed=3)
    assert len(response.session_id) == 32 and int(response.session_id, 16) >= 0
    size = response.behavior_spec.observation.size
    decision, terminal = response.batch.decision_steps, response.batch.terminal_steps
    assert from_tensor(decision.agent_ids).tolist() == list(range(20))
    assert from_tensor(decision.observations).shape == (20, size)
    assert from_tensor(decision.rewards).tolist() == [0.0] * 20
    mask = from_tensor(decision.action_mask)
    assert mask.shape == (20, 6) and mask.all()
    assert from_tensor(terminal.agent_ids).shape == (0,)
    assert from_tensor(terminal.observations).shape == (0, size)
    assert from_tensor(response.batch.seen_agent_counts).shape == (20,)
    assert response.batch.step_index == 0 and not response.batch.trials


@pytest.mark.parametrize("text", [INLINE_YAML, json.dumps(yaml.safe_load(INLINE_YAML))])
def test_reset_inline_scenario_yaml_or_json(stub, text):
    response = reset(stub, inline_scenario=text, seed=1)
    assert from_tensor(response.batch.decision_steps.agent_ids).tolist() == list(range(6))
    goals = np.asarray(from_tensor(response.batch.decision_steps.observations))
    assert np.isfinite(goals).all()


def test_reset_config_overrides_change_the_spec_and_mask(stub):
    config = pb.WorldConfig(ray_count=8, observation=pb.OBSERVATION_PRESET_PAPER, mask_a0=True)
    response = reset(stub, **SMALL, config=config)
    obs = response.behavior_spec.observation
    assert obs.size == 16 and [f.name for f in obs.fields] == ["ray_distance", "ray_type"]
    mask = from_tensor(response.batch.decision_steps.action_mask)
    assert not mask[:, 0].any() and mask[:, 1:].all()
    assert from_tensor(response.batch.decision_steps.observations).shape == (6, 16)


@pytest.mark.parametrize(
    ("dtype", "atol"),
    [(tensor_pb2.DATA_TYPE_FLOAT16, 1e-3), (tensor_pb2.DATA_TYPE_UINT8, 2.0 / 255 / 2 + 1e-6)],
)
def test_reset_observation_dtypes_decode_close_to_float32(stub, dtype, atol):
    exact = reset(stub, **SMALL, observation_dtype=tensor_pb2.DATA_TYPE_FLOAT32)
    other = reset(stub, **SMALL, observation_dtype=dtype)
    assert other.behavior_spec.observation.dtype == dtype
    wire = other.batch.decision_steps.observations
    assert wire.dtype == dtype
    if dtype == tensor_pb2.DATA_TYPE_UINT8:
        assert len(wire.scale) == len(wire.offset) == other.behavior_spec.observation.size
    reference = from_tensor(exact.batch.decision_steps.observations)
    decoded = from_tensor(wire).astype(np.float32)
    assert np.abs(decoded - reference).max() <= atol


# ------------------------------------------------------------------ stepping


def test_navigate_until_trials_end(stub):
    session = reset(stub, **SMALL).session_id
    seen_terminal, seen_outcomes = 0, set()
    for index in range(1, 301):
        batch = step(stub, session, np.zeros(6, np.int8)).batch
        assert batch.step_index == index
        decision_ids = from_tensor(batch.decision_steps.agent_ids)
        assert decision_ids.tolist() == list(range(6))
        terminal = batch.terminal_steps
        ids = from_tensor(terminal.agent_ids).tolist()
        if not ids:
            continue
        seen_terminal += len(ids)
        assert set(ids) <= set(decision_ids.tolist())  # ended agents decide again at once
        assert from_tensor(terminal.observations).shape[0] == len(ids)
        assert len(terminal.outcomes) == len(terminal.interrupted) == len(ids)
        assert [t.agent_id for t in batch.trials] == ids
        rewards = from_tensor(batch.decision_steps.rewards)
        assert np.all(rewards[ids] == 0.0)
        for record, outcome, cut, reward in zip(
            batch.trials, terminal.outcomes, terminal.interrupted, from_tensor(terminal.rewards),
            strict=True,
        ):  # fmt: skip
            assert record.outcome == outcome and cut == (outcome == pb.OUTCOME_TIMEOUT)
            assert max(abs(record.start.x), abs(record.start.y), abs(record.goal.x)) <= 20.0
            assert record.step_count >= 1 and record.shortest_length > 0
            if outcome == pb.OUTCOME_ARRIVED:
                assert reward > 0.9
            seen_outcomes.add(outcome)
        if pb.OUTCOME_ARRIVED in seen_outcomes and index > 50:
            break
    assert seen_terminal > 0 and pb.OUTCOME_ARRIVED in seen_outcomes


def test_timeouts_are_interrupted(stub):
    session = reset(stub, **SMALL, config=pb.WorldConfig(max_trial_steps=3)).session_id
    for _ in range(2):
        assert not step(stub, session, np.ones(6)).batch.trials  # a1 = stay
    batch = step(stub, session, np.ones(6)).batch
    assert list(batch.terminal_steps.outcomes) == [pb.OUTCOME_TIMEOUT] * 6
    assert list(batch.terminal_steps.interrupted) == [True] * 6
    assert [t.step_count for t in batch.trials] == [3] * 6


def test_permuted_agent_ids_mean_the_same_actions(stub):
    first, second = reset(stub, **SMALL).session_id, reset(stub, **SMALL).session_id
    actions = np.array([0, 2, 3, 4, 5, 1])
    order = np.array([5, 3, 1, 0, 2, 4])
    plain = step(stub, first, actions)
    permuted = step(stub, second, actions[order], ids=order)
    assert plain.SerializeToString() == permuted.SerializeToString()


def test_stream_steps_match_unary_steps(stub):
    streamed, unary = reset(stub, **SMALL).session_id, reset(stub, **SMALL).session_id
    rng = np.random.default_rng(0)
    plan = [rng.integers(0, 6, 6) for _ in range(20)]
    requests = [
        pb.StreamStepsRequest(session_id=streamed, actions=step_request(streamed, a).actions)
        for a in plan
    ]
    responses = list(stub.StreamSteps(iter(requests), timeout=DEADLINE_S))
    assert [r.batch.step_index for r in responses] == list(range(1, 21))
    for actions, response in zip(plan, responses, strict=True):
        expected = step(stub, unary, actions)
        assert response.batch.SerializeToString() == expected.batch.SerializeToString()


def test_a_refused_stream_message_ends_the_stream_and_keeps_the_session(stub):
    streamed, reference = reset(stub, **SMALL).session_id, reset(stub, **SMALL).session_id
    good = step_request(streamed, np.zeros(6)).actions
    bad = step_request(streamed, np.zeros(5)).actions
    requests = [pb.StreamStepsRequest(session_id=streamed, actions=a) for a in (good, good, bad, good)]
    received = []
    with pytest.raises(grpc.RpcError) as caught:
        for response in stub.StreamSteps(iter(requests), timeout=DEADLINE_S):
            received.append(response)
    assert caught.value.code() == grpc.StatusCode.INVALID_ARGUMENT
    assert "actions.actions.shape" in caught.value.details()
    assert len(received) == 2
    for _ in range(2):
        step(stub, reference, np.zeros(6))
    after = step(stub, streamed, np.zeros(6))
    assert after.batch.step_index == 3
    assert after.SerializeToString() == step(stub, reference, np.zeros(6)).SerializeToString()


def test_a_stream_keeps_to_one_session(stub):
    first, second = reset(stub, **SMALL).session_id, reset(stub, **SMALL).session_id
    actions = step_request(first, np.zeros(6)).actions
    requests = iter([pb.StreamStepsRequest(session_id=first, actions=actions),
                     pb.StreamStepsRequest(session_id=second, actions=actions)])  # fmt: skip
    with pytest.raises(grpc.RpcError) as caught:
        list(stub.StreamSteps(requests, timeout=DEADLINE_S))
    assert caught.value.code() == grpc.StatusCode.INVALID_ARGUMENT
    assert "session_id" in caught.value.details()


def test_a_stream_ends_when_the_client_stops_sending(stub):
    session = reset(stub, **SMALL).session_id
    outbox: queue.Queue = queue.Queue()
    calls = stub.StreamSteps(iter(outbox.get, None), timeout=DEADLINE_S)
    outbox.put(pb.StreamStepsRequest(session_id=session, actions=step_request(session, [0] * 6).actions))
    assert next(calls).batch.step_index == 1
    outbox.put(None)
    assert list(calls) == []


# ------------------------------------------------------------------ refusals


def bad_step_requests(session_id: str) -> list[tuple[pb.StepRequest, str]]:
    """Step requests that must be refused INVALID_ARGUMENT, with the field each names."""
    raw = pb.StepRequest(session_id=session_id)
    raw.actions.actions.CopyFrom(tensor_pb2.Tensor(dtype=tensor_pb2.DATA_TYPE_INT32, shape=[6],
                                                   data=b"\0" * 10))  # fmt: skip
    return [
        (step_request(session_id, np.zeros(5)), "actions.actions.shape"),
        (step_request(session_id, np.zeros(7)), "actions.actions.shape"),
        (step_request(session_id, np.zeros(6), dtype=np.float32), "actions.actions.dtype"),
        (step_request(session_id, np.zeros(6), dtype=bool), "actions.actions.dtype"),
        (pb.StepRequest(session_id=session_id, actions=pb.ActionBatch(
            actions=tensor_pb2.Tensor(shape=[6], data=b"\0" * 6))), "actions.actions.dtype"),
        (raw, "actions.actions.data"),
        (step_request(session_id, [0, 0, 0, 6, 0, 0]), "actions.actions[3]"),
        (step_request(session_id, [0, 0, -1, 0, 0, 0], dtype=np.int8), "actions.actions[2]"),
        (step_request(session_id, np.zeros(6), ids=[0, 1, 2, 3, 4, 6]), "actions.agent_ids"),
        (step_request(session_id, np.zeros(6), ids=[0, 1, 2, 3, 4, 4]), "actions.agent_ids"),
        (step_request(session_id, np.zeros(6), ids=[0, 1, 2]), "actions.agent_ids"),
        (pb.StepRequest(session_id=session_id), "actions.actions"),
    ]


def test_bad_steps_are_refused_by_field(stub):
    session = reset(stub, **SMALL).session_id
    for request, field in bad_step_requests(session):
        refused(stub.Step, request, grpc.StatusCode.INVALID_ARGUMENT, field)


def test_masked_actions_are_refused(stub):
    session = reset(stub, **SMALL, config=pb.WorldConfig(mask_a0=True)).session_id
    details = refused(stub.Step, step_request(session, [1, 1, 0, 1, 1, 1]),
                      grpc.StatusCode.INVALID_ARGUMENT, "actions.actions[2]")  # fmt: skip
    assert "action 0 (navigate) is masked for agent 2: mask_a0 is on in this world" in details
    assert step(stub, session, np.ones(6)).batch.step_index == 1


def test_blocked_moves_are_masked_per_agent_and_refused(stub):
    response = reset(stub, **SMALL, config=pb.WorldConfig(mask_blocked_moves=True))
    session, mask = response.session_id, from_tensor(response.batch.decision_steps.action_mask)
    for _ in range(60):  # back away from the goals until a border blocks someone
        if not mask[:, 5].all():
            break
        mask = from_tensor(step(stub, session, np.full(6, 5)).batch.decision_steps.action_mask)
    blocked = int(np.flatnonzero(~mask[:, 5])[0])
    assert mask[:, [0, 1, 3, 4]].all()
    actions = np.ones(6)
    actions[blocked] = 5
    details = refused(stub.Step, step_request(session, actions), grpc.StatusCode.INVALID_ARGUMENT,
                      f"actions.actions[{blocked}]")  # fmt: skip
    reason = "the move would hit a static obstacle (mask_blocked_moves)"
    assert f"action 5 (backward) is masked for agent {blocked}: {reason}" in details
    assert step(stub, session, np.ones(6)).batch.decision_steps.HasField("action_mask")


def test_contact_moves_are_masked_per_agent_and_refused(stub):
    config = pb.WorldConfig(mask_contact_moves=True)
    response = reset(stub, scenario_name="circle_transport", agent_count=20, seed=3, config=config)
    session, mask = response.session_id, from_tensor(response.batch.decision_steps.action_mask)
    for _ in range(200):  # every agent follows its path to the far side, through the centre
        if not mask[:, 0].all():
            break
        mask = from_tensor(step(stub, session, np.zeros(20)).batch.decision_steps.action_mask)
    stopped = int(np.flatnonzero(~mask[:, 0])[0])
    assert mask[:, [1, 3, 4]].all()
    actions = np.where(mask[:, 0], 0, 1)
    actions[stopped] = 0
    details = refused(stub.Step, step_request(session, actions), grpc.StatusCode.INVALID_ARGUMENT,
                      f"actions.actions[{stopped}]")  # fmt: skip
    reason = "the move could end in contact with another agent (mask_contact_moves)"
    assert f"(navigate) is masked for agent {stopped}: {reason}" in details
    outcomes = step(stub, session, np.where(mask[:, 0], 0, 1)).batch.terminal_steps.outcomes
    assert pb.OUTCOME_COLLIDED_AGENT not in outcomes


@pytest.mark.parametrize(
    ("fields", "code", "field"),
    [
        ({"scenario_name": "no_such_map"}, "INVALID_ARGUMENT", "scenario_name"),
        ({}, "INVALID_ARGUMENT", "scenario"),
        ({"inline_scenario": "name: x\nspawn: {kind: teleport}"}, "INVALID_ARGUMENT",
         "inline_scenario: spawn.kind"),
        ({"inline_scenario": "{unclosed"}, "INVALID_ARGUMENT", "inline_scenario"),
        ({"scenario_name": "basic", "config": pb.WorldConfig(speed=math.nan)}, "INVALID_ARGUMENT",
         "config.speed"),
        ({"scenario_name": "basic", "config": pb.WorldConfig(ray_range=math.inf)},
         "INVALID_ARGUMENT", "config.ray_range"),
        ({"scenario_name": "basic", "config": pb.WorldConfig(agent_radius=-1)}, "INVALID_ARGUMENT",
         "config.agent_radius"),
        ({"scenario_name": "basic", "config": pb.WorldConfig(turn_unit=5)}, "INVALID_ARGUMENT",
         "config.turn_unit"),
        ({"scenario_name": "basic", "config": pb.WorldConfig(
            rewards=pb.RewardConfig(step=math.nan))}, "INVALID_ARGUMENT", "config.rewards.step"),
        ({"scenario_name": "basic", "config": pb.WorldConfig(
            rewards=pb.RewardConfig(crowding=-math.inf))}, "INVALID_ARGUMENT", "config.rewards.crowding"),
        ({"scenario_name": "basic", "observation_dtype": tensor_pb2.DATA_TYPE_BOOL},
         "INVALID_ARGUMENT", "observation_dtype"),
        ({"scenario_name": "basic", "arena_size": -5.0}, "INVALID_ARGUMENT", "arena_size"),
        ({"scenario_name": "basic", "agent_count": 500, "arena_size": 20.0}, "INVALID_ARGUMENT",
         "agent_count, arena_size"),
        ({"scenario_name": "basic", "world_count": 1000}, "RESOURCE_EXHAUSTED", "world_count"),
        ({"scenario_name": "basic", "agent_count": 5000, "world_count": 4}, "RESOURCE_EXHAUSTED",
         "agent_count"),
        ({"session_id": "0" * 32, "scenario_name": "basic"}, "NOT_FOUND", "session_id"),
    ],
)  # fmt: skip
def test_bad_resets_are_refused_by_field(stub, fields, code, field):
    refused(stub.Reset, pb.ResetRequest(**fields), getattr(grpc.StatusCode, code), field)


def test_unknown_sessions_are_not_found(stub):
    missing = "f" * 32
    refused(stub.Step, step_request(missing, np.zeros(6)), grpc.StatusCode.NOT_FOUND, "session_id")
    refused(stub.Close, pb.CloseRequest(session_id=missing), grpc.StatusCode.NOT_FOUND, "session_id")
    stream = iter([pb.StreamStepsRequest(session_id=missing)])
    with pytest.raises(grpc.RpcError) as caught:
        list(stub.StreamSteps(stream, timeout=DEADLINE_S))
    assert caught.value.code() == grpc.StatusCode.NOT_FOUND


def test_closed_sessions_are_gone(stub):
    session = reset(stub, **SMALL).session_id
    stub.Close(pb.CloseRequest(session_id=session), timeout=DEADLINE_S)
    refused(stub.Step, step_request(session, np.zeros(6)), grpc.StatusCode.NOT_FOUND, "session_id")


def test_step_before_a_successful_reset_is_a_failed_precondition(stub, server):
    never_reset = server.sessions.create()  # what Reset holds before its world is built
    request = step_request(never_reset.id, np.zeros(6))
    details = refused(stub.Step, request, grpc.StatusCode.FAILED_PRECONDITION, "session_id")
    assert "Reset" in details
    response = reset(stub, session_id=never_reset.id, **SMALL)
    assert response.session_id == never_reset.id
    assert step(stub, never_reset.id, np.zeros(6)).batch.step_index == 1


def test_refused_requests_leave_the_session_as_if_they_never_came(stub):
    """Two sessions with one seed; one gets every bad request in between: same results."""
    clean, disturbed = reset(stub, **SMALL).session_id, reset(stub, **SMALL).session_id
    rng = np.random.default_rng(5)
    plan = [rng.integers(0, 6, 6) for _ in range(12)]
    for index, actions in enumerate(plan):
        if index == 4:
            for request, field in bad_step_requests(disturbed):
                refused(stub.Step, request, grpc.StatusCode.INVALID_ARGUMENT, field)
            bad_reset = pb.ResetRequest(session_id=disturbed, scenario_name="basic",
                                        config=pb.WorldConfig(speed=-1))  # fmt: skip
            refused(stub.Reset, bad_reset, grpc.StatusCode.INVALID_ARGUMENT, "config.speed")
            unfit = pb.ResetRequest(session_id=disturbed, scenario_name="basic", agent_count=500,
                                    arena_size=20)  # fmt: skip
            refused(stub.Reset, unfit, grpc.StatusCode.INVALID_ARGUMENT, "agent_count")
        expected = step(stub, clean, actions).SerializeToString()
        assert step(stub, disturbed, actions).SerializeToString() == expected, index


def test_reset_in_place_keeps_the_id_and_restarts(stub):
    first = reset(stub, **SMALL)
    step(stub, first.session_id, np.zeros(6))
    again = reset(stub, session_id=first.session_id, scenario_name="basic", agent_count=3, seed=2)
    assert again.session_id == first.session_id and again.batch.step_index == 0
    assert from_tensor(again.batch.decision_steps.agent_ids).tolist() == [0, 1, 2]
    assert step(stub, first.session_id, np.zeros(3)).batch.step_index == 1
