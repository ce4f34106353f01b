"""`SwarmnavVectorEnv` against a real server, checked with Gymnasium's own checkers."""

from __future__ import annotations

from copy import deepcopy

import numpy as np
import pytest

gymnasium = pytest.importorskip("gymnasium")

from gymnasium.spaces import Box, Discrete, MultiDiscrete  # noqa: E402
from gymnasium.utils.env_checker import (  # noqa: E402
    check_reset_options,
    check_reset_return_info_deprecation,
    check_reset_return_type,
    check_reset_seed_determinism,
    check_seed_deprecation,
    check_space_limit,
    data_equivalence,
)
from gymnasium.utils.passive_env_checker import (  # noqa: E402
    check_action_space,
    check_obs,
    check_observation_space,
    data_shares_objects,
    env_reset_passive_checker,
)
from gymnasium.vector import AutoresetMode  # noqa: E402
from gymnasium.wrappers.vector import RecordEpisodeStatistics  # noqa: E402
from swarmnav import Outcome  # noqa: E402
from swarmnav.gymnasium import SwarmnavVectorEnv  # noqa: E402

AGENTS, WORLDS = 12, 2


@pytest.fixture
def make_env(server_address: str):
    made: list[SwarmnavVectorEnv] = []

    def make(**reset_args) -> SwarmnavVectorEnv:
        reset_args = {"agent_count": AGENTS, "world_count": WORLDS,
                      "config": {"max_trial_steps": 25}, **reset_args}  # fmt: skip
        made.append(SwarmnavVectorEnv(server_address, **reset_args))
        return made[-1]

    yield make
    for env in made:
        env.close()


def test_spaces(make_env):
    env = make_env()
    assert env.num_envs == AGENTS * WORLDS
    assert env.metadata["autoreset_mode"] is AutoresetMode.SAME_STEP
    assert isinstance(env.single_observation_space, Box)
    assert env.single_observation_space.shape == (env.client.behavior_spec.observation_size,)
    assert env.single_action_space == Discrete(6)
    assert env.action_space == MultiDiscrete([6] * env.num_envs)
    assert env.observation_space.shape == (env.num_envs, *env.single_observation_space.shape)
    check_observation_space(env.single_observation_space)
    check_action_space(env.single_action_space)
    check_space_limit(env.single_observation_space, "observation")


def test_gymnasium_reset_checks(make_env):
    env = make_env()
    check_seed_deprecation(env)
    check_reset_return_info_deprecation(env)
    check_reset_return_type(env)
    check_reset_seed_determinism(env)
    check_reset_options(env)
    env_reset_passive_checker(env)


def _rollout(env: SwarmnavVectorEnv, seed: int, steps: int) -> list:
    env.action_space.seed(seed)
    history = [deepcopy(env.reset(seed=seed))]
    for _ in range(steps):
        history.append(deepcopy(env.step(env.action_space.sample())))
    return history


def test_seeding_is_deterministic(make_env):
    env = make_env()
    first, second = _rollout(env, 5, 30), _rollout(env, 5, 30)
    assert data_equivalence(first, second, exact=True)
    other = _rollout(env, 6, 1)
    assert not data_equivalence(first[0][0], other[0][0])


def test_reset_and_step_shapes_dtypes_and_spaces(make_env):
    env = make_env()
    obs, info = env.reset(seed=1)
    check_obs(obs, env.observation_space, "reset")
    assert info["action_mask"].shape == (env.num_envs, 6)
    previous = (obs, info)
    env.action_space.seed(1)
    for _ in range(30):
        obs, reward, terminated, truncated, info = env.step(env.action_space.sample())
        check_obs(obs, env.observation_space, "step")
        assert obs.dtype == np.float32 and obs.flags.writeable
        for array, dtype in ((reward, np.float32), (terminated, bool), (truncated, bool)):
            assert array.shape == (env.num_envs,) and array.dtype == dtype
        assert not np.any(terminated & truncated)
        assert not data_shares_objects(previous, (obs, info))
        previous = (obs, info)


@pytest.mark.parametrize("observation_dtype", ["float16", "uint8"])
def test_compact_observations_stay_in_their_space(make_env, observation_dtype: str):
    env = make_env(observation_dtype=observation_dtype)
    expected = np.float16 if observation_dtype == "float16" else np.float32
    assert env.single_observation_space.dtype == expected
    obs, _ = env.reset(seed=2)
    assert obs in env.observation_space
    for _ in range(10):
        obs, *_ = env.step(np.zeros(env.num_envs, dtype=np.int64))
        assert obs in env.observation_space


def test_same_step_autoreset_reports_the_ended_trial(make_env):
    env = make_env()
    env.reset(seed=3)
    ended_steps = 0
    for _ in range(60):
        obs, reward, terminated, truncated, info = env.step(np.zeros(env.num_envs, dtype=int))
        decision, terminal = env.client.get_steps()
        done = terminated | truncated
        if not done.any():
            assert "final_obs" not in info
            continue
        ended_steps += 1
        assert np.array_equal(info["_final_obs"], done)
        final_info = info["final_info"]
        for i in np.flatnonzero(done):
            row = terminal.agent_id_to_index[i]
            assert np.array_equal(info["final_obs"][i], terminal.obs[row])  # the ended trial's
            assert np.array_equal(obs[i], decision.obs[i])  # already the new trial's first
            assert not np.array_equal(obs[i], info["final_obs"][i])
            assert reward[i] == terminal.reward[row]
            outcome = Outcome(final_info["outcome"][i])
            assert truncated[i] == (outcome is Outcome.TIMEOUT) != terminated[i]
        assert all(info["final_obs"][i] is None for i in np.flatnonzero(~done))
        assert np.array_equal(final_info["_outcome"], done)
    assert ended_steps > 0
    assert truncated.any() or ended_steps > 1


def test_episode_statistics_match_the_trial_records(make_env):
    env = RecordEpisodeStatistics(make_env())  # Gymnasium's wrapper honours SAME_STEP
    env.reset(seed=4)
    episodes = 0
    for _ in range(60):
        _, _, terminated, truncated, info = env.step(np.zeros(env.num_envs, dtype=int))
        done = terminated | truncated
        if done.any():
            lengths = info["episode"]["l"][done]
            assert lengths.tolist() == info["final_info"]["step_count"][done].tolist()
            episodes += int(done.sum())
    assert episodes > 0 and env.episode_count == episodes


def test_constructor_refuses_a_seed(server_address: str):
    with pytest.raises(TypeError, match="seed"):
        SwarmnavVectorEnv(server_address, seed=1)
