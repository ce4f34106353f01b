"""A viewer never holds the simulator back: steps with a slow reader attached take about as
long as without one, and the reader gets fewer, newer frames instead of a backlog."""

from __future__ import annotations

import socket
import statistics
import threading
import time
from urllib.parse import urlsplit

import numpy as np
import pytest
from swarmnav import Client
from swarmnav.tensors import to_tensor
from swarmnav.v1 import simulator_pb2 as pb
from viewer_helpers import DEADLINE_S, sessions, wait_for

pytestmark = pytest.mark.timeout(120)
AGENTS = 40
BLOCK_S = 0.6  # seconds per timed block of steps


class SlowReader:
    """An SSE client with a tiny receive buffer that reads 256 bytes every 50 ms."""

    def __init__(self, url: str, path: str) -> None:
        parts = urlsplit(url)
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
        self.sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 4096)
        self.sock.settimeout(DEADLINE_S)
        self.sock.connect((parts.hostname, parts.port))
        self.sock.sendall(f"GET {path} HTTP/1.0\r\nHost: {parts.netloc}\r\n\r\n".encode())
        self.received = bytearray()
        self.stop = threading.Event()
        self.thread = threading.Thread(target=self._run, daemon=True)
        self.thread.start()

    def _run(self) -> None:
        while not self.stop.wait(0.05):
            try:
                chunk = self.sock.recv(256)
            except OSError:
                return
            if not chunk:
                return
            self.received += chunk

    def close(self) -> None:
        self.stop.set()
        self.thread.join(timeout=DEADLINE_S)
        self.sock.close()


def timed_steps(session, seconds: float) -> list[float]:
    """Step ``session`` for ``seconds``; the time of each step."""
    actions = pb.ActionBatch(actions=to_tensor(np.zeros(AGENTS, np.int32)))
    times = []
    end = time.perf_counter() + seconds
    while (started := time.perf_counter()) < end:
        session.step_response(actions)
        times.append(time.perf_counter() - started)
    return times


def test_a_slow_viewer_does_not_slow_the_steps(make_server):
    server = make_server(viewer_port=0)
    client = Client(server.address, timeout=DEADLINE_S)
    client.reset("basic", agent_count=AGENTS, seed=3)
    (session,) = server.sessions.open_sessions()
    url = server.viewer.url
    try:
        timed_steps(session, 0.2)  # warm up
        before = timed_steps(session, BLOCK_S)
        (row,) = sessions(url)
        reader = SlowReader(url, f"/api/stream?session={row['id']}&agent=1&fps=30")
        try:
            wait_for(lambda: session.observer is not None, what="the viewer to attach")
            feed = session.observer
            watched = timed_steps(session, BLOCK_S)
            wait_for(lambda: len(reader.received) > 1000, what="the slow reader's first bytes")
            watched += timed_steps(session, 2 * BLOCK_S)
        finally:
            reader.close()
        after = timed_steps(session, BLOCK_S)
    finally:
        client.close()
    baseline = min(statistics.median(before), statistics.median(after))
    slowed = statistics.median(watched)
    # Tolerant bounds (a shared 2-core machine): about the same median step, no stall.
    assert slowed <= 2.0 * baseline + 0.5e-3, (slowed, baseline)
    assert max(watched) < 1.0, max(watched)
    # The feed copied a frame only when the reader asked: far fewer copies than steps.
    assert feed.calls >= len(watched) and 5 <= feed.published < feed.calls / 10
    assert feed.publish_seconds / feed.calls < 1e-3
    assert b"event: scene" in reader.received
