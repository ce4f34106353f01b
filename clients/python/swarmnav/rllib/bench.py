"""RLlib's sampling rate on swarmnav: agent-steps/s of 1, 2, ... env runners against given servers.

The RLlib half of ``swarmnav-bench rllib`` (server/swarmnav_server/bench/rllib.py), run in a
venv with ray[rllib]: ``python -m swarmnav.rllib.bench JSON_SETTINGS`` prints one JSON line.
One local Ray and one PPO algorithm with as many env runners as the largest count; a count
``k`` is timed by sampling with env runners 1..k at once (the others idle), so Ray and the
algorithm are built once. Env runner ``i`` talks to ``servers[i - 1]``.
"""

from __future__ import annotations

import functools
import json
import sys
import time
from collections.abc import Mapping, Sequence
from typing import Any

import ray

from .config import ppo_config


def sample_agent_steps(runner: Any, env_steps: int) -> int:
    """On an env runner: sample ``env_steps`` env steps; the agent-steps its env stepped."""
    env = runner.env.envs[0].unwrapped
    before = env.agent_steps
    runner.sample(num_timesteps=env_steps, random_actions=False)
    return env.agent_steps - before


def measure_sampling(
    servers: Sequence[str],
    env_runner_counts: Sequence[int],
    env_config: Mapping[str, Any],
    *,
    frame_stack: int,
    model: Mapping[str, Any],
    seconds: float,
    fragment: int,
) -> dict[str, Any]:
    """Agent-steps/s sampled by each count of env runners, each over about ``seconds``.

    Each round asks every timed env runner for ``fragment`` env steps and waits for all of
    them; one untimed round with every env runner comes first (connectors, first forward
    passes). Needs ``len(servers) >= max(env_runner_counts)``.
    """
    most = max(env_runner_counts)
    if len(servers) < most:
        raise ValueError(f"servers: {most} env runners need {most} servers, got {len(servers)}")
    ray.init(num_cpus=most + 1, include_dashboard=False, log_to_driver=False)
    try:
        config = (
            ppo_config({**env_config, "servers": list(servers)}, frame_stack=frame_stack, model=dict(model))
            .env_runners(num_env_runners=most, num_cpus_per_env_runner=1, rollout_fragment_length=fragment)
            .learners(num_learners=0)
        )
        started = time.monotonic()
        algo = config.build_algo()
        build_s = time.monotonic() - started
        group, sample = algo.env_runner_group, functools.partial(sample_agent_steps, env_steps=fragment)
        group.foreach_env_runner(sample, local_env_runner=False)  # warm-up
        rows = []
        for count in env_runner_counts:
            ids = list(range(1, count + 1))
            steps = rounds = 0
            begin = time.monotonic()
            while rounds == 0 or time.monotonic() - begin < seconds:
                steps += sum(group.foreach_env_runner(sample, local_env_runner=False, remote_worker_ids=ids))
                rounds += 1
            wall = time.monotonic() - begin
            rows.append({"env_runners": count, "agent_steps_per_s": steps / wall, "agent_steps": steps,
                         "rounds": rounds, "seconds": wall})  # fmt: skip
        algo.stop()
        return {"ray": ray.__version__, "build_s": build_s, "fragment": fragment, "rows": rows}
    finally:
        ray.shutdown()


def main(argv: Sequence[str] | None = None) -> None:
    settings = json.loads((sys.argv[1:] if argv is None else argv)[0])
    result = measure_sampling(
        settings["servers"], settings["env_runners"], settings["env_config"],
        frame_stack=settings["frame_stack"], model=settings["model"], seconds=settings["seconds"],
        fragment=settings["fragment"],
    )  # fmt: skip
    print(json.dumps(result), flush=True)


if __name__ == "__main__":
    main()
