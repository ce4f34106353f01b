"""`swarmnav-eval`: run a checkpoint or a built-in policy in-process through the paper's
test protocol and print its table (success rate, collision rate, EDP mean/std).

``--render out.gif`` (or ``.png``: the last frame) renders one episode of the policy
instead: ``--render-steps`` steps of world ``--render-world`` from a fresh reset."""

from __future__ import annotations

import argparse
import csv
import sys
from pathlib import Path

import numpy as np
from swarmnav import strict_json
from swarmnav.cli_args import positive_int
from swarmnav_server.sim.evaluation import EvaluationResult, markdown_table
from swarmnav_server.sim.policies import POLICY_NAMES, step_policy
from swarmnav_server.sim.scenario import resolve_scenario
from swarmnav_server.sim.world import World

from ..policies import (
    LoadedPolicy,
    builtin_policy,
    checkpoint_policy,
    evaluate_policy,
    with_moves_masked,
)
from ..threads import inference_threads
from .extra import needs_trainer_extra
from .orca_flags import add_orca_arguments, orca_config
from .protocol import add_protocol_arguments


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
    which = p.add_mutually_exclusive_group()
    which.add_argument("--checkpoint", help="a swarmnav-train checkpoint (needs the trainer extra: torch)")
    which.add_argument("--policy", choices=POLICY_NAMES, help="a built-in policy (default navigate)")
    p.add_argument("--scenario", default="basic", help="built-in name or a YAML file")
    p.add_argument("--agents", type=agent_counts, default=None, help="N, or a list: 40,80,120")
    p.add_argument("--worlds", type=positive_int, default=1)
    add_protocol_arguments(p, trials=2000, max_steps=1_000_000)
    add_orca_arguments(p)
    p.add_argument(
        "--out", help="folder for results.csv/json and PNGs (trajectories, crowdedness, learning curve)"
    )
    p.add_argument("--json", action="store_true", help="print one JSON object instead of a table")
    render = p.add_argument_group("rendering an episode (instead of the protocol)")
    render.add_argument("--render", metavar="PATH",
                        help="write an animated GIF (.gif) or the last frame (.png)")
    render.add_argument("--render-steps", type=positive_int, default=300, help="steps to run (default 300)")
    render.add_argument("--render-every", type=positive_int, default=1,
                        help="one GIF frame per this many steps (default 1)")
    render.add_argument("--render-fps", type=positive_int, default=20,
                        help="GIF frames per second (default 20)")
    render.add_argument("--render-world", type=int, default=0, help="which of --worlds to draw (default 0)")
    render.add_argument("--render-dpi", type=positive_int, default=72, help="resolution (default 72)")
    return p


#: Flags of the test protocol that ``--render`` (one episode of ``--render-steps``) does not use.
PROTOCOL_ONLY = ("trials", "max_steps", "out", "json")


def parse(argv: list[str] | None) -> tuple[argparse.Namespace, list[str]]:
    """The arguments, and the `PROTOCOL_ONLY` flags given on the command line (as flags).

    Those start as None, which argparse keeps where a flag is absent; they then get their
    defaults, so a flag given with its default value still counts as given.
    """
    p = parser()
    args = p.parse_args(argv, namespace=argparse.Namespace(**dict.fromkeys(PROTOCOL_ONLY)))
    given = []
    for dest in PROTOCOL_ONLY:
        if getattr(args, dest) is None:
            setattr(args, dest, p.get_default(dest))
        else:
            given.append("--" + dest.replace("_", "-"))
    if args.agents is not None and len(args.agents) > 1:
        given.append("--agents with several counts")
    return args, given


def load_policy(args: argparse.Namespace) -> LoadedPolicy:
    if args.checkpoint:
        policy = checkpoint_policy(args.checkpoint, temperature=args.temperature, seed=args.seed)
    else:
        policy = builtin_policy(args.policy or "navigate", args.seed, orca_config(args))
    return with_moves_masked(policy, args.mask_blocked_moves, args.mask_contact_moves)


def result_rows(results: list[EvaluationResult]) -> list[dict]:
    return [{"agents": r.agent_count, "steps": r.steps, **r.summary.as_dict()} for r in results]


def record_episode(policy: LoadedPolicy, scenario, agents: int, steps: int, seed: int) -> tuple:
    """Positions [steps, N, 2] and trial ends [steps, N] of one world under ``policy``."""
    world = World(scenario, policy.world_config, agent_count=agents, world_count=1, seed=seed)
    batch = world.reset()
    act = policy.start()
    trials_ended = getattr(act, "trials_ended", None)
    positions = np.zeros((steps, agents, 2))
    ends = np.zeros((steps, agents), dtype=bool)
    for t in range(steps):
        previous = world.positions[0].copy()
        batch = step_policy(world, act, batch)
        ended = batch.trials["agent_id"][batch.trials["agent_id"] < agents]
        if trials_ended is not None:
            trials_ended(ended)
        positions[t] = world.positions[0]
        positions[t, ended] = previous[ended]  # where the trial ended, not the new start
        ends[t, ended] = True
    return world.layouts[0], positions, ends


def write_outputs(
    out: Path, policy: LoadedPolicy, scenario, results: list[EvaluationResult], seed: int
) -> None:
    from ..plots import plot_crowdedness, plot_learning_curve, plot_trajectories

    out.mkdir(parents=True, exist_ok=True)
    rows = result_rows(results)
    with (out / "results.csv").open("w", newline="", encoding="utf-8") as file:
        writer = csv.DictWriter(file, fieldnames=list(rows[0]))
        writer.writeheader()
        writer.writerows(rows)
    document = {"policy": policy.name, "scenario": scenario.name, "results": rows}
    (out / "results.json").write_text(strict_json.dumps(document, indent=2), encoding="utf-8")
    layout, positions, ends = record_episode(policy, scenario, results[0].agent_count, 400, seed)
    title = f"{policy.name}, {scenario.name}"
    plot_trajectories(
        out / "trajectories.png", layout, positions, ends, f"{title}, N={results[0].agent_count}"
    )
    plot_crowdedness(out / "crowdedness.png", [(r.agent_count, r.crowdedness) for r in results], title)
    if policy.progress:
        plot_learning_curve(out / "learning_curve.png", policy.progress, f"training of {policy.name}")


def render_episode(args: argparse.Namespace, policy: LoadedPolicy, scenario) -> int:
    """``--render``: record one episode and draw it; prints the file written."""
    from ..render import FORMATS, record, render

    if Path(args.render).suffix.lower() not in FORMATS:
        print(f"swarmnav-eval: --render {args.render}: the file must end in .gif or .png", file=sys.stderr)
        return 2
    agents = (args.agents or [scenario.agent_count])[0]
    try:
        episode = record(
            policy, scenario, agents, args.render_steps, args.render_world, args.worlds, args.seed
        )
    except ValueError as error:
        print(f"swarmnav-eval: {error}", file=sys.stderr)
        return 2
    path = render(episode, args.render, fps=args.render_fps, every=args.render_every, dpi=args.render_dpi)
    print(f"rendered {episode.steps} steps of {episode.title} to {path}")
    return 0


@needs_trainer_extra("swarmnav-eval")
def main(argv: list[str] | None = None) -> int:
    args, protocol_flags = parse(argv)
    if args.render and protocol_flags:
        print(
            f"swarmnav-eval: --render draws one episode of --render-steps steps instead of the test "
            f"protocol, so it takes no {', '.join(protocol_flags)}: drop them, or --render",
            file=sys.stderr,
        )
        return 2
    try:
        scenario = resolve_scenario(args.scenario)
    except (ValueError, OSError) as error:
        print(f"swarmnav-eval: --scenario: {error}", file=sys.stderr)
        return 2
    try:
        policy = load_policy(args)
    except (ValueError, OSError) as error:
        print(f"swarmnav-eval: {error}", file=sys.stderr)
        return 2
    with inference_threads(bool(args.checkpoint)):
        if args.render:
            return render_episode(args, policy, scenario)
        results = [
            evaluate_policy(policy, scenario, n, args.trials, args.worlds, args.seed, args.max_steps)
            for n in (args.agents or [scenario.agent_count])
        ]
    if args.out:
        write_outputs(Path(args.out), policy, scenario, results, args.seed)
    if args.json:
        document = {"policy": policy.name, "scenario": scenario.name, "results": result_rows(results)}
        print(strict_json.dumps(document))
    else:
        print(f"policy {policy.name}, scenario {scenario.name}")
        print(markdown_table(results))
    return 0


if __name__ == "__main__":
    sys.exit(main())
