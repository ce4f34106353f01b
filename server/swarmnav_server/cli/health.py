"""`swarmnav-health`: ask a server's gRPC health service whether it is SERVING.

Exit status 0 when it is, 1 when it answers anything else or cannot be reached in
time, 2 on bad arguments: the shape a container HEALTHCHECK or a script expects.
It needs no token (the health service is exempt from the server's authentication);
``--tls-ca`` talks TLS to a server started with ``--tls-cert``.
"""

from __future__ import annotations

import argparse
import sys

import grpc
from grpc_health.v1 import health_pb2, health_pb2_grpc
from swarmnav.cli_args import positive_float
from swarmnav.credentials import CredentialsError, open_channel
from swarmnav.v1 import simulator_pb2

# From the contract, not the service module: a health probe should not import the simulator.
SERVICE_NAME = simulator_pb2.DESCRIPTOR.services_by_name["SimulatorService"].full_name


def parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="swarmnav-health", description=__doc__.splitlines()[0])
    p.add_argument("address", nargs="?", default="127.0.0.1:50051",
                   help="HOST:PORT of the server (default %(default)s)")
    p.add_argument("--service", default=SERVICE_NAME,
                   help="service to ask about; '' = the whole server (default %(default)s)")
    p.add_argument("--timeout", type=positive_float, default=3.0,
                   help="seconds to wait for the answer (default %(default)s)")
    p.add_argument("--tls-ca", metavar="PATH",
                   help="use TLS, trusting the PEM CA certificate(s) in PATH")
    p.add_argument("--tls-server-name", metavar="NAME",
                   help="with --tls-ca: the name the server's certificate must hold "
                   "(default: the host of ADDRESS)")
    return p


def check(
    address: str,
    service: str,
    timeout: float,
    tls_ca: str | None = None,
    tls_server_name: str | None = None,
) -> str:
    """The health status name the server reports for ``service`` (e.g. ``SERVING``)."""
    with open_channel(address, tls_ca=tls_ca, tls_server_name=tls_server_name) as channel:
        stub = health_pb2_grpc.HealthStub(channel)
        reply = stub.Check(health_pb2.HealthCheckRequest(service=service), timeout=timeout)
    return health_pb2.HealthCheckResponse.ServingStatus.Name(reply.status)


def main(argv: list[str] | None = None) -> int:
    p = parser()
    args = p.parse_args(argv)
    if args.tls_server_name is not None and args.tls_ca is None:
        p.error("--tls-server-name: needs --tls-ca")
    try:
        status = check(args.address, args.service, args.timeout, args.tls_ca, args.tls_server_name)
    except CredentialsError as error:
        print(f"swarmnav-health: {error}", file=sys.stderr)
        return 2
    except grpc.RpcError as error:
        print(f"swarmnav-health: {args.address}: {error.code().name}: {error.details()}", file=sys.stderr)
        return 1
    print(f"swarmnav-health: {args.address} {args.service or '(server)'}: {status}")
    return 0 if status == "SERVING" else 1


if __name__ == "__main__":
    sys.exit(main())
