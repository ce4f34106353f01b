"""`swarmnav-eval`: run a built-in policy in-process and print the paper's metrics."""

from __future__ import annotations

import argparse
import json
import sys

from ..sim.config import WorldConfig
from ..sim.evaluation import evaluate, markdown_table
from ..sim.policies import POLICY_NAMES, make_policy
from ..sim.scenario import builtin_scenarios, load_scenario


def agent_counts(text: str) -> list[int]:
    try:
        counts = [int(part) for part in text.split(",")]
    except ValueError:
        raise argparse.ArgumentTypeError(f"--agents: expected integers like 40,80, got {text!r}") from None
    if not counts or min(counts) < 1:
        raise argparse.ArgumentTypeError(f"--agents: every count must be >= 1, got {text!r}")
    return counts


def parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="swarmnav-eval", description=__doc__)
    p.add_argument("--policy", choices=POLICY_NAMES, default="navigate")
    p.add_argument("--scenario", default="basic", help="built-in name or a YAML file")
    p.add_argument("--agents", type=agent_counts, default=None, help="N, or a list: 40,80,120")
    p.add_argument("--trials", type=int, default=2000, help="trials per N")
    p.add_argument("--worlds", type=int, default=1)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--max-steps", type=int, default=1_000_000, help="give up after this many steps")
    p.add_argument("--json", action="store_true", help="print one JSON object instead of a table")
    return p


def resolve_scenario(name: str):
    scenarios = builtin_scenarios()
    return scenarios[name] if name in scenarios else load_scenario(name)


def main(argv: list[str] | None = None) -> int:
    args = parser().parse_args(argv)
    scenario = resolve_scenario(args.scenario)
    policy = make_policy(args.policy, args.seed)
    results = [
        evaluate(policy, scenario, n, args.trials, WorldConfig(), args.worlds, args.seed, args.max_steps)
        for n in (args.agents or [scenario.agent_count])
    ]
    if args.json:
        rows = [{"agents": r.agent_count, "steps": r.steps, **r.summary.as_dict()} for r in results]
        print(json.dumps({"policy": args.policy, "scenario": scenario.name, "results": rows}))
    else:
        print(f"policy {args.policy}, scenario {scenario.name}")
        print(markdown_table(results))
    return 0


if __name__ == "__main__":
    sys.exit(main())
