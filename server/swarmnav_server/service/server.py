"""`SimulatorServer`: the grpc.Server with the simulator, health and reflection services.

Shutdown is graceful: health turns NOT_SERVING first, new requests and new stream
messages are refused UNAVAILABLE, steps in flight finish and are delivered, and only
after ``shutdown_grace_seconds`` are calls still open (idle streams) cancelled.

Security, both optional: with ``ServerOptions.tokens`` every rpc but the health service
needs a shared token (`auth`), and each session belongs to the token that created it;
with ``tls_cert`` and ``tls_key`` the port speaks TLS only. The browser viewer
(`swarmnav_server.viewer`) reads `SimulatorServer.sessions`; ``swarmnav-server`` wires it
(`swarmnav_server.cli.server`): the service does not know of it.
"""

from __future__ import annotations

import ipaddress
import logging
import ssl
import threading
from collections.abc import Mapping
from concurrent import futures
from dataclasses import dataclass, field
from importlib import metadata
from pathlib import Path

import grpc
from grpc_health.v1 import health, health_pb2, health_pb2_grpc
from grpc_reflection.v1alpha import reflection
from swarmnav.credentials import read_pem
from swarmnav.v1 import simulator_pb2

from ..sim.config import WorldConfig
from ..sim.scenario import Scenario, builtin_scenarios
from ..sim.warmup import warm_up_kernels
from .auth import AuthInterceptor, Tokens, owner_of
from .servicer import SimulatorServicer, add_to_server
from .sessions import SessionStore
from .spec import Limits

log = logging.getLogger(__name__)

SERVICE_NAME = simulator_pb2.DESCRIPTOR.services_by_name["SimulatorService"].full_name


@dataclass(frozen=True)
class ServerOptions:
    """What `swarmnav-server` takes on its command line."""

    host: str = "127.0.0.1"
    port: int = 50051  # 0: any free port
    max_sessions: int = 64
    max_agents_per_session: int = 10_000
    max_worlds_per_session: int = 64
    max_message_bytes: int = 64 << 20
    session_idle_timeout_seconds: float = 600.0
    worker_threads: int = 80  # each open StreamSteps holds one; more streams wait for one
    shutdown_grace_seconds: float = 5.0
    #: The accepted tokens (`auth.load_tokens`); None = no authentication.
    tokens: Tokens | None = field(default=None, compare=False)
    tls_cert: str | None = None  # PEM certificate chain; with tls_key, the port speaks TLS only
    tls_key: str | None = None  # PEM private key of tls_cert
    #: Bind with SO_REUSEPORT, sharing the port with the other processes of a
    #: `ServerGroup`; off, a port already in use is refused.
    share_port: bool = False

    @property
    def limits(self) -> Limits:
        return Limits(
            max_sessions=self.max_sessions,
            max_agents_per_session=self.max_agents_per_session,
            max_worlds_per_session=self.max_worlds_per_session,
            max_message_bytes=self.max_message_bytes,
            session_idle_timeout_seconds=self.session_idle_timeout_seconds,
        )


def server_version() -> str:
    try:
        return metadata.version("swarmnav")
    except metadata.PackageNotFoundError:
        return "0+unknown"


def host_port(host: str, port: int) -> str:
    return f"[{host}]:{port}" if ":" in host else f"{host}:{port}"


def is_loopback(host: str) -> bool:
    """Whether binding ``host`` keeps the server on this machine: ``localhost`` or an IP
    literal in 127.0.0.0/8 or ::1. Anything else (0.0.0.0, ::, a LAN address, another
    name) may be reachable from the network."""
    host = host.strip().strip("[]").lower()
    if host == "localhost":
        return True
    try:
        return ipaddress.ip_address(host).is_loopback
    except ValueError:
        return False


def server_credentials(cert: str | None, key: str | None) -> grpc.ServerCredentials | None:
    """TLS credentials from a PEM certificate chain and its key (None when neither is given).

    Raises:
        ValueError: only one given, a file that cannot be read or is not PEM, or a key
            that does not match the certificate.
    """
    if cert is None and key is None:
        return None
    if cert is None or key is None:
        raise ValueError("--tls-cert and --tls-key: give both, or neither")
    cert_pem = read_pem(cert, "--tls-cert", "CERTIFICATE")
    key_pem = read_pem(key, "--tls-key", "PRIVATE KEY")
    try:  # a clear error now rather than failed handshakes later
        ssl.create_default_context(ssl.Purpose.CLIENT_AUTH).load_cert_chain(cert, key)
    except ssl.SSLError as exc:
        raise ValueError(
            f"--tls-cert {cert}, --tls-key {key}: not a certificate chain and its private key "
            f"({exc.reason or exc})"
        ) from None
    return grpc.ssl_server_credentials([(key_pem, cert_pem)])


def scenario_definitions(scenarios: Mapping[str, Scenario]) -> dict[str, str]:
    """Each scenario's file text, by name ("" for one that came from no file)."""
    texts = {}
    for name, scenario in scenarios.items():
        path = Path(scenario.source)
        texts[name] = path.read_text(encoding="utf-8") if path.is_file() else ""
    return texts


class SimulatorServer:
    """A swarmnav gRPC server; `start` binds and serves, `stop` shuts down gracefully.

    Example:
        >>> server = SimulatorServer(ServerOptions(port=0)).start()  # doctest: +SKIP
        >>> server.address  # doctest: +SKIP
        '127.0.0.1:40123'
        >>> server.stop()  # doctest: +SKIP

    Args:
        options: address, limits and threads.
        scenarios: the scenarios known by name (default: `builtin_scenarios()`).
        default_config: the config Reset overrides apply to (default: the paper's).
    """

    def __init__(
        self,
        options: ServerOptions,
        scenarios: Mapping[str, Scenario] | None = None,
        default_config: WorldConfig | None = None,
    ) -> None:
        self.options = options
        self._credentials = server_credentials(options.tls_cert, options.tls_key)
        scenarios = builtin_scenarios() if scenarios is None else scenarios
        self.sessions = SessionStore(options.max_sessions, options.session_idle_timeout_seconds)
        self.draining = threading.Event()
        self._health_pool = futures.ThreadPoolExecutor(max_workers=1, thread_name_prefix="swarmnav-health")
        self.health = health.HealthServicer(
            experimental_non_blocking=True, experimental_thread_pool=self._health_pool
        )
        servicer = SimulatorServicer(
            self.sessions, scenarios, scenario_definitions(scenarios),
            default_config or WorldConfig(), options.limits, server_version(), self.draining,
            owner_of=owner_of(options.tokens),
        )  # fmt: skip
        self._grpc = grpc.server(
            futures.ThreadPoolExecutor(
                max_workers=options.worker_threads, thread_name_prefix="swarmnav-rpc"
            ),
            interceptors=[AuthInterceptor(options.tokens)] if options.tokens is not None else [],
            options=[
                ("grpc.max_receive_message_length", options.max_message_bytes),
                ("grpc.max_send_message_length", options.max_message_bytes),
                ("grpc.so_reuseport", int(options.share_port)),
            ],
        )
        add_to_server(servicer, self._grpc)
        health_pb2_grpc.add_HealthServicer_to_server(self.health, self._grpc)
        reflection.enable_server_reflection(
            (SERVICE_NAME, health.SERVICE_NAME, reflection.SERVICE_NAME), self._grpc
        )
        self.port = 0
        self._stopped = threading.Event()

    @property
    def address(self) -> str:
        """``HOST:PORT`` as bound (``[HOST]:PORT`` for an IPv6 host)."""
        return host_port(self.options.host, self.port)

    def start(self) -> SimulatorServer:
        """Bind (a free port when ``options.port`` is 0), warm the kernels, serve, report SERVING.

        The simulator's kernels are compiled (or loaded from numba's cache) before the
        port serves, so the first ``Reset`` is as fast as any other (`warm_up_kernels`).

        Raises:
            RuntimeError: the address cannot be bound.
        """
        target = host_port(self.options.host, self.options.port)
        if self._credentials is None:
            self.port = self._grpc.add_insecure_port(target)
        else:
            self.port = self._grpc.add_secure_port(target, self._credentials)
        if not self.port:
            raise RuntimeError(f"cannot bind {target}")
        log.info("simulator kernels ready in %.1f s", warm_up_kernels())
        self._grpc.start()
        self.sessions.start_reaper()
        for name in ("", SERVICE_NAME):
            self.health.set(name, health_pb2.HealthCheckResponse.SERVING)
        log.info(
            "serving %s on %s (%s, %s)", SERVICE_NAME, self.address,
            "TLS" if self._credentials is not None else "plaintext",
            f"{self.options.tokens!r} required" if self.options.tokens is not None else "no token",
        )  # fmt: skip
        return self

    def stop(self, grace: float | None = None) -> None:
        """Graceful shutdown: NOT_SERVING, refuse new work, let in-flight calls finish."""
        if self._stopped.is_set():
            return
        self._stopped.set()
        # Refuse new work before telling anyone: a client that saw NOT_SERVING and sends
        # one more message must be refused, not served.
        self.draining.set()
        self.health.enter_graceful_shutdown()
        wait = self.options.shutdown_grace_seconds if grace is None else grace
        self._grpc.stop(wait).wait()
        self.sessions.stop_reaper()
        self._health_pool.shutdown(wait=False)
        log.info("stopped")

    def __enter__(self) -> SimulatorServer:
        return self.start()

    def __exit__(self, *exc: object) -> None:
        self.stop()
