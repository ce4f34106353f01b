"""The latency proxy: real sockets through it to a real echo server on loopback."""

from __future__ import annotations

import json
import socket
import threading
import time
from collections.abc import Iterator

import pytest
from swarmnav_trainer.latency_proxy import ProxyProcess, ProxyThread, split_address

ROUND_TRIP_MS = 60.0
LATE_S = 0.25  # how late a busy shared machine may deliver beyond the delay


class EchoServer:
    """Echoes every connection until its end of stream, then half-closes it in turn."""

    def __init__(self) -> None:
        self.listener = socket.create_server(("127.0.0.1", 0))
        self.address = f"127.0.0.1:{self.listener.getsockname()[1]}"
        self.threads: list[threading.Thread] = []
        threading.Thread(target=self._accept, daemon=True).start()

    def _accept(self) -> None:
        while True:
            try:
                connection, _ = self.listener.accept()
            except OSError:
                return
            thread = threading.Thread(target=self._echo, args=(connection,), daemon=True)
            thread.start()
            self.threads.append(thread)

    @staticmethod
    def _echo(connection: socket.socket) -> None:
        with connection:
            while data := connection.recv(65536):
                connection.sendall(data)
            connection.shutdown(socket.SHUT_WR)


@pytest.fixture()
def echo() -> Iterator[EchoServer]:
    server = EchoServer()
    yield server
    server.listener.close()


def connect(address: str) -> socket.socket:
    host, port = split_address(address)
    sock = socket.create_connection((host, port), timeout=10)
    sock.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
    return sock


def receive(sock: socket.socket, size: int) -> bytes:
    data = b""
    while len(data) < size:
        chunk = sock.recv(size - len(data))
        assert chunk, f"connection ended after {len(data)} of {size} bytes"
        data += chunk
    return data


def round_trip(sock: socket.socket, payload: bytes = b"ping") -> float:
    started = time.perf_counter()
    sock.sendall(payload)
    assert receive(sock, len(payload)) == payload
    return time.perf_counter() - started


def test_each_round_trip_takes_the_added_delay(echo):
    with ProxyThread(echo.address, ROUND_TRIP_MS) as proxy, connect(proxy.address) as sock:
        seconds = sorted(round_trip(sock) for _ in range(5))
    assert ROUND_TRIP_MS / 1e3 <= seconds[0]
    assert seconds[2] < ROUND_TRIP_MS / 1e3 + LATE_S


def test_no_delay_forwards_at_once(echo):
    with ProxyThread(echo.address, 0) as proxy, connect(proxy.address) as sock:
        seconds = sorted(round_trip(sock) for _ in range(5))
    assert seconds[2] < LATE_S


def test_a_stream_keeps_its_order_and_is_not_slowed_chunk_by_chunk(echo):
    # 100 chunks 5 ms apart: a proxy that slept 30 ms before forwarding each would need 3 s
    # one way; one that delays each from its arrival needs the sending time plus 60 ms.
    chunks = [f"{i:05d}".encode() * 200 for i in range(100)]
    with ProxyThread(echo.address, ROUND_TRIP_MS) as proxy, connect(proxy.address) as sock:
        received: list[bytes] = []
        reader = threading.Thread(target=lambda: received.append(receive(sock, sum(map(len, chunks)))))
        started = time.perf_counter()
        reader.start()
        for chunk in chunks:
            sock.sendall(chunk)
            time.sleep(0.005)
        reader.join(30)
        elapsed = time.perf_counter() - started
    assert received == [b"".join(chunks)]
    assert elapsed < len(chunks) * 0.005 + ROUND_TRIP_MS / 1e3 + 1.0


def test_a_half_close_travels_after_the_data_and_closes_cleanly(echo):
    with ProxyThread(echo.address, ROUND_TRIP_MS) as proxy, connect(proxy.address) as sock:
        started = time.perf_counter()
        sock.sendall(b"last words")
        sock.shutdown(socket.SHUT_WR)
        assert receive(sock, 10) == b"last words"
        assert sock.recv(10) == b""  # the echo server's own end of stream, through the proxy
        assert time.perf_counter() - started >= ROUND_TRIP_MS / 1e3
        deadline = time.monotonic() + 10
        while proxy._proxy._connections and time.monotonic() < deadline:
            time.sleep(0.01)
        assert not proxy._proxy._connections  # the proxy dropped the finished connection


def test_closing_the_proxy_ends_its_connections(echo):
    proxy = ProxyThread(echo.address, ROUND_TRIP_MS)
    with connect(proxy.address) as sock:
        round_trip(sock)
        proxy.close()
        try:
            assert sock.recv(10) == b""
        except ConnectionResetError:
            pass
    assert not proxy._thread.is_alive()
    with pytest.raises(OSError):
        connect(proxy.address)


def test_a_refused_target_ends_the_client_connection():
    with socket.create_server(("127.0.0.1", 0)) as unused:
        address = f"127.0.0.1:{unused.getsockname()[1]}"
    with ProxyThread(address, 0) as proxy, connect(proxy.address) as sock:
        try:
            assert sock.recv(10) == b""
        except ConnectionResetError:
            pass


@pytest.mark.parametrize(
    ("target", "round_trip_ms", "field"),
    [("no-port", 1.0, "target"), ("host:99999", 1.0, "target"), ("127.0.0.1:1", -1.0, "round_trip_ms"),
     ("127.0.0.1:1", float("nan"), "round_trip_ms")],
)  # fmt: skip
def test_bad_arguments_name_their_field(target, round_trip_ms, field):
    with pytest.raises(ValueError, match=field):
        ProxyThread(target, round_trip_ms)
    with pytest.raises(ValueError, match=field):
        ProxyProcess(target, round_trip_ms)


def test_the_proxy_process_delays_and_stops(echo):
    with ProxyProcess(echo.address, ROUND_TRIP_MS) as proxy, connect(proxy.address) as sock:
        seconds = sorted(round_trip(sock) for _ in range(3))
        process = proxy.process
    assert ROUND_TRIP_MS / 1e3 <= seconds[0] and seconds[1] < ROUND_TRIP_MS / 1e3 + LATE_S
    assert process.returncode == 0  # it stopped on SIGTERM, closing its connections


def test_bench_train_measures_each_round_trip_against_no_delay(server_address, tmp_path, capsys):
    from swarmnav_trainer.cli import bench
    from trainer_configs import tiny_config

    path = tmp_path / "tiny.yaml"
    path.write_text(json.dumps(tiny_config().to_dict()), encoding="utf-8")
    argv = ["train", "--config", str(path), "--env", server_address, "--updates", "1", "--latency-ms", "20"]
    assert bench.main([*argv, "--json"]) == 0
    rows = json.loads(capsys.readouterr().out)["rows"]
    assert [row["round_trip_ms"] for row in rows] == [0.0, 20.0]  # 0 measured first, unasked
    assert rows[0]["collect_ratio"] == 1.0 and rows[0]["ratio"] == 1.0
    # 2 sessions of 8 agents, 32 steps per rollout: each step waits at least the round trip
    assert rows[1]["collect_agent_steps_per_s"] < 16 / 0.020
    assert 0 < rows[1]["collect_ratio"] < 1


def test_bench_train_refuses_a_bad_round_trip(capsys):
    from swarmnav_trainer.cli import bench

    with pytest.raises(SystemExit):
        bench.main(["train", "--latency-ms", "0,-2"])
    assert "--latency-ms" in capsys.readouterr().err


def test_bench_collect_only_times_rollouts_and_their_waiting(server_address, tmp_path, capsys):
    from swarmnav_trainer.cli import bench
    from trainer_configs import tiny_config

    path = tmp_path / "tiny.yaml"
    path.write_text(json.dumps(tiny_config().to_dict()), encoding="utf-8")
    argv = ["train", "--config", str(path), "--env", server_address, "--updates", "2", "--collect-only"]
    assert bench.main([*argv, "--latency-ms", "30", "--json"]) == 0
    result = json.loads(capsys.readouterr().out)
    assert result["collect_only"] and [row["rollouts"] for row in result["rows"]] == [2, 2]
    slow = result["rows"][1]
    assert slow["agent_steps"] == 2 * 32 * 16  # 32 steps of 2 sessions x 8 agents a rollout
    assert slow["collect_agent_steps_per_s"] < 16 / 0.030 and slow["wait_share"] > 0.5
    assert bench.main(argv) == 0
    assert capsys.readouterr().out.startswith("collection: ")
