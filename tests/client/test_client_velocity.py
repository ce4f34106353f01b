"""The velocity action mode through `swarmnav.Client` and its Gymnasium and PettingZoo
adapters, against a real server on a loopback port, checked with those libraries' checkers."""

from __future__ import annotations

from copy import deepcopy

import grpc
import numpy as np
import pytest
from swarmnav import Client, InvalidArgumentError
from swarmnav.client import _step_request

gymnasium = pytest.importorskip("gymnasium")
pytest.importorskip("pettingzoo")

from gymnasium.spaces import Box  # noqa: E402
from gymnasium.utils.env_checker import (  # noqa: E402
    check_reset_return_type,
    check_reset_seed_determinism,
    check_space_limit,
    data_equivalence,
)
from gymnasium.utils.passive_env_checker import (  # noqa: E402
    check_action_space,
    check_obs,
    env_reset_passive_checker,
)
from pettingzoo.test import parallel_api_test, parallel_seed_test  # noqa: E402
from swarmnav.gymnasium import SwarmnavVectorEnv  # noqa: E402
from swarmnav.pettingzoo import SwarmnavParallelEnv  # noqa: E402

VELOCITY = {"action_mode": "velocity", "max_trial_steps": 25}
RESET = {"agent_count": 8, "world_count": 2, "config": VELOCITY}
A = 16


@pytest.fixture
def env(server_address: str):
    with Client(server_address, timeout=30.0) as client:
        client.reset(seed=4, **RESET)
        yield client


def test_the_behavior_spec_is_continuous(env: Client):
    spec = env.behavior_spec
    assert spec.action_mode == "velocity" and spec.continuous_size == 2
    assert spec.continuous_names == ("vx", "vy") and spec.max_speed == 1.0
    assert spec.action_count == 0 and spec.action_names == ()
    decision, _ = env.get_steps()
    assert decision.action_mask.all()


@pytest.mark.parametrize("streaming", [False, True])
def test_velocities_move_the_agents(server_address: str, streaming: bool):
    """Moving along the path direction (x v0) brings agents toward their goals; staying
    put keeps every observation."""
    with Client(server_address, timeout=30.0, streaming=streaming) as client:
        client.reset(seed=4, **RESET)
        spec = client.behavior_spec
        distance = spec.field("goal_distance").slice
        start, _ = client.get_steps()
        stay, _ = client.step()  # no actions set: zero velocities
        np.testing.assert_array_equal(stay.obs, start.obs)
        path = spec.field("path_direction").slice
        for _ in range(3):
            decision, _ = client.get_steps()
            client.set_actions(np.asarray(decision.obs[:, path], np.float64) * 5.0)  # scaled to v0
            client.step()
        moved, terminal = client.get_steps()
        ongoing = np.setdiff1d(np.arange(A), terminal.agent_id)
        assert np.all(moved.obs[ongoing, distance] < start.obs[ongoing, distance])


def test_set_action_for_agent_takes_a_vector(env: Client):
    env.set_action_for_agent(3, (0.5, -0.5))
    with pytest.raises(ValueError, match=r"^action\[0\]: \[nan"):
        env.set_action_for_agent(2, (np.nan, 0.0))
    with pytest.raises(ValueError, match=r"^action: expected shape \(1, 2\)"):
        env.set_action_for_agent(2, 1)
    env.step()


def test_bad_velocities_are_refused_before_sending(env: Client):
    with pytest.raises(ValueError, match=r"^actions: expected shape \(16, 2\)"):
        env.set_actions(np.zeros(A, np.int32))  # discrete actions in a velocity session
    with pytest.raises(ValueError, match=r"^actions\[5\]: \[inf, 0.0\] is not finite"):
        v = np.zeros((A, 2))
        v[5, 0] = np.inf
        env.set_actions(v)
    with pytest.raises(TypeError, match="^actions: expected velocities"):
        env.set_actions(np.full((A, 2), "x"))


def test_the_server_refuses_what_the_client_would_not_send(env: Client):
    """Requests built by hand: the server's own refusals name the field."""
    decision, _ = env.get_steps()
    stub, session = env._stub, env.session_id
    discrete = _step_request(session, np.zeros(A, np.int32), streaming=False)
    with pytest.raises(grpc.RpcError) as caught:
        stub.Step(discrete, timeout=30)
    assert "actions.actions: this session is in velocity mode" in caught.value.details()
    env.set_actions(np.zeros((A, 2)))
    env.step()
    assert env.step_index == 1


def test_a_discrete_session_refuses_velocities_in_the_client(server_address: str):
    with Client(server_address, timeout=30.0) as client:
        client.reset(seed=4, agent_count=8)
        assert client.behavior_spec.action_mode == "discrete"
        with pytest.raises(ValueError, match=r"^actions: expected shape \(8,\)"):
            client.set_actions(np.zeros((8, 2)))
        velocities = _step_request(client.session_id, np.zeros((8, 2), "<f4"), streaming=False)
        with pytest.raises(grpc.RpcError) as caught:
            client._stub.Step(velocities, timeout=30)
        assert caught.value.details().startswith("actions.velocities: this session is in discrete mode")


def test_masks_are_refused_in_velocity_mode(server_address: str):
    with Client(server_address, timeout=30.0) as client:
        with pytest.raises(InvalidArgumentError, match="config.mask_a0: masks discrete actions"):
            client.reset(config={"action_mode": "velocity", "mask_a0": True})


# --------------------------------------------------------------------------- Gymnasium


@pytest.fixture
def make_vector_env(server_address: str):
    made: list[SwarmnavVectorEnv] = []

    def make(**options) -> SwarmnavVectorEnv:
        made.append(SwarmnavVectorEnv(server_address, **{**RESET, **options}))
        return made[-1]

    yield make
    for env in made:
        env.close()


def _rollout(env: SwarmnavVectorEnv, seed: int, steps: int) -> list:
    env.action_space.seed(seed)
    history = [deepcopy(env.reset(seed=seed))]
    for _ in range(steps):
        history.append(deepcopy(env.step(env.action_space.sample())))
    return history


def test_gymnasium_box_action_space_and_checkers(make_vector_env):
    env = make_vector_env()
    assert env.single_action_space == Box(-1.0, 1.0, (2,), np.float32)
    assert env.action_space == Box(-1.0, 1.0, (A, 2), np.float32)
    check_action_space(env.single_action_space)
    check_space_limit(env.single_action_space, "action")
    check_reset_return_type(env)
    check_reset_seed_determinism(env)
    env_reset_passive_checker(env)
    first, second = _rollout(env, 5, 30), _rollout(env, 5, 30)
    assert data_equivalence(first, second, exact=True)
    for obs, *_ in first[1:]:
        check_obs(obs, env.observation_space, "step")
    ended = sum(int(step[2].sum() + step[3].sum()) for step in first[1:])
    assert ended > 0  # trials of 25 steps time out inside 30


def test_gymnasium_box_follows_the_speed(make_vector_env):
    env = make_vector_env(config={**VELOCITY, "speed": 0.5})
    assert env.single_action_space == Box(-0.5, 0.5, (2,), np.float32)


# --------------------------------------------------------------------------- PettingZoo


@pytest.fixture
def make_parallel_env(server_address: str):
    made: list[SwarmnavParallelEnv] = []

    def make(**options) -> SwarmnavParallelEnv:
        made.append(SwarmnavParallelEnv(server_address, **{**RESET, **options}))
        return made[-1]

    yield make
    for env in made:
        env.close()


def test_pettingzoo_parallel_api_test(make_parallel_env):
    env = make_parallel_env()
    assert env.action_space("agent_0") == Box(-1.0, 1.0, (2,), np.float32)
    parallel_api_test(env, num_cycles=40)


def test_pettingzoo_parallel_seed_test(make_parallel_env):
    parallel_seed_test(lambda: make_parallel_env(max_cycles=30), num_cycles=30)


def test_pettingzoo_steps_take_vectors(make_parallel_env):
    env = make_parallel_env()
    obs, _ = env.reset(seed=1)
    actions = {agent: env.action_space(agent).sample() for agent in env.agents}
    obs, rewards, terminations, truncations, infos = env.step(actions)
    assert set(obs) == set(env.possible_agents)
    assert all(info["action_mask"].all() for info in infos.values())
