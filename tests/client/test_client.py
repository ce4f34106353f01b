"""`swarmnav.Client` against a real server on a loopback port."""

from __future__ import annotations

import socket
import threading
import time

import grpc
import numpy as np
import pytest
from swarmnav import (
    TRIAL_DTYPE,
    Client,
    DeadlineExceededError,
    InvalidArgumentError,
    NotFoundError,
    Outcome,
    ResourceExhaustedError,
    SwarmnavError,
    UnavailableError,
)
from swarmnav.errors import error_from_rpc
from swarmnav.tensors import to_tensor
from swarmnav.v1 import simulator_pb2 as pb

NAVIGATE, STAY = 0, 1


@pytest.fixture
def env(server_address: str):
    with Client(server_address, timeout=30.0) as client:
        yield client


def test_spec_describes_the_server(env: Client):
    spec = env.spec
    assert spec.protocol_version >= 1 and spec.server_version
    assert "basic" in spec.scenario_names
    assert [s.name for s in env.list_scenarios()] == sorted(spec.scenario_names)
    behavior = spec.default_behavior_spec
    assert behavior.action_names[0] == "navigate" and behavior.action_count == 6
    tiles = [(f.offset, f.size) for f in behavior.observation_fields]
    assert sum(size for _, size in tiles) == behavior.observation_size
    assert [offset for offset, _ in tiles] == np.cumsum([0] + [s for _, s in tiles[:-1]]).tolist()
    assert spec.limits.max_agents_per_session > 0
    assert spec.default_config["ray_count"] == behavior.field("ray_distance").size


def test_reset_returns_every_agent_in_id_order(env: Client):
    env.reset(scenario="basic", agent_count=20, world_count=2, seed=3)
    spec = env.behavior_spec
    decision, terminal = env.get_steps()
    assert decision.agent_id.dtype == np.int32
    assert decision.agent_id.tolist() == list(range(40))
    assert decision.obs.shape == (40, spec.observation_size)
    assert decision.obs.dtype == np.float32 and decision.reward.dtype == np.float32
    assert decision.action_mask.shape == (40, 6) and decision.action_mask.all()
    assert np.all(decision.obs >= spec.observation_low) and np.all(decision.obs <= spec.observation_high)
    assert len(terminal) == 0 and terminal.obs.shape == (0, spec.observation_size)
    assert env.trials.dtype == TRIAL_DTYPE and len(env.trials) == 0
    assert env.step_index == 0 and env.seen_agent_counts.shape == (40,)
    assert env.session_id


@pytest.mark.parametrize(("observation_dtype", "decoded"), [("float16", np.float16), ("uint8", np.float32)])
def test_compact_observation_dtypes(env: Client, observation_dtype: str, decoded: type):
    env.reset(agent_count=10, seed=5)
    reference = np.array(env.get_steps()[0].obs)
    env.reset(agent_count=10, seed=5, observation_dtype=observation_dtype)
    spec = env.behavior_spec
    assert spec.observation_dtype == decoded and spec.wire_dtype.itemsize < 4
    obs = env.get_steps()[0].obs
    assert obs.dtype == decoded
    span = spec.observation_high - spec.observation_low
    np.testing.assert_allclose(obs, reference, atol=float(span.max()) / 255 + 1e-3)


def test_inline_scenario_and_arena_size(env: Client):
    basic = next(s for s in env.list_scenarios() if s.name == "basic")
    assert basic.definition and basic.default_agent_count > 0
    env.reset(inline_scenario=basic.definition, agent_count=5, arena_size=60.0, seed=0)
    assert len(env.get_steps()[0]) == 5
    env.step()


def test_navigating_agents_end_trials_and_are_reinitialised(env: Client):
    env.reset(scenario="basic", agent_count=40, seed=1, config={"max_trial_steps": 60})
    seen: set[int] = set()
    for step in range(1, 200):
        env.set_actions(np.zeros(40, dtype=np.int64))
        decision, terminal = env.step()
        assert env.step_index == step and len(decision) == 40
        trials = env.trials
        assert trials["agent_id"].tolist() == terminal.agent_id.tolist()
        assert trials["outcome"].tolist() == terminal.outcome.tolist()
        assert terminal.interrupted.tolist() == (terminal.outcome == Outcome.TIMEOUT).tolist()
        for agent_id in terminal:  # in both lists: final step, then the new trial
            assert agent_id in decision.agent_id_to_index
            assert decision[agent_id].reward == 0.0
            assert not np.array_equal(decision[agent_id].obs, terminal[agent_id].obs)
        arrived = trials[trials["outcome"] == Outcome.ARRIVED]
        assert np.all(arrived["travelled_distance"] > 0)
        assert np.all(trials["step_count"][terminal.interrupted] == 60)
        assert np.all(terminal.reward[terminal.outcome == Outcome.ARRIVED] > 0.9)
        seen |= set(terminal.outcome.tolist())
        if {Outcome.ARRIVED, Outcome.TIMEOUT} <= seen:
            break
    assert {Outcome.ARRIVED, Outcome.TIMEOUT} <= seen, f"outcomes seen: {seen}"


def _run(address: str, streaming: bool, steps: int = 40) -> list[tuple]:
    rng = np.random.default_rng(7)
    records = []
    with Client(address, streaming=streaming, timeout=30.0) as env:
        env.reset(scenario="basic", agent_count=30, world_count=2, seed=11,
                  config={"max_trial_steps": 15})  # fmt: skip
        for _ in range(steps):
            actions = rng.choice([NAVIGATE, NAVIGATE, STAY, 2, 3, 4, 5], size=60)
            env.set_actions(actions)
            decision, terminal = env.step()
            records.append((decision.obs.copy(), decision.reward.copy(), terminal.agent_id.copy(),
                            terminal.obs.copy(), terminal.reward.copy(), env.trials.copy()))  # fmt: skip
    return records


def test_streaming_and_unary_give_identical_results(server_address: str):
    unary, streamed = _run(server_address, False), _run(server_address, True)
    assert sum(len(r[2]) for r in unary) > 0, "no trial ended: the comparison would be weak"
    for left, right in zip(unary, streamed, strict=True):
        for a, b in zip(left, right, strict=True):
            np.testing.assert_array_equal(a, b)


@pytest.mark.parametrize("streaming", [False, True])
def test_send_then_recv_is_a_step(server_address: str, streaming: bool):
    with Client(server_address, streaming=streaming) as env:
        env.reset(agent_count=10, seed=2)
        env.send(np.full(10, STAY))
        with pytest.raises(RuntimeError, match="in flight"):
            env.get_steps()
        decision, _ = env.recv()
        assert env.step_index == 1 and decision.obs.shape[0] == 10
        speed = env.behavior_spec.field("speed").slice
        assert np.all(decision.obs[:, speed] == 0.0)


def test_set_action_for_agent_overrides_one_agent(env: Client):
    env.reset(agent_count=12, seed=4)
    env.set_action_for_agent(5, STAY)
    decision, terminal = env.step()  # the others take the default: a0 (navigate)
    speed = decision.obs[:, env.behavior_spec.field("speed").slice][:, 0]
    moved = np.ones(12, dtype=bool)
    moved[terminal.agent_id] = False  # re-initialised agents start at rest
    assert speed[5] == 0.0
    assert np.all(speed[moved & (np.arange(12) != 5)] == 1.0)
    with pytest.raises(ValueError, match="agent_id: 99"):
        env.set_action_for_agent(99, STAY)


def test_default_actions_respect_the_mask(env: Client):
    env.reset(agent_count=6, seed=0, config={"mask_a0": True})
    decision, _ = env.get_steps()
    assert not decision.action_mask[:, NAVIGATE].any()
    env.step()  # defaults to each agent's first allowed action: stay
    assert env.step_index == 1


def test_refused_actions_carry_the_servers_message(env: Client, stub):
    env.reset(agent_count=6, seed=0, config={"mask_a0": True})
    env.set_actions(np.zeros(6, dtype=np.int32))  # a0, which the mask forbids
    with pytest.raises(InvalidArgumentError) as caught:
        env.step()
    request = pb.StepRequest(session_id=env.session_id)
    request.actions.actions.CopyFrom(to_tensor(np.zeros(6, dtype=np.int32)))
    with pytest.raises(grpc.RpcError) as raw:
        stub.Step(request, timeout=10)
    assert caught.value.details == raw.value.details() and "actions" in caught.value.details
    assert env.step_index == 0  # the refused step left the session as it was
    env.set_actions(np.full(6, STAY))
    env.step()
    assert env.step_index == 1


def test_wrong_action_count(env: Client, stub):
    env.reset(agent_count=6, seed=0)
    with pytest.raises(ValueError, match=r"actions: expected shape \(6,\)"):
        env.set_actions(np.zeros(5, dtype=np.int32))  # refused before sending
    request = pb.StepRequest(session_id=env.session_id)
    request.actions.actions.CopyFrom(to_tensor(np.zeros(5, dtype=np.int32)))
    with pytest.raises(grpc.RpcError) as raw:
        stub.Step(request, timeout=10)
    error = error_from_rpc(raw.value)
    assert isinstance(error, InvalidArgumentError) and "actions" in error.details
    assert error.details == raw.value.details()


def test_unknown_session_after_close(env: Client, stub):
    env.reset(agent_count=4, seed=0)
    old = env.session_id
    stub.Close(pb.CloseRequest(session_id=old), timeout=10)
    with pytest.raises(NotFoundError) as caught:
        env.step()
    assert caught.value.code is grpc.StatusCode.NOT_FOUND and old in caught.value.details
    env.reset(agent_count=4, seed=0)  # the client forgot the lost session: a new one
    assert env.session_id and env.session_id != old


def test_bad_reset_is_refused_with_the_field_named(env: Client):
    with pytest.raises(InvalidArgumentError, match="ray_range"):
        env.reset(config={"ray_range": -1.0})
    with pytest.raises(SwarmnavError, match="no_such_map"):
        env.reset(scenario="no_such_map")


def test_limits_raise_resource_exhausted(make_server):
    small = make_server(max_agents_per_session=10)
    with Client(small.address) as env:
        with pytest.raises(ResourceExhaustedError) as caught:
            env.reset(agent_count=11)
        assert caught.value.details


@pytest.mark.parametrize("streaming", [False, True])
def test_refused_streamed_step_leaves_the_session_usable(server_address: str, streaming: bool):
    with Client(server_address, streaming=streaming) as env:
        env.reset(agent_count=5, seed=0, config={"mask_a0": True})
        env.set_actions(np.full(5, STAY))
        env.step()
        with pytest.raises(InvalidArgumentError):
            env.send(np.zeros(5, dtype=np.int8))
            env.recv()
        assert env.step_index == 1
        env.set_actions(np.full(5, STAY))
        env.step()
        assert env.step_index == 2


def test_context_manager_closes_the_session(server_address: str, stub):
    with Client(server_address) as env:
        env.reset(agent_count=4, seed=0)
        session_id = env.session_id
    with pytest.raises(grpc.RpcError) as raw:
        stub.Close(pb.CloseRequest(session_id=session_id), timeout=10)
    assert raw.value.code() is grpc.StatusCode.NOT_FOUND
    with pytest.raises(RuntimeError, match="closed"):
        env.reset()
    env.close()  # a second close is harmless


def _free_port() -> int:
    with socket.socket() as probe:
        probe.bind(("127.0.0.1", 0))
        return probe.getsockname()[1]


def test_retries_until_the_server_is_up(start_server_process):
    port = _free_port()
    results: list[object] = []

    def connect() -> None:
        try:
            with Client(f"127.0.0.1:{port}", retries=10, backoff=0.25, timeout=10.0) as env:
                results.append(env.spec.protocol_version)
        except Exception as error:  # reported by the assertion below
            results.append(error)

    started = time.monotonic()
    client = threading.Thread(target=connect)
    client.start()
    time.sleep(0.5)  # the client's first attempts find nothing listening
    server = start_server_process("--port", str(port))
    client.join(timeout=60)
    assert server.port == port
    assert results and isinstance(results[0], int), results
    assert time.monotonic() - started < 60


def test_gives_up_after_its_retries():
    started = time.monotonic()
    with Client(f"127.0.0.1:{_free_port()}", retries=2, backoff=0.05) as env:
        with pytest.raises(UnavailableError) as caught:
            env.list_scenarios()
    assert caught.value.details and time.monotonic() - started < 10.0


def test_deadline_exceeded(make_server):
    server = make_server()  # its own server: the abandoned session stays there
    with Client(server.address, timeout=0.005, retries=0) as env:
        with pytest.raises(DeadlineExceededError):
            env.reset(agent_count=1000, world_count=4)  # takes ~0.1 s to build


def test_streamed_step_deadline(make_server):
    server = make_server()
    with Client(server.address, streaming=True, timeout=30.0) as env:
        env.reset(agent_count=1000, world_count=4, seed=0)
        env.timeout = 1e-4  # far less than a step of 4000 agents takes
        with pytest.raises(DeadlineExceededError):
            env.step()
        env.timeout = 30.0  # a new stream; the session is still there
        env.step()
        assert env.step_index >= 1
