"""Run the "always a0" policy on a swarmnav server and print trial counts and rates.

The Python twin of ``clients/node/examples/navigate.js``: the same arguments and, with
``--json``, the same one-line JSON object (a test checks both give the same figures for
the same seed)::

    python clients/python/examples/navigate.py --address 127.0.0.1:50051 --steps 500 --json
"""

from __future__ import annotations

import argparse
import json
import sys

import numpy as np
from swarmnav import Client, SwarmnavError
from swarmnav.steps import Outcome


def count_outcomes(address: str, scenario: str, agents: int, worlds: int, seed: int, steps: int) -> dict:
    """Step ``steps`` times with a0 for every agent; the ended trials by outcome."""
    counts = {outcome: 0 for outcome in Outcome}
    with Client(address) as env:
        env.reset(scenario, agent_count=agents, world_count=worlds, seed=seed)
        for _ in range(steps):
            decision, _ = env.get_steps()
            env.set_actions(np.zeros(len(decision), dtype=np.int32))  # a0 = navigate
            _, terminal = env.step()
            for outcome in terminal.outcome:
                counts[Outcome(int(outcome))] += 1
    trials = sum(counts.values())
    collided = counts[Outcome.COLLIDED_AGENT] + counts[Outcome.COLLIDED_STATIC]
    return {
        "scenario": scenario, "agents": agents, "worlds": worlds, "seed": seed, "steps": steps,
        "trials": trials, "arrived": counts[Outcome.ARRIVED], "collided": collided,
        "timeouts": counts[Outcome.TIMEOUT],
        "success_rate": counts[Outcome.ARRIVED] / trials if trials else None,
        "collision_rate": collided / trials if trials else None,
    }  # fmt: skip


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="navigate.py", description=__doc__.splitlines()[0])
    p.add_argument("--address", default="127.0.0.1:50051", help="HOST:PORT of the server")
    p.add_argument("--scenario", default="basic")
    p.add_argument("--agents", type=int, default=80, help="N per world")
    p.add_argument("--worlds", type=int, default=1)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--steps", type=int, default=500)
    p.add_argument("--json", action="store_true", help="one JSON object instead of a summary")
    args = p.parse_args(argv)
    if args.steps < 0:
        p.error(f"--steps: must be >= 0, got {args.steps}")
    try:
        figures = count_outcomes(args.address, args.scenario, args.agents, args.worlds, args.seed, args.steps)
    except SwarmnavError as error:
        print(f"navigate.py: {error}", file=sys.stderr)
        return 1
    if args.json:
        print(json.dumps(figures))
    else:
        rate = "n/a" if figures["trials"] == 0 else f"{figures['success_rate']:.3f}"
        collisions = "n/a" if figures["trials"] == 0 else f"{figures['collision_rate']:.3f}"
        print(f"{figures['scenario']}: N={figures['agents']} W={figures['worlds']} seed={figures['seed']}, "
              f"{figures['steps']} steps: {figures['trials']} trials, {figures['arrived']} arrived, "
              f"{figures['collided']} collided, {figures['timeouts']} timeouts; "
              f"success {rate}, collision {collisions}")  # fmt: skip
    return 0


if __name__ == "__main__":
    sys.exit(main())
