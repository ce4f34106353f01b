"""`swarmnav-train-bench train`: trainer throughput (collection + learning) in agent-steps/s,
optionally through a latency proxy at several round trips;
`swarmnav-train-bench model`: where a PPO update's time goes (matrix products, the update, `act`)."""

from __future__ import annotations

import contextlib
import copy
import statistics
import tempfile
import time
from collections.abc import Callable, Sequence
from pathlib import Path

import torch
from swarmnav_server.sim.config import WorldConfig
from swarmnav_server.sim.kinematics import ACTION_COUNT
from swarmnav_server.sim.observation import observation_size

from .addresses import expand_addresses
from .config import TrainConfig
from .latency_proxy import ProxyProcess
from .local_server import LocalServer
from .model import ActorCritic
from .ppo import Batch, ppo_update
from .reporting import PROGRESS_NAME, read_progress
from .threads import choose_threads, torch_threads
from .train import TrainingLoop, make_state, open_sessions, train


def measure_training(
    config: TrainConfig, addresses: Sequence[str] = (), updates: int = 20, warmup: int = 3
) -> dict:
    """Run ``warmup + updates`` PPO updates; figures are over the last ``updates``."""
    config = copy.deepcopy(config)
    addresses = expand_addresses(addresses)
    config.run.total_steps = max(config.run.total_steps, (updates + warmup + 1) * config.ppo.buffer_size * 2)
    config.run.checkpoint_every = 10**9
    with tempfile.TemporaryDirectory(prefix="swarmnav-bench-train-") as run_dir:
        result = train(config, run_dir, addresses, progress=False, max_updates=updates + warmup)
        rows = _progress_rows(run_dir)[warmup:]
    steps = sum(r["steps"] for r in rows)
    collect = sum(r["collect"] for r in rows)
    update = sum(r["update"] for r in rows)
    return {
        "agent_steps_per_s": steps / (collect + update),
        "collect_agent_steps_per_s": steps / collect,
        "update_agent_steps_per_s": steps / update,
        "collect_share": collect / (collect + update),
        "updates": len(rows),
        "agent_steps": steps,
        "sessions": config.env.sessions * max(len(addresses), 1),
        "agents_per_session": config.env.agents * config.env.worlds,
        "layers": config.model.layers,
        "hidden_units": config.model.hidden_units,
        "buffer_size": config.ppo.buffer_size,
        "epochs": config.ppo.epochs,
        "total_updates": result.updates,
    }


def measure_collection(
    config: TrainConfig, addresses: Sequence[str] = (), rollouts: int = 20, warmup: int = 1
) -> dict:
    """Collect ``warmup + rollouts`` rollouts as `swarmnav-train` does (its `TrainingLoop`),
    with no update between them; figures are over the last ``rollouts``.

    ``wait_share``: the part of collection spent in `Client.recv`, waiting for replies
    (and decoding them); the rest is the trainer's own work (forward passes, stacking).
    """
    config = copy.deepcopy(config)
    pick = choose_threads(config.run.torch_threads)
    with (
        torch_threads(pick.threads),
        open_sessions(config, addresses) as (clients, local_server),
        tempfile.TemporaryDirectory(prefix="swarmnav-bench-collect-") as run_dir,
    ):
        loop = TrainingLoop(config, clients, Path(run_dir), None, False, None, local_server)
        try:
            seconds = wait = 0.0
            steps = 0
            for index in range(warmup + rollouts):
                started = time.perf_counter()
                stats = loop.collect()
                if index >= warmup:
                    seconds += time.perf_counter() - started
                    wait += stats.wait_seconds
                    steps += stats.agent_steps
        finally:
            loop.reporter.close()
    return {
        "collect_agent_steps_per_s": steps / seconds,
        "wait_share": wait / seconds,
        "rollouts": rollouts,
        "agent_steps": steps,
        "sessions": len(clients),
        "agents_per_session": config.env.agents * config.env.worlds,
        "buffer_size": config.ppo.buffer_size,
        "threads": pick.threads,
    }


def report_collection(result: dict) -> str:
    return (
        f"collection: {result['collect_agent_steps_per_s']:,.0f} agent-steps/s over {result['rollouts']} "
        f"rollouts of {result['buffer_size']} agent-steps, {result['sessions']} sessions of "
        f"{result['agents_per_session']} agents, torch threads: {result['threads']}; "
        f"{result['wait_share']:.0%} of it waiting for replies"
    )


def measure_latency(
    config: TrainConfig,
    addresses: Sequence[str],
    round_trips_ms: Sequence[float],
    updates: int = 20,
    collect_only: bool = False,
) -> dict:
    """`measure_training` (with ``collect_only`` `measure_collection`, ``updates`` rollouts)
    once per round trip, through a `ProxyProcess` per server that adds it.

    0 (the proxy without delay, so every row pays the proxy's own cost) is measured first
    whether listed or not: each row's ratios are to it. With no ``addresses`` one local
    server serves every row.
    """
    round_trips = [0.0, *sorted({float(ms) for ms in round_trips_ms} - {0.0})]
    rows = []
    with contextlib.ExitStack() as stack:
        targets = list(expand_addresses(addresses))
        if not targets:
            targets = [stack.enter_context(LocalServer()).address]
        for round_trip in round_trips:
            with contextlib.ExitStack() as proxies:
                proxied = [proxies.enter_context(ProxyProcess(t, round_trip)).address for t in targets]
                measure = measure_collection if collect_only else measure_training
                rows.append({"round_trip_ms": round_trip, **measure(config, proxied, updates)})
    base = rows[0]
    for row in rows:
        row["collect_ratio"] = row["collect_agent_steps_per_s"] / base["collect_agent_steps_per_s"]
        if not collect_only:
            row["ratio"] = row["agent_steps_per_s"] / base["agent_steps_per_s"]
    return {"collect_only": collect_only, "rows": rows}


def report_latency(result: dict) -> str:
    first, collect_only = result["rows"][0], result["collect_only"]
    runs = f"{first['rollouts']} rollouts" if collect_only else f"{first['updates']} updates"
    lines = [
        f"train through a latency proxy: {runs} of {first['buffer_size']} agent-steps per round trip, "
        f"{first['sessions']} sessions of {first['agents_per_session']} agents",
        f"  {'round trip':>10}  {'collection':>12}  {'vs 0 ms':>7}  "
        + (f"{'waiting':>7}" if collect_only else f"{'end to end':>12}  {'vs 0 ms':>7}"),
    ]
    for row in result["rows"]:
        end = (
            f"{row['wait_share']:>7.0%}"
            if collect_only
            else f"{row['agent_steps_per_s']:>12,.0f}  {row['ratio']:>7.2f}"
        )
        lines.append(
            f"  {row['round_trip_ms']:>7g} ms  {row['collect_agent_steps_per_s']:>12,.0f}  "
            f"{row['collect_ratio']:>7.2f}  {end}"
        )
    lines.append("  (agent-steps/s; every row through the proxy, 0 ms adding no delay)")
    return "\n".join(lines)


def _progress_rows(run_dir: str) -> list[dict]:
    rows = read_progress(Path(run_dir) / PROGRESS_NAME)
    previous = 0.0
    out = []
    for row in rows:
        out.append(
            {
                "steps": row["agent_steps"] - previous,
                "collect": row["charts/collect_seconds"],
                "update": row["charts/update_seconds"],
            }
        )
        previous = row["agent_steps"]
    return out


def report(result: dict) -> str:
    return (
        f"train: {result['agent_steps_per_s']:,.0f} agent-steps/s (collection + learning) over "
        f"{result['updates']} updates of {result['buffer_size']} agent-steps, {result['epochs']} epochs, "
        f"{result['layers']}x{result['hidden_units']} MLPs, {result['sessions']} sessions of "
        f"{result['agents_per_session']} agents\n"
        f"  collection alone {result['collect_agent_steps_per_s']:,.0f} agent-steps/s, "
        f"learning alone {result['update_agent_steps_per_s']:,.0f}; collection takes "
        f"{result['collect_share']:.0%} of the time"
    )


def measure_model(
    config: TrainConfig,
    repeats: int = 3,
    act_rows: int | None = None,
    threads_source: str = "run.torch_threads",
) -> dict:
    """Time the learner's pieces on random data of the config's shapes, in this process.

    ``matmul``: fp32 products of a minibatch of hidden activations by a hidden layer's
    weights; ``update``: one `ppo.ppo_update` over ``ppo.buffer_size`` random rows, with
    the GFLOP of its matrix products counted from the layer shapes; ``act``:
    `ActorCritic.act` on one session's rows (``act_rows``, default N x W), on the
    process's threads and on one. Each figure is the median of its timed calls (``repeats``
    updates, 20 x as many products, 100 x as many acts, after one untimed call); the
    update's fastest call is kept too. The threads are the trainer's: ``run.torch_threads``,
    or with 0 one per idle core (`threads.choose_threads`); torch's count is restored after.
    """
    pick = choose_threads(config.run.torch_threads, threads_source)
    with torch_threads(pick.threads):
        result = _measure_model(copy.deepcopy(config), repeats, act_rows)
    return {**result, "threads_picked_by": pick.reason}


def _measure_model(config: TrainConfig, repeats: int, act_rows: int | None) -> dict:
    inputs = observation_size(WorldConfig.from_dict(config.env.world)) * config.model.frame_stack
    state = make_state(config, inputs, ACTION_COUNT)
    hidden, batch_rows = config.model.hidden_units, config.ppo.batch_size
    left, right = torch.randn(batch_rows, hidden), torch.randn(hidden, hidden)
    matmul_s = statistics.median(_timings(lambda: torch.mm(left, right), repeats * 20))
    batch = _random_batch(state.model, config.ppo.buffer_size, state.generator)
    updates = _timings(
        lambda: ppo_update(state.model, state.optimizer, batch, config.ppo, state.generator), repeats
    )
    update_s = statistics.median(updates)
    update_gflop = _update_gflop(state.model, config.ppo.buffer_size, config.ppo.epochs)
    rows = act_rows or config.env.agents * config.env.worlds
    obs, mask = torch.randn(rows, inputs), torch.ones(rows, ACTION_COUNT, dtype=torch.bool)

    def act() -> object:
        return state.model.act(obs, mask, state.generator)

    act_s = statistics.median(_timings(act, repeats * 100))
    threads = torch.get_num_threads()
    with torch_threads(1):
        act_one_s = statistics.median(_timings(act, repeats * 100))
    return {
        "threads": threads,
        "matmul_shape": [batch_rows, hidden, hidden],
        "matmul_gflop_per_s": 2 * batch_rows * hidden * hidden / matmul_s / 1e9,
        "update_seconds": update_s,
        "update_seconds_fastest": min(updates),
        "update_gflop": update_gflop,
        "update_gflop_per_s": update_gflop / update_s,
        "update_agent_steps_per_s": config.ppo.buffer_size / update_s,
        "act_rows": rows,
        "act_ms": act_s * 1e3,
        "act_ms_one_thread": act_one_s * 1e3,
        "buffer_size": config.ppo.buffer_size,
        "batch_size": batch_rows,
        "epochs": config.ppo.epochs,
        "layers": config.model.layers,
        "hidden_units": hidden,
        "observation_size": inputs,
    }


def _timings(call: Callable[[], object], repeats: int) -> list[float]:
    """Seconds of each of ``repeats`` timed calls, after one untimed call."""
    call()
    seconds = []
    for _ in range(max(repeats, 1)):
        started = time.perf_counter()
        call()
        seconds.append(time.perf_counter() - started)
    return seconds


def _random_batch(model: ActorCritic, rows: int, generator: torch.Generator) -> Batch:
    obs = torch.randn(rows, model.observation_size, generator=generator)
    mask = torch.ones(rows, model.action_count, dtype=torch.bool)
    actions, log_probs, _ = model.act(obs, mask, generator)
    return Batch(
        obs, mask, actions, log_probs, torch.randn(rows, generator=generator),
        torch.randn(rows, generator=generator),
    )  # fmt: skip


def _update_gflop(model: ActorCritic, rows: int, epochs: int) -> float:
    """Matrix-product GFLOP of ``epochs`` passes over ``rows``: 2 per weight and row
    forward, 4 backward (the input's gradient and the weight's), less the first layers'
    input gradient, which autograd skips (observations need none)."""
    weights = sum(p.numel() for name, p in model.named_parameters() if name.endswith("weight"))
    first = model.actor[0].weight.numel() + model.critic[0].weight.numel()
    return epochs * rows * (6 * weights - 2 * first) / 1e9


def report_model(result: dict) -> str:
    rows, hidden, _ = result["matmul_shape"]
    return (
        f"model: one PPO update of {result['buffer_size']} rows ({result['epochs']} epochs, minibatches of "
        f"{result['batch_size']}, {result['layers']}x{result['hidden_units']} MLPs, "
        f"{result['threads']} threads: {result['threads_picked_by']}): "
        f"{result['update_seconds']:.2f} s (fastest "
        f"{result['update_seconds_fastest']:.2f}), "
        f"{result['update_agent_steps_per_s']:,.0f} agent-steps/s of learning\n"
        f"  matrix products: {result['update_gflop']:.0f} GFLOP in the update, "
        f"{result['update_gflop_per_s']:.0f} GFLOP/s through it; {result['matmul_gflop_per_s']:.0f} GFLOP/s "
        f"for {rows}x{hidden} by {hidden}x{hidden} alone\n"
        f"  act on {result['act_rows']} rows: {result['act_ms']:.2f} ms, "
        f"{result['act_ms_one_thread']:.2f} ms on one thread"
    )
