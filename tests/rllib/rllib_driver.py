"""Runs in ``.venv-rllib`` (Ray's RLlib, the repo's client on PYTHONPATH): ``rllib_driver.py MODE
JSON_ARGS``; prints one JSON line of what it saw for the test to check.

- ``env``: `SwarmnavMultiAgentEnv` alone against ``args["server"]`` (started by the test):
  agent ids, trial ends, masks, the episode's end, a dead address failed over, bad configs,
  and an episode whose trials all end in one step.
- ``cluster``: a `ray.cluster_utils.Cluster` of a head and a worker node, PPO with one env
  runner pinned to each (a custom resource per node), each with a swarmnav-server of its
  own; a few iterations, then one server SIGKILLed while sampling and a few more.
"""

from __future__ import annotations

import json
import math
import os
import signal
import sys
import threading
import time
from typing import Any

import numpy as np


def emit(result: dict[str, Any]) -> None:
    print(json.dumps(result, default=str), flush=True)


def first_allowed(obs: dict[str, dict[str, np.ndarray]], done: set[str]) -> dict[str, int]:
    return {name: int(np.argmax(o["action_mask"])) for name, o in obs.items() if name not in done}


def env_mode(args: dict[str, Any]) -> dict[str, Any]:
    from swarmnav.rllib import SwarmnavMultiAgentEnv

    base = {"agent_count": 3, "world_count": 2, "episode_steps": args["episode_steps"],
            "config": {"max_trial_steps": args["max_trial_steps"]}}  # fmt: skip
    env = SwarmnavMultiAgentEnv({**base, "servers": [args["dead"], args["server"]]})
    out: dict[str, Any] = {"address": env.client.target, "possible_agents": env.possible_agents,
                           "action_space": str(env.agent_action_space)}  # fmt: skip
    obs, _ = env.reset(seed=3)
    out["reset_agents"] = sorted(obs)
    out["reset_shapes"] = sorted({(k, v.shape, str(v.dtype)) for o in obs.values() for k, v in o.items()})
    out["reset_shapes"] = [[key, list(shape), dtype] for key, shape, dtype in out["reset_shapes"]]
    out.update(run_episode(env, obs), agents_after=env.agents, outcomes=dict(env.outcomes),
               agent_steps=env.agent_steps)  # fmt: skip
    obs, _ = env.reset(seed=3)
    out["agents_after_reset"] = sorted(obs)
    errors = {}
    for key, action in (("missing", {}), ("unknown", {**first_allowed(obs, set()), "a99t0": 0})):
        try:
            env.step(action)
        except ValueError as error:
            errors[key] = str(error)
    env.close()
    bad_configs = {"bad_key": {"agents": 3}, "bad_steps": {"episode_steps": 0},
                   "bad_address": {"servers": ["nowhere"]}, "bad_startup": {"server_startup_timeout": 0},
                   "all_dead": {"servers": [args["dead"]], "retries": 0, "timeout": 2.0}}  # fmt: skip
    for key, config in bad_configs.items():
        try:
            SwarmnavMultiAgentEnv({**base, **config}).close()
        except (ValueError, ConnectionError) as error:
            errors[key] = f"{type(error).__name__}: {error}"
    out["errors"] = errors
    # Every trial of the episode times out in the same step (all start at the reset).
    config = {"max_trial_steps": args["together_trial_steps"]}
    together = SwarmnavMultiAgentEnv({**base, "servers": [args["server"]], "config": config})
    obs, _ = together.reset(seed=3)
    out["together"] = run_episode(together, obs)
    together.close()
    return out


def run_episode(env: Any, obs: dict[str, dict[str, np.ndarray]]) -> dict[str, Any]:
    """One episode from its reset observations ``obs``, the first allowed action for each
    agent: its length, each trial end and the last step's agents."""
    from swarmnav.rllib import parse_agent_name

    done: set[str] = set()
    events: list[dict[str, Any]] = []
    uncovered: list[int] = []  # steps whose ids are not all in env.agents
    steps = 0
    while True:
        acting = first_allowed(obs, done)
        obs, rewards, terminateds, truncateds, infos = env.step(acting)
        steps += 1
        for name in obs:
            if terminateds.get(name) or truncateds.get(name):
                done.add(name)
        for name, info in infos.items():
            slot, trial = parse_agent_name(name)
            events.append({
                "step": steps, "name": name, "slot": slot, "trial": trial, "outcome": info["outcome"],
                "terminated": terminateds[name], "truncated": truncateds[name], "reward": rewards[name],
                "final_mask": obs[name]["action_mask"].tolist(),
                "successor_in_obs": f"a{slot}t{trial + 1}" in obs,
                "successor_has_reward": f"a{slot}t{trial + 1}" in rewards,
            })  # fmt: skip
        if truncateds["__all__"]:
            break
        if set(obs) - set(env.agents):  # RLlib's env check: every id a step reports is an agent
            uncovered.append(steps)
    return {"steps": steps, "events": events, "uncovered": uncovered, "last_obs": sorted(obs),
            "last_truncated": sorted(n for n, t in truncateds.items() if t)}  # fmt: skip


def runner_state(runner: Any) -> dict[str, Any]:
    """What an env runner reports about itself: its node, its env's server and counts."""
    import ray

    env = runner.env.envs[0].unwrapped
    return {"worker_index": runner.worker_index, "node_id": ray.get_runtime_context().get_node_id(),
            "pid": os.getpid(), "server_pid": env.server_pid, "server_address": env.client.target,
            "agent_steps": env.agent_steps, "outcomes": dict(env.outcomes)}  # fmt: skip


def agent_steps_sampled(runners: dict[str, Any]) -> float:
    """The agent-steps the env runners sampled in the iteration: RLlib counts them per agent
    id (NaN for an id that did not step in it)."""
    counts = runners.get("num_agent_steps_sampled", {})
    values = counts.values() if isinstance(counts, dict) else [counts]
    return sum(float(value) for value in values if math.isfinite(float(value)))


def learner_losses(result: dict[str, Any]) -> dict[str, float]:
    from swarmnav.rllib import POLICY_ID

    stats = result["learners"][POLICY_ID]
    keys = ("policy_loss", "vf_loss", "entropy", "total_loss")
    return {key: float(stats[key]) for key in keys if key in stats}


def cluster_mode(args: dict[str, Any]) -> dict[str, Any]:
    import ray
    from ray.cluster_utils import Cluster
    from swarmnav.rllib import TRIALS_KEY, ppo_config

    node_args = {"num_cpus": 1, "include_dashboard": False, "object_store_memory": 80 * 2**20}
    cluster = Cluster(initialize_head=True, head_node_args={**node_args, "resources": {"swarmnav_runner": 1}})
    worker = cluster.add_node(**{k: v for k, v in node_args.items() if k != "include_dashboard"},
                              resources={"swarmnav_runner": 1})  # fmt: skip
    ray.init(address=cluster.address, log_to_driver=False)
    out: dict[str, Any] = {"nodes": {"head": cluster.head_node.node_id, "worker": worker.node_id}}
    env_config = {"server_command": args["server_command"], "agent_count": 4, "world_count": 1,
                  "episode_steps": 100, "config": {"max_trial_steps": 40}, "timeout": 10.0,
                  "server_startup_timeout": args["server_startup_timeout_s"]}  # fmt: skip
    config = (
        ppo_config(env_config, frame_stack=3, model={"hidden_units": 32, "layers": 2})
        .env_runners(num_env_runners=2, num_cpus_per_env_runner=0, rollout_fragment_length=50,
                     custom_resources_per_env_runner={"swarmnav_runner": 1}, sample_timeout_s=120.0)
        .learners(num_learners=0)
        .training(train_batch_size_per_learner=400, minibatch_size=200, num_epochs=1, lr=3e-4)
        .fault_tolerance(restart_failed_env_runners=True, delay_between_env_runner_restarts_s=1.0,
                         env_runner_health_probe_timeout_s=10.0)
    )  # fmt: skip
    started = time.monotonic()
    algo = config.build_algo()
    out["build_s"] = time.monotonic() - started
    iterations: list[dict[str, Any]] = []

    def train(label: str) -> None:
        begin = time.monotonic()
        result = algo.train()
        runners = result.get("env_runners", {})
        iterations.append({
            "label": label, "wall_s": time.monotonic() - begin, "losses": learner_losses(result),
            "agent_steps_sampled": agent_steps_sampled(runners),
            "trials": runners.get(TRIALS_KEY, {}),
            "restarts": algo.env_runner_group.num_remote_worker_restarts(),
        })  # fmt: skip

    for i in range(args["iterations"]):
        train(f"before-{i}")
    out["runners_before"] = algo.env_runner_group.foreach_env_runner(runner_state, local_env_runner=False)
    victim = out["runners_before"][0]
    killer = threading.Timer(args["kill_after_s"], os.kill, (victim["server_pid"], signal.SIGKILL))
    killer.start()
    train("kill")
    killer.join()
    out["killed"] = {key: victim[key] for key in ("worker_index", "server_pid", "node_id")}
    deadline = time.monotonic() + args["recover_within_s"]
    for i in range(args["iterations_after"]):
        train(f"after-{i}")
    while algo.env_runner_group.num_healthy_remote_workers() < 2 and time.monotonic() < deadline:
        train("recovering")
    if algo.env_runner_group.num_healthy_remote_workers() == 2:
        train("recovered")  # the restarted env runner samples with its new server
    out["runners_after"] = algo.env_runner_group.foreach_env_runner(runner_state, local_env_runner=False)
    out["iterations"] = iterations
    out["healthy_after"] = algo.env_runner_group.num_healthy_remote_workers()
    algo.stop()
    ray.shutdown()
    cluster.shutdown()
    return out


def main() -> None:
    mode, args = sys.argv[1], json.loads(sys.argv[2])
    result = {"env": env_mode, "cluster": cluster_mode}[mode](args)
    losses = [value for it in result.get("iterations", []) for value in it["losses"].values()]
    result["finite"] = all(math.isfinite(value) for value in losses)
    emit(result)


if __name__ == "__main__":
    main()
    sys.stdout.flush()
    os._exit(0)  # Ray's threads may linger; the result is out
