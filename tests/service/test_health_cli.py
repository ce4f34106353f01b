"""`swarmnav-health`: exit 0 only when the server's health service says SERVING."""

from __future__ import annotations

from collections.abc import Callable

import pytest
from grpc_health.v1 import health_pb2
from swarmnav_server.cli import health
from swarmnav_server.service import SimulatorServer


def test_a_serving_server_is_healthy(server_address: str, capsys: pytest.CaptureFixture[str]) -> None:
    assert health.main([server_address]) == 0
    assert capsys.readouterr().out.strip().endswith("swarmnav.v1.SimulatorService: SERVING")
    assert health.main([server_address, "--service", ""]) == 0


def test_not_serving_unknown_and_unreachable_are_unhealthy(
    make_server: Callable[..., SimulatorServer], capsys: pytest.CaptureFixture[str]
) -> None:
    running = make_server()
    running.health.set(health.SERVICE_NAME, health_pb2.HealthCheckResponse.NOT_SERVING)
    assert health.main([running.address]) == 1
    assert "NOT_SERVING" in capsys.readouterr().out
    assert health.main([running.address, "--service", "no.such.Service"]) == 1
    assert "NOT_FOUND" in capsys.readouterr().err
    address = running.address
    running.stop(grace=0.5)
    assert health.main([address, "--timeout", "2"]) == 1
    assert "UNAVAILABLE" in capsys.readouterr().err


def test_bad_timeout_is_a_usage_error(capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit) as caught:
        health.main(["127.0.0.1:1", "--timeout", "0"])
    assert caught.value.code == 2
    assert "--timeout" in capsys.readouterr().err
