"""`swarmnav-bench`: commands that measure the simulator and the server and print figures."""

from __future__ import annotations

import argparse
import sys

from swarmnav import strict_json
from swarmnav.cli_args import add_json_flag, positive_float, positive_int

from ..bench.rllib import RllibBenchSettings
from ..sim.policies import POLICY_NAMES
from ..sim.scenario import Scenario, resolve_scenario


def add_world_size(p: argparse.ArgumentParser, scenario: bool = True) -> None:
    """--agents, --worlds and (with ``scenario``) --scenario: the world every subcommand times."""
    if scenario:
        p.add_argument("--scenario", default="basic", help="built-in name or a YAML file")
    p.add_argument("--agents", type=positive_int, default=80, help="N per world (default %(default)s)")
    p.add_argument("--worlds", type=positive_int, default=1, help="worlds per session (default %(default)s)")


def parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="swarmnav-bench", description=__doc__)
    sub = p.add_subparsers(dest="command", required=True)
    sim = sub.add_parser("sim", help="simulator core agent-steps/s, in-process")
    add_world_size(sim)
    sim.add_argument("--arena", type=positive_float, default=None, help="arena side (default: scenario's)")
    sim.add_argument("--policy", choices=POLICY_NAMES, default="navigate")
    sim.add_argument("--seconds", type=positive_float, default=2.0, help="time spent per measurement")
    sim.add_argument("--no-scaling", action="store_true", help="skip the N=100 vs N=1000 check")
    add_json_flag(sim)
    orca = sub.add_parser("orca", help="the built-in ORCA policy's agent-steps per CPU second, one thread")
    orca.add_argument("--scenario", default="basic", help="built-in name or a YAML file")
    orca.add_argument("--agents", type=agent_list, default=[80, 200], help="N, or a list (default 80,200)")
    orca.add_argument("--seconds", type=positive_float, default=2.0, help="time spent per measurement")
    add_json_flag(orca)
    grpc = sub.add_parser("grpc", help="Step over a real server vs a bare gRPC echo")
    add_world_size(grpc, scenario=False)
    grpc.add_argument("--wide-worlds", type=positive_int, default=16, help="W compared against --worlds")
    grpc.add_argument("--seconds", type=positive_float, default=2.0, help="time spent per measurement")
    add_json_flag(grpc)
    load = sub.add_parser("load", help="concurrent sessions against one server: throughput, latency, errors")
    add_world_size(load)
    load.add_argument("--clients", type=positive_int, default=16, help="client processes, one session each")
    load.add_argument("--seconds", type=positive_float, default=30.0, help="length of the load window")
    load.add_argument("--baseline-seconds", type=positive_float, default=10.0,
                      help="length of the one-client baseline")
    load.add_argument("--streaming", action="store_true", help="StreamSteps instead of unary Step")
    load.add_argument("--address", default=None, metavar="HOST:PORT",
                      help="an existing server (default: start one on loopback)")
    load.add_argument("--server-processes", type=positive_int, default=None, metavar="K",
                      help="--processes of the started server (default: one per core)")
    add_json_flag(load)
    rllib = sub.add_parser("rllib", help="RLlib's sampling vs swarmnav's own collector, same servers")
    add_world_size(rllib)
    rllib.set_defaults(agents=RllibBenchSettings.agents)
    rllib.add_argument("--env-runners", type=agent_list, default=[1, 2], help="counts to time (default 1,2)")
    rllib.add_argument("--seconds", type=positive_float, default=RllibBenchSettings.seconds,
                       help="time RLlib samples per count (default %(default)s)")
    rllib.add_argument("--fragment", type=positive_int, default=RllibBenchSettings.fragment,
                       help="env steps per env runner per sampling round (default %(default)s)")
    rllib.add_argument("--frame-stack", type=positive_int, default=RllibBenchSettings.frame_stack)
    rllib.add_argument("--hidden-units", type=positive_int, default=RllibBenchSettings.hidden_units)
    rllib.add_argument("--layers", type=positive_int, default=RllibBenchSettings.layers)
    rllib.add_argument("--rllib-python", default=None, metavar="PYTHON",
                       help="a Python with ray[rllib] (default: this one if it has ray, else .venv-rllib's)")
    rllib.add_argument("--timeout-s", type=positive_float, default=RllibBenchSettings.timeout_s,
                       help="bound on each half's subprocess, ended with its children (default %(default)s)")
    add_json_flag(rllib)
    return p


def run_sim(args: argparse.Namespace, scenario: Scenario, timed: Scenario) -> dict:
    """``timed`` (``scenario`` at ``--arena``) timed; the scaling check runs on ``scenario``."""
    from ..bench.sim import scaling, time_steps

    result = {"throughput": time_steps(timed, args.agents, args.worlds, args.policy, args.seconds)}
    if not args.no_scaling:
        result["scaling"] = scaling(scenario, args.policy, args.seconds)
    return result


def sim_report(result: dict) -> str:
    t = result["throughput"]
    lines = [
        f"sim: {t['agent_steps_per_s']:,.0f} agent-steps/s  "
        f"(N={t['agents']}, W={t['worlds']}, arena {t['arena']:g}, "
        f"{t['seconds_per_step'] * 1e6:.1f} us/step over {t['steps']} steps)"
    ]
    if "scaling" in result:
        s = result["scaling"]
        lines.append(
            f"scaling: N=1000/arena 632 takes {s['time_ratio']:.2f}x the time of N=100/arena 200 "
            f"({s['large']['seconds_per_step'] * 1e6:.0f} us vs "
            f"{s['small']['seconds_per_step'] * 1e6:.0f} us per step; linear would be 10x)"
        )
    return "\n".join(lines)


def agent_list(text: str) -> list[int]:
    """``80`` or ``80,200``: agent counts, each >= 1."""
    try:
        counts = [positive_int(part) for part in text.split(",")]
    except (ValueError, argparse.ArgumentTypeError):
        raise argparse.ArgumentTypeError(f"expected counts >= 1 like 80,200, got {text!r}") from None
    return counts


def orca_report(rows: list[dict]) -> str:
    return "\n".join(
        f"orca: {r['agent_steps_per_s']:,.0f} agent-steps per CPU second at N={r['agents']} "
        f"(one thread; ORCA's velocities alone {r['orca_agent_steps_per_s']:,.0f}/s; "
        f"{r['seconds_per_step'] * 1e6:.0f} CPU us/step over {r['steps']} steps)"
        for r in rows
    )


def run_rllib(args: argparse.Namespace) -> int:
    """``swarmnav-bench rllib``: 2 with `bench.rllib.NEEDS_RAY`'s message when no ray is found."""
    from ..bench import rllib

    settings = RllibBenchSettings(
        env_runners=tuple(args.env_runners), scenario=args.scenario, agents=args.agents, worlds=args.worlds,
        frame_stack=args.frame_stack, hidden_units=args.hidden_units, layers=args.layers,
        seconds=args.seconds, fragment=args.fragment, timeout_s=args.timeout_s,
    )  # fmt: skip
    try:
        result = rllib.run(settings, args.rllib_python)
    except RuntimeError as error:
        print(f"swarmnav-bench: {error}", file=sys.stderr)
        return 2
    print(strict_json.dumps(result) if args.json else rllib.report(result))
    return 0


def main(argv: list[str] | None = None) -> int:
    args = parser().parse_args(argv)
    if args.command == "orca":
        from ..bench.sim import time_orca

        try:
            scenario = resolve_scenario(args.scenario)
        except (ValueError, OSError) as error:
            print(f"swarmnav-bench: {error}", file=sys.stderr)
            return 2
        rows = [time_orca(scenario, n, args.seconds) for n in args.agents]
        print(strict_json.dumps(rows) if args.json else orca_report(rows))
    elif args.command == "sim":
        try:
            scenario = resolve_scenario(args.scenario)
            timed = scenario if args.arena is None else scenario.with_arena_size(args.arena)
        except (ValueError, OSError) as error:  # the message names --scenario's name or file
            print(f"swarmnav-bench: {error}", file=sys.stderr)
            return 2
        result = run_sim(args, scenario, timed)
        print(strict_json.dumps(result) if args.json else sim_report(result))
    elif args.command == "grpc":
        from ..bench import grpc

        result = grpc.run(args.agents, args.worlds, args.wide_worlds, args.seconds)
        print(strict_json.dumps(result) if args.json else grpc.report(result))
    elif args.command == "load":
        from ..bench import load

        settings = load.LoadSettings(
            clients=args.clients, seconds=args.seconds, agents=args.agents, worlds=args.worlds,
            scenario=args.scenario, streaming=args.streaming, baseline_seconds=args.baseline_seconds,
            server_processes=args.server_processes,
        )  # fmt: skip
        result = load.run(settings, args.address)
        print(strict_json.dumps(result) if args.json else load.report(result))
    elif args.command == "rllib":
        return run_rllib(args)
    return 0


if __name__ == "__main__":
    sys.exit(main())
