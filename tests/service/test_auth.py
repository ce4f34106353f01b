"""Shared-token authentication: every rpc but health needs the token, sessions are private."""

from __future__ import annotations

import logging
import re
import secrets
import socket
import uuid
from collections.abc import Callable
from pathlib import Path

import grpc
import numpy as np
import pytest
from grpc_health.v1 import health_pb2, health_pb2_grpc
from grpc_reflection.v1alpha import reflection_pb2, reflection_pb2_grpc
from swarmnav import Client, UnauthenticatedError
from swarmnav.credentials import (
    TOKEN_ENV,
    TOKEN_FILE_ENV,
    CredentialsError,
    read_token_file,
    resolve_client_token,
)
from swarmnav.v1 import simulator_pb2 as pb
from swarmnav.v1 import simulator_pb2_grpc
from swarmnav_server.cli import health
from swarmnav_server.cli import server as cli
from swarmnav_server.service import ServerOptions, SimulatorServer
from swarmnav_server.service.auth import Tokens, load_tokens
from swarmnav_server.service.server import is_loopback
from swarmnav_server.service.sessions import SessionStore

TOKEN_A = secrets.token_urlsafe(32)
TOKEN_B = secrets.token_urlsafe(32)
WRONG = secrets.token_urlsafe(32)
T = 10
FIRST_RESET_S = 120.0


def connect(target: str, **options) -> Client:
    """A Client with room for a fresh process's first Reset (numba compiles the simulator then)."""
    return Client(target, **{"timeout": FIRST_RESET_S, **options})


@pytest.fixture(autouse=True)
def _no_token_env(monkeypatch: pytest.MonkeyPatch) -> None:
    """Tests here choose the env themselves: a developer's own tokens must not leak in."""
    monkeypatch.delenv(TOKEN_FILE_ENV, raising=False)
    monkeypatch.delenv(TOKEN_ENV, raising=False)


def token_file(folder: Path, *lines: str, mode: int = 0o600) -> Path:
    path = folder / f"tokens-{len(list(folder.iterdir()))}"
    path.write_text("".join(f"{line}\n" for line in lines), encoding="utf-8")
    path.chmod(mode)
    return path


def bearer(token: str) -> tuple[tuple[str, str], ...]:
    return (("authorization", f"Bearer {token}"),)


@pytest.fixture
def secured(make_server: Callable[..., SimulatorServer]) -> SimulatorServer:
    """A server that accepts TOKEN_A (owner "token 1") and TOKEN_B ("token 2")."""
    return make_server(tokens=Tokens([TOKEN_A, TOKEN_B], "test"))


@pytest.fixture
def raw_stub(secured: SimulatorServer):
    with grpc.insecure_channel(secured.address) as channel:
        yield simulator_pb2_grpc.SimulatorServiceStub(channel), channel


def step_request(session_id: str, count: int) -> pb.StepRequest:
    request = pb.StepRequest(session_id=session_id)
    tensor = request.actions.actions
    tensor.dtype = 5  # DATA_TYPE_INT32
    tensor.shape.append(count)
    tensor.data = np.zeros(count, "<i4").tobytes()
    return request


def assert_no_token(text: str) -> None:
    for token in (TOKEN_A, TOKEN_B, WRONG):
        assert token not in text


# --- tokens: files, precedence, reprs ---------------------------------------------------


def test_token_files_skip_blanks_and_comments_and_are_checked(tmp_path: Path) -> None:
    path = token_file(tmp_path, "# ops team", "", f"  {TOKEN_A}  ", TOKEN_B)
    assert read_token_file(path) == [TOKEN_A, TOKEN_B]
    (tmp_path / "crlf").write_bytes(f"{TOKEN_A}\r\n".encode())
    assert read_token_file(tmp_path / "crlf") == [TOKEN_A]
    bad = {
        "empty": [],
        "only comments": ["# nothing", "   "],
        "short": ["abc123"],
        "spaces inside": [f"{TOKEN_A[:10]} {TOKEN_A[10:]}"],
        "quotes": [f'"{TOKEN_A}"'],
        "too long": ["a" * 1025],
    }
    for why, lines in bad.items():
        path = token_file(tmp_path, *lines)
        with pytest.raises(CredentialsError) as caught:
            read_token_file(path)
        assert str(path) in str(caught.value), why
        for line in lines:
            if len(line) > 8:
                assert line.strip('"') not in str(caught.value), why
    with pytest.raises(CredentialsError, match="cannot read it"):
        read_token_file(tmp_path / "missing")
    (tmp_path / "binary").write_bytes(b"\xff\xfe" * 20)
    with pytest.raises(CredentialsError, match="not UTF-8"):
        read_token_file(tmp_path / "binary")


def test_server_token_precedence(tmp_path: Path, caplog: pytest.LogCaptureFixture) -> None:
    file_a = token_file(tmp_path, TOKEN_A)
    file_b = token_file(tmp_path, TOKEN_B)
    env = {TOKEN_FILE_ENV: str(file_b), TOKEN_ENV: WRONG}
    assert load_tokens(None, {}) is None
    assert load_tokens(file_a, env).owner(bearer(TOKEN_A)) == "token 1"  # the flag wins
    assert load_tokens(file_a, env).owner(bearer(TOKEN_B)) is None
    assert load_tokens(None, env).owner(bearer(TOKEN_B)) == "token 1"  # then the env's file
    assert load_tokens(None, {TOKEN_ENV: WRONG}).owner(bearer(WRONG)) == "token 1"  # then the env's token
    with pytest.raises(CredentialsError, match=TOKEN_FILE_ENV):
        load_tokens(None, {TOKEN_FILE_ENV: str(tmp_path / "missing")})
    with pytest.raises(CredentialsError, match=TOKEN_ENV):
        load_tokens(None, {TOKEN_ENV: "short"})
    with caplog.at_level(logging.WARNING):
        load_tokens(token_file(tmp_path, TOKEN_A, mode=0o644))
    assert "readable by other users (mode 0644); chmod 600" in caplog.text
    caplog.clear()
    with caplog.at_level(logging.WARNING):
        load_tokens(file_a)
    assert caplog.text == ""


def test_client_token_precedence(tmp_path: Path) -> None:
    file_a = token_file(tmp_path, TOKEN_A)
    env = {TOKEN_FILE_ENV: str(token_file(tmp_path, TOKEN_B)), TOKEN_ENV: WRONG}
    assert resolve_client_token(environ={}) is None
    assert resolve_client_token(token_file=file_a, environ=env) == TOKEN_A
    assert resolve_client_token(token=TOKEN_A, environ=env) == TOKEN_A
    assert resolve_client_token(environ=env) == TOKEN_B
    assert resolve_client_token(environ={TOKEN_ENV: WRONG}) == WRONG
    with pytest.raises(CredentialsError, match="give one, not both"):
        resolve_client_token(TOKEN_A, file_a)
    with pytest.raises(CredentialsError, match="holds 2 tokens; a client's token file holds one"):
        resolve_client_token(token_file=token_file(tmp_path, TOKEN_A, TOKEN_B))


def test_no_repr_or_message_holds_a_token(secured: SimulatorServer, tmp_path: Path) -> None:
    tokens = Tokens([TOKEN_A, TOKEN_B], "test")
    assert repr(tokens) == "Tokens(2 from test)"
    assert_no_token(repr(ServerOptions(tokens=tokens)))
    client = connect(secured.address, token=TOKEN_A)
    client.reset(agent_count=2)
    assert_no_token(repr(client))
    with pytest.raises(UnauthenticatedError) as caught:
        connect(secured.address, token=WRONG, retries=0).reset(agent_count=2)
    assert_no_token(str(caught.value) + repr(caught.value))
    with pytest.raises(CredentialsError) as bad:
        connect(secured.address, token=TOKEN_A + " x")
    assert_no_token(str(bad.value))
    client.close()


# --- the interceptor --------------------------------------------------------------------


def test_every_simulator_rpc_needs_the_token(raw_stub, caplog: pytest.LogCaptureFixture) -> None:
    stub, _ = raw_stub
    calls = {
        "GetSpec": lambda md: stub.GetSpec(pb.GetSpecRequest(), metadata=md, timeout=T),
        "ListScenarios": lambda md: stub.ListScenarios(pb.ListScenariosRequest(), metadata=md, timeout=T),
        "Reset": lambda md: stub.Reset(pb.ResetRequest(scenario_name="basic"), metadata=md, timeout=T),
        "Step": lambda md: stub.Step(step_request("x", 1), metadata=md, timeout=T),
        "Close": lambda md: stub.Close(pb.CloseRequest(session_id="x"), metadata=md, timeout=T),
        "StreamSteps": lambda md: list(
            stub.StreamSteps(iter([pb.StreamStepsRequest(session_id="x")]), metadata=md, timeout=T)
        ),
    }
    refusals = {
        (): "requires a token",
        bearer(WRONG): "not accepted",
        (("authorization", f"Basic {TOKEN_A}"),): "expected 'Bearer <token>'",
        (("authorization", "Bearer"),): "expected 'Bearer <token>'",
        (("authorization", f"Bearer {TOKEN_A}x"),): "not accepted",
        bearer(TOKEN_A) + bearer(TOKEN_B): "expected 'Bearer <token>'",
    }
    with caplog.at_level(logging.DEBUG):
        for name, call in calls.items():
            for metadata, message in refusals.items():
                with pytest.raises(grpc.RpcError) as caught:
                    call(metadata)
                assert caught.value.code() == grpc.StatusCode.UNAUTHENTICATED, (name, metadata)
                assert message in caught.value.details(), (name, metadata)
                assert_no_token(caught.value.details())
    assert "refused /swarmnav.v1.SimulatorService/Reset" in caplog.text
    assert_no_token(caplog.text)
    # With the token the same channel works; a lower-case scheme is fine too (RFC 6750).
    assert stub.GetSpec(pb.GetSpecRequest(), metadata=bearer(TOKEN_A), timeout=T).protocol_version
    lower = (("authorization", f"bearer {TOKEN_B}"),)
    assert stub.ListScenarios(pb.ListScenariosRequest(), metadata=lower, timeout=T).scenarios


def test_an_unknown_method_is_unauthenticated_too(raw_stub) -> None:
    _, channel = raw_stub
    call = channel.unary_unary("/swarmnav.v1.SimulatorService/NoSuchMethod")
    with pytest.raises(grpc.RpcError) as caught:
        call(b"", timeout=T)
    assert caught.value.code() == grpc.StatusCode.UNAUTHENTICATED
    with pytest.raises(grpc.RpcError) as caught:
        call(b"", metadata=bearer(TOKEN_A), timeout=T)
    assert caught.value.code() == grpc.StatusCode.UNIMPLEMENTED


def test_health_is_exempt_and_reflection_is_not(secured: SimulatorServer, raw_stub) -> None:
    _, channel = raw_stub
    reply = health_pb2_grpc.HealthStub(channel).Check(health_pb2.HealthCheckRequest(), timeout=T)
    assert reply.status == health_pb2.HealthCheckResponse.SERVING
    assert health.main([secured.address]) == 0
    reflect = reflection_pb2_grpc.ServerReflectionStub(channel)
    ask = reflection_pb2.ServerReflectionRequest(list_services="")
    with pytest.raises(grpc.RpcError) as caught:
        list(reflect.ServerReflectionInfo(iter([ask]), timeout=T))
    assert caught.value.code() == grpc.StatusCode.UNAUTHENTICATED
    (answer,) = reflect.ServerReflectionInfo(iter([ask]), metadata=bearer(TOKEN_A), timeout=T)
    names = {service.name for service in answer.list_services_response.service}
    assert "swarmnav.v1.SimulatorService" in names


@pytest.mark.parametrize("streaming", [False, True])
def test_a_client_with_the_token_runs_a_session(secured: SimulatorServer, streaming: bool) -> None:
    with connect(secured.address, token=TOKEN_A, streaming=streaming) as client:
        assert "basic" in client.spec.scenario_names
        client.reset("basic", agent_count=3, world_count=2, seed=1)
        for _ in range(5):
            decision, _ = client.step()
        assert client.step_index == 5 and len(decision) == 6
    assert len(secured.sessions) == 0


def test_the_client_reads_the_token_file_and_the_env(
    secured: SimulatorServer, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    with connect(secured.address, token_file=token_file(tmp_path, TOKEN_B)) as client:
        client.reset(agent_count=2)
    monkeypatch.setenv(TOKEN_FILE_ENV, str(token_file(tmp_path, TOKEN_A)))
    monkeypatch.setenv(TOKEN_ENV, WRONG)  # the file comes first
    with connect(secured.address) as client:
        client.reset(agent_count=2)
    monkeypatch.delenv(TOKEN_FILE_ENV)
    with pytest.raises(UnauthenticatedError):
        connect(secured.address, retries=0).reset(agent_count=2)
    monkeypatch.setenv(TOKEN_ENV, TOKEN_B)
    with connect(secured.address) as client:
        client.reset(agent_count=2)


# --- private sessions -------------------------------------------------------------------


def test_a_session_is_not_found_for_another_token(secured: SimulatorServer, raw_stub) -> None:
    stub, _ = raw_stub
    owner = connect(secured.address, token=TOKEN_A, streaming=True)
    owner.reset(agent_count=2, seed=4)
    owner.step()
    session_id = owner.session_id
    other = bearer(TOKEN_B)
    calls = {
        "Step": lambda: stub.Step(step_request(session_id, 2), metadata=other, timeout=T),
        "Reset": lambda: stub.Reset(
            pb.ResetRequest(session_id=session_id, scenario_name="basic"), metadata=other, timeout=T
        ),
        "StreamSteps": lambda: list(
            stub.StreamSteps(
                iter([pb.StreamStepsRequest(session_id=session_id, actions=step_request("", 2).actions)]),
                metadata=other, timeout=T,
            )  # fmt: skip
        ),
        "Close": lambda: stub.Close(pb.CloseRequest(session_id=session_id), metadata=other, timeout=T),
    }
    for name, call in calls.items():
        with pytest.raises(grpc.RpcError) as caught:
            call()
        assert caught.value.code() == grpc.StatusCode.NOT_FOUND, name
        assert "no open session" in caught.value.details(), name
    # ... and nothing happened to it: its owner steps on, then closes it.
    owner.step()
    assert owner.step_index == 2
    owner.close()
    assert len(secured.sessions) == 0


def test_a_made_up_session_id_is_not_found(secured: SimulatorServer, raw_stub) -> None:
    stub, _ = raw_stub
    with connect(secured.address, token=TOKEN_A) as client:
        client.reset(agent_count=2)
        real = client.session_id
        guesses = [uuid.uuid4().hex, real[:-1] + ("0" if real[-1] != "0" else "1"), real.upper(), ""]
        for guess in guesses:
            with pytest.raises(grpc.RpcError) as caught:
                stub.Step(step_request(guess, 2), metadata=bearer(TOKEN_A), timeout=T)
            assert caught.value.code() == grpc.StatusCode.NOT_FOUND, guess
        with pytest.raises(grpc.RpcError) as caught:
            stub.Close(pb.CloseRequest(session_id=guesses[0]), metadata=bearer(TOKEN_A), timeout=T)
        assert caught.value.code() == grpc.StatusCode.NOT_FOUND
        client.step()  # the real one is untouched


def test_session_ids_are_long_and_random() -> None:
    store = SessionStore(max_sessions=1000, idle_timeout=60)
    ids = [store.create().id for _ in range(500)]
    assert len(set(ids)) == len(ids)
    for session_id in ids:
        assert re.fullmatch(r"[0-9a-f]{32}", session_id)
        assert uuid.UUID(session_id).version == 4  # 122 bits from os.urandom
    # No shared prefix or counter: every hex position takes many values over 500 ids.
    for position in range(32):
        if position not in (12, 16):  # the uuid version and variant digits
            assert len({session_id[position] for session_id in ids}) >= 12, position


# --- the command ------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("host", "loopback"),
    [
        ("127.0.0.1", True), ("127.0.0.2", True), ("127.255.0.9", True), ("localhost", True),
        ("LOCALHOST", True), ("::1", True), ("[::1]", True), ("0.0.0.0", False), ("::", False),
        ("", False), ("10.0.0.5", False), ("192.168.1.2", False), ("fe80::1", False),
        ("sim", False), ("example.com", False), ("localhost.example.com", False),
    ],
)  # fmt: skip
def test_which_binds_stay_on_this_machine(host: str, loopback: bool) -> None:
    assert is_loopback(host) is loopback


def test_the_warning_rule() -> None:
    tokens = Tokens([TOKEN_A], "test")
    assert cli.exposure_warning(ServerOptions(host="127.0.0.1"), "a") is None
    assert cli.exposure_warning(ServerOptions(host="::1"), "a") is None
    warning = cli.exposure_warning(ServerOptions(host="0.0.0.0"), "0.0.0.0:50051")
    assert warning == (
        "swarmnav-server: warning: 0.0.0.0:50051 is reachable from the network without "
        "authentication; pass --token-file PATH (or bind --host 127.0.0.1)"
    )
    plain = cli.exposure_warning(ServerOptions(host="0.0.0.0", tokens=tokens), "0.0.0.0:1")
    assert plain is not None and "unencrypted; pass --tls-cert and --tls-key" in plain
    secure = ServerOptions(host="0.0.0.0", tokens=tokens, tls_cert="c", tls_key="k")
    assert cli.exposure_warning(secure, "0.0.0.0:1") is None


def test_the_command_requires_the_token_file_it_is_given(start_server_process, tmp_path: Path) -> None:
    path = token_file(tmp_path, "# two clients", TOKEN_A, TOKEN_B)
    proc = start_server_process("--token-file", str(path))
    with pytest.raises(UnauthenticatedError):
        connect(proc.address, retries=0).reset(agent_count=2)
    for token in (TOKEN_A, TOKEN_B):
        with connect(proc.address, token=token) as client:
            client.reset(agent_count=2)
            client.step()
    assert health.main([proc.address]) == 0
    logs = proc.logs()
    assert "Tokens(2 from" in logs and "warning" not in logs
    assert_no_token(logs)


def test_the_command_takes_the_env_token(start_server_process, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv(TOKEN_ENV, TOKEN_B)  # the child inherits it
    proc = start_server_process()
    with pytest.raises(UnauthenticatedError):
        connect(proc.address, token=TOKEN_A, retries=0).reset(agent_count=2)
    with connect(proc.address) as client:  # the client's env fallback: the same token
        client.reset(agent_count=2)
    assert_no_token(proc.logs())


def test_the_command_refuses_bad_token_files(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    cases = {
        str(tmp_path / "missing"): "cannot read it",
        str(token_file(tmp_path)): "holds no token",
        str(token_file(tmp_path, "tooshort")): "16 to 1024 characters",
    }
    for path, message in cases.items():
        assert cli.main(["--port", "0", "--token-file", path]) == 1
        err = capsys.readouterr().err
        assert err.startswith(f"swarmnav-server: --token-file {path}") and message in err, err
        assert "tooshort" not in err


def _loopback_name() -> str | None:
    """A host name other than localhost that resolves to loopback addresses only, if any."""
    for name in (socket.gethostname(), "ip6-localhost", "ip6-loopback"):
        try:
            infos = socket.getaddrinfo(name, None, type=socket.SOCK_STREAM)
        except OSError:
            continue
        hosts = {info[4][0] for info in infos}
        if name.lower() != "localhost" and hosts and all(is_loopback(h) for h in hosts) and len(hosts) == 1:
            return name
    return None


def test_a_bind_that_may_be_public_warns_once_on_stderr(start_server_process) -> None:
    name = _loopback_name()
    if name is None:
        pytest.skip("no host name here resolves to loopback only")
    # A name, not a loopback literal: the rule cannot know where it points, so it warns;
    # on this machine it resolves to loopback, so the test stays on it.
    proc = start_server_process("--host", name)
    lines = [line for line in proc.logs().splitlines() if "warning" in line]
    assert lines == [
        f"swarmnav-server: warning: {proc.address} is reachable from the network without "
        "authentication; pass --token-file PATH (or bind --host 127.0.0.1)"
    ]
