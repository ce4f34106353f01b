"""`Client`: one simulator session over gRPC, in the shape of ``mlagents_envs``.

>>> with Client("127.0.0.1:50051") as env:                      # doctest: +SKIP
...     env.reset(scenario="basic", agent_count=80, seed=0)
...     decision, terminal = env.get_steps()
...     env.set_actions(np.zeros(len(decision), dtype=np.int32))  # a0 = navigate
...     env.step()
...     decision, terminal = env.get_steps()

In velocity mode (``config={"action_mode": "velocity"}``) the actions are float [A, 2],
one (vx, vy) per agent in world units per step (``behavior_spec.max_speed`` at most).
"""

from __future__ import annotations

import functools
import os
import queue
import sys
import threading
import time
from collections.abc import Callable, Mapping
from types import TracebackType
from typing import Any, TypeVar

import grpc
import numpy as np

from .credentials import auth_metadata, open_channel, resolve_client_token
from .errors import NotFoundError, SwarmnavError, error_from_rpc
from .steps import (
    BehaviorSpec,
    DecisionSteps,
    ScenarioInfo,
    ServerSpec,
    StepBatch,
    TerminalSteps,
    batch_from_proto,
    behavior_spec_from_proto,
    fill_message,
    scenario_from_proto,
    server_spec_from_proto,
)
from .tensors import WIRE_TYPES
from .v1 import simulator_pb2 as pb
from .v1 import simulator_pb2_grpc, tensor_pb2

Response = TypeVar("Response")

OBSERVATION_DTYPES: dict[str, int] = {
    "float32": tensor_pb2.DATA_TYPE_FLOAT32,
    "float16": tensor_pb2.DATA_TYPE_FLOAT16,
    "uint8": tensor_pb2.DATA_TYPE_UINT8,
}
_LITTLE_ENDIAN = sys.byteorder == "little"
_MAX_BACKOFF_S = 5.0
_END_OF_STREAM = None


class Client:
    """A session of W worlds × N agents on a swarmnav server.

    Args:
        target: ``host:port`` of the server.
        timeout: Deadline in seconds of each call (each step when streaming); None for
            no deadline.
        retries: How often a call refused with UNAVAILABLE is tried again, with
            exponential backoff. Step is never retried (the server may have applied it).
        backoff: Seconds before the first retry; doubled after each.
        streaming: Step over one StreamSteps stream instead of unary Step calls.
        token: The server's shared token, sent with every call as ``authorization:
            Bearer <token>``.
        token_file: A file holding the token instead (one line). With neither, env
            ``SWARMNAV_TOKEN_FILE``, then env ``SWARMNAV_TOKEN``, else no token (see
            `swarmnav.credentials`).
        tls_ca: Talk TLS, trusting the PEM CA certificate(s) in this file; None = plaintext.
        tls_server_name: The name the server's certificate must hold, when it is not the
            host of ``target`` (e.g. a test certificate for ``localhost``).

    A call the server refuses raises a :class:`~swarmnav.errors.SwarmnavError` subclass
    with the server's message; a mistake seen before sending raises ``ValueError`` or
    ``TypeError`` and sends nothing. Step arrays are read-only views of the response.
    """

    def __init__(
        self,
        target: str = "127.0.0.1:50051",
        *,
        timeout: float | None = 10.0,
        retries: int = 3,
        backoff: float = 0.1,
        streaming: bool = False,
        token: str | None = None,
        token_file: str | os.PathLike[str] | None = None,
        tls_ca: str | os.PathLike[str] | None = None,
        tls_server_name: str | None = None,
    ) -> None:
        if timeout is not None and not timeout > 0:
            raise ValueError(f"timeout: must be > 0 seconds or None, got {timeout!r}")
        _check_int("retries", retries, 0, 100)
        if not backoff >= 0:
            raise ValueError(f"backoff: must be >= 0 seconds, got {backoff!r}")
        self.target = target
        self.timeout = timeout
        self.retries = retries
        self.backoff = backoff
        self.streaming = streaming
        reconnect_ms = max(1, int(backoff * 500))
        # Only in the metadata: no attribute, repr or message holds the token.
        self._metadata = auth_metadata(resolve_client_token(token, token_file))
        self.tls = tls_ca is not None
        self._channel = open_channel(
            target,
            tls_ca=tls_ca,
            tls_server_name=tls_server_name,
            options=[
                ("grpc.max_receive_message_length", -1),
                ("grpc.max_send_message_length", -1),
                ("grpc.initial_reconnect_backoff_ms", reconnect_ms),
                ("grpc.max_reconnect_backoff_ms", max(reconnect_ms, int(_MAX_BACKOFF_S * 1000))),
                # A connection of its own (gRPC shares one between equal channels by
                # default), so the clients of one process spread over the processes of a
                # `swarmnav-server --processes K`.
                ("grpc.use_local_subchannel_pool", 1),
            ],
        )
        self._stub = simulator_pb2_grpc.SimulatorServiceStub(self._channel)
        self._spec: ServerSpec | None = None
        self._session_id = ""
        self._behavior_spec: BehaviorSpec | None = None
        self._batch: StepBatch | None = None
        self._actions: np.ndarray | None = None
        self._actions_owned = False
        self._in_flight: Callable[[], pb.StepResponse] | None = None
        self._stream: _StepStream | None = None
        self._closed = False

    # --- server ---------------------------------------------------------------------

    @property
    def spec(self) -> ServerSpec:
        """Protocol version, default behaviour spec, scenario names and limits."""
        if self._spec is None:
            response = self._call(self._stub.GetSpec, pb.GetSpecRequest())
            self._spec = server_spec_from_proto(response)
        return self._spec

    def list_scenarios(self) -> list[ScenarioInfo]:
        """The scenarios the server knows, sorted by name."""
        response = self._call(self._stub.ListScenarios, pb.ListScenariosRequest())
        return [scenario_from_proto(s) for s in response.scenarios]

    # --- session --------------------------------------------------------------------

    @property
    def session_id(self) -> str:
        """The server's id of this client's session; empty before the first reset."""
        return self._session_id

    @property
    def behavior_spec(self) -> BehaviorSpec:
        """Observation layout and action names of this session."""
        self._require_session()
        assert self._behavior_spec is not None
        return self._behavior_spec

    def reset(
        self,
        scenario: str | None = None,
        *,
        agent_count: int = 0,
        world_count: int = 1,
        seed: int = 0,
        config: Mapping[str, Any] | None = None,
        observation_dtype: str = "float32",
        inline_scenario: str | None = None,
        arena_size: float | None = None,
    ) -> None:
        """Create the session, or re-initialise it with these parameters.

        Args:
            scenario: A name from :meth:`list_scenarios`; "basic" when neither this
                nor ``inline_scenario`` is given.
            agent_count: N, agents per world; 0 = the scenario's default.
            world_count: W, independent worlds stepped together.
            seed: Fixes every random draw of the session, in [0, 2**32).
            config: World config overrides by field name of ``swarmnav.v1.WorldConfig``,
                e.g. ``{"ray_range": 20.0, "turn_unit": "radians", "rewards": {...}}``.
            observation_dtype: "float32", "float16" or "uint8" (quantised; decoded
                back to float32).
            inline_scenario: A scenario document (YAML or JSON text) instead of a name.
            arena_size: Side of the square arena; None = the scenario's.
        """
        request = _reset_request(
            scenario, agent_count, world_count, seed, config, observation_dtype,
            inline_scenario, arena_size,
        )
        self._check_open()
        self._end_step()
        request.session_id = self._session_id
        try:
            response = self._call(self._stub.Reset, request)
        except NotFoundError:
            self._forget_session()  # expired or closed on the server; reset() starts anew
            raise
        self._session_id = response.session_id
        self._behavior_spec = behavior_spec_from_proto(response.behavior_spec)
        self._batch = batch_from_proto(response.batch)

    def get_steps(self) -> tuple[DecisionSteps, TerminalSteps]:
        """The agents that must act now and those whose trial just ended."""
        batch = self._last_batch()
        return batch.decision, batch.terminal

    @property
    def trials(self) -> np.ndarray:
        """``TRIAL_DTYPE`` records of the trials that ended in the last step."""
        return self._last_batch().trials

    @property
    def seen_agent_counts(self) -> np.ndarray:
        """int32 [A]: how many distinct agents each agent's rays hit now."""
        return self._last_batch().seen_agent_counts

    @property
    def step_index(self) -> int:
        """Steps taken since the last reset."""
        return self._last_batch().step_index

    # --- actions and steps ----------------------------------------------------------

    def set_actions(self, actions: Any) -> None:
        """Set one action per agent, in the order of the last DecisionSteps: an action
        index each, or, in velocity mode, a velocity (vx, vy) each (float ``[A, 2]``).

        Raises:
            TypeError: ``actions`` is not integral (not numeric in velocity mode).
            ValueError: the shape is not ``(A,)`` (or ``(A, 1)``) or a value is not an
                action index of the behaviour spec (``[0, action_count)``); in velocity
                mode, the shape is not ``(A, 2)`` or a value is not finite.
        """
        decision = self._last_batch().decision
        spec = self.behavior_spec
        if spec.continuous_size:
            self._actions = _check_velocities(actions, len(decision), spec.continuous_size)
        else:
            self._actions = _check_actions(actions, len(decision), spec.action_count)
        self._actions_owned = False

    def set_action_for_agent(self, agent_id: int, action: Any) -> None:
        """Set the action of one agent of the last DecisionSteps (an index, or in
        velocity mode a (vx, vy) pair)."""
        decision = self._last_batch().decision
        index = decision.agent_id_to_index.get(agent_id)
        if index is None:
            raise ValueError(f"agent_id: {agent_id!r} is not in the last DecisionSteps")
        spec = self.behavior_spec
        if spec.continuous_size:
            action = _check_velocities(np.asarray(action)[None], 1, spec.continuous_size, "action")[0]
        else:
            _check_int("action", action, 0, spec.action_count - 1)
        if self._actions is None or not self._actions_owned:
            base = self._default_actions(decision) if self._actions is None else self._actions
            self._actions = np.array(base, dtype="<f4" if spec.continuous_size else np.int32)
            self._actions_owned = True
        self._actions[index] = action

    def send(self, actions: Any = None) -> None:
        """Start a step with ``actions`` (or those set, or the defaults); do not wait.

        Agents without an action set take their first allowed one: a0 (navigate)
        unless the session masks it. Call :meth:`recv` for the result. When streaming,
        the request is on its way as this returns, so the caller can compute while the
        server steps; a unary Step is made by :meth:`recv`.
        """
        if actions is not None:
            self.set_actions(actions)
        batch = self._last_batch()
        array = self._actions if self._actions is not None else self._default_actions(batch.decision)
        self._actions = None
        request = _step_request(self._session_id, array, streaming=self.streaming)
        if self.streaming:
            if self._stream is None:
                self._stream = _StepStream(self._stub, self.timeout, self._metadata)
            self._in_flight = self._stream.send(request)
        else:  # sent by recv: a blocking call costs far less in grpcio than a future
            self._in_flight = functools.partial(
                self._stub.Step, request, timeout=self.timeout, metadata=self._metadata
            )

    def recv(self) -> tuple[DecisionSteps, TerminalSteps]:
        """Wait for the step :meth:`send` started; returns :meth:`get_steps`."""
        if self._in_flight is None:
            raise RuntimeError("recv: no step in flight; call send() first")
        wait, self._in_flight = self._in_flight, None
        try:
            response = wait()
        except grpc.RpcError as error:
            self._end_stream()
            failure = _explained(error_from_rpc(error), self.tls)
            if isinstance(failure, NotFoundError):
                self._forget_session()  # expired or closed on the server
            raise failure from error
        self._batch = batch_from_proto(response.batch)
        return self._batch.decision, self._batch.terminal

    def step(self) -> tuple[DecisionSteps, TerminalSteps]:
        """Apply the actions set (or the defaults) and advance one step: send + recv."""
        self.send()
        return self.recv()

    # --- lifetime -------------------------------------------------------------------

    def close(self) -> None:
        """End the session (Close rpc) and the channel; safe to call twice."""
        if self._closed:
            return
        try:
            self._end_step()
            if self._session_id:
                try:
                    self._call(self._stub.Close, pb.CloseRequest(session_id=self._session_id))
                except NotFoundError:
                    pass  # already gone on the server (idle timeout)
        finally:
            self._forget_session()
            self._closed = True
            self._channel.close()

    def __enter__(self) -> Client:
        return self

    def __exit__(
        self,
        kind: type[BaseException] | None,
        value: BaseException | None,
        traceback: TracebackType | None,
    ) -> None:
        try:
            self.close()
        except SwarmnavError:
            if kind is None:
                raise  # do not hide the exception that ended the block

    def __repr__(self) -> str:
        return f"Client({self.target!r}, session_id={self._session_id!r})"

    # --- internals ------------------------------------------------------------------

    def _call(self, rpc: Callable[..., Response], request: Any) -> Response:
        """A unary call with the deadline, retried with backoff on UNAVAILABLE only."""
        self._check_open()
        attempt = 0
        while True:
            try:
                return rpc(request, timeout=self.timeout, metadata=self._metadata)
            except grpc.RpcError as error:
                if error.code() != grpc.StatusCode.UNAVAILABLE or attempt >= self.retries:
                    raise _explained(error_from_rpc(error), self.tls) from error
            time.sleep(min(self.backoff * 2**attempt, _MAX_BACKOFF_S))
            attempt += 1

    def _default_actions(self, decision: DecisionSteps) -> np.ndarray:
        """`default_actions`, or in velocity mode zero velocities (every agent stays)."""
        size = self.behavior_spec.continuous_size
        return np.zeros((len(decision), size), "<f4") if size else default_actions(decision)

    def _check_open(self) -> None:
        if self._closed:
            raise RuntimeError("the client is closed")

    def _require_session(self) -> None:
        self._check_open()
        if not self._session_id:
            raise RuntimeError("no session: call reset() first")

    def _last_batch(self) -> StepBatch:
        self._require_session()
        if self._in_flight is not None:
            raise RuntimeError("a step is in flight: call recv() first")
        assert self._batch is not None
        return self._batch

    def _end_step(self) -> None:
        """Drop a step in flight and the stream (before reset and close)."""
        self._in_flight = None
        self._actions = None
        self._end_stream()

    def _end_stream(self) -> None:
        if self._stream is not None:
            self._stream.close()
            self._stream = None

    def _forget_session(self) -> None:
        self._session_id = ""
        self._behavior_spec = None
        self._batch = None


class _StepStream:
    """One StreamSteps call, read on the caller's thread (no hand-off to a reader thread:
    a thread switch per step costs more than the step's own work on a busy machine).

    Requests go through a queue that grpc's request thread drains, so :meth:`send`
    returns at once. Each wait has a deadline: a watchdog thread, started with the
    stream when it has a timeout, wakes a few times per timeout and cancels the call
    once a wait has run past it (so a deadline fires up to an eighth of it late).
    """

    def __init__(
        self,
        stub: simulator_pb2_grpc.SimulatorServiceStub,
        timeout: float | None,
        metadata: tuple[tuple[str, str], ...] = (),
    ):
        self._timeout = timeout
        self._requests: queue.SimpleQueue[pb.StreamStepsRequest | None] = queue.SimpleQueue()
        self._call = stub.StreamSteps(iter(self._requests.get, _END_OF_STREAM), metadata=metadata)
        self._lock = threading.Lock()
        self._deadline: float | None = None  # of the wait in progress
        self._expired = False
        self._stop = threading.Event()
        self._watchdog: threading.Thread | None = None
        if timeout is not None:
            self._watchdog = threading.Thread(target=self._watch, name="swarmnav-stream", daemon=True)
            self._watchdog.start()

    def _watch(self) -> None:
        assert self._timeout is not None
        period = min(max(self._timeout / 8, 1e-4), 0.25)
        while not self._stop.wait(period):
            with self._lock:
                if self._deadline is not None and time.monotonic() > self._deadline:
                    self._expired = True
                    self._call.cancel()
                    return

    def send(self, request: pb.StreamStepsRequest) -> Callable[[], pb.StreamStepsResponse]:
        self._requests.put(request)
        return self._receive

    def _receive(self) -> pb.StreamStepsResponse:
        if self._timeout is not None:
            with self._lock:
                self._deadline = time.monotonic() + self._timeout
        try:
            item = next(self._call)
        except StopIteration:
            raise _Ended() from None
        except grpc.RpcError:
            if self._expired:
                raise _Deadline() from None
            raise
        finally:
            with self._lock:
                self._deadline = None
        if self._expired:  # the answer came as the watchdog cancelled the call
            raise _Deadline()
        return item

    def close(self) -> None:
        self._requests.put(_END_OF_STREAM)
        if self._timeout is not None:
            with self._lock:
                self._deadline = time.monotonic() + self._timeout
        try:
            for _ in self._call:  # a response still in flight, then the end of the stream
                pass
        except grpc.RpcError:
            pass
        self._stop.set()


class _Ended(grpc.RpcError):
    """The server ended a stream without answering a step."""

    def code(self) -> grpc.StatusCode:
        return grpc.StatusCode.UNKNOWN

    def details(self) -> str:
        return "the StreamSteps stream ended without a response"


class _Deadline(grpc.RpcError):
    """A streamed step that did not answer within the client's timeout."""

    def code(self) -> grpc.StatusCode:
        return grpc.StatusCode.DEADLINE_EXCEEDED

    def details(self) -> str:
        return "no StreamSteps response within the client's timeout"


def _explained(failure: SwarmnavError, tls: bool) -> SwarmnavError:
    """``failure`` with a hint when an UNAVAILABLE looks like a TLS mismatch."""
    if failure.code != grpc.StatusCode.UNAVAILABLE:
        return failure
    details = failure.details
    if tls and any(s in details for s in ("handshake", "CERTIFICATE_VERIFY", "Hostname Verification")):
        hint = (
            "TLS failed: does tls_ca hold the CA that signed the server's certificate, and does "
            "that certificate name the address's host (else set tls_server_name)? Does the "
            "server speak TLS (--tls-cert)?"
        )
    elif not tls and "Socket closed" in details:
        hint = "if the server speaks TLS (--tls-cert), connect with tls_ca"
    else:
        return failure
    return type(failure)(failure.code, f"{details} [{hint}]")


# --- requests (pure functions) --------------------------------------------------------


def default_actions(decision: DecisionSteps) -> np.ndarray:
    """int32 [A]: each agent's first allowed action (a0 unless masked)."""
    return np.argmax(decision.action_mask, axis=1).astype(np.int32)


def _check_int(name: str, value: Any, low: int, high: int) -> int:
    if isinstance(value, bool) or not isinstance(value, int | np.integer):
        raise TypeError(f"{name}: expected an integer, got {value!r}")
    if not low <= value <= high:
        raise ValueError(f"{name}: must be in [{low}, {high}], got {value}")
    return int(value)


def _observation_dtype(value: Any) -> int:
    try:
        name = np.dtype(value).name
    except TypeError:
        name = ""
    if name not in OBSERVATION_DTYPES:
        raise ValueError(
            f"observation_dtype: expected one of {list(OBSERVATION_DTYPES)}, got {value!r}"
        )
    return OBSERVATION_DTYPES[name]


def _check_actions(actions: Any, count: int, action_count: int) -> np.ndarray:
    """``actions`` as an integer array [count] in [0, action_count), coerced like ``ActionTuple``."""
    array = np.asarray(actions)
    kind = array.dtype.kind
    if kind == "f":
        if not np.all(np.mod(array, 1) == 0):
            raise TypeError("actions: expected integer action indices, got fractional values")
        array = array.astype(np.int32)
    elif kind not in "iu":
        raise TypeError(f"actions: expected an integer array, got dtype {array.dtype}")
    if array.ndim == 2 and array.shape[1] == 1:
        array = array[:, 0]
    if array.shape != (count,):
        raise ValueError(
            f"actions: expected shape ({count},), one action per agent of the last "
            f"DecisionSteps, got {array.shape}"
        )
    if array.dtype not in WIRE_TYPES or not _LITTLE_ENDIAN:
        array = array.astype("<i4")  # int16, uint32, ... or a big-endian host
    # One pass: as unsigned, a negative index is huge.
    if count and array.view(f"u{array.dtype.itemsize}").max() >= action_count:
        bad = int(np.flatnonzero((array < 0) | (array >= action_count))[0])
        raise ValueError(
            f"actions[{bad}]: {array[bad]} is not an action index in [0, {action_count})"
        )
    return array


def _check_velocities(actions: Any, count: int, size: int, name: str = "actions") -> np.ndarray:
    """``actions`` as little-endian float32 [count, size], every value finite."""
    array = np.asarray(actions)
    if array.dtype.kind not in "iuf":
        raise TypeError(f"{name}: expected velocities, a number array, got dtype {array.dtype}")
    if array.shape != (count, size):
        raise ValueError(
            f"{name}: expected shape ({count}, {size}), one (vx, vy) per agent of the last "
            f"DecisionSteps, got {array.shape}"
        )
    array = array.astype("<f4")
    finite = np.isfinite(array).all(axis=1)
    if not finite.all():
        bad = int(np.flatnonzero(~finite)[0])
        raise ValueError(f"{name}[{bad}]: {array[bad].tolist()} is not finite")
    return array


def _step_request(
    session_id: str, actions: np.ndarray, *, streaming: bool
) -> pb.StepRequest | pb.StreamStepsRequest:
    """The request with the action Tensor filled in place (no intermediate message).

    ``actions`` comes from :func:`_check_actions` (a little-endian wire dtype, [A]: field
    ``actions``) or :func:`_check_velocities` (float32 [A, 2]: field ``velocities``).
    """
    request = pb.StreamStepsRequest() if streaming else pb.StepRequest()
    request.session_id = session_id
    tensor = request.actions.velocities if actions.ndim == 2 else request.actions.actions
    tensor.dtype = WIRE_TYPES[actions.dtype.newbyteorder("=")]
    tensor.shape.extend(actions.shape)
    tensor.data = actions.tobytes()
    return request


def _reset_request(
    scenario: str | None,
    agent_count: int,
    world_count: int,
    seed: int,
    config: Mapping[str, Any] | None,
    observation_dtype: str,
    inline_scenario: str | None,
    arena_size: float | None,
) -> pb.ResetRequest:
    request = pb.ResetRequest(
        agent_count=_check_int("agent_count", agent_count, 0, 2**32 - 1),
        world_count=_check_int("world_count", world_count, 1, 2**32 - 1),
        seed=_check_int("seed", seed, 0, 2**32 - 1),
    )
    if scenario is not None and inline_scenario is not None:
        raise ValueError("scenario, inline_scenario: give one, not both")
    if inline_scenario is not None:
        if not isinstance(inline_scenario, str):
            raise TypeError(f"inline_scenario: expected a str, got {inline_scenario!r}")
        request.inline_scenario = inline_scenario
    else:
        if scenario is not None and not isinstance(scenario, str):
            raise TypeError(f"scenario: expected a str, got {scenario!r}")
        request.scenario_name = scenario or "basic"
    request.observation_dtype = _observation_dtype(observation_dtype)
    if arena_size is not None:
        if isinstance(arena_size, bool) or not isinstance(arena_size, int | float | np.number):
            raise TypeError(f"arena_size: expected a number, got {arena_size!r}")
        if not np.isfinite(arena_size) or arena_size <= 0:
            raise ValueError(f"arena_size: must be a finite number > 0, got {arena_size!r}")
        request.arena_size = float(arena_size)
    if config is not None:
        fill_message(request.config, config, "config")
    return request
