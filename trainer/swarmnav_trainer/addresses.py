"""Server addresses of ``--env``: ``HOST:PORT`` as given, ``dns:///NAME:PORT`` expanded.

``dns:///sim:50051`` stands for every address the name resolves to, one server each:
with ``docker compose up --scale sim=4`` the service name ``sim`` resolves to the four
replicas, and the trainer collects from all of them.
"""

from __future__ import annotations

import socket
from collections.abc import Sequence

DNS_PREFIX = "dns:///"


class AddressError(ValueError):
    """An ``--env`` address that cannot be used; the message names it."""


def split_host_port(target: str) -> tuple[str, int]:
    """``HOST:PORT`` or ``[V6]:PORT`` → (host, port)."""
    host, sep, port = target.rpartition(":")
    if not sep or not host or not port.isdigit() or not 0 < int(port) < 65536:
        raise AddressError(f"--env {target!r}: expected HOST:PORT with a port in [1, 65535]")
    if host.startswith("[") and host.endswith("]"):
        host = host[1:-1]
    elif ":" in host:
        raise AddressError(f"--env {target!r}: an IPv6 host goes in brackets, [HOST]:PORT")
    return host, int(port)


def join_host_port(host: str, port: int) -> str:
    return f"[{host}]:{port}" if ":" in host else f"{host}:{port}"


def resolve(name: str, port: int) -> list[str]:
    """Every distinct address ``name`` resolves to, as ``HOST:PORT``, in resolver order."""
    try:
        infos = socket.getaddrinfo(name, port, type=socket.SOCK_STREAM)
    except socket.gaierror as error:
        raise AddressError(f"--env dns:///{name}:{port}: cannot resolve {name!r}: {error.strerror}") from None
    addresses: list[str] = []
    for _family, _type, _proto, _canonical, sockaddr in infos:
        address = join_host_port(str(sockaddr[0]), port)
        if address not in addresses:
            addresses.append(address)
    return addresses


def expand_addresses(targets: Sequence[str]) -> list[str]:
    """The servers to collect from: each ``dns:///`` target replaced by its addresses."""
    addresses: list[str] = []
    for target in targets:
        if target.startswith(DNS_PREFIX):
            host, port = split_host_port(target[len(DNS_PREFIX):])
            found = resolve(host, port)
        else:
            split_host_port(target)
            found = [target]
        addresses.extend(address for address in found if address not in addresses)
    return addresses
