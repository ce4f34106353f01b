"""`swarmnav-server`: serve the simulator over gRPC until SIGTERM or SIGINT.

When ready it prints one line, ``swarmnav-server listening on HOST:PORT``, to stdout
(``--port 0`` picks a free port); logs go to stderr. On SIGTERM or SIGINT it shuts down
gracefully (see `swarmnav_server.service.server`) and exits 0.

Security: ``--token-file`` (else env SWARMNAV_TOKEN_FILE, else env SWARMNAV_TOKEN) makes
every rpc but the health service require ``authorization: Bearer <token>``;
``--tls-cert``/``--tls-key`` serve TLS. Bound to anything but a loopback address without a
token, the server warns on stderr that it is open to the network.

``--processes K`` runs K server processes on the one port (`ServerGroup`): the kernel
spreads connections over them, each keeps its own sessions and limits.

``--viewer-port PORT`` (off by default) also serves the read-only browser viewer on
``--host``:PORT, behind the same token and certificate; once ready it prints a second
line, ``swarmnav-server viewer on URL``. The wiring is here (`ViewedServer`): the service
does not import the viewer, and the viewer reads the sessions through its own protocol
(`swarmnav_server.viewer.protocol`), which the service's session store satisfies.
"""

from __future__ import annotations

import argparse
import logging
import os
import sys
from collections.abc import Mapping

from swarmnav.cli_args import listen_port, positive_float, positive_int

from ..service.auth import load_tokens
from ..service.server import ServerOptions, SimulatorServer, host_port, is_loopback
from ..service.server_group import ServerGroup
from ..service.shutdown_signals import ShutdownSignals
from ..sim.config import WorldConfig
from ..sim.scenario import Scenario
from ..viewer.http import ViewerServer

DEFAULTS = ServerOptions()
LOG_FORMAT = "%(asctime)s %(levelname)s %(name)s: %(message)s"


def parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="swarmnav-server", description=__doc__.splitlines()[0])
    p.add_argument("--host", default=DEFAULTS.host, help="address to bind (default %(default)s)")
    p.add_argument("--port", type=listen_port, default=DEFAULTS.port, help="0 = any free port, printed")
    p.add_argument("--max-sessions", type=positive_int, default=DEFAULTS.max_sessions,
                   help="sessions open at once (default %(default)s)")
    p.add_argument("--max-agents-per-session", type=positive_int,
                   default=DEFAULTS.max_agents_per_session,
                   help="world_count x agent_count of one session (default %(default)s)")
    p.add_argument("--max-worlds-per-session", type=positive_int,
                   default=DEFAULTS.max_worlds_per_session,
                   help="worlds of one session (default %(default)s)")
    p.add_argument("--max-message-bytes", type=positive_int, default=DEFAULTS.max_message_bytes,
                   help="largest request or response (default %(default)s)")
    p.add_argument("--session-idle-timeout-seconds", type=positive_float,
                   default=DEFAULTS.session_idle_timeout_seconds,
                   help="an unused session is closed after this long (default %(default)s)")
    p.add_argument("--processes", type=positive_int, default=1,
                   help="server processes sharing the port, each with its own sessions and "
                   "limits; more than 1 lets a server use more than one core (default %(default)s)")
    p.add_argument("--worker-threads", type=positive_int, default=DEFAULTS.worker_threads,
                   help="rpc threads; each open stream holds one (default %(default)s)")
    p.add_argument("--shutdown-grace-seconds", type=positive_float,
                   default=DEFAULTS.shutdown_grace_seconds,
                   help="on SIGTERM/SIGINT, how long open calls may finish (default %(default)s)")
    p.add_argument("--token-file", metavar="PATH",
                   help="require a token: one per line, each accepted; a session belongs to its "
                   "token (default: env SWARMNAV_TOKEN_FILE, else env SWARMNAV_TOKEN, else none)")
    p.add_argument("--tls-cert", metavar="PATH", help="serve TLS with this PEM certificate chain")
    p.add_argument("--tls-key", metavar="PATH", help="the PEM private key of --tls-cert")
    p.add_argument("--viewer-port", type=listen_port, metavar="PORT",
                   help="serve the browser viewer on --host:PORT (0 = any free port, printed; "
                   "default: no viewer)")
    return p


def options_from(args: argparse.Namespace) -> ServerOptions:
    return ServerOptions(
        host=args.host,
        port=args.port,
        max_sessions=args.max_sessions,
        max_agents_per_session=args.max_agents_per_session,
        max_worlds_per_session=args.max_worlds_per_session,
        max_message_bytes=args.max_message_bytes,
        session_idle_timeout_seconds=args.session_idle_timeout_seconds,
        worker_threads=args.worker_threads,
        shutdown_grace_seconds=args.shutdown_grace_seconds,
        tokens=load_tokens(args.token_file, os.environ),
        tls_cert=args.tls_cert,
        tls_key=args.tls_key,
    )


class ViewedServer(SimulatorServer):
    """A `SimulatorServer` with the browser viewer of its sessions on ``viewer_port`` of its
    host (0: any free port; None: no viewer), behind the same tokens and certificate.

    Args:
        options, scenarios, default_config: as `SimulatorServer`'s.
        viewer_port: the viewer's port.
    """

    def __init__(
        self,
        options: ServerOptions,
        scenarios: Mapping[str, Scenario] | None = None,
        default_config: WorldConfig | None = None,
        viewer_port: int | None = None,
    ) -> None:
        super().__init__(options, scenarios, default_config)
        self.viewer_port = viewer_port
        self.viewer: ViewerServer | None = None

    def start(self) -> ViewedServer:
        """Bind and serve the viewer, then the server (`SimulatorServer.start`).

        Raises:
            RuntimeError: the viewer's address or the server's cannot be bound.
        """
        if self.viewer_port is not None:
            o = self.options
            try:
                self.viewer = ViewerServer(
                    self.sessions, o.host, self.viewer_port, o.tokens, o.tls_cert, o.tls_key
                ).start()
            except OSError as exc:
                target = host_port(o.host, self.viewer_port)
                raise RuntimeError(f"viewer: cannot bind {target}: {exc}") from None
        try:
            super().start()
        except BaseException:
            if self.viewer is not None:
                self.viewer.stop()
            raise
        return self

    def stop(self, grace: float | None = None) -> None:
        """Stop the viewer (its streams end), then the server gracefully."""
        if self.viewer is not None:
            self.viewer.stop()
        super().stop(grace)


def exposure_warning(options: ServerOptions, address: str) -> str | None:
    """The one-line warning for a server that the network can reach unprotected, else None."""
    if is_loopback(options.host):
        return None
    if options.tokens is None:
        return (
            f"swarmnav-server: warning: {address} is reachable from the network without "
            "authentication; pass --token-file PATH (or bind --host 127.0.0.1)"
        )
    if options.tls_cert is None:
        return (
            f"swarmnav-server: warning: {address} is reachable from the network and its tokens "
            "travel unencrypted; pass --tls-cert and --tls-key"
        )
    return None


def main(argv: list[str] | None = None) -> int:
    args = parser().parse_args(argv)
    logging.basicConfig(level=logging.INFO, stream=sys.stderr, format=LOG_FORMAT)
    if args.viewer_port is not None and args.processes > 1:
        print(
            "swarmnav-server: --viewer-port: the viewer shows the sessions of one process; "
            f"it needs --processes 1, not {args.processes}",
            file=sys.stderr,
        )
        return 1
    signals = ShutdownSignals()
    try:
        options = options_from(args)
        if args.processes > 1:
            server: ViewedServer | ServerGroup = ServerGroup(options, args.processes).start()
        else:
            server = ViewedServer(options, viewer_port=args.viewer_port).start()
    except (RuntimeError, OSError, ValueError) as exc:
        print(f"swarmnav-server: {exc}", file=sys.stderr)
        return 1
    warning = exposure_warning(options, server.address)
    if warning:
        print(warning, file=sys.stderr, flush=True)
    print(f"swarmnav-server listening on {server.address}", flush=True)
    if isinstance(server, ViewedServer) and server.viewer is not None:
        print(f"swarmnav-server viewer on {server.viewer.url}", flush=True)
    received = signals.wait()
    logging.getLogger(__name__).info("%s received, shutting down", received.name)
    server.stop()
    return 0


if __name__ == "__main__":
    sys.exit(main())
