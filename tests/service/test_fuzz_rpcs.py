"""Fuzzing every rpc: random, truncated, mutated and oversized bytes on the raw channel,
and well-formed requests with random field values.

Every answer must be OK or a refusal the contract names (INVALID_ARGUMENT, NOT_FOUND,
RESOURCE_EXHAUSTED, FAILED_PRECONDITION), never UNKNOWN or INTERNAL; and an honest
session stepped beside the fuzzing (interleaved, or from another thread) must give the
very bytes the same session gives on a server that saw no fuzzing.

``SWARMNAV_FUZZ_SCALE=20`` multiplies every example count for a longer local run.
"""

from __future__ import annotations

import hashlib
import math
import re
import threading
from collections.abc import Iterator

import grpc
import numpy as np
import pytest
import yaml
from fuzzing import fuzz
from hypothesis import given
from hypothesis import strategies as st
from swarmnav.tensors import from_tensor, to_tensor
from swarmnav.v1 import simulator_pb2 as pb
from swarmnav.v1 import simulator_pb2_grpc, tensor_pb2
from swarmnav_server.service import ServerOptions, SimulatorServer
from swarmnav_server.service.requests import MAX_INLINE_SCENARIO_BYTES

pytestmark = pytest.mark.timeout(240)

DEADLINE_S = 20.0
MAX_MESSAGE_BYTES = 256 << 10
REFUSALS = {
    grpc.StatusCode.INVALID_ARGUMENT, grpc.StatusCode.NOT_FOUND,
    grpc.StatusCode.RESOURCE_EXHAUSTED, grpc.StatusCode.FAILED_PRECONDITION,
}  # fmt: skip
# Our refusals start with the field they are about: "config.speed: ...", "agent_count, arena_size: ..."
FIELD = re.compile(r"^[a-z_][\w.\[\]]*(, [a-z_][\w.\[\]]*)*: ")
SERVICE = pb.DESCRIPTOR.services_by_name["SimulatorService"]
METHODS = {m.name: m for m in SERVICE.methods}
HONEST = {"scenario_name": "cross_road", "agent_count": 8, "arena_size": 60.0, "seed": 2024}
VICTIM = {"scenario_name": "basic", "agent_count": 6, "arena_size": 40.0, "seed": 3}


def honest_actions(step: int) -> np.ndarray:
    return np.random.default_rng(step).integers(0, 6, HONEST["agent_count"]).astype(np.int32)


def step_request(session_id: str, actions) -> pb.StepRequest:
    batch = pb.ActionBatch(actions=to_tensor(np.asarray(actions, dtype=np.int32)))
    return pb.StepRequest(session_id=session_id, actions=batch)


class Honest:
    """A session stepped by a fixed plan; ``digests[k]`` hashes its first batch and k steps."""

    def __init__(self, stub: simulator_pb2_grpc.SimulatorServiceStub) -> None:
        self.stub = stub
        first = stub.Reset(pb.ResetRequest(**HONEST), timeout=DEADLINE_S)
        self.session = first.session_id
        self._hash = hashlib.sha256(first.batch.SerializeToString())
        self.digests = [self._hash.hexdigest()]

    def step(self) -> None:
        request = step_request(self.session, honest_actions(len(self.digests) - 1))
        response = self.stub.Step(request, timeout=DEADLINE_S)
        assert response.batch.step_index == len(self.digests)
        self._hash.update(response.batch.SerializeToString())
        self.digests.append(self._hash.hexdigest())


def start(**options) -> SimulatorServer:
    return SimulatorServer(ServerOptions(host="127.0.0.1", port=0, **options)).start()


@pytest.fixture(scope="module")
def fuzzed() -> Iterator[SimulatorServer]:
    server = start(
        max_sessions=1000, max_agents_per_session=400, max_worlds_per_session=4,
        max_message_bytes=MAX_MESSAGE_BYTES, worker_threads=16,
    )  # fmt: skip
    yield server
    server.stop(grace=0.5)


@pytest.fixture(scope="module")
def channel(fuzzed) -> Iterator[grpc.Channel]:
    """To the fuzzed server (this module's `channel` and `stub` replace the shared ones)."""
    with grpc.insecure_channel(fuzzed.address) as ch:
        yield ch


@pytest.fixture(scope="module")
def stub(channel) -> simulator_pb2_grpc.SimulatorServiceStub:
    return simulator_pb2_grpc.SimulatorServiceStub(channel)


@pytest.fixture(scope="module")
def clean() -> Iterator[Honest]:
    """The honest plan on a server that sees nothing else."""
    server = start()
    with grpc.insecure_channel(server.address) as ch:
        yield Honest(simulator_pb2_grpc.SimulatorServiceStub(ch))
    server.stop(grace=0.5)


def assert_same(honest: Honest, clean: Honest) -> None:
    """``honest`` saw exactly what the same steps give on the clean server."""
    assert len(honest.digests) > 1
    while len(clean.digests) < len(honest.digests):
        clean.step()
    assert honest.digests == clean.digests[: len(honest.digests)]


@pytest.fixture
def victim(stub) -> str:
    """A session the fuzzing may step, reset or close (not the honest one)."""
    return stub.Reset(pb.ResetRequest(**VICTIM), timeout=DEADLINE_S).session_id


def raw_call(channel: grpc.Channel, name: str, messages: list[bytes]) -> list[bytes]:
    """Send ``messages`` (one for a unary rpc) as they are; the raw response bytes."""
    path = f"/{SERVICE.full_name}/{name}"
    if METHODS[name].client_streaming:
        return list(channel.stream_stream(path)(iter(messages), timeout=DEADLINE_S))
    return [channel.unary_unary(path)(messages[0], timeout=DEADLINE_S)]


def assert_proper(call) -> object:
    """Run ``call``; its result when OK, else the RpcError, which must be a proper refusal."""
    try:
        return call()
    except grpc.RpcError as error:
        code, details = error.code(), error.details() or ""
        assert code in REFUSALS, f"{code}: {details}"
        if code != grpc.StatusCode.RESOURCE_EXHAUSTED:  # gRPC itself refuses oversized messages
            assert FIELD.match(details), f"{code}: refusal names no field: {details!r}"
        return error


def check_raw(channel: grpc.Channel, name: str, messages: list[bytes]) -> None:
    answer = assert_proper(lambda: raw_call(channel, name, messages))
    if not isinstance(answer, grpc.RpcError):
        response_type = getattr(pb, METHODS[name].output_type.name)
        for data in answer:
            response_type.FromString(data)


# ------------------------------------------------------------------ raw bytes


def templates(victim: str) -> dict[str, list[bytes]]:
    """Valid serialized requests of each rpc, for mutating."""
    inline = pb.ResetRequest(inline_scenario="name: t\narena: {size: 30}\nagents: 4\n", seed=1)
    configured = pb.ResetRequest(**VICTIM, config=pb.WorldConfig(speed=0.5, ray_count=8))
    step = step_request(victim, np.ones(6))
    stream = pb.StreamStepsRequest(session_id=victim, actions=step.actions)
    return {
        "GetSpec": [b""],
        "ListScenarios": [b""],
        "Reset": [r.SerializeToString() for r in (pb.ResetRequest(**VICTIM), inline, configured)],
        "Step": [step.SerializeToString()],
        "StreamSteps": [stream.SerializeToString()],
        "Close": [pb.CloseRequest(session_id=victim).SerializeToString()],
    }


@st.composite
def mutated(draw, data: bytes) -> bytes:
    """``data`` truncated, with bytes replaced, inserted or deleted, or repeated (a merge)."""
    data = bytearray(data)
    for _ in range(draw(st.integers(1, 3))):
        op = draw(st.sampled_from(["truncate", "replace", "insert", "delete", "repeat"]))
        at = draw(st.integers(0, len(data)))
        if op == "truncate":
            del data[at:]
        elif op == "replace" and at < len(data):
            data[at] = draw(st.integers(0, 255))
        elif op == "insert":
            data[at:at] = draw(st.binary(min_size=1, max_size=8))
        elif op == "delete":
            del data[at : at + draw(st.integers(1, 8))]
        elif op == "repeat":
            data.extend(bytes(data))
    return bytes(data)


def payloads(examples: list[bytes]) -> st.SearchStrategy[bytes]:
    return st.one_of(
        st.binary(max_size=256),
        st.sampled_from(examples).flatmap(mutated),
    )


@pytest.mark.parametrize("name", list(METHODS))
def test_random_bytes_get_proper_statuses(name, channel, stub, victim, clean):
    """Random and mutated bytes to every rpc, the honest session stepped after each."""
    honest = Honest(stub)
    is_stream = METHODS[name].client_streaming
    messages = st.lists(payloads(templates(victim)[name]), min_size=1, max_size=4 if is_stream else 1)

    @fuzz(60)
    @given(messages=messages)
    def check(messages: list[bytes]) -> None:
        check_raw(channel, name, messages)
        honest.step()

    check()
    assert_same(honest, clean)


def test_fuzzing_beside_a_stepping_thread_changes_nothing(channel, stub, victim, clean):
    """The honest session steps in its own thread while every rpc gets random bytes."""
    honest, stop, failures = Honest(stub), threading.Event(), []

    def run() -> None:
        try:
            while not stop.is_set():
                honest.step()
        except Exception as exc:  # reported below
            failures.append(exc)

    forms = templates(victim)
    thread = threading.Thread(target=run)
    thread.start()
    try:

        @fuzz(80)
        @given(name=st.sampled_from(list(METHODS)), data=st.data())
        def check(name: str, data) -> None:
            check_raw(channel, name, [data.draw(payloads(forms[name]))])

        check()
    finally:
        stop.set()
        thread.join(timeout=60)
    assert not failures
    assert_same(honest, clean)


@pytest.mark.parametrize("name", list(METHODS))
def test_oversized_requests_are_resource_exhausted(name, channel, stub):
    big = pb.StepRequest(session_id="x" * (MAX_MESSAGE_BYTES + 1)).SerializeToString()
    with pytest.raises(grpc.RpcError) as caught:
        raw_call(channel, name, [big])
    assert caught.value.code() == grpc.StatusCode.RESOURCE_EXHAUSTED
    assert stub.GetSpec(pb.GetSpecRequest(), timeout=DEADLINE_S).limits.max_sessions == 1000


# ------------------------------------------------------------------ structured requests

DTYPES = st.one_of(st.sampled_from(list(tensor_pb2.DataType.values())), st.integers(-(2**31), 2**31 - 1))
UINT32 = st.one_of(st.integers(0, 8), st.sampled_from([2**31, 2**32 - 1]), st.integers(0, 2**32 - 1))
DOUBLES = st.one_of(
    st.floats(0.05, 5.0),
    st.sampled_from([0.0, -1.0, math.nan, math.inf, -math.inf, 1e300, -1e300, 5e-324, 1e-12, 1e6]),
    st.floats(),
)


@st.composite
def tensors(draw) -> tensor_pb2.Tensor:
    """A Tensor of any dtype and shape: data of the right length more often than not."""
    code = draw(DTYPES)
    shape = draw(st.one_of(st.just([6]), st.lists(UINT32, max_size=3)))
    tensor = tensor_pb2.Tensor(dtype=code, shape=shape)
    dtype = {1: "<f4", 2: "<f2", 3: "u1", 4: "i1", 5: "<i4", 6: "<i8", 7: "?"}.get(code, "u1")
    count = math.prod(shape)
    if count <= 64 and draw(st.booleans()):
        if np.dtype(dtype).kind == "f":
            values = draw(st.lists(st.one_of(DOUBLES, st.integers(-2, 8)), min_size=count, max_size=count))
        else:
            values = draw(st.lists(st.integers(-2, 8), min_size=count, max_size=count))
        with np.errstate(over="ignore", invalid="ignore"):  # inf and NaN in integer tensors too
            tensor.data = np.asarray(values).astype(dtype).tobytes()
    else:
        tensor.data = draw(st.binary(max_size=64))
    if draw(st.integers(0, 9)) == 0:
        tensor.scale.extend(draw(st.lists(st.floats(width=32), max_size=7)))
        tensor.offset.extend(draw(st.lists(st.floats(width=32), max_size=7)))
    return tensor


@st.composite
def action_batches(draw) -> pb.ActionBatch:
    batch = pb.ActionBatch()
    if draw(st.integers(0, 4)):
        batch.actions.CopyFrom(draw(tensors()))
    which = draw(st.integers(0, 3))
    if which == 1:
        batch.agent_ids.CopyFrom(draw(tensors()))
    elif which == 2:  # a permutation, or one with a repeat or a stranger
        ids = draw(st.permutations(range(6)))
        ids[draw(st.integers(0, 5))] = draw(st.sampled_from([ids[0], 6, -1, 2**31 - 1]))
        batch.agent_ids.CopyFrom(to_tensor(np.asarray(ids, np.int32)))
    return batch


def test_random_actions_are_answered_properly(stub, victim, clean):
    honest = Honest(stub)
    ids = st.one_of(st.just(victim), st.text(max_size=40), st.just(victim + "0"), st.just(""))

    @fuzz(150)
    @given(session=ids, batch=action_batches(), streamed=st.booleans())
    def check(session: str, batch: pb.ActionBatch, streamed: bool) -> None:
        if streamed:
            request = pb.StreamStepsRequest(session_id=session, actions=batch)
            assert_proper(lambda: list(stub.StreamSteps(iter([request]), timeout=DEADLINE_S)))
        else:
            assert_proper(lambda: stub.Step(pb.StepRequest(session_id=session, actions=batch),
                                            timeout=DEADLINE_S))  # fmt: skip
        honest.step()

    check()
    assert_same(honest, clean)


BASES = [
    {"scenario_name": "basic", "agent_count": 6, "arena_size": 40.0},
    {"scenario_name": "cross_road", "agent_count": 8, "arena_size": 60.0},
    {"scenario_name": "circle_transport", "agent_count": 4},
    {"scenario_name": "four_wall", "agent_count": 8},
    {"scenario_name": "random_obstacle", "agent_count": 8},
    {"inline_scenario": "name: t\narena: {size: 30}\nagents: 4\nobstacles: [{rect: [-2, -2, 2, 2]}]\n"},
]
ENUMS = st.one_of(st.integers(0, 3), st.integers(-(2**31), 2**31 - 1))
PLAIN = st.one_of(st.none(), st.booleans(), st.integers(), st.floats(), st.text(max_size=10))
DATA = st.recursive(
    PLAIN,
    lambda inner: st.one_of(
        st.lists(inner, max_size=4),
        st.dictionaries(st.sampled_from(["name", "arena", "size", "agents", "spawn", "kind",
                                         "obstacles", "rect", "polygon", "radius"]), inner,
                        max_size=4),
    ),
    max_leaves=12,
)  # fmt: skip
INLINE = st.one_of(
    st.text(max_size=200),
    DATA.map(yaml.safe_dump),
    st.builds("name: t\narena: {{size: {}}}\nagents: {}\n".format, DOUBLES, st.integers(-2, 50)),
)
# What a field of a ResetRequest may be set to; "config.x" is a field of its WorldConfig.
RESET_FIELDS = {
    "agent_count": st.one_of(st.integers(0, 12), UINT32),
    "world_count": st.one_of(st.integers(0, 4), UINT32),
    "seed": UINT32,
    "observation_dtype": DTYPES,
    "arena_size": st.one_of(st.floats(10.0, 200.0), DOUBLES),
    "scenario_name": st.text(max_size=20),
    "inline_scenario": INLINE,
    "session_id": st.text(max_size=40),
    **{f"config.{name}": DOUBLES for name in (
        "agent_radius", "speed", "turn_rate", "safe_distance", "arrival_radius", "ray_range",
        "nav_margin", "min_trip_length")},
    **{f"config.rewards.{term}": DOUBLES
       for term in ("navigation", "collision", "arrival", "step", "crowding")},  # fmt: skip
    "config.max_trial_steps": UINT32,
    "config.ray_count": st.one_of(UINT32, st.integers(1, 400)),
    "config.turn_unit": ENUMS,
    "config.observation": ENUMS,
    "config.mask_a0": st.booleans(),
    "config.mask_blocked_moves": st.booleans(),
    "config.mask_contact_moves": st.booleans(),
}  # fmt: skip


@st.composite
def reset_requests(draw) -> pb.ResetRequest:
    """A valid ResetRequest with up to four fields set to random values."""
    request = pb.ResetRequest(**draw(st.sampled_from(BASES)), seed=draw(st.integers(0, 9)))
    for key in draw(st.lists(st.sampled_from(sorted(RESET_FIELDS)), max_size=4, unique=True)):
        *path, name = key.split(".")
        target = request
        for part in path:
            target = getattr(target, part)
        setattr(target, name, draw(RESET_FIELDS[key]))
    return request


HOSTILE = [math.nan, math.inf, -math.inf, -1.0, 0.0, 5e-324, 1e-12, 1e6, 1e300, -1e300]


def check_session(stub, reset: pb.ResetResponse, actions: list[int]) -> None:
    """Step an accepted session: every number that comes back is finite; then close it."""
    batch = reset.batch
    for index, action in enumerate([*actions, None]):
        for tensor in (batch.decision_steps.observations, batch.decision_steps.rewards,
                       batch.terminal_steps.observations, batch.terminal_steps.rewards):  # fmt: skip
            values = from_tensor(tensor) if tensor.dtype else np.zeros(0)
            assert np.isfinite(values).all(), (index, values)
        if action is not None:
            # stay (never masked) where the mask refuses ``action`` (a0 masked, a blocked move)
            mask = from_tensor(batch.decision_steps.action_mask)
            chosen = np.where(mask[:, action], action, 1)
            batch = stub.Step(step_request(reset.session_id, chosen), timeout=DEADLINE_S).batch
            assert batch.step_index == index + 1
    stub.Close(pb.CloseRequest(session_id=reset.session_id), timeout=DEADLINE_S)


def test_every_config_field_takes_every_hostile_value(stub):
    for key in (k for k, values in RESET_FIELDS.items() if values is DOUBLES):
        for value in HOSTILE:
            request = pb.ResetRequest(**BASES[0])
            *path, name = key.split(".")
            target = request
            for part in path:
                target = getattr(target, part)
            setattr(target, name, value)
            answer = assert_proper(lambda: stub.Reset(request, timeout=DEADLINE_S))  # noqa: B023
            if not isinstance(answer, grpc.RpcError):
                check_session(stub, answer, [2, 0, 3, 5])


HOSTILE_SCENARIOS = {
    "nested": "[" * 100_000,
    "long-int": "name: x\nagents: " + "1" * 5000,
    "huge-hex-int": "name: x\nagents: 0x" + "f" * 5000,
    "bad-bool": "name: x\nobstacles: !!bool maybe",
    "many-vertices": "name: x\nobstacles: [{polygon: [" + "[0, 0], " * 30_000 + "]}]",
    "huge-arena": "name: x\narena: {size: 1e300}",
    "self-alias": "&a [*a]",
}


@pytest.mark.parametrize("text", HOSTILE_SCENARIOS.values(), ids=HOSTILE_SCENARIOS)
def test_hostile_inline_scenarios_are_invalid_arguments(text, stub):
    with pytest.raises(grpc.RpcError) as caught:
        stub.Reset(pb.ResetRequest(inline_scenario=text), timeout=DEADLINE_S)
    assert caught.value.code() == grpc.StatusCode.INVALID_ARGUMENT, caught.value.details()
    assert caught.value.details().startswith("inline_scenario: ")


def test_inline_scenarios_over_the_limit_are_resource_exhausted(make_server):
    stub = simulator_pb2_grpc.SimulatorServiceStub(grpc.insecure_channel(make_server().address))
    text = "name: x\ndescription: " + "x" * MAX_INLINE_SCENARIO_BYTES
    with pytest.raises(grpc.RpcError) as caught:
        stub.Reset(pb.ResetRequest(inline_scenario=text), timeout=DEADLINE_S)
    assert caught.value.code() == grpc.StatusCode.RESOURCE_EXHAUSTED
    assert caught.value.details().startswith("inline_scenario: ")


def test_random_resets_are_answered_properly(stub, clean):
    """Random ResetRequests; those accepted must then step and close like any session."""
    honest = Honest(stub)

    @fuzz(200)
    @given(request=reset_requests(), actions=st.lists(st.integers(1, 5), min_size=1, max_size=3))
    def check(request: pb.ResetRequest, actions: list[int]) -> None:
        answer = assert_proper(lambda: stub.Reset(request, timeout=DEADLINE_S))
        if not isinstance(answer, grpc.RpcError):
            check_session(stub, answer, actions)
        honest.step()

    check()
    assert_same(honest, clean)
