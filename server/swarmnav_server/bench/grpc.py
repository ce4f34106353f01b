"""`swarmnav-bench grpc`: what the service adds on top of the gRPC transport.

In one run: the simulator in-process; a bare gRPC echo of the same request and reply
sizes (unary and streaming); Step over a real `swarmnav-server` on loopback through
`swarmnav.Client` (unary and streaming); W = 16 against W = 1; and the reply size of
each observation dtype. Servers run in their own processes, as they would in use.
"""

from __future__ import annotations

import subprocess
import sys
import tempfile
import time
from collections.abc import Iterator
from contextlib import contextmanager

import numpy as np
from swarmnav import Client

from ..sim.scenario import builtin_scenarios
from .echo import echo_round_trips
from .sim import time_steps

#: A loopback `swarmnav-server` on a free port, and the line it prints when ready.
SERVER_COMMAND = [sys.executable, "-m", "swarmnav_server.cli.server", "--host", "127.0.0.1", "--port", "0"]
SERVER_READY = "swarmnav-server listening on"


@contextmanager
def running(command: list[str], ready_prefix: str) -> Iterator[str]:
    """Start a server process, yield the address it prints, stop it afterwards.

    Its log goes to a temporary file, shown only when it fails to start.
    """
    log = tempfile.TemporaryFile("w+", encoding="utf-8")
    proc = subprocess.Popen(command, stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=log, text=True)
    try:
        line = proc.stdout.readline()
        if not line.startswith(ready_prefix):
            log.seek(0)
            raise RuntimeError(f"{command[0]}: unexpected first line {line!r}:\n{log.read()[-4000:]}")
        yield line.rsplit(" ", 1)[1].strip()
    finally:
        log.close()
        proc.terminate()
        try:
            proc.wait(timeout=10)
        except subprocess.TimeoutExpired:
            proc.kill()


def _client_rate(client: Client, seconds: float) -> float:
    """Steps per second of the navigate policy (all a0) through ``client``."""
    agents = len(client.get_steps()[0])
    actions = np.zeros(agents, dtype=np.int32)
    for _ in range(20):
        client.set_actions(actions)
        client.step()
    count, start = 0, time.perf_counter()
    while (elapsed := time.perf_counter() - start) < seconds:
        client.set_actions(actions)
        client.step()
        count += 1
    return count / elapsed


def _payload_sizes(address: str, agents: int, worlds: int) -> dict[str, int]:
    """Bytes of one StepRequest and of one StepResponse per observation dtype."""
    import grpc
    from swarmnav.tensors import to_tensor
    from swarmnav.v1 import simulator_pb2 as pb
    from swarmnav.v1 import simulator_pb2_grpc as rpc

    sizes: dict[str, int] = {}
    with grpc.insecure_channel(address) as channel:
        stub = rpc.SimulatorServiceStub(channel)
        for name, dtype in (("float32", 1), ("float16", 2), ("uint8", 3)):
            reset = stub.Reset(pb.ResetRequest(
                scenario_name="basic", agent_count=agents, world_count=worlds, observation_dtype=dtype
            ))
            request = pb.StepRequest(
                session_id=reset.session_id,
                actions=pb.ActionBatch(actions=to_tensor(np.zeros(agents * worlds, np.int32))),
            )
            sizes["request"] = request.ByteSize()
            sizes[f"response_{name}"] = stub.Step(request).ByteSize()
            stub.Close(pb.CloseRequest(session_id=reset.session_id))
    return sizes


def run(agents: int = 80, worlds: int = 1, wide_worlds: int = 16, seconds: float = 2.0) -> dict:
    """Every figure of the benchmark, in one dict."""
    in_process = time_steps(builtin_scenarios()["basic"], agents, worlds, min_seconds=seconds)
    with running(SERVER_COMMAND, SERVER_READY) as address:
        sizes = _payload_sizes(address, agents, worlds)
        rates = {}
        for streaming in (False, True):
            with Client(address, streaming=streaming) as client:
                client.reset("basic", agent_count=agents, world_count=worlds, seed=0)
                rates["stream" if streaming else "unary"] = _client_rate(client, seconds)
        with Client(address, streaming=True) as client:
            client.reset("basic", agent_count=agents, world_count=wide_worlds, seed=0)
            wide_rate = _client_rate(client, seconds)
    reply_size = str(sizes["response_float32"])
    echo_cmd = [sys.executable, "-m", "swarmnav_server.bench.echo", "--reply-size", reply_size]
    with running(echo_cmd, "echo listening on") as address:
        echo = {
            "unary": echo_round_trips(address, sizes["request"], False, seconds),
            "stream": echo_round_trips(address, sizes["request"], True, seconds),
        }
    per_step = agents * worlds
    return {
        "agents": agents,
        "worlds": worlds,
        "payload_bytes": sizes,
        "in_process_agent_steps_per_s": in_process["agent_steps_per_s"],
        "echo_round_trips_per_s": echo,
        "step_per_s": rates,
        "step_vs_echo": {mode: rates[mode] / echo[mode] for mode in ("unary", "stream")},
        "grpc_agent_steps_per_s": {mode: rates[mode] * per_step for mode in rates},
        "wide": {
            "worlds": wide_worlds,
            "agent_steps_per_s": wide_rate * agents * wide_worlds,
            "vs_w1_stream": (wide_rate * wide_worlds) / (rates["stream"] * worlds),
        },
    }


def report(result: dict) -> str:
    s, e, r = result["payload_bytes"], result["echo_round_trips_per_s"], result["step_per_s"]
    n, w, ratio, wide = result["agents"], result["worlds"], result["step_vs_echo"], result["wide"]
    grpc_rate = result["grpc_agent_steps_per_s"]["stream"]
    lines = [
        f"grpc benchmark, N={n}, W={w} (request {s['request']} B, reply {s['response_float32']} B)",
        f"  in-process simulator       {result['in_process_agent_steps_per_s']:>12,.0f} agent-steps/s",
        f"  bare echo, unary           {e['unary']:>12,.0f} round trips/s",
        f"  bare echo, streaming       {e['stream']:>12,.0f} round trips/s",
        f"  Step, unary                {r['unary']:>12,.0f} steps/s = {ratio['unary']:.2f} x echo",
        f"  Step, streaming            {r['stream']:>12,.0f} steps/s = {ratio['stream']:.2f} x echo",
        f"  agent-steps/s over gRPC    {grpc_rate:>12,.0f} (streaming, W={w})",
        f"  agent-steps/s over gRPC    {wide['agent_steps_per_s']:>12,.0f} (streaming, "
        f"W={wide['worlds']}) = {wide['vs_w1_stream']:.1f} x W={w}",
        f"  reply bytes by obs dtype   float32 {s['response_float32']}, float16 {s['response_float16']}, "
        f"uint8 {s['response_uint8']}",
    ]
    return "\n".join(lines)
