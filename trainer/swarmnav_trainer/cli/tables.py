"""`swarmnav-tables`: the paper's test tables, measured for our policies, beside the paper's."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from swarmnav import strict_json

from ..paper import PAPER, markdown, measure
from ..policies import (
    LoadedPolicy,
    builtin_policy,
    checkpoint_policy,
    masked_suffix,
    with_moves_masked,
)
from .extra import needs_trainer_extra
from .orca_flags import add_orca_arguments, orca_config
from .protocol import add_protocol_arguments


def parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="swarmnav-tables", description=__doc__)
    p.add_argument(
        "--checkpoint",
        action="append",
        default=[],
        metavar="NAME=PATH",
        help="a checkpoint to measure, named in the table; repeat for several",
    )
    p.add_argument("--navigate", action="store_true", help="add the built-in navigate policy")
    p.add_argument("--orca", action="store_true", help="add the built-in ORCA policy (see --orca-*)")
    p.add_argument("--scenario", action="append", default=None, help="only these scenarios")
    add_protocol_arguments(p, trials=20000, max_steps=200_000)
    add_orca_arguments(p)
    p.add_argument("--json", help="also write every figure to this JSON file")
    return p  # fmt: skip


def row_name(name: str, args: argparse.Namespace, tempered: bool) -> str:
    """A policy's row label: its name, then the masks and the temperature it ran with."""
    parts = [name]
    if args.mask_blocked_moves or args.mask_contact_moves:
        parts.append(masked_suffix(args.mask_blocked_moves, args.mask_contact_moves))
    if tempered:
        parts.append(f"temperature {args.temperature:g}")
    return ", ".join(parts)


@needs_trainer_extra("swarmnav-tables")
def main(argv: list[str] | None = None) -> int:
    args = parser().parse_args(argv)
    policies: dict[str, LoadedPolicy] = {}
    try:
        for item in args.checkpoint:
            name, _, path = item.rpartition("=")
            policy = checkpoint_policy(path, temperature=args.temperature, seed=args.seed)
            policies[name or Path(path).stem] = policy
    except ValueError as error:
        print(f"swarmnav-tables: {error}", file=sys.stderr)
        return 2
    tempered = set(policies) if args.temperature else set()
    if args.navigate:
        policies["navigate"] = builtin_policy("navigate")
    if args.orca:
        policies["orca"] = builtin_policy("orca", orca=orca_config(args))
    if args.mask_blocked_moves or args.mask_contact_moves:
        policies = {
            name: with_moves_masked(policy, args.mask_blocked_moves, args.mask_contact_moves)
            for name, policy in policies.items()
        }
    policies = {row_name(name, args, name in tempered): policy for name, policy in policies.items()}
    scenarios = args.scenario or list(dict.fromkeys(name for name, _ in PAPER))
    document: dict[str, dict] = {}
    for scenario in scenarios:
        counts = sorted(n for name, n in PAPER if name == scenario)
        measured = {
            name: {n: measure(policy, scenario, n, args.trials, args.seed, args.max_steps) for n in counts}
            for name, policy in policies.items()
        }
        document[scenario] = measured
        print(markdown(scenario, measured), end="\n\n", flush=True)
    if args.json:
        Path(args.json).write_text(strict_json.dumps(document, indent=2), encoding="utf-8")
    return 0


if __name__ == "__main__":
    sys.exit(main())
