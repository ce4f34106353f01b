"""Client-side checks that refuse a call before anything is sent (no server)."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import grpc
import numpy as np
import pytest
from swarmnav import Client, InvalidArgumentError, NotFoundError, SwarmnavError
from swarmnav.client import _check_actions, _reset_request, _step_request
from swarmnav.errors import error_from_status
from swarmnav.steps import behavior_spec_from_proto
from swarmnav.tensors import from_tensor
from swarmnav.v1 import simulator_pb2 as pb
from swarmnav.v1 import tensor_pb2

CLIENT_DIR = Path(__file__).resolve().parents[2] / "clients" / "python" / "swarmnav"
SIX = 6  # the simulator's action count


def action_count(names: list[str]) -> int:
    """The action count of a BehaviorSpec message with these action names, as the client decodes it."""
    return behavior_spec_from_proto(pb.BehaviorSpec(action=pb.ActionSpec(action_names=names))).action_count


@pytest.mark.parametrize(
    ("actions", "error", "match"),
    [
        (np.zeros(3, np.int32), ValueError, r"actions: expected shape \(4,\).*got \(3,\)"),
        (np.zeros((4, 2), np.int32), ValueError, r"actions: expected shape \(4,\)"),
        (np.array([0, 1, 6, 0]), ValueError, r"actions\[2\]: 6 is not an action index"),
        (np.array([0, -1, 0, 0]), ValueError, r"actions\[1\]: -1"),
        (np.array([0.5, 0, 0, 0]), TypeError, "actions: expected integer action indices"),
        (np.array(["a"] * 4), TypeError, "actions: expected an integer array"),
    ],
)
def test_bad_actions_are_refused_with_the_argument_named(actions, error, match):
    with pytest.raises(error, match=match):
        _check_actions(actions, 4, SIX)


def test_actions_are_coerced_like_action_tuple():
    assert _check_actions([0, 1, 2, 5], 4, SIX).dtype.kind == "i"
    assert _check_actions(np.array([[1], [2]], dtype=np.uint8), 2, SIX).tolist() == [1, 2]
    assert _check_actions(np.array([1.0, 2.0]), 2, SIX).dtype == np.int32
    big_endian = np.array([3, 4], dtype=">i4")
    request = _step_request("s", _check_actions(big_endian, 2, SIX), streaming=False)
    assert from_tensor(request.actions.actions).tolist() == [3, 4]


def test_the_action_range_is_the_spec_s_action_count():
    four = action_count(["navigate", "stay", "forward", "backward"])
    assert four == 4
    with pytest.raises(ValueError, match=r"actions\[1\]: 4 is not an action index in \[0, 4\)"):
        _check_actions([3, 4], 2, four)
    eight = action_count([f"a{i}" for i in range(8)])
    assert _check_actions([6, 7], 2, eight).tolist() == [6, 7]
    with pytest.raises(ValueError, match=r"in \[0, 8\)"):
        _check_actions([8, 0], 2, eight)


def test_step_request_carries_the_action_tensor_directly():
    request = _step_request("abc", np.array([0, 5, 2], dtype=np.int8), streaming=True)
    assert request.session_id == "abc"
    assert request.actions.actions.dtype == tensor_pb2.DATA_TYPE_INT8
    assert list(request.actions.actions.shape) == [3]
    assert not request.actions.HasField("agent_ids")  # follows DecisionSteps order


def _reset(**overrides):
    args = dict(scenario=None, agent_count=0, world_count=1, seed=0, config=None,
                observation_dtype="float32", inline_scenario=None, arena_size=None)  # fmt: skip
    args.update(overrides)
    return _reset_request(**args)


@pytest.mark.parametrize(
    ("overrides", "error", "match"),
    [
        ({"seed": -1}, ValueError, "seed: must be in"),
        ({"seed": 2**32}, ValueError, "seed: must be in"),
        ({"seed": 1.5}, TypeError, "seed: expected an integer"),
        ({"world_count": 0}, ValueError, "world_count: must be in"),
        ({"agent_count": True}, TypeError, "agent_count: expected an integer"),
        ({"observation_dtype": "float64"}, ValueError, "observation_dtype: expected one of"),
        ({"observation_dtype": "bogus"}, ValueError, "observation_dtype: expected one of"),
        ({"arena_size": -3.0}, ValueError, "arena_size: must be"),
        ({"scenario": "basic", "inline_scenario": "x"}, ValueError, "give one, not both"),
        ({"config": {"nope": 1}}, ValueError, r"config\.nope: unknown key"),
    ],
)
def test_bad_reset_arguments_are_named(overrides, error, match):
    with pytest.raises(error, match=match):
        _reset(**overrides)


def test_reset_request_defaults_to_basic():
    request = _reset(observation_dtype=np.uint8, arena_size=50)
    assert request.scenario_name == "basic"
    assert request.observation_dtype == tensor_pb2.DATA_TYPE_UINT8
    assert request.arena_size == 50.0
    assert _reset(inline_scenario="name: x").inline_scenario == "name: x"


def test_constructor_arguments_are_checked():
    with pytest.raises(ValueError, match="timeout"):
        Client("127.0.0.1:1", timeout=0)
    with pytest.raises(ValueError, match="retries"):
        Client("127.0.0.1:1", retries=-1)


def test_session_calls_before_reset_are_refused():
    with Client("127.0.0.1:1") as env:  # nothing listens; nothing is sent
        for call in (env.get_steps, env.step, lambda: env.behavior_spec, lambda: env.trials):
            with pytest.raises(RuntimeError, match="reset"):
                call()
        with pytest.raises(RuntimeError, match="send"):
            env.recv()
    with pytest.raises(RuntimeError, match="closed"):
        env.reset()


def test_status_codes_map_to_error_classes():
    error = error_from_status(grpc.StatusCode.INVALID_ARGUMENT, "actions.actions: bad")
    assert isinstance(error, InvalidArgumentError) and isinstance(error, SwarmnavError)
    assert error.details == "actions.actions: bad" and error.code is grpc.StatusCode.INVALID_ARGUMENT
    assert "actions.actions: bad" in str(error)
    assert type(error_from_status(grpc.StatusCode.NOT_FOUND, "x")) is NotFoundError
    assert type(error_from_status(grpc.StatusCode.DATA_LOSS, "x")) is SwarmnavError


def test_client_package_knows_nothing_of_the_server():
    for path in CLIENT_DIR.glob("*.py"):
        assert "swarmnav_server" not in path.read_text(), path
    probe = (
        "import sys, swarmnav; "
        "bad = [m for m in sys.modules if m.split('.')[0] in "
        "('swarmnav_server', 'gymnasium', 'pettingzoo')]; "
        "assert not bad, bad"
    )
    result = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True,
                            timeout=60)  # fmt: skip
    assert result.returncode == 0, result.stderr
