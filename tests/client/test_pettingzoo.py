"""`SwarmnavParallelEnv` against a real server, checked with PettingZoo's own tests."""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("pettingzoo")

from pettingzoo.test import parallel_api_test, parallel_seed_test  # noqa: E402
from swarmnav import Outcome  # noqa: E402
from swarmnav.pettingzoo import SwarmnavParallelEnv  # noqa: E402

RESET_ARGS = {"agent_count": 8, "world_count": 2, "config": {"max_trial_steps": 15}}


@pytest.fixture
def make_env(server_address: str):
    made: list[SwarmnavParallelEnv] = []

    def make(**options) -> SwarmnavParallelEnv:
        made.append(SwarmnavParallelEnv(server_address, **{**RESET_ARGS, **options}))
        return made[-1]

    yield make
    for env in made:
        env.close()


def test_parallel_api_test(make_env):
    parallel_api_test(make_env(), num_cycles=40)


def test_parallel_seed_test(make_env):
    parallel_seed_test(lambda: make_env(max_cycles=30), num_cycles=30)


def test_agents_and_spaces(make_env):
    env = make_env()
    assert env.possible_agents == [f"agent_{i}" for i in range(16)]
    obs, infos = env.reset(seed=0)
    assert env.agents == env.possible_agents
    for agent in env.agents:
        assert obs[agent] in env.observation_space(agent)
        assert env.action_space(agent).n == 6
        assert infos[agent]["action_mask"].shape == (6,)


def test_ended_trials_are_reported_in_infos_and_agents_stay(make_env):
    env = make_env(max_cycles=200)
    env.reset(seed=1)
    ended = 0
    for _ in range(40):
        obs, rewards, terminations, truncations, infos = env.step(dict.fromkeys(env.agents, 0))
        assert env.agents == env.possible_agents
        assert not any(terminations.values()) and not any(truncations.values())
        decision, terminal = env.client.get_steps()
        for agent_id in terminal:
            info = infos[f"agent_{agent_id}"]
            step = terminal[agent_id]
            assert np.array_equal(info["final_observation"], step.obs)
            assert np.array_equal(obs[f"agent_{agent_id}"], decision[agent_id].obs)
            assert rewards[f"agent_{agent_id}"] == pytest.approx(step.reward)
            assert info["outcome"] is step.outcome
            assert info["trial_truncated"] == (step.outcome is Outcome.TIMEOUT)
            assert info["trial_terminated"] != info["trial_truncated"]
            assert info["trial"]["agent_id"] == agent_id
            ended += 1
        quiet = set(env.agents) - {f"agent_{i}" for i in terminal}
        assert not any(infos[a]["trial_terminated"] or infos[a]["trial_truncated"] for a in quiet)
    assert ended > 0


def test_max_cycles_truncates_every_agent(make_env):
    env = make_env(max_cycles=3)
    env.reset(seed=2)
    for step in range(3):
        assert len(env.agents) == 16
        _, _, terminations, truncations, _ = env.step(dict.fromkeys(env.agents, 1))
        assert all(truncations.values()) == (step == 2)
    assert all(truncations.values()) and not any(terminations.values())
    assert len(truncations) == 16 and env.agents == []
    with pytest.raises(RuntimeError, match="reset"):
        env.step({})


def test_every_agent_must_act(make_env):
    env = make_env()
    env.reset(seed=0)
    actions = dict.fromkeys(env.agents, 0)
    del actions["agent_3"]
    with pytest.raises(ValueError, match="agent_3"):
        env.step(actions)
    with pytest.raises(ValueError, match="unknown agents"):
        env.step({**dict.fromkeys(env.agents, 0), "agent_99": 0})
