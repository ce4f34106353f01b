"""TLS: a server with --tls-cert/--tls-key speaks TLS only; clients need the right CA."""

from __future__ import annotations

import secrets
from collections.abc import Callable
from pathlib import Path

import pytest
from swarmnav import Client, UnauthenticatedError, UnavailableError
from swarmnav.credentials import TOKEN_ENV, TOKEN_FILE_ENV, CredentialsError, open_channel
from swarmnav_server.cli import health
from swarmnav_server.cli import server as cli
from swarmnav_server.service import SimulatorServer
from swarmnav_server.service.auth import Tokens
from swarmnav_server.service.server import server_credentials
from tls_certs import Pki, make_pki

TOKEN = secrets.token_urlsafe(32)
FIRST_RESET_S = 120.0


def connect(target: str, **options) -> Client:
    """A Client with room for a fresh process's first Reset (numba compiles the simulator then)."""
    return Client(target, **{"timeout": FIRST_RESET_S, **options})


@pytest.fixture(autouse=True)
def _no_token_env(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.delenv(TOKEN_FILE_ENV, raising=False)
    monkeypatch.delenv(TOKEN_ENV, raising=False)


@pytest.fixture(scope="module")
def pki(tmp_path_factory: pytest.TempPathFactory) -> Pki:
    return make_pki(tmp_path_factory.mktemp("pki"))


@pytest.fixture
def tls_server(make_server: Callable[..., SimulatorServer], pki: Pki) -> SimulatorServer:
    return make_server(tls_cert=str(pki.cert), tls_key=str(pki.key))


def run_session(client: Client, steps: int = 4) -> None:
    with client:
        client.reset("basic", agent_count=3, world_count=2, seed=2)
        for _ in range(steps):
            decision, _ = client.step()
        assert client.step_index == steps and len(decision) == 6


@pytest.mark.parametrize("streaming", [False, True])
def test_a_session_over_tls(tls_server: SimulatorServer, pki: Pki, streaming: bool) -> None:
    run_session(connect(tls_server.address, tls_ca=pki.ca, streaming=streaming))  # IP SAN 127.0.0.1
    run_session(connect(f"localhost:{tls_server.port}", tls_ca=str(pki.ca), streaming=streaming))  # DNS SAN


def test_the_server_name_can_be_overridden(tls_server: SimulatorServer, pki: Pki) -> None:
    run_session(connect(tls_server.address, tls_ca=pki.ca, tls_server_name="localhost"))
    with pytest.raises(UnavailableError) as caught:
        connect(tls_server.address, tls_ca=pki.ca, tls_server_name="sim.example", retries=0).reset()
    assert "TLS failed" in str(caught.value)


def test_a_plaintext_client_is_unavailable_with_a_hint(tls_server: SimulatorServer) -> None:
    with pytest.raises(UnavailableError) as caught:
        Client(tls_server.address, retries=0, timeout=5).reset(agent_count=2)
    assert "if the server speaks TLS (--tls-cert), connect with tls_ca" in str(caught.value)


def test_the_wrong_ca_is_unavailable_with_a_hint(tls_server: SimulatorServer, pki: Pki) -> None:
    for streaming in (False, True):
        with pytest.raises(UnavailableError) as caught:
            Client(tls_server.address, tls_ca=pki.other_ca, retries=0, timeout=5, streaming=streaming).reset()
        message = str(caught.value)
        assert "CERTIFICATE_VERIFY_FAILED" in message
        assert "does tls_ca hold the CA that signed the server's certificate" in message


def test_a_tls_client_of_a_plaintext_server_is_unavailable(server, pki: Pki) -> None:
    with pytest.raises(UnavailableError) as caught:
        Client(server.address, tls_ca=pki.ca, retries=0, timeout=5).reset()
    assert "TLS failed" in str(caught.value) or "Socket closed" in str(caught.value)


def test_the_health_probe_over_tls(tls_server: SimulatorServer, pki: Pki, capsys) -> None:
    assert health.main([tls_server.address, "--tls-ca", str(pki.ca)]) == 0
    assert capsys.readouterr().out.strip().endswith("SERVING")
    assert health.main([tls_server.address, "--tls-ca", str(pki.ca), "--tls-server-name", "localhost"]) == 0
    assert health.main([tls_server.address, "--timeout", "3"]) == 1  # plaintext
    assert "UNAVAILABLE" in capsys.readouterr().err
    assert health.main([tls_server.address, "--tls-ca", str(pki.other_ca), "--timeout", "3"]) == 1
    assert "CERTIFICATE_VERIFY_FAILED" in capsys.readouterr().err
    assert health.main([tls_server.address, "--tls-ca", str(pki.key)]) == 2  # not a certificate
    assert "no PEM '-----BEGIN ...CERTIFICATE-----' block" in capsys.readouterr().err
    with pytest.raises(SystemExit) as caught:
        health.main([tls_server.address, "--tls-server-name", "localhost"])
    assert caught.value.code == 2


def test_tls_and_a_token_together(make_server: Callable[..., SimulatorServer], pki: Pki) -> None:
    running = make_server(tls_cert=str(pki.cert), tls_key=str(pki.key), tokens=Tokens([TOKEN], "test"))
    run_session(connect(running.address, tls_ca=pki.ca, token=TOKEN, streaming=True))
    with pytest.raises(UnauthenticatedError):
        connect(running.address, tls_ca=pki.ca, retries=0).reset()
    assert health.main([running.address, "--tls-ca", str(pki.ca)]) == 0  # no token needed


def test_bad_tls_files_are_refused_at_startup(pki: Pki, tmp_path: Path) -> None:
    assert server_credentials(None, None) is None
    with pytest.raises(ValueError, match="give both, or neither"):
        server_credentials(str(pki.cert), None)
    with pytest.raises(ValueError, match="--tls-key .*cannot read it"):
        server_credentials(str(pki.cert), str(tmp_path / "missing.pem"))
    with pytest.raises(ValueError, match="--tls-cert .*no PEM"):
        server_credentials(str(pki.key), str(pki.key))
    other = make_pki(tmp_path / "other")
    with pytest.raises(ValueError, match="not a certificate chain and its private key"):
        server_credentials(str(pki.cert), str(other.key))
    with pytest.raises(CredentialsError, match="needs tls_ca"):
        open_channel("127.0.0.1:1", tls_server_name="localhost")


def test_the_command_serves_tls(start_server_process, pki: Pki, tmp_path: Path, capsys) -> None:
    tokens = tmp_path / "token"
    tokens.write_text(f"{TOKEN}\n", encoding="utf-8")
    tokens.chmod(0o600)
    tls = ("--tls-cert", str(pki.cert), "--tls-key", str(pki.key))
    proc = start_server_process(*tls, "--token-file", str(tokens))
    run_session(connect(proc.address, tls_ca=pki.ca, token_file=tokens, streaming=True))
    assert health.main([proc.address, "--tls-ca", str(pki.ca)]) == 0
    assert "(TLS, Tokens(1 from" in proc.logs()
    assert cli.main(["--port", "0", "--tls-cert", str(pki.cert)]) == 1
    assert "--tls-cert and --tls-key: give both, or neither" in capsys.readouterr().err


def test_the_gymnasium_and_pettingzoo_adapters_reach_a_server_with_a_token_and_tls(
    make_server: Callable[..., SimulatorServer], pki: Pki
) -> None:
    from swarmnav.gymnasium import SwarmnavVectorEnv
    from swarmnav.pettingzoo import SwarmnavParallelEnv

    server = make_server(tokens=Tokens([TOKEN], "test"), tls_cert=str(pki.cert), tls_key=str(pki.key))
    options = {"token": TOKEN, "tls_ca": pki.ca}
    vector = SwarmnavVectorEnv(
        server.address, timeout=FIRST_RESET_S, client_options=options, scenario="basic", agent_count=3
    )
    vector.reset(seed=1)
    vector.step(vector.action_space.sample())
    assert vector.client.tls
    vector.close()
    parallel = SwarmnavParallelEnv(
        server.address, timeout=FIRST_RESET_S, client_options=options, scenario="basic", agent_count=3
    )
    parallel.reset(seed=1)
    parallel.step({agent: 0 for agent in parallel.agents})
    parallel.close()
    with pytest.raises(UnauthenticatedError):  # the options are what let it in
        SwarmnavVectorEnv(server.address, timeout=FIRST_RESET_S, client_options={"tls_ca": pki.ca},
                          scenario="basic", agent_count=3)  # fmt: skip
