"""A bare gRPC echo (bytes in, bytes out), the transport baseline of `swarmnav-bench grpc`.

The server answers every request with a preset reply of the size a Step response has,
so the echo moves the same bytes as a Step without any simulator or protobuf work.
"""

from __future__ import annotations

import argparse
import queue
import sys
import time
from collections.abc import Iterator
from concurrent import futures

import grpc

SERVICE = "swarmnav.bench.Echo"
UNARY = f"/{SERVICE}/Unary"
STREAM = f"/{SERVICE}/Stream"


def _identity(data: bytes) -> bytes:
    return data


def start_echo_server(reply_size: int, host: str = "127.0.0.1") -> tuple[grpc.Server, str]:
    """An echo server on a free port; returns it and its address."""
    reply = b"\x01" * reply_size

    def unary(request: bytes, context: grpc.ServicerContext) -> bytes:
        return reply

    def stream(requests: Iterator[bytes], context: grpc.ServicerContext) -> Iterator[bytes]:
        for _ in requests:
            yield reply

    handler = grpc.method_handlers_generic_handler(
        SERVICE,
        {
            "Unary": grpc.unary_unary_rpc_method_handler(unary, _identity, _identity),
            "Stream": grpc.stream_stream_rpc_method_handler(stream, _identity, _identity),
        },
    )
    options = [("grpc.max_receive_message_length", -1), ("grpc.max_send_message_length", -1)]
    server = grpc.server(futures.ThreadPoolExecutor(max_workers=4), options=options)
    server.add_generic_rpc_handlers((handler,))
    port = server.add_insecure_port(f"{host}:0")
    server.start()
    return server, f"{host}:{port}"


def echo_round_trips(address: str, request_size: int, streaming: bool, seconds: float) -> float:
    """Round trips per second of ``request_size``-byte requests for ``seconds``."""
    payload = b"\x02" * request_size
    options = [("grpc.max_receive_message_length", -1), ("grpc.max_send_message_length", -1)]
    with grpc.insecure_channel(address, options=options) as channel:
        if streaming:
            call = channel.stream_stream(STREAM, _identity, _identity)
            return _stream_rate(call, payload, seconds)
        call = channel.unary_unary(UNARY, _identity, _identity)
        for _ in range(20):
            call(payload)
        count, start = 0, time.perf_counter()
        while (elapsed := time.perf_counter() - start) < seconds:
            call(payload)
            count += 1
        return count / elapsed


def _stream_rate(call: grpc.StreamStreamMultiCallable, payload: bytes, seconds: float) -> float:
    """Ping-pong over one stream: the next request goes only after the last reply."""
    outbox: queue.Queue[bytes | None] = queue.Queue()
    replies = call(iter(outbox.get, None))
    for _ in range(20):
        outbox.put(payload)
        next(replies)
    count, start = 0, time.perf_counter()
    while (elapsed := time.perf_counter() - start) < seconds:
        outbox.put(payload)
        next(replies)
        count += 1
    outbox.put(None)
    for _ in replies:
        pass
    return count / elapsed


def main(argv: list[str] | None = None) -> int:
    """Serve an echo with a fixed reply size; print the address, run until stdin closes."""
    parser = argparse.ArgumentParser(description="bare gRPC echo for swarmnav-bench")
    parser.add_argument("--reply-size", type=int, required=True)
    args = parser.parse_args(argv)
    server, address = start_echo_server(args.reply_size)
    print(f"echo listening on {address}", flush=True)
    sys.stdin.read()
    server.stop(0)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
