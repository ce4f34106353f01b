"""`SimulatorServicer`: the gRPC face of the session store; it only delegates.

Every refusal becomes a gRPC status at this boundary: `RequestError` keeps its code and
message, bytes that do not parse as the request message are refused INVALID_ARGUMENT,
anything unexpected is logged and answered with INTERNAL. No request can take the
server down. An open StreamSteps idle longer than the session idle timeout (no request
arrives, or the client does not read its responses) is cancelled by the store's sweep,
so a silent client cannot hold a worker thread forever.
"""

from __future__ import annotations

import logging
import threading
from collections.abc import Callable, Iterator, Mapping
from contextlib import contextmanager
from dataclasses import dataclass
from typing import Any

import grpc
from swarmnav.v1 import simulator_pb2 as pb
from swarmnav.v1 import simulator_pb2_grpc

from ..sim.config import WorldConfig
from ..sim.scenario import Scenario
from .requests import RequestError, invalid, reset_params
from .sessions import SessionStore
from .spec import Limits, get_spec_response, scenario_info

log = logging.getLogger(__name__)


def _serializer(message_type: type) -> Callable[[Any], bytes]:
    """Serializes a ``message_type`` message; passes bytes (an already serialized one) through."""
    serialize = message_type.SerializeToString

    def write(response: Any) -> bytes:
        return response if type(response) is bytes else serialize(response)

    return write


@dataclass(frozen=True)
class Undecodable:
    """What the deserializer hands on for bytes that are not a ``message_type`` message
    (gRPC would answer INTERNAL for a deserializer that raises)."""

    message_type: str
    reason: str

    def refusal(self) -> RequestError:
        return invalid(f"request: not a valid {self.message_type} message ({self.reason})")


def _deserializer(message_type: type) -> Callable[[bytes], Any]:
    """Parses a ``message_type`` message; `Undecodable` when the bytes do not parse."""
    parse = message_type.FromString
    name = message_type.DESCRIPTOR.full_name

    def read(data: bytes) -> Any:
        try:
            return parse(data)
        except Exception as exc:  # DecodeError; anything else a parser raises is the same fault
            return Undecodable(name, str(exc) or type(exc).__name__)

    return read


def _parsed(behaviour: Callable[..., Any], streaming: bool) -> Callable[..., Any]:
    """``behaviour`` behind a check that refuses `Undecodable` requests INVALID_ARGUMENT."""

    def checked_stream(requests: Iterator[Any]) -> Iterator[Any]:
        for request in requests:
            if isinstance(request, Undecodable):
                raise request.refusal()
            yield request

    def handle(request: Any, context: grpc.ServicerContext) -> Any:
        if streaming:
            return behaviour(checked_stream(request), context)
        if isinstance(request, Undecodable):
            context.abort(grpc.StatusCode.INVALID_ARGUMENT, request.refusal().message)
        return behaviour(request, context)

    return handle


def add_to_server(servicer: SimulatorServicer, server: grpc.Server) -> None:
    """Register ``servicer`` as the generated ``add_SimulatorServiceServicer_to_server``
    does, with serializers that also take pre-serialized responses (Step, StreamSteps)
    and deserializers whose parse failures are refused INVALID_ARGUMENT."""
    service = pb.DESCRIPTOR.services_by_name["SimulatorService"]
    kinds = {
        (False, False): grpc.unary_unary_rpc_method_handler,
        (True, True): grpc.stream_stream_rpc_method_handler,
    }
    handlers = {}
    for method in service.methods:
        request_type = getattr(pb, method.input_type.name)
        response_type = getattr(pb, method.output_type.name)
        kind = kinds[(method.client_streaming, method.server_streaming)]
        handlers[method.name] = kind(
            _parsed(getattr(servicer, method.name), method.client_streaming),
            request_deserializer=_deserializer(request_type),
            response_serializer=_serializer(response_type),
        )
    server.add_generic_rpc_handlers((grpc.method_handlers_generic_handler(service.full_name, handlers),))
    server.add_registered_method_handlers(service.full_name, handlers)


class SimulatorServicer(simulator_pb2_grpc.SimulatorServiceServicer):
    """swarmnav.v1.SimulatorService over a `SessionStore`.

    Args:
        store: the sessions.
        scenarios: the scenarios known by name.
        definitions: each scenario's YAML text, by name.
        default_config: the config Reset overrides apply to.
        limits: the limits Reset enforces and GetSpec reports.
        server_version: the version GetSpec reports.
        draining: once set, every new request or stream message is refused UNAVAILABLE.
        owner_of: the caller's owner label (`auth.owner_of`); a session is visible only to
            the owner that created it. Default: everyone is "" (no authentication).
    """

    def __init__(
        self,
        store: SessionStore,
        scenarios: Mapping[str, Scenario],
        definitions: Mapping[str, str],
        default_config: WorldConfig,
        limits: Limits,
        server_version: str,
        draining: threading.Event,
        owner_of: Callable[[grpc.ServicerContext], str] = lambda context: "",
    ) -> None:
        self._store = store
        self._scenarios = dict(scenarios)
        self._default_config = default_config
        self._limits = limits
        self._draining = draining
        self._owner_of = owner_of
        self._spec = get_spec_response(
            server_version, default_config, list(self._scenarios), limits
        )
        self._listing = pb.ListScenariosResponse(
            scenarios=[
                scenario_info(self._scenarios[name], definitions.get(name, ""))
                for name in sorted(self._scenarios)
            ]
        )

    def GetSpec(
        self, request: pb.GetSpecRequest, context: grpc.ServicerContext
    ) -> pb.GetSpecResponse:
        with self._refusals(context):
            return self._spec

    def ListScenarios(
        self, request: pb.ListScenariosRequest, context: grpc.ServicerContext
    ) -> pb.ListScenariosResponse:
        with self._refusals(context):
            return self._listing

    def Reset(self, request: pb.ResetRequest, context: grpc.ServicerContext) -> pb.ResetResponse:
        with self._refusals(context):
            params = reset_params(
                request, self._scenarios, self._default_config, self._limits
            )
            return self._store.reset(params, request.session_id, self._owner_of(context))

    def Step(self, request: pb.StepRequest, context: grpc.ServicerContext) -> bytes:
        """The serialized StepResponse: the session writes it directly (`add_to_server`)."""
        with self._refusals(context):
            return self._store.step_response(
                request.session_id, request.actions, self._owner_of(context)
            )

    def StreamSteps(
        self, request_iterator: Iterator[pb.StreamStepsRequest], context: grpc.ServicerContext
    ) -> Iterator[bytes]:
        """Serialized StreamStepsResponses, one per request."""
        with self._refusals(context), self._store.watch_stream(context.cancel) as watch:
            owner = self._owner_of(context)
            session_id: str | None = None
            for request in request_iterator:
                watch.busy()
                self._check_serving()
                if session_id is None:
                    session_id = request.session_id
                elif request.session_id != session_id:
                    raise invalid(
                        f"session_id: {request.session_id[:64]!r} differs from {session_id!r}, "
                        "the session this stream started with"
                    )
                response = self._store.step_response(session_id, request.actions, owner)
                watch.idle()  # from here until the next request; a stalled send counts as idle
                yield response

    def Close(self, request: pb.CloseRequest, context: grpc.ServicerContext) -> pb.CloseResponse:
        with self._refusals(context):
            self._store.close(request.session_id, self._owner_of(context))
            return pb.CloseResponse()

    def _check_serving(self) -> None:
        if self._draining.is_set():
            raise RequestError(grpc.StatusCode.UNAVAILABLE, "server is shutting down")

    @contextmanager
    def _refusals(self, context: grpc.ServicerContext) -> Iterator[None]:
        """Refuse a draining server's requests; turn every exception into a status."""
        try:
            self._check_serving()
            yield
        except RequestError as exc:
            context.abort(exc.code, exc.message)
        except grpc.RpcError:
            if context.is_active():
                raise
            # The client went away while the stream waited for its next request.
        except Exception as exc:
            log.exception("unexpected error while serving a request")
            context.abort(grpc.StatusCode.INTERNAL, f"internal error: {type(exc).__name__}: {exc}")
