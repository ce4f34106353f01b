"""A loopback TCP proxy that adds a round-trip delay, to measure a trainer against far servers.

Each chunk read from one side is written to the other half a round trip after it arrived,
in order: the chunks wait in a queue stamped with their arrival, so a steady stream keeps its
bandwidth and only gains latency (a proxy that slept before each forward would serialise
them). Each direction buffers at most `MAX_QUEUED_CHUNKS` chunks of up to `CHUNK_BYTES`;
past that it stops reading, and TCP's flow control holds the sender back.

`LatencyProxy` runs on an asyncio loop; `ProxyThread` runs one on a thread of its own (for
tests); ``python -m swarmnav_trainer.latency_proxy`` runs one as a process, and
`ProxyProcess` starts that process (the benchmark does, so the proxy's timers never wait
for the trainer's interpreter lock).
"""

from __future__ import annotations

import argparse
import asyncio
import contextlib
import signal
import subprocess
import sys
import threading
from collections.abc import Sequence
from types import TracebackType

from swarmnav.parent_death import die_with_parent
from swarmnav.processes import stop_process

CHUNK_BYTES = 64 * 1024
MAX_QUEUED_CHUNKS = 256  # per direction: at most 16 MiB held
READY_PREFIX = "latency proxy listening on "


def split_address(address: str) -> tuple[str, int]:
    """``HOST:PORT`` (``[::1]:PORT`` for IPv6) to ``(host, port)``; a clear error otherwise."""
    host, sep, port = address.rpartition(":")
    if not sep or not host or not port.isdigit() or not 0 < int(port) < 65536:
        raise ValueError(f"target: expected HOST:PORT, got {address!r}")
    return host.strip("[]"), int(port)


def check_round_trip(round_trip_ms: float) -> float:
    """The added round trip in ms, refused when negative or not finite."""
    if not 0 <= round_trip_ms < float("inf"):
        raise ValueError(f"round_trip_ms: expected a finite number >= 0, got {round_trip_ms}")
    return float(round_trip_ms)


class LatencyProxy:
    """Listens on ``host:port`` (0: a free port) and forwards each connection to ``target``,
    every chunk in either direction ``round_trip_ms / 2`` after it arrived."""

    def __init__(self, target: str, round_trip_ms: float, *, host: str = "127.0.0.1", port: int = 0) -> None:
        self.target = split_address(target)
        self.one_way_s = check_round_trip(round_trip_ms) / 2e3
        self.host, self.port = host, port
        self._server: asyncio.Server | None = None
        self._connections: set[asyncio.Task] = set()

    @property
    def address(self) -> str:
        """``host:port`` it listens on, once started."""
        return f"{self.host}:{self.port}"

    async def start(self) -> str:
        """Start listening; returns the address."""
        self._server = await asyncio.start_server(self._accept, self.host, self.port)
        self.port = self._server.sockets[0].getsockname()[1]
        return self.address

    async def close(self) -> None:
        """Stop listening and drop every connection (queued chunks are discarded)."""
        if self._server is not None:
            self._server.close()
            await self._server.wait_closed()
        for task in list(self._connections):
            task.cancel()
        await asyncio.gather(*self._connections, return_exceptions=True)

    async def serve_forever(self) -> None:
        assert self._server is not None
        await self._server.serve_forever()

    def _accept(self, reader: asyncio.StreamReader, writer: asyncio.StreamWriter) -> None:
        task = asyncio.get_running_loop().create_task(self._connection(reader, writer))
        self._connections.add(task)
        task.add_done_callback(self._connections.discard)

    async def _connection(
        self, client_reader: asyncio.StreamReader, client_writer: asyncio.StreamWriter
    ) -> None:
        writers = [client_writer]
        try:
            server_reader, server_writer = await asyncio.open_connection(*self.target)
            writers.append(server_writer)
            async with asyncio.TaskGroup() as group:  # one direction failing cancels the other
                group.create_task(self._pipe(client_reader, server_writer))
                group.create_task(self._pipe(server_reader, client_writer))
        except* OSError:
            pass  # a side reset, or the target refused: both sides are closed below
        finally:
            for writer in writers:
                writer.close()
            for writer in writers:
                with contextlib.suppress(OSError, asyncio.CancelledError):
                    await writer.wait_closed()

    async def _pipe(self, reader: asyncio.StreamReader, writer: asyncio.StreamWriter) -> None:
        """One direction: read chunks and stamp them; write each at its stamp + the delay.
        End of stream travels as a half-close, delayed like a chunk."""
        queue: asyncio.Queue[tuple[float, bytes | None]] = asyncio.Queue(MAX_QUEUED_CHUNKS)
        loop = asyncio.get_running_loop()

        async def read() -> None:
            while True:
                try:
                    chunk: bytes | None = await reader.read(CHUNK_BYTES)
                except OSError:
                    chunk = None  # reset: passed on after the chunks before it, as the connection's end
                await queue.put((loop.time() + self.one_way_s, chunk))
                if not chunk:
                    return

        reading = loop.create_task(read())
        try:
            while True:
                due, chunk = await queue.get()
                wait = due - loop.time()
                if wait > 0:
                    await asyncio.sleep(wait)
                if chunk is None:
                    raise ConnectionResetError("the other side of the proxy reset its connection")
                if not chunk:
                    if writer.can_write_eof():
                        writer.write_eof()
                    return
                writer.write(chunk)
                await writer.drain()
        finally:
            reading.cancel()
            with contextlib.suppress(asyncio.CancelledError):
                await reading


class ProxyThread:
    """A `LatencyProxy` on an event loop of its own thread, stopped on ``with`` exit."""

    def __init__(self, target: str, round_trip_ms: float) -> None:
        self._proxy = LatencyProxy(target, round_trip_ms)  # bad arguments raise here
        self._loop = asyncio.new_event_loop()
        self._thread = threading.Thread(target=self._loop.run_forever, name="latency-proxy", daemon=True)
        self._thread.start()
        try:
            self.address = asyncio.run_coroutine_threadsafe(self._proxy.start(), self._loop).result(10)
        except BaseException:
            self._stop_loop()
            raise

    def close(self) -> None:
        if self._thread.is_alive():
            asyncio.run_coroutine_threadsafe(self._proxy.close(), self._loop).result(10)
            self._stop_loop()

    def _stop_loop(self) -> None:
        self._loop.call_soon_threadsafe(self._loop.stop)
        self._thread.join(10)
        self._loop.close()

    def __enter__(self) -> ProxyThread:
        return self

    def __exit__(self, kind: type[BaseException] | None, value: BaseException | None,
                 traceback: TracebackType | None) -> None:  # fmt: skip
        self.close()


class ProxyProcess:
    """``python -m swarmnav_trainer.latency_proxy`` as a child process; stopped (SIGTERM,
    then kill) on :meth:`close` or ``with`` exit."""

    def __init__(self, target: str, round_trip_ms: float, startup_timeout_s: float = 30.0) -> None:
        split_address(target)  # a bad argument fails here, not in the child
        check_round_trip(round_trip_ms)
        command = [sys.executable, "-m", "swarmnav_trainer.latency_proxy", target,
                   "--round-trip-ms", repr(float(round_trip_ms))]  # fmt: skip
        self.process = subprocess.Popen(
            command, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, preexec_fn=die_with_parent
        )
        self.address = self._wait_ready(startup_timeout_s)

    def _wait_ready(self, timeout_s: float) -> str:
        assert self.process.stdout is not None
        lines: list[str] = []
        reader = threading.Thread(target=lambda: lines.append(self.process.stdout.readline()), daemon=True)
        reader.start()
        reader.join(timeout_s)
        line = lines[0] if lines else ""
        if not line.startswith(READY_PREFIX):
            self.close()
            error = self.process.stderr.read() if self.process.stderr else ""
            raise RuntimeError(f"latency proxy did not start within {timeout_s:g} s: {line}{error}".strip())
        return line[len(READY_PREFIX) :].strip()

    def close(self) -> None:
        stop_process(self.process)

    def __enter__(self) -> ProxyProcess:
        return self

    def __exit__(self, kind: type[BaseException] | None, value: BaseException | None,
                 traceback: TracebackType | None) -> None:  # fmt: skip
        self.close()


async def _serve(target: str, round_trip_ms: float, port: int) -> None:
    proxy = LatencyProxy(target, round_trip_ms, port=port)
    address = await proxy.start()
    print(f"{READY_PREFIX}{address}", flush=True)
    stop = asyncio.Event()
    loop = asyncio.get_running_loop()
    for signum in (signal.SIGTERM, signal.SIGINT):
        loop.add_signal_handler(signum, stop.set)
    await stop.wait()
    await proxy.close()


def main(argv: Sequence[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m swarmnav_trainer.latency_proxy", description=__doc__)
    p.add_argument("target", help="HOST:PORT to forward to")
    p.add_argument("--round-trip-ms", type=float, required=True, help="added round trip, half each way")
    p.add_argument("--port", type=int, default=0, help="port on 127.0.0.1 to listen on (0: a free one)")
    args = p.parse_args(argv)
    try:
        split_address(args.target)
        check_round_trip(args.round_trip_ms)
    except ValueError as error:
        p.error(str(error))
    asyncio.run(_serve(args.target, args.round_trip_ms, args.port))
    return 0


if __name__ == "__main__":
    sys.exit(main())
