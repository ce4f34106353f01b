"""Clients that misbehave: vanish mid-session, hold a stream open and stay silent, stop
reading. The server must end up with no session, no stream and every worker thread free.

(`test_service_sessions.py` covers idle expiry of sessions used by unary calls.)
"""

from __future__ import annotations

import queue
import signal
import subprocess
import sys
import textwrap
import time
from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor

import grpc
import numpy as np
import pytest
from swarmnav.tensors import to_tensor
from swarmnav.v1 import simulator_pb2 as pb
from swarmnav.v1 import simulator_pb2_grpc

pytestmark = pytest.mark.timeout(120)

DEADLINE_S = 10.0
IDLE_S = 1.0
SMALL = {"scenario_name": "basic", "agent_count": 6, "arena_size": 40.0, "seed": 4}
SLOTS = 3  # max_sessions and worker_threads: one leaked thread shows


def stream_request(session_id: str, count: int = 6) -> pb.StreamStepsRequest:
    actions = pb.ActionBatch(actions=to_tensor(np.zeros(count, np.int32)))
    return pb.StreamStepsRequest(session_id=session_id, actions=actions)


def faulty_server(make_server):
    return make_server(max_sessions=SLOTS, worker_threads=SLOTS, session_idle_timeout_seconds=IDLE_S)


def wait_until(condition: Callable[[], bool], timeout: float = 10.0) -> None:
    deadline = time.monotonic() + timeout
    while not condition():
        assert time.monotonic() < deadline, "the server kept what a client left behind"
        time.sleep(0.05)


def outcome(call) -> grpc.StatusCode:
    """How a stream call ends (read to its end); cancelled here if it has not within DEADLINE_S."""
    with ThreadPoolExecutor(1) as pool:
        reading = pool.submit(list, call)
        try:
            reading.result(timeout=DEADLINE_S)
        except grpc.RpcError as error:
            return error.code()
        except TimeoutError:
            call.cancel()
            raise AssertionError("the server never ended the stream") from None
    return grpc.StatusCode.OK


def assert_nothing_left(server) -> None:
    """No session, no stream, and every worker thread free: SLOTS new sessions can each
    hold a stream (one worker thread apiece) at the same time and step through it."""
    wait_until(lambda: len(server.sessions) == 0 and server.sessions.open_streams == 0)
    stub = simulator_pb2_grpc.SimulatorServiceStub(grpc.insecure_channel(server.address))
    sessions = [stub.Reset(pb.ResetRequest(**SMALL), timeout=DEADLINE_S).session_id for _ in range(SLOTS)]
    outboxes = [queue.Queue() for _ in sessions]
    streams = [stub.StreamSteps(iter(box.get, None), timeout=DEADLINE_S) for box in outboxes]
    try:
        for session, box in zip(sessions, outboxes, strict=True):
            box.put(stream_request(session))  # every stream is open before any is answered
        with ThreadPoolExecutor(SLOTS) as pool:
            assert [b.batch.step_index for b in pool.map(next, streams)] == [1] * SLOTS
    finally:
        for box in outboxes:
            box.put(None)
    for session in sessions:
        stub.Close(pb.CloseRequest(session_id=session), timeout=DEADLINE_S)


def test_a_silent_stream_is_cut_by_its_deadline(make_server):
    server = make_server(max_sessions=SLOTS, worker_threads=SLOTS)  # sessions never expire here
    stub = simulator_pb2_grpc.SimulatorServiceStub(grpc.insecure_channel(server.address))
    session = stub.Reset(pb.ResetRequest(**SMALL), timeout=DEADLINE_S).session_id
    silent: queue.Queue = queue.Queue()
    started = time.monotonic()
    quiet = [stub.StreamSteps(iter(silent.get, None), timeout=1.0) for _ in range(SLOTS)]
    for stream in quiet:
        with pytest.raises(grpc.RpcError) as caught:
            next(stream)
        assert caught.value.code() == grpc.StatusCode.DEADLINE_EXCEEDED
    assert time.monotonic() - started < 5
    stub.Close(pb.CloseRequest(session_id=session), timeout=DEADLINE_S)
    assert_nothing_left(server)


def test_silent_and_unread_streams_are_cut_by_the_idle_timeout(make_server):
    """No deadline: one stream sends nothing, one goes quiet after a step, and one keeps
    sending but never reads its (large) responses, so the server's send stalls."""
    server = make_server(
        max_sessions=SLOTS, worker_threads=SLOTS, session_idle_timeout_seconds=IDLE_S,
        max_agents_per_session=2000,
    )  # fmt: skip
    stub = simulator_pb2_grpc.SimulatorServiceStub(grpc.insecure_channel(server.address))
    quiet = stub.Reset(pb.ResetRequest(**SMALL), timeout=DEADLINE_S).session_id
    big = {"scenario_name": "basic", "agent_count": 1500, "seed": 1}
    unread = stub.Reset(pb.ResetRequest(**big), timeout=DEADLINE_S).session_id
    never: queue.Queue = queue.Queue()
    after_one: queue.Queue = queue.Queue()
    after_one.put(stream_request(quiet))
    flood = iter(lambda: stream_request(unread, 1500), None)  # endless
    calls = [stub.StreamSteps(iter(q.get, None)) for q in (never, after_one)]
    calls.append(stub.StreamSteps(flood))
    assert next(calls[1]).batch.step_index == 1
    wait_until(lambda: server.sessions.open_streams == 3)
    time.sleep(IDLE_S / 2)
    assert server.sessions.open_streams == 3  # not cut before the timeout
    wait_until(lambda: server.sessions.open_streams == 0)  # before reading: that would unstall it
    assert [outcome(call) for call in calls] == [grpc.StatusCode.CANCELLED] * 3
    assert_nothing_left(server)


CLIENT = textwrap.dedent(
    """
    import sys, time, grpc, numpy as np
    from swarmnav.tensors import to_tensor
    from swarmnav.v1 import simulator_pb2 as pb, simulator_pb2_grpc
    stub = simulator_pb2_grpc.SimulatorServiceStub(grpc.insecure_channel(sys.argv[1]))
    session = stub.Reset(pb.ResetRequest(scenario_name="basic", agent_count=6, arena_size=40.0)).session_id
    def requests():
        while True:
            yield pb.StreamStepsRequest(session_id=session,
                                        actions=pb.ActionBatch(actions=to_tensor(np.zeros(6, np.int32))))
            time.sleep(0.01)
    for response in stub.StreamSteps(requests()):
        if response.batch.step_index == 5:
            print("streaming", flush=True)
    """
)


def test_a_client_killed_mid_stream_leaves_nothing_behind(make_server):
    server = faulty_server(make_server)
    client = subprocess.Popen(
        [sys.executable, "-c", CLIENT, server.address], stdout=subprocess.PIPE, text=True
    )
    try:
        assert client.stdout.readline() == "streaming\n"
        assert len(server.sessions) == 1 and server.sessions.open_streams == 1
        client.send_signal(signal.SIGKILL)  # no Close, no half-close: the socket just goes
    finally:
        client.kill()
        client.wait(timeout=10)
        client.stdout.close()
    wait_until(lambda: server.sessions.open_streams == 0)
    assert_nothing_left(server)


def test_a_channel_closed_abruptly_leaves_nothing_behind(make_server):
    server = faulty_server(make_server)
    channel = grpc.insecure_channel(server.address)
    stub = simulator_pb2_grpc.SimulatorServiceStub(channel)
    sessions = [stub.Reset(pb.ResetRequest(**SMALL), timeout=DEADLINE_S).session_id for _ in range(SLOTS)]
    outboxes = [queue.Queue() for _ in sessions]
    streams = [stub.StreamSteps(iter(box.get, None)) for box in outboxes]
    for session, box, stream in zip(sessions, outboxes, streams, strict=True):
        box.put(stream_request(session))
        assert next(stream).batch.step_index == 1
    channel.close()  # streams open, sessions never closed
    assert_nothing_left(server)
