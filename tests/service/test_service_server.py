"""The server around the service: health, reflection, message limits, the failure
boundary, graceful shutdown, and the ``swarmnav-server`` command itself."""

from __future__ import annotations

import dataclasses
import queue
import signal
import subprocess
import threading
import time

import grpc
import numpy as np
import pytest
from google.protobuf import descriptor_pool
from grpc_health.v1 import health_pb2, health_pb2_grpc
from grpc_reflection.v1alpha import reflection_pb2, reflection_pb2_grpc
from grpc_reflection.v1alpha.proto_reflection_descriptor_database import (
    ProtoReflectionDescriptorDatabase,
)
from server_command import server_command
from swarmnav.tensors import from_tensor, to_tensor
from swarmnav.v1 import simulator_pb2 as pb
from swarmnav.v1 import simulator_pb2_grpc
from swarmnav_server.cli import server as cli
from swarmnav_server.sim.scenario import Scenario, builtin_scenarios

pytestmark = pytest.mark.timeout(180)

DEADLINE_S = 30.0
SERVICE = "swarmnav.v1.SimulatorService"
SMALL = {"scenario_name": "basic", "agent_count": 6, "arena_size": 40.0, "seed": 4}
SERVING = health_pb2.HealthCheckResponse.SERVING
NOT_SERVING = health_pb2.HealthCheckResponse.NOT_SERVING


def stream_request(session_id: str, count: int) -> pb.StreamStepsRequest:
    actions = pb.ActionBatch(actions=to_tensor(np.zeros(count, dtype=np.int8)))
    return pb.StreamStepsRequest(session_id=session_id, actions=actions)


def test_health_reports_serving(channel):
    health = health_pb2_grpc.HealthStub(channel)
    for name in ("", SERVICE):
        response = health.Check(health_pb2.HealthCheckRequest(service=name), timeout=DEADLINE_S)
        assert response.status == SERVING, name
    with pytest.raises(grpc.RpcError) as caught:
        health.Check(health_pb2.HealthCheckRequest(service="no.such.Service"), timeout=DEADLINE_S)
    assert caught.value.code() == grpc.StatusCode.NOT_FOUND


def test_reflection_lists_and_describes_the_service(channel):
    reflection = reflection_pb2_grpc.ServerReflectionStub(channel)
    request = reflection_pb2.ServerReflectionRequest(list_services="")
    (response,) = list(reflection.ServerReflectionInfo(iter([request]), timeout=DEADLINE_S))
    names = {s.name for s in response.list_services_response.service}
    assert {SERVICE, "grpc.health.v1.Health", "grpc.reflection.v1alpha.ServerReflection"} <= names
    pool = descriptor_pool.DescriptorPool(ProtoReflectionDescriptorDatabase(channel))
    service = pool.FindServiceByName(SERVICE)
    assert {m.name for m in service.methods} == {
        "GetSpec", "ListScenarios", "Reset", "Step", "StreamSteps", "Close",
    }  # fmt: skip
    assert pool.FindMessageTypeByName("swarmnav.v1.Tensor").fields_by_name["data"]


def test_message_size_limit(make_server):
    server = make_server(max_message_bytes=64 * 1024)
    stub = simulator_pb2_grpc.SimulatorServiceStub(grpc.insecure_channel(server.address))
    session = stub.Reset(pb.ResetRequest(**SMALL), timeout=DEADLINE_S).session_id
    huge = pb.StepRequest(session_id=session, actions=pb.ActionBatch(
        actions=to_tensor(np.zeros(20_000, dtype=np.int64))))  # fmt: skip
    with pytest.raises(grpc.RpcError) as caught:
        stub.Step(huge, timeout=DEADLINE_S)
    assert caught.value.code() == grpc.StatusCode.RESOURCE_EXHAUSTED
    with pytest.raises(grpc.RpcError) as caught:
        stub.Reset(pb.ResetRequest(scenario_name="basic", agent_count=400), timeout=DEADLINE_S)
    assert caught.value.code() == grpc.StatusCode.RESOURCE_EXHAUSTED
    assert "max_message_bytes" in caught.value.details()
    good = pb.StepRequest(session_id=session, actions=stream_request(session, 6).actions)
    assert stub.Step(good, timeout=DEADLINE_S).batch.step_index == 1


@dataclasses.dataclass(frozen=True)
class ExplodingScenario(Scenario):
    """A scenario whose layout fails with an error nobody planned for."""

    def layout(self, *args, **kwargs):
        raise ZeroDivisionError("the layout exploded")


def test_unexpected_errors_become_internal_and_the_server_lives_on(make_server):
    basic = builtin_scenarios()["basic"]
    boom = ExplodingScenario(**{f.name: getattr(basic, f.name) for f in dataclasses.fields(basic)})
    server = make_server(scenarios={"basic": basic, "boom": boom})
    stub = simulator_pb2_grpc.SimulatorServiceStub(grpc.insecure_channel(server.address))
    with pytest.raises(grpc.RpcError) as caught:
        stub.Reset(pb.ResetRequest(scenario_name="boom"), timeout=DEADLINE_S)
    assert caught.value.code() == grpc.StatusCode.INTERNAL
    assert "ZeroDivisionError" in caught.value.details()
    assert len(server.sessions) == 0
    assert stub.Reset(pb.ResetRequest(**SMALL), timeout=DEADLINE_S).session_id


def test_graceful_stop_flips_health_then_ends_streams(make_server):
    server = make_server(shutdown_grace_seconds=20.0)
    channel = grpc.insecure_channel(server.address)
    stub = simulator_pb2_grpc.SimulatorServiceStub(channel)
    session = stub.Reset(pb.ResetRequest(**SMALL), timeout=DEADLINE_S).session_id
    watch = health_pb2_grpc.HealthStub(channel).Watch(
        health_pb2.HealthCheckRequest(service=SERVICE), timeout=DEADLINE_S
    )
    assert next(watch).status == SERVING
    outbox: queue.Queue = queue.Queue()
    responses = stub.StreamSteps(iter(outbox.get, None), timeout=DEADLINE_S)
    outbox.put(stream_request(session, 6))
    assert next(responses).batch.step_index == 1
    stopper = threading.Thread(target=server.stop)
    started = time.monotonic()
    stopper.start()
    assert next(watch).status == NOT_SERVING
    watch.cancel()
    outbox.put(stream_request(session, 6))  # the open stream's next message is refused
    with pytest.raises(grpc.RpcError) as caught:
        next(responses)
    assert caught.value.code() == grpc.StatusCode.UNAVAILABLE
    stopper.join(timeout=10)
    assert not stopper.is_alive() and time.monotonic() - started < 10  # well inside the grace


# ------------------------------------------------------------------ the command


def test_the_command_prints_its_port_serves_and_exits_on_sigint(start_server_process):
    proc = start_server_process(
        "--max-sessions", "3", "--max-agents-per-session", "500", "--max-worlds-per-session", "4",
        "--max-message-bytes", "2000000", "--session-idle-timeout-seconds", "30",
        "--worker-threads", "8", "--shutdown-grace-seconds", "2",
    )  # fmt: skip
    host, port = proc.address.rsplit(":", 1)
    assert host == "127.0.0.1" and int(port) > 0
    with grpc.insecure_channel(proc.address) as channel:
        spec = simulator_pb2_grpc.SimulatorServiceStub(channel).GetSpec(
            pb.GetSpecRequest(), timeout=DEADLINE_S
        )
        assert spec.limits == pb.Limits(
            max_sessions=3, max_agents_per_session=500, max_worlds_per_session=4,
            max_message_bytes=2_000_000, session_idle_timeout_seconds=30.0,
        )  # fmt: skip
        health = health_pb2_grpc.HealthStub(channel)
        assert health.Check(health_pb2.HealthCheckRequest(), timeout=DEADLINE_S).status == SERVING
    proc.process.send_signal(signal.SIGINT)
    assert proc.process.wait(timeout=15) == 0, proc.logs()
    assert proc.process.stdout.read() == ""  # the ready line was the only one


def test_sigterm_during_a_stream_finishes_the_step_in_flight(start_server_process):
    proc = start_server_process()
    channel = grpc.insecure_channel(proc.address)
    stub = simulator_pb2_grpc.SimulatorServiceStub(channel)
    big = pb.ResetRequest(scenario_name="basic", agent_count=1000, world_count=8, seed=0)
    session = stub.Reset(big, timeout=60).session_id
    outbox: queue.Queue = queue.Queue()
    responses = stub.StreamSteps(iter(outbox.get, None), timeout=60)
    outbox.put(stream_request(session, 8000))
    assert next(responses).batch.step_index == 1
    outbox.put(stream_request(session, 8000))
    time.sleep(0.005)  # the step (tens of ms for 8000 agents) is under way
    proc.process.send_signal(signal.SIGTERM)
    signalled = time.monotonic()
    received = [next(responses)]  # the step in flight when the signal came is delivered
    with pytest.raises(grpc.RpcError) as caught:
        while len(received) < 100:
            outbox.put(stream_request(session, 8000))
            received.append(next(responses))
    assert caught.value.code() == grpc.StatusCode.UNAVAILABLE, caught.value.details()
    assert len(received) <= 5  # new steps are refused once the signal is handled
    assert [r.batch.step_index for r in received] == list(range(2, 2 + len(received)))
    for response in received:
        assert from_tensor(response.batch.decision_steps.observations).shape == (8000, 96)
    assert proc.process.wait(timeout=10) == 0, proc.logs()
    assert time.monotonic() - signalled < 10
    assert "shutting down" in proc.logs()
    outbox.put(None)
    channel.close()


def test_the_command_refuses_a_bad_option_and_a_busy_port(server):
    with pytest.raises(SystemExit) as caught:
        cli.main(["--port", "70000"])
    assert caught.value.code == 2
    busy = subprocess.run(
        [*server_command(), "--port", str(server.port)],
        capture_output=True, text=True, timeout=60,
    )  # fmt: skip
    assert busy.returncode == 1 and busy.stdout == ""
    assert str(server.port) in busy.stderr


def test_a_burst_of_signals_still_shuts_down(start_server_process):
    # a signal handler that sets an Event can deadlock when a second signal lands while
    # the first holds the Event's lock; the server waits for its signals with sigwait
    proc = start_server_process()
    for _ in range(200):
        proc.process.send_signal(signal.SIGTERM)
    assert proc.process.wait(timeout=15) == 0, proc.logs()
    assert "SIGTERM received, shutting down" in proc.logs()
