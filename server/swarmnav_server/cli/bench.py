"""`swarmnav-bench`: commands that measure and print figures."""

from __future__ import annotations

import argparse
import json
import sys

from ..sim.policies import POLICY_NAMES
from .arguments import positive_float, positive_int
from .scenarios import resolve_scenario


def parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="swarmnav-bench", description=__doc__)
    sub = p.add_subparsers(dest="command", required=True)
    sim = sub.add_parser("sim", help="simulator core agent-steps/s, in-process")
    sim.add_argument("--scenario", default="basic")
    sim.add_argument("--agents", type=int, default=80)
    sim.add_argument("--worlds", type=int, default=1)
    sim.add_argument("--arena", type=float, default=None, help="arena side (default: scenario's)")
    sim.add_argument("--policy", choices=POLICY_NAMES, default="navigate")
    sim.add_argument("--seconds", type=float, default=2.0, help="time spent per measurement")
    sim.add_argument("--no-scaling", action="store_true", help="skip the N=100 vs N=1000 check")
    sim.add_argument("--json", action="store_true", help="print one JSON object")
    grpc = sub.add_parser("grpc", help="Step over a real server vs a bare gRPC echo")
    grpc.add_argument("--agents", type=int, default=80)
    grpc.add_argument("--worlds", type=int, default=1)
    grpc.add_argument("--wide-worlds", type=int, default=16, help="W compared against --worlds")
    grpc.add_argument("--seconds", type=float, default=2.0, help="time spent per measurement")
    grpc.add_argument("--json", action="store_true", help="print one JSON object")
    load = sub.add_parser("load", help="concurrent sessions against one server: throughput, latency, errors")
    load.add_argument("--clients", type=positive_int, default=16, help="client processes, one session each")
    load.add_argument("--seconds", type=positive_float, default=30.0, help="length of the load window")
    load.add_argument("--baseline-seconds", type=positive_float, default=10.0,
                      help="length of the one-client baseline")
    load.add_argument("--agents", type=positive_int, default=80)
    load.add_argument("--worlds", type=positive_int, default=1)
    load.add_argument("--scenario", default="basic")
    load.add_argument("--streaming", action="store_true", help="StreamSteps instead of unary Step")
    load.add_argument("--address", default=None, metavar="HOST:PORT",
                      help="an existing server (default: start one on loopback)")
    load.add_argument("--server-processes", type=positive_int, default=None, metavar="K",
                      help="--processes of the started server (default: one per core)")
    load.add_argument("--json", action="store_true", help="print one JSON object")
    train = sub.add_parser("train", help="trainer agent-steps/s, collection + PPO updates (needs torch)")
    train.add_argument("--config", default=None, help="trainer YAML config (default: the paper's)")
    train.add_argument("--env", action="append", default=[], metavar="HOST:PORT",
                       help="servers to collect from (default: a local one)")
    train.add_argument("--updates", type=int, default=20, help="updates measured, after 3 of warm-up")
    train.add_argument("--json", action="store_true", help="print one JSON object")
    model = sub.add_parser("model", help="one PPO update, matrix products and act, in-process (needs torch)")
    model.add_argument("--config", default=None, help="trainer YAML config (default: the paper's)")
    model.add_argument("--repeats", type=positive_int, default=3,
                       help="timed updates: their median is printed, and the fastest")
    model.add_argument("--json", action="store_true", help="print one JSON object")
    return p


def run_sim(args: argparse.Namespace) -> dict:
    from ..bench.sim import scaling, time_steps

    scenario = resolve_scenario(args.scenario)
    if args.arena is not None:
        scenario = scenario.with_arena_size(args.arena)
    result = {"throughput": time_steps(scenario, args.agents, args.worlds, args.policy, args.seconds)}
    if not args.no_scaling:
        result["scaling"] = scaling(resolve_scenario(args.scenario), args.policy, args.seconds)
    return result


def print_sim(result: dict) -> None:
    t = result["throughput"]
    print(
        f"sim: {t['agent_steps_per_s']:,.0f} agent-steps/s  "
        f"(N={t['agents']}, W={t['worlds']}, arena {t['arena']:g}, "
        f"{t['seconds_per_step'] * 1e6:.1f} us/step over {t['steps']} steps)"
    )
    if "scaling" in result:
        s = result["scaling"]
        print(
            f"scaling: N=1000/arena 632 takes {s['time_ratio']:.2f}x the time of N=100/arena 200 "
            f"({s['large']['seconds_per_step'] * 1e6:.0f} us vs "
            f"{s['small']['seconds_per_step'] * 1e6:.0f} us per step; linear would be 10x)"
        )


def main(argv: list[str] | None = None) -> int:
    args = parser().parse_args(argv)
    if args.command == "sim":
        result = run_sim(args)
        if args.json:
            print(json.dumps(result))
        else:
            print_sim(result)
    elif args.command == "grpc":
        from ..bench import grpc

        result = grpc.run(args.agents, args.worlds, args.wide_worlds, args.seconds)
        print(json.dumps(result) if args.json else grpc.report(result))
    elif args.command == "load":
        from ..bench import load

        settings = load.LoadSettings(
            clients=args.clients, seconds=args.seconds, agents=args.agents, worlds=args.worlds,
            scenario=args.scenario, streaming=args.streaming, baseline_seconds=args.baseline_seconds,
            server_processes=args.server_processes,
        )  # fmt: skip
        result = load.run(settings, args.address)
        print(json.dumps(result) if args.json else load.report(result))
    elif args.command == "train":
        from swarmnav_trainer.bench import measure_training, report
        from swarmnav_trainer.config import load_config

        result = measure_training(load_config(args.config), args.env, args.updates)
        print(json.dumps(result) if args.json else report(result))
    elif args.command == "model":
        from swarmnav_trainer.bench import measure_model, report_model
        from swarmnav_trainer.config import load_config

        result = measure_model(load_config(args.config), args.repeats)
        print(json.dumps(result) if args.json else report_model(result))
    return 0


if __name__ == "__main__":
    sys.exit(main())
