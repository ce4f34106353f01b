"""`--env` addresses: HOST:PORT kept, dns:///NAME:PORT expanded to one server per address."""

from __future__ import annotations

import socket
from pathlib import Path

import pytest
from swarmnav_server.service import ServerOptions, SimulatorServer
from swarmnav_trainer.addresses import AddressError, expand_addresses, split_host_port
from swarmnav_trainer.train import train
from trainer_configs import tiny_config


def test_plain_addresses_pass_through_once_each() -> None:
    assert expand_addresses(["10.0.0.1:50051", "[::1]:7", "10.0.0.1:50051"]) == ["10.0.0.1:50051", "[::1]:7"]
    assert split_host_port("[::1]:7") == ("::1", 7)


@pytest.mark.parametrize(
    ("target", "words"),
    [
        ("localhost", "HOST:PORT"),
        ("localhost:0", "[1, 65535]"),
        ("localhost:http", "HOST:PORT"),
        ("::1:50051", "brackets"),
        ("dns:///:50051", "HOST:PORT"),
        ("dns:///no-such-host.invalid:50051", "cannot resolve 'no-such-host.invalid'"),
    ],
)
def test_bad_addresses_are_refused_by_name(target: str, words: str) -> None:
    with pytest.raises(AddressError, match="--env") as caught:
        expand_addresses([target])
    assert words in str(caught.value)
    assert target.removeprefix("dns:///") in str(caught.value)


def test_dns_target_resolves_through_the_system_resolver() -> None:
    found = expand_addresses(["dns:///localhost:50051"])
    expected = {f"{a[4][0]}:50051" if "." in a[4][0] else f"[{a[4][0]}]:50051"
                for a in socket.getaddrinfo("localhost", 50051, type=socket.SOCK_STREAM)}  # fmt: skip
    assert set(found) == expected and len(found) == len(expected)


def test_trainer_collects_from_every_address_a_name_resolves_to(
    monkeypatch: pytest.MonkeyPatch, tmp_path: Path
) -> None:
    """A name with two loopback addresses (as `--scale sim=2` gives in compose): one
    server on each, both get the trainer's sessions."""
    first = SimulatorServer(ServerOptions(host="127.0.0.1", port=0)).start()
    second = SimulatorServer(ServerOptions(host="127.0.0.2", port=first.port)).start()
    real_getaddrinfo = socket.getaddrinfo

    def getaddrinfo(host, port, *args, **kwargs):  # the name "sim" as a compose network resolves it
        if host != "sim":
            return real_getaddrinfo(host, port, *args, **kwargs)
        return [(socket.AF_INET, socket.SOCK_STREAM, 6, "", (ip, port)) for ip in ("127.0.0.1", "127.0.0.2")]

    monkeypatch.setattr(socket, "getaddrinfo", getaddrinfo)
    seen: list[tuple[int, int]] = []

    def should_stop() -> bool:
        seen.append((len(first.sessions), len(second.sessions)))
        return False

    config = tiny_config(total_steps=2 * 512)
    try:
        targets = [f"dns:///sim:{first.port}"]
        result = train(config, tmp_path, targets, progress=False, should_stop=should_stop)
    finally:
        first.stop(grace=1.0)
        second.stop(grace=1.0)
    assert result.updates >= 1
    assert seen and all(counts == (config.env.sessions, config.env.sessions) for counts in seen)

