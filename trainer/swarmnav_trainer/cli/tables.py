"""`swarmnav-tables`: the paper's test tables, measured for our policies, beside the paper's."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from swarmnav import strict_json
from swarmnav.cli_args import positive_int
from swarmnav_server.sim.orca import OrcaConfig

from ..paper import PAPER, markdown, measure, measure_with_first
from ..policies import (
    LoadedPolicy,
    builtin_policy,
    checkpoint_policy,
    masked_suffix,
    with_moves_masked,
)
from ..seed_sets import STD_NOTE, aggregate, check_seed_set, set_table, target_summary
from ..threads import inference_threads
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
    p.add_argument(
        "--seed-set",
        nargs="+",
        metavar="PATH",
        help="instead of --checkpoint / --navigate: NAME=PATH PATH PATH ..., one config's checkpoints "
        "of at least three run seeds, reported as mean ± std over the seeds (sample std, ddof = 1) "
        "with each seed's row",
    )
    p.add_argument(
        "--committed",
        metavar="PATH",
        help="with --seed-set: the set's committed checkpoint, shown in a row of its own",
    )
    p.add_argument(
        "--committed-trials",
        type=positive_int,
        metavar="N",
        help="with --committed: its trials per N (default --trials); its seed row and the "
        "mean take its first --trials",
    )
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
    with inference_threads(bool(args.checkpoint or args.seed_set)):
        return measure_tables(args)


def measure_tables(args: argparse.Namespace) -> int:
    """`main` after parsing: the seed set, or every other row."""
    if args.seed_set or args.committed or args.committed_trials:
        try:
            return seed_set_main(args)
        except ValueError as error:
            print(f"swarmnav-tables: {error}", file=sys.stderr)
            return 2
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
        orca = orca_config(args)
        changed = [
            f"{label} {value:g}"
            for label, value, default in (
                ("safety margin", orca.safety_margin, OrcaConfig.safety_margin),
                ("perturbation", orca.perturbation, OrcaConfig.perturbation),
            )
            if value != default
        ]
        name = ", ".join(["orca", *changed])
        policies[name] = builtin_policy("orca", orca=orca)
    if args.mask_blocked_moves or args.mask_contact_moves:
        policies = {
            name: with_moves_masked(policy, args.mask_blocked_moves, args.mask_contact_moves)
            for name, policy in policies.items()
        }
    policies = {row_name(name, args, name in tempered): policy for name, policy in policies.items()}
    document: dict[str, dict] = {}
    for scenario, counts in tables(args):
        measured = {
            name: {n: measure(policy, scenario, n, args.trials, args.seed, args.max_steps) for n in counts}
            for name, policy in policies.items()
        }
        document[scenario] = measured
        print(markdown(scenario, measured), end="\n\n", flush=True)
    write_json(args, document)
    return 0


def tables(args: argparse.Namespace) -> list[tuple[str, list[int]]]:
    """The scenarios to measure (--scenario, or every table of the paper), each with its Ns."""
    scenarios = args.scenario or list(dict.fromkeys(name for name, _ in PAPER))
    return [(scenario, sorted(n for name, n in PAPER if name == scenario)) for scenario in scenarios]


def write_json(args: argparse.Namespace, document: dict) -> None:
    if args.json:
        Path(args.json).write_text(strict_json.dumps(document, indent=2), encoding="utf-8")


def seed_set_checkpoints(args: argparse.Namespace) -> tuple[str, list[str], int | None, int]:
    """--seed-set's name and paths, the index of --committed among them and its trials.

    Raises:
        ValueError: naming the flag that is wrong.
    """
    if not args.seed_set:
        given = "--committed" if args.committed else "--committed-trials"
        raise ValueError(f"{given}: only with --seed-set")
    if args.checkpoint or args.navigate or args.orca:
        raise ValueError(
            "--seed-set: measured alone; give --checkpoint, --navigate and --orca in another command"
        )
    name, _, first = args.seed_set[0].rpartition("=")
    if not name or any("=" in path for path in args.seed_set[1:]):
        raise ValueError("--seed-set: expected NAME=PATH PATH ... (the set's name once, before its first)")
    paths = [first, *args.seed_set[1:]]
    resolved = [Path(path).resolve() for path in paths]
    for i, path in enumerate(resolved):
        if path in resolved[:i]:
            raise ValueError(f"--seed-set: {paths[i]} is given twice")
    committed = None
    if args.committed:
        if Path(args.committed).resolve() not in resolved:
            raise ValueError(f"--committed: {args.committed} is not one of --seed-set's checkpoints")
        committed = resolved.index(Path(args.committed).resolve())
    if args.committed_trials and committed is None:
        raise ValueError("--committed-trials: only with --committed")
    committed_trials = args.committed_trials or args.trials
    if committed_trials < args.trials:
        raise ValueError(f"--committed-trials: must be >= --trials ({args.trials}), got {committed_trials}")
    return name, paths, committed, committed_trials


def seed_set_main(args: argparse.Namespace) -> int:
    """Measure --seed-set's checkpoints alike, print each table's mean ± std and seed rows,
    and write them all to --json (`seed_sets` describes the file)."""
    from ..checkpoint import read_checkpoint  # imports torch

    name, paths, committed, committed_trials = seed_set_checkpoints(args)
    try:
        configs = {path: read_checkpoint(path)["config"] for path in paths}
    except ValueError as error:  # read_checkpoint names --checkpoint
        raise ValueError(str(error).replace("--checkpoint:", "--seed-set:", 1)) from None
    check_seed_set(configs)
    policies = [
        with_moves_masked(
            checkpoint_policy(path, temperature=args.temperature, seed=args.seed),
            args.mask_blocked_moves,
            args.mask_contact_moves,
        )
        for path in paths
    ]
    document = {
        "seed_set": row_name(name, args, bool(args.temperature)),
        "std": STD_NOTE,
        "checkpoints": [{"path": path, "run_seed": configs[path]["run"]["seed"]} for path in paths],
        "committed": committed,
        "protocol": {
            "trials": args.trials,
            "committed_trials": committed_trials if committed is not None else None,
            "seed": args.seed,
            "max_steps": args.max_steps,
            "temperature": args.temperature,
            "mask_blocked_moves": args.mask_blocked_moves,
            "mask_contact_moves": args.mask_contact_moves,
        },
        "tables": {},
    }
    for scenario, counts in tables(args):
        by_n = document["tables"][scenario] = {}
        for n in counts:
            seeds, committed_row = [], {}
            for i, policy in enumerate(policies):
                trials = committed_trials if i == committed else args.trials
                protocol = (args.trials, args.seed, args.max_steps)
                full, first = measure_with_first(policy, scenario, n, trials, *protocol)
                seeds.append(first)
                if i == committed:
                    committed_row["committed"] = full
            by_n[str(n)] = {**aggregate(seeds), "seeds": seeds, **committed_row}
        print(f"**{scenario}**\n\n{set_table(document, scenario)}", end="\n\n", flush=True)
    print(target_summary(document))
    write_json(args, document)
    return 0


if __name__ == "__main__":
    sys.exit(main())
