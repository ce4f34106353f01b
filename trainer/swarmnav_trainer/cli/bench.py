"""`swarmnav-train-bench`: the trainer's benchmarks (the trainer extra: torch).

``train``: trainer agent-steps/s, collection + PPO updates against servers (default: a local
one), with ``--latency-ms`` through a proxy that adds each round trip in turn; ``model``: one
PPO update, its matrix products and ``act``, in-process on random data
of a config's shapes. The simulator's and the server's benchmarks are ``swarmnav-bench``.
"""

from __future__ import annotations

import argparse
import sys

from swarmnav import strict_json
from swarmnav.cli_args import add_json_flag, non_negative_float, positive_int

from ..config import load_config
from .extra import needs_trainer_extra


def thread_count(text: str) -> int:
    """--threads: ``auto`` (0: picked from the idle cores, as the trainer does) or a count >= 1."""
    if text == "auto":
        return 0
    try:
        return positive_int(text)
    except (ValueError, argparse.ArgumentTypeError):
        raise argparse.ArgumentTypeError(f"auto or an integer >= 1, got {text}") from None


def round_trips(text: str) -> list[float]:
    """--latency-ms: ``10`` or ``0,2,10``: added round trips in ms, each finite and >= 0."""
    try:
        return [non_negative_float(part) for part in text.split(",")]
    except (ValueError, argparse.ArgumentTypeError):
        message = f"expected round trips in ms >= 0 like 0,2,10, got {text!r}"
        raise argparse.ArgumentTypeError(message) from None


def add_config(p: argparse.ArgumentParser) -> None:
    """--config: the run whose shapes are timed; --threads: torch's threads (both subcommands)."""
    p.add_argument("--config", default=None, help="trainer YAML config (default: the paper's)")
    p.add_argument(
        "--threads",
        type=thread_count,
        default=None,
        metavar="auto|N",
        help="torch threads: auto = one per core idle at the start, as swarmnav-train picks them "
        "(default: the config's run.torch_threads, which is auto when 0); the report names the count",
    )


def parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="swarmnav-train-bench", description=__doc__)
    sub = p.add_subparsers(dest="command", required=True)
    train = sub.add_parser("train", help="trainer agent-steps/s, collection + PPO updates")
    add_config(train)
    train.add_argument("--env", action="append", default=[], metavar="HOST:PORT",
                       help="servers to collect from (default: a local one)")
    train.add_argument("--updates", type=positive_int, default=20,
                       help="updates measured, after 3 of warm-up")
    train.add_argument("--latency-ms", type=round_trips, default=None, metavar="MS[,MS...]",
                       help="measure through a loopback proxy adding each round trip (0 is always "
                       "measured first: the ratios are to it)")
    train.add_argument("--collect-only", action="store_true",
                       help="collection alone: --updates rollouts with no PPO update between them, "
                       "and the share of it spent waiting for replies")
    add_json_flag(train)
    model = sub.add_parser("model", help="one PPO update, matrix products and act, in-process")
    add_config(model)
    model.add_argument("--repeats", type=positive_int, default=3,
                       help="timed updates: their median is printed, and the fastest")
    add_json_flag(model)
    return p  # fmt: skip


@needs_trainer_extra("swarmnav-train-bench")
def main(argv: list[str] | None = None) -> int:
    args = parser().parse_args(argv)
    from .. import bench  # torch: imported here, so --help works without the trainer extra

    try:
        config = load_config(args.config)
    except (ValueError, OSError) as error:  # ConfigError: the message names --config
        print(f"swarmnav-train-bench: {error}", file=sys.stderr)
        return 2
    if args.threads is not None:
        config.run.torch_threads = args.threads
    if args.command == "train" and args.latency_ms is not None:
        result = bench.measure_latency(config, args.env, args.latency_ms, args.updates, args.collect_only)
        text = bench.report_latency(result)
    elif args.command == "train" and args.collect_only:
        result = bench.measure_collection(config, args.env, args.updates)
        text = bench.report_collection(result)
    elif args.command == "train":
        result = bench.measure_training(config, args.env, args.updates)
        text = bench.report(result)
    else:
        source = "run.torch_threads" if args.threads is None else "--threads"
        result = bench.measure_model(config, args.repeats, threads_source=source)
        text = bench.report_model(result)
    print(strict_json.dumps(result) if args.json else text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
