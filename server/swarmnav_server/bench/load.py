"""`swarmnav-bench load`: many concurrent sessions against one server.

One `swarmnav-server` (with ``--processes`` one per core unless told otherwise); first
one client alone (the baseline), then ``clients`` client processes, each with its own
session, stepping as fast as the server answers for the same wall-clock window.
Reported: total agent-steps/s, step latency p50/p99 over every step of every client,
errors, and the total against the baseline times the cores the server may use. Clients
are processes, not threads, so the clients' own Python does not serialise on one GIL;
on a small machine they compete with the server for the same cores, which the figures
include.
"""

from __future__ import annotations

import multiprocessing as mp
import os
import time
from dataclasses import dataclass
from multiprocessing.connection import Connection

import numpy as np

from .grpc import SERVER_COMMAND, SERVER_READY, running

READY = "ready"
_MAX_ERROR_MESSAGES = 5


@dataclass(frozen=True)
class LoadSettings:
    clients: int = 16
    seconds: float = 30.0
    agents: int = 80
    worlds: int = 1
    scenario: str = "basic"
    streaming: bool = False
    baseline_seconds: float = 10.0
    server_processes: int | None = None  # the started server's --processes; None: one per core


def available_cores() -> int:
    """Cores this process (and so a server started from it) may run on."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # not Linux
        return os.cpu_count() or 1


def _client(address: str, settings: LoadSettings, seed: int, pipe: Connection) -> None:
    """One client process: reset, report ready, wait for the start time, step until the end."""
    from swarmnav import Client, SwarmnavError

    latencies: list[float] = []
    errors: list[str] = []
    error_count = 0
    with Client(address, streaming=settings.streaming, timeout=30.0) as env:

        def reset() -> None:
            env.reset(settings.scenario, agent_count=settings.agents, world_count=settings.worlds, seed=seed)

        reset()
        actions = np.zeros(settings.agents * settings.worlds, dtype=np.int32)
        pipe.send(READY)
        start, end = pipe.recv()
        time.sleep(max(0.0, start - time.time()))
        while time.time() < end:
            began = time.perf_counter()
            try:
                env.set_actions(actions)
                env.step()
            except SwarmnavError as error:
                error_count += 1
                if len(errors) < _MAX_ERROR_MESSAGES:
                    errors.append(str(error))
                reset()
                continue
            latencies.append(time.perf_counter() - began)
    pipe.send((np.asarray(latencies, dtype=np.float64).tobytes(), error_count, errors))


def _drive(address: str, settings: LoadSettings, clients: int, seconds: float) -> dict:
    """``clients`` processes stepping for ``seconds`` together; their merged figures."""
    context = mp.get_context("spawn")
    pipes, workers = [], []
    for index in range(clients):
        parent, child = context.Pipe()
        worker = context.Process(target=_client, args=(address, settings, index, child), daemon=True)
        worker.start()
        child.close()
        pipes.append(parent)
        workers.append(worker)
    try:
        for pipe in pipes:
            if not pipe.poll(120) or pipe.recv() != READY:
                raise RuntimeError("a load client did not get ready within 120 s")
        start = time.time() + 0.5
        for pipe in pipes:
            pipe.send((start, start + seconds))
        results = []
        for pipe in pipes:
            if not pipe.poll(seconds + 120):
                raise RuntimeError("a load client did not report within its window + 120 s")
            results.append(pipe.recv())
    finally:
        for worker in workers:
            worker.join(timeout=30)
            if worker.is_alive():
                worker.kill()
    latencies = np.concatenate([np.frombuffer(data, dtype=np.float64) for data, _, _ in results])
    steps = len(latencies)
    agent_steps_per_s = steps * settings.agents * settings.worlds / seconds
    return {
        "clients": clients,
        "steps": steps,
        "agent_steps_per_s": agent_steps_per_s,
        "latency_p50_ms": float(np.percentile(latencies, 50) * 1e3) if steps else float("nan"),
        "latency_p99_ms": float(np.percentile(latencies, 99) * 1e3) if steps else float("nan"),
        "errors": sum(count for _, count, _ in results),
        "error_messages": [text for _, _, messages in results for text in messages][:_MAX_ERROR_MESSAGES],
    }


def run(settings: LoadSettings, address: str | None = None) -> dict:
    """Baseline (one client), then the load; a server is started unless ``address`` is given."""
    if address is not None:
        return _measure(address, settings)
    threads = str(settings.clients + 8)  # each open stream holds a server thread
    processes = settings.server_processes or available_cores()
    command = [
        *SERVER_COMMAND, "--max-sessions", str(settings.clients + 8), "--worker-threads", threads,
        "--processes", str(processes),
    ]  # fmt: skip
    with running(command, SERVER_READY) as started:
        return _measure(started, settings, processes)


def _measure(address: str, settings: LoadSettings, processes: int | None = None) -> dict:
    baseline = _drive(address, settings, 1, settings.baseline_seconds)
    load = _drive(address, settings, settings.clients, settings.seconds)
    cores = available_cores()
    return {
        "address": address,
        "server_processes": processes,
        "agents": settings.agents,
        "worlds": settings.worlds,
        "streaming": settings.streaming,
        "seconds": settings.seconds,
        "cores": cores,
        "baseline": baseline,
        "load": load,
        "vs_baseline_times_cores": load["agent_steps_per_s"] / (baseline["agent_steps_per_s"] * cores),
        "p99_over_p50": load["latency_p99_ms"] / load["latency_p50_ms"],
    }


def report(result: dict) -> str:
    base, load = result["baseline"], result["load"]
    mode = "streaming" if result["streaming"] else "unary"
    lines = [
        f"load benchmark: {load['clients']} clients x N={result['agents']}, W={result['worlds']}, "
        f"{mode} Step, {result['seconds']:g} s, {result['cores']} core(s), "
        f"server processes: {result['server_processes'] or 'unknown (--address)'}",
        f"  one client            {base['agent_steps_per_s']:>12,.0f} agent-steps/s, "
        f"p50 {base['latency_p50_ms']:.2f} ms, p99 {base['latency_p99_ms']:.2f} ms",
        f"  {load['clients']:>2} clients            {load['agent_steps_per_s']:>12,.0f} agent-steps/s, "
        f"p50 {load['latency_p50_ms']:.2f} ms, p99 {load['latency_p99_ms']:.2f} ms "
        f"(p99 = {result['p99_over_p50']:.1f} x p50)",
        f"  errors                {load['errors'] + base['errors']:>12}",
        f"  total vs one client x {result['cores']} cores: {result['vs_baseline_times_cores']:.2f}",
    ]
    lines += [f"  error: {message}" for message in load["error_messages"]]
    return "\n".join(lines)
