"""Sessions over a real server: isolation under threads, locking, expiry, limits."""

from __future__ import annotations

import time
from concurrent.futures import ThreadPoolExecutor

import grpc
import numpy as np
import pytest
from swarmnav.tensors import to_tensor
from swarmnav.v1 import simulator_pb2 as pb
from swarmnav.v1 import simulator_pb2_grpc

pytestmark = pytest.mark.timeout(120)

DEADLINE_S = 30.0
SMALL = {"scenario_name": "basic", "agent_count": 6, "arena_size": 40.0, "seed": 4}


def step_request(session_id: str, actions) -> pb.StepRequest:
    batch = pb.ActionBatch(actions=to_tensor(np.asarray(actions, dtype=np.int32)))
    return pb.StepRequest(session_id=session_id, actions=batch)


def connect(address: str) -> simulator_pb2_grpc.SimulatorServiceStub:
    return simulator_pb2_grpc.SimulatorServiceStub(grpc.insecure_channel(address))


def code_of(call, request) -> tuple[grpc.StatusCode, str]:
    with pytest.raises(grpc.RpcError) as caught:
        call(request, timeout=DEADLINE_S)
    return caught.value.code(), caught.value.details()


def run_session(stub, plan: list[np.ndarray]) -> list[bytes]:
    session = stub.Reset(pb.ResetRequest(**SMALL), timeout=DEADLINE_S).session_id
    out = [stub.Step(step_request(session, a), timeout=DEADLINE_S).SerializeToString() for a in plan]
    stub.Close(pb.CloseRequest(session_id=session), timeout=DEADLINE_S)
    return out


def test_concurrent_sessions_are_isolated(stub):
    rng = np.random.default_rng(1)
    plan = [rng.integers(0, 6, 6) for _ in range(40)]
    with ThreadPoolExecutor(max_workers=6) as pool:
        results = list(pool.map(lambda _: run_session(stub, plan), range(6)))
    assert all(result == results[0] for result in results[1:])


def test_concurrent_steps_of_one_session_are_serialised(stub):
    """Steps racing on one session run one at a time: as if they had come in a row."""
    params = {"scenario_name": "basic", "agent_count": 400, "world_count": 2, "seed": 9}
    raced = stub.Reset(pb.ResetRequest(**params), timeout=DEADLINE_S).session_id
    in_a_row = stub.Reset(pb.ResetRequest(**params), timeout=DEADLINE_S).session_id
    request = step_request(raced, np.zeros(800))

    def steps(_: int) -> list[int]:
        return [stub.Step(request, timeout=DEADLINE_S).batch.step_index for _ in range(8)]

    with ThreadPoolExecutor(max_workers=4) as pool:
        indices = sorted(i for chunk in pool.map(steps, range(4)) for i in chunk)
    assert indices == list(range(1, 33))
    for _ in range(32):
        stub.Step(step_request(in_a_row, np.zeros(800)), timeout=DEADLINE_S)
    after_race = stub.Step(request, timeout=DEADLINE_S)
    after_row = stub.Step(step_request(in_a_row, np.zeros(800)), timeout=DEADLINE_S)
    assert after_race.SerializeToString() == after_row.SerializeToString()


def test_idle_sessions_expire(make_server):
    server = make_server(session_idle_timeout_seconds=0.5)
    stub = connect(server.address)
    kept = stub.Reset(pb.ResetRequest(**SMALL), timeout=DEADLINE_S).session_id
    dropped = stub.Reset(pb.ResetRequest(**SMALL), timeout=DEADLINE_S).session_id
    for _ in range(8):  # `kept` stays in use, `dropped` idles past the timeout
        time.sleep(0.15)
        stub.Step(step_request(kept, np.zeros(6)), timeout=DEADLINE_S)
    deadline = time.monotonic() + 5
    while len(server.sessions) > 1 and time.monotonic() < deadline:
        time.sleep(0.05)
    assert len(server.sessions) == 1  # swept without being asked about
    code, details = code_of(stub.Step, step_request(dropped, np.zeros(6)))
    assert code == grpc.StatusCode.NOT_FOUND and "session_id" in details and "expired" in details
    assert stub.Step(step_request(kept, np.zeros(6)), timeout=DEADLINE_S).batch.step_index == 9


def test_max_sessions(make_server):
    stub = connect(make_server(max_sessions=2).address)
    first = stub.Reset(pb.ResetRequest(**SMALL), timeout=DEADLINE_S).session_id
    stub.Reset(pb.ResetRequest(**SMALL), timeout=DEADLINE_S)
    code, details = code_of(stub.Reset, pb.ResetRequest(**SMALL))
    assert code == grpc.StatusCode.RESOURCE_EXHAUSTED and "max_sessions" in details
    again = pb.ResetRequest(session_id=first, **SMALL)  # re-initialising needs no new slot
    assert stub.Reset(again, timeout=DEADLINE_S).session_id == first
    stub.Close(pb.CloseRequest(session_id=first), timeout=DEADLINE_S)
    assert stub.Reset(pb.ResetRequest(**SMALL), timeout=DEADLINE_S).session_id


def test_a_failed_reset_takes_no_session_slot(make_server):
    server = make_server(max_sessions=1)
    stub = connect(server.address)
    crowded = pb.ResetRequest(scenario_name="basic", agent_count=600, arena_size=40.0)
    assert code_of(stub.Reset, crowded)[0] == grpc.StatusCode.INVALID_ARGUMENT
    assert len(server.sessions) == 0
    assert stub.Reset(pb.ResetRequest(**SMALL), timeout=DEADLINE_S).session_id


def test_limits_on_agents_and_worlds(make_server):
    stub = connect(make_server(max_agents_per_session=20, max_worlds_per_session=3).address)
    code, details = code_of(stub.Reset, pb.ResetRequest(scenario_name="basic", agent_count=21))
    assert code == grpc.StatusCode.RESOURCE_EXHAUSTED and "agent_count" in details
    too_many_worlds = pb.ResetRequest(scenario_name="basic", agent_count=2, world_count=4)
    code, details = code_of(stub.Reset, too_many_worlds)
    assert code == grpc.StatusCode.RESOURCE_EXHAUSTED and "world_count" in details
    fits = pb.ResetRequest(scenario_name="basic", agent_count=6, world_count=3, arena_size=40.0)
    assert stub.Reset(fits, timeout=DEADLINE_S).session_id
