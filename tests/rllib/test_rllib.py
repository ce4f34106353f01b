"""swarmnav through RLlib (new API stack): the multi-agent env against a real server, and PPO
on a real two-node Ray cluster with a server SIGKILLed while it samples (``make test-rllib``)."""

from __future__ import annotations

import socket
from collections import Counter
from collections.abc import Callable

import pytest

# Bounds, not figures. On a machine busy with other work the env run took 20 s and the cluster
# run 100 s, but starved of CPU there a swarmnav-server took up to 190 s to listen (2.3 CPU-s)
# and the env run more than 120 s: the cluster run starts three servers (two, then the
# restarted env runner's).
ENV_TIMEOUT_S = 300.0
SERVER_STARTUP_TIMEOUT_S = 300.0
CLUSTER_TIMEOUT_S = 1200.0
ITERATIONS, ITERATIONS_AFTER = 2, 2
RECOVER_WITHIN_S = 360.0  # a restart includes a new server's startup
EPISODE_STEPS, MAX_TRIAL_STEPS = 100, 60  # seed 3: trials end at different steps
TOGETHER_TRIAL_STEPS = 25  # < the first arrival: every trial times out at once


def dead_address() -> str:
    """A loopback port that nothing listens on."""
    with socket.socket() as probe:
        probe.bind(("127.0.0.1", 0))
        return f"127.0.0.1:{probe.getsockname()[1]}"


@pytest.fixture(scope="module")
def env_run(run_driver: Callable[..., dict], server_address: str) -> dict:
    return run_driver("env", ENV_TIMEOUT_S, server=server_address, dead=dead_address(),
                      episode_steps=EPISODE_STEPS, max_trial_steps=MAX_TRIAL_STEPS,
                      together_trial_steps=TOGETHER_TRIAL_STEPS)  # fmt: skip


def test_env_fails_over_to_the_next_server_and_names_each_trials_agent(
    env_run: dict, server_address: str
) -> None:
    assert env_run["address"] == server_address  # the dead first address was passed over
    agents = [f"a{slot}t0" for slot in range(6)]  # 2 worlds x 3 agents
    assert env_run["possible_agents"] == agents
    assert env_run["reset_agents"] == sorted(agents)
    assert env_run["reset_shapes"] == [["action_mask", [6], "float32"], ["observations", [96], "float32"]]
    assert "Discrete(6)" in env_run["action_space"]


def test_a_trial_end_is_terminated_or_truncated_and_its_successor_appears(env_run: dict) -> None:
    events = env_run["events"]
    assert events, "no trial ended in the episode"
    outcomes = {event["outcome"] for event in events}
    assert "TIMEOUT" in outcomes  # max_trial_steps < episode_steps: some trials time out
    for event in events:
        timeout = event["outcome"] == "TIMEOUT"
        assert (event["terminated"], event["truncated"]) == (not timeout, timeout), event
        assert event["final_mask"] == [1.0] * 6  # no action is taken on a final observation
        last_step = event["step"] == env_run["steps"]
        assert event["successor_in_obs"] is not last_step  # no new trial at the episode's end
        assert not event["successor_has_reward"]
    trials = {}
    for event in events:  # each slot's trials count up from t0, one at a time
        assert event["trial"] == trials.get(event["slot"], 0), event
        trials[event["slot"]] = event["trial"] + 1
    assert env_run["outcomes"] == dict(Counter(event["outcome"] for event in events))
    assert env_run["uncovered"] == []  # an ended trial's id is in env.agents in its last step


def test_the_episode_ends_after_episode_steps_with_every_agent_truncated(env_run: dict) -> None:
    assert env_run["steps"] == EPISODE_STEPS
    ended_at_last = {e["name"] for e in env_run["events"] if e["step"] == EPISODE_STEPS}
    assert set(env_run["last_truncated"]) == ({"__all__"} | set(env_run["last_obs"])) - {
        e["name"] for e in env_run["events"] if e["step"] == EPISODE_STEPS and e["terminated"]
    }
    assert len(env_run["last_obs"]) == 6 and ended_at_last <= set(env_run["last_obs"])
    assert env_run["agents_after"] == []
    assert env_run["agent_steps"] == 6 * EPISODE_STEPS
    assert env_run["agents_after_reset"] == sorted(f"a{slot}t0" for slot in range(6))


def test_the_episode_ends_where_every_trial_ends_at_once(env_run: dict) -> None:
    together = env_run["together"]
    assert together["steps"] == TOGETHER_TRIAL_STEPS < EPISODE_STEPS
    assert [event["step"] for event in together["events"]] == [TOGETHER_TRIAL_STEPS] * 6
    assert {event["outcome"] for event in together["events"]} == {"TIMEOUT"}
    assert not any(event["successor_in_obs"] for event in together["events"])  # no a{i}t1
    assert together["last_obs"] == sorted(f"a{slot}t0" for slot in range(6))
    assert together["last_truncated"] == ["__all__", *together["last_obs"]]


def test_bad_actions_and_configs_are_refused_naming_the_field(env_run: dict) -> None:
    errors = env_run["errors"]
    assert "no action for agent 'a0t0'" in errors["missing"]
    assert "a99t0" in errors["unknown"]
    assert "unknown keys ['agents']" in errors["bad_key"]
    assert errors["bad_steps"].startswith("ValueError: episode_steps")
    assert "servers[0]: 'nowhere' is not HOST:PORT" in errors["bad_address"]
    assert errors["all_dead"].startswith("ConnectionError: no swarmnav server answered")
    assert errors["bad_startup"].startswith("ValueError: server_startup_timeout")


@pytest.fixture(scope="module")
def cluster_run(run_driver: Callable[..., dict], server_command: list[str]) -> dict:
    return run_driver(
        "cluster", CLUSTER_TIMEOUT_S, server_command=server_command, iterations=ITERATIONS,
        iterations_after=ITERATIONS_AFTER, kill_after_s=1.0, recover_within_s=RECOVER_WITHIN_S,
        server_startup_timeout_s=SERVER_STARTUP_TIMEOUT_S,
    )  # fmt: skip


def test_ppo_trains_on_two_env_runners_on_two_nodes_each_with_its_server(cluster_run: dict) -> None:
    before = sorted(cluster_run["runners_before"], key=lambda runner: runner["worker_index"])
    assert [runner["worker_index"] for runner in before] == [1, 2]
    assert {runner["node_id"] for runner in before} == set(cluster_run["nodes"].values())
    assert len({runner["server_address"] for runner in before}) == 2
    for runner in before:
        assert runner["server_address"].startswith("127.0.0.1:")
        assert runner["agent_steps"] > 0, runner  # each env runner sampled
        assert sum(runner["outcomes"].values()) > 0, runner  # and saw trials end
    first = cluster_run["iterations"][:ITERATIONS]
    assert all(it["agent_steps_sampled"] > 0 and it["losses"] for it in first)
    assert cluster_run["finite"]
    assert sum(first[-1]["trials"].values()) > 0  # the TrialMetrics callback counted them


def test_a_killed_server_s_env_runner_is_restarted_and_training_goes_on(cluster_run: dict) -> None:
    killed = cluster_run["killed"]
    after = {runner["worker_index"]: runner for runner in cluster_run["runners_after"]}
    assert cluster_run["healthy_after"] == 2
    assert cluster_run["iterations"][-1]["restarts"] >= 1
    restarted = after[killed["worker_index"]]
    assert restarted["server_pid"] != killed["server_pid"]  # a new server, on the same node
    assert restarted["node_id"] == killed["node_id"] and restarted["agent_steps"] > 0, restarted
    later = cluster_run["iterations"][ITERATIONS + 1 :]
    assert later and all(it["agent_steps_sampled"] > 0 and it["losses"] for it in later)
    assert max(it["wall_s"] for it in cluster_run["iterations"]) < RECOVER_WITHIN_S
