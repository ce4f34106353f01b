"""Helpers of the viewer tests: a session stepped over gRPC in a thread, and SSE/HTTP reads."""

from __future__ import annotations

import http.client
import json
import threading
import time
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field
from urllib.parse import urlsplit

import numpy as np
from swarmnav import Client

DEADLINE_S = 20.0


@dataclass
class Stepper:
    """A gRPC client stepping its session in a thread until stopped."""

    client: Client
    steps: int = 0
    error: BaseException | None = None
    stop: threading.Event = field(default_factory=threading.Event)


@contextmanager
def stepping(
    address: str, scenario: str = "basic", agents: int = 12, worlds: int = 1, seed: int = 1,
    token: str | None = None, pause: float = 0.001, arena_size: float | None = None,
) -> Iterator[Stepper]:  # fmt: skip
    """Reset a session and step it (mostly a0, some random moves) in a thread."""
    client = Client(address, token=token, timeout=DEADLINE_S)
    client.reset(scenario, agent_count=agents, world_count=worlds, seed=seed, arena_size=arena_size)
    stepper = Stepper(client)
    rng = np.random.default_rng(seed)

    def run() -> None:
        try:
            while not stepper.stop.is_set():
                actions = np.where(rng.random(agents * worlds) < 0.8, 0, rng.integers(1, 6, agents * worlds))
                client.send(actions.astype(np.int32))
                client.recv()
                stepper.steps += 1
                if pause:
                    time.sleep(pause)
        except BaseException as exc:  # reported by the test
            stepper.error = exc

    thread = threading.Thread(target=run, daemon=True)
    thread.start()
    try:
        yield stepper
    finally:
        stepper.stop.set()
        thread.join(timeout=DEADLINE_S)
        client.close()
    assert stepper.error is None, stepper.error


def wait_for(predicate, timeout: float = DEADLINE_S, what: str = "a condition") -> None:
    deadline = time.monotonic() + timeout
    while not predicate():
        assert time.monotonic() < deadline, f"timed out after {timeout} s waiting for {what}"
        time.sleep(0.02)


def request(
    url: str, path: str, method: str = "GET", headers: dict[str, str] | None = None, body: bytes | None = None
) -> tuple[int, dict[str, str], bytes]:
    """One HTTP request to the viewer at ``url``: (status, headers, body)."""
    parts = urlsplit(url)
    connection = http.client.HTTPConnection(parts.hostname, parts.port, timeout=DEADLINE_S)
    try:
        connection.request(method, path, body=body, headers=headers or {})
        response = connection.getresponse()
        return response.status, {k.lower(): v for k, v in response.getheaders()}, response.read()
    finally:
        connection.close()


def sessions(url: str, headers: dict[str, str] | None = None) -> list[dict]:
    status, _, body = request(url, "/api/sessions", headers=headers)
    assert status == 200, body
    return json.loads(body)["sessions"]


class EventStream:
    """An open ``/api/stream``: `next` parses one event at a time, every read bounded."""

    def __init__(self, url: str, path: str, headers: dict[str, str] | None = None) -> None:
        parts = urlsplit(url)
        self.connection = http.client.HTTPConnection(parts.hostname, parts.port, timeout=DEADLINE_S)
        self.connection.request("GET", path, headers=headers or {})
        self.response = self.connection.getresponse()
        self.status = self.response.status

    def next(self) -> tuple[str, dict]:
        """The next event (name, data), comments skipped."""
        name, data = "", ""
        while True:
            line = self.response.readline()
            assert line, "the stream ended"
            text = line.decode().rstrip("\n")
            if text.startswith(":"):
                continue
            if text.startswith("event: "):
                name = text[len("event: ") :]
            elif text.startswith("data: "):
                data += text[len("data: ") :]
            elif text == "" and name:
                return name, json.loads(data)

    def until(self, name: str, limit: int = 500) -> dict:
        for _ in range(limit):
            event, data = self.next()
            if event == name:
                return data
        raise AssertionError(f"no {name!r} event in {limit} events")

    def close(self) -> None:
        self.response.close()  # the response holds the socket open as long as it is open
        self.connection.close()

    def __enter__(self) -> EventStream:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
