"""The velocity action mode over a real server on loopback: spec, steps, refusals."""

from __future__ import annotations

import grpc
import numpy as np
import pytest
from swarmnav.tensors import from_tensor, to_tensor
from swarmnav.v1 import simulator_pb2 as pb
from swarmnav.v1 import tensor_pb2
from swarmnav_server.sim.config import ConfigError, WorldConfig
from swarmnav_server.sim.kinematics import ACTION_NAMES
from swarmnav_server.sim.scenario import builtin_scenarios
from swarmnav_server.sim.world import World

pytestmark = pytest.mark.timeout(120)

DEADLINE_S = 30.0
N = 6
VELOCITY = pb.WorldConfig(action_mode=pb.ACTION_MODE_VELOCITY)
SMALL = {"scenario_name": "basic", "agent_count": N, "arena_size": 40.0, "seed": 11}


def reset(stub, config: pb.WorldConfig = VELOCITY) -> pb.ResetResponse:
    return stub.Reset(pb.ResetRequest(**SMALL, config=config), timeout=DEADLINE_S)


def velocity_request(session_id: str, velocities, dtype=np.float32, ids=None) -> pb.StepRequest:
    batch = pb.ActionBatch(velocities=to_tensor(np.asarray(velocities, dtype=dtype)))
    if ids is not None:
        batch.agent_ids.CopyFrom(to_tensor(np.asarray(ids, dtype=np.int32)))
    return pb.StepRequest(session_id=session_id, actions=batch)


def observations(response) -> np.ndarray:
    return from_tensor(response.batch.decision_steps.observations).copy()


def refused(stub, request, field: str) -> str:
    with pytest.raises(grpc.RpcError) as caught:
        stub.Step(request, timeout=DEADLINE_S)
    error = caught.value
    assert error.code() == grpc.StatusCode.INVALID_ARGUMENT, error.details()
    assert error.details().startswith(field), error.details()
    return error.details()


def test_the_behavior_spec_says_velocity_mode(stub):
    response = reset(stub)
    action = response.behavior_spec.action
    assert action.continuous_size == 2
    assert list(action.continuous_names) == ["vx", "vy"]
    assert action.max_speed == 1.0  # v0, the default speed
    assert list(action.action_names) == []
    mask = from_tensor(response.batch.decision_steps.action_mask)
    assert mask.shape == (N, len(ACTION_NAMES)) and mask.all()
    faster = reset(stub, pb.WorldConfig(action_mode=pb.ACTION_MODE_VELOCITY, speed=1.5))
    assert faster.behavior_spec.action.max_speed == 1.5
    discrete = reset(stub, pb.WorldConfig())
    assert list(discrete.behavior_spec.action.action_names) == list(ACTION_NAMES)
    assert discrete.behavior_spec.action.continuous_size == 0


def test_get_spec_reports_the_default_mode(stub):
    spec = stub.GetSpec(pb.GetSpecRequest(), timeout=DEADLINE_S)
    assert spec.protocol_version == 2
    assert spec.default_config.action_mode == pb.ACTION_MODE_DISCRETE
    assert spec.default_behavior_spec.action.continuous_size == 0


def test_velocity_steps_match_the_in_process_world(stub):
    """The server steps what `World.step_velocities` steps: same observations, rewards."""
    session = reset(stub).session_id
    world = World(
        builtin_scenarios()["basic"].with_arena_size(40.0), WorldConfig(action_mode="velocity"),
        agent_count=N, seed=11,
    )  # fmt: skip
    first = world.reset()
    rng = np.random.default_rng(3)
    for _ in range(5):
        v = rng.uniform(-2, 2, (N, 2)).astype(np.float32)
        response = stub.Step(velocity_request(session, v), timeout=DEADLINE_S)
        expected = world.step(v)
        np.testing.assert_array_equal(observations(response), expected.observations)
        np.testing.assert_array_equal(from_tensor(response.batch.decision_steps.rewards), expected.rewards)
    assert first.observations.shape == (N, world.spec.observation_size)


def test_agent_ids_reorder_velocities(stub):
    """Velocities sent in reversed id order move each agent as in id order."""
    v = np.random.default_rng(5).uniform(-1, 1, (N, 2)).astype(np.float32)
    in_order = reset(stub).session_id
    ordered = observations(stub.Step(velocity_request(in_order, v), timeout=DEADLINE_S))
    reversed_ids = np.arange(N)[::-1]
    shuffled = reset(stub).session_id
    response = stub.Step(velocity_request(shuffled, v[::-1], ids=reversed_ids), timeout=DEADLINE_S)
    np.testing.assert_array_equal(observations(response), ordered)


def test_bad_velocities_are_refused_naming_the_field_and_change_nothing(stub):
    session = reset(stub).session_id
    zero = np.zeros((N, 2), np.float32)
    before = observations(stub.Step(velocity_request(session, zero), timeout=DEADLINE_S))
    nan = zero.copy()
    nan[4, 1] = np.nan
    inf = zero.copy()
    inf[2, 0] = np.inf
    assert "velocities[4]" in refused(stub, velocity_request(session, nan), "actions.velocities[4]")
    refused(stub, velocity_request(session, inf), "actions.velocities[2]")
    refused(stub, velocity_request(session, np.zeros((N, 3))), "actions.velocities.shape")
    refused(stub, velocity_request(session, np.zeros(2 * N)), "actions.velocities.shape")
    refused(stub, velocity_request(session, np.zeros((N - 1, 2))), "actions.velocities.shape")
    refused(stub, velocity_request(session, zero, dtype=np.float16), "actions.velocities.dtype")
    refused(stub, velocity_request(session, zero, dtype=np.int32), "actions.velocities.dtype")
    short = pb.StepRequest(session_id=session, actions=pb.ActionBatch(
        velocities=tensor_pb2.Tensor(dtype=tensor_pb2.DATA_TYPE_FLOAT32, shape=[N, 2], data=b"\0" * 8)
    ))  # fmt: skip
    refused(stub, short, "actions.velocities.data")
    refused(stub, velocity_request(session, zero, ids=[0, 1, 2, 3, 4, 4]), "actions.agent_ids")
    discrete = pb.StepRequest(session_id=session, actions=pb.ActionBatch(
        actions=to_tensor(np.zeros(N, np.int32))
    ))  # fmt: skip
    message = refused(stub, discrete, "actions.actions")
    assert "velocity mode" in message and "actions.velocities" in message
    both = velocity_request(session, zero)
    both.actions.actions.CopyFrom(to_tensor(np.zeros(N, np.int32)))
    refused(stub, both, "actions.actions")
    refused(stub, pb.StepRequest(session_id=session, actions=pb.ActionBatch()), "actions.velocities")
    after = stub.Step(velocity_request(session, zero), timeout=DEADLINE_S)
    assert after.batch.step_index == 2  # none of the refused steps counted
    np.testing.assert_array_equal(observations(after), before)


def test_a_discrete_session_refuses_velocities(stub):
    session = reset(stub, pb.WorldConfig()).session_id
    message = refused(stub, velocity_request(session, np.zeros((N, 2))), "actions.velocities")
    assert "discrete mode" in message and "actions.actions" in message


@pytest.mark.parametrize("mask", ["mask_a0", "mask_blocked_moves", "mask_contact_moves"])
def test_discrete_masks_are_refused_in_velocity_mode(stub, mask):
    config = pb.WorldConfig(action_mode=pb.ACTION_MODE_VELOCITY, **{mask: True})
    with pytest.raises(grpc.RpcError) as caught:
        reset(stub, config)
    assert caught.value.code() == grpc.StatusCode.INVALID_ARGUMENT
    assert caught.value.details().startswith(f"config.{mask}: masks discrete actions")
    with pytest.raises(ConfigError, match=f"^{mask}: "):
        WorldConfig(action_mode="velocity", **{mask: True})


def test_unknown_action_mode_is_refused(stub):
    with pytest.raises(grpc.RpcError) as caught:
        reset(stub, pb.WorldConfig(action_mode=7))
    assert caught.value.details().startswith("config.action_mode: unknown value 7")
    with pytest.raises(ConfigError, match="^action_mode: "):
        WorldConfig(action_mode="continuous")


def test_velocity_mode_streams(stub):
    session = reset(stub).session_id
    v = np.full((N, 2), 0.5, np.float32)
    requests = [pb.StreamStepsRequest(session_id=session, actions=velocity_request(session, v).actions)] * 3
    responses = list(stub.StreamSteps(iter(requests), timeout=DEADLINE_S))
    assert [r.batch.step_index for r in responses] == [1, 2, 3]


def test_the_world_step_takes_velocities_in_each_agent_s_frame():
    """In velocity mode `World.step` is `step_velocities` of the vectors turned by each
    agent's heading (x ahead, y to the left); moving along the observed path direction
    follows a0's path, as a0 does."""
    scenario = builtin_scenarios()["basic"].with_arena_size(40.0)
    velocity = World(scenario, WorldConfig(action_mode="velocity"), agent_count=N, seed=2)
    plain = World(scenario, WorldConfig(), agent_count=N, seed=2)
    velocity.reset(), plain.reset()
    local = np.random.default_rng(1).uniform(-1, 1, (N, 2))
    h = plain.headings.reshape(N)
    world_frame = np.stack([np.cos(h) * local[:, 0] - np.sin(h) * local[:, 1],
                            np.sin(h) * local[:, 0] + np.cos(h) * local[:, 1]], axis=1)  # fmt: skip
    np.testing.assert_array_equal(
        velocity.step(local).observations, plain.step_velocities(world_frame).observations
    )
    path = next(f for f in velocity.spec.observation_fields if f.name == "path_direction")
    batch = velocity.step(np.zeros((N, 2)))
    for _ in range(3):
        before = velocity.positions.reshape(N, 2).copy()
        waypoint = velocity.waypoints[np.arange(N), velocity.waypoint_next]
        batch = velocity.step(batch.observations[:, path.offset : path.offset + 2])
        moved = velocity.positions.reshape(N, 2) - before
        toward = waypoint - before
        toward /= np.linalg.norm(toward, axis=1, keepdims=True)
        ongoing = np.setdiff1d(np.arange(N), batch.terminal_agents)
        np.testing.assert_allclose(moved[ongoing], toward[ongoing], atol=1e-5)  # v0 = 1 toward it
    with pytest.raises(ValueError, match=r"^velocities: expected shape \(6, 2\)"):
        velocity.step(np.zeros(N, np.int64))


def test_a_watched_velocity_session_gives_its_observer_no_action_indices():
    """The viewer's feed reads observer actions as indices: velocity steps pass None."""
    from swarmnav_server.service.requests import reset_params
    from swarmnav_server.service.sessions import Session
    from swarmnav_server.service.spec import Limits

    params = reset_params(
        pb.ResetRequest(**SMALL, config=VELOCITY), builtin_scenarios(), WorldConfig(), Limits()
    )
    session = Session("s")
    seen: list = []
    session.observer = lambda world, batch, actions, step: seen.append((actions, step))
    session.reset(params, pb.ResetResponse())
    session.step(velocity_request("s", np.ones((N, 2))).actions, pb.StepBatch())
    assert seen == [(None, 0), (None, 1)]
