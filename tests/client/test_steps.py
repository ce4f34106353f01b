"""Pure conversion of protobuf batches and specs (no server)."""

from __future__ import annotations

import numpy as np
import pytest
from swarmnav import TRIAL_DTYPE, Outcome
from swarmnav.steps import (
    batch_from_proto,
    behavior_spec_from_proto,
    fill_message,
    message_to_dict,
)
from swarmnav.tensors import quantize, to_tensor
from swarmnav.v1 import simulator_pb2 as pb
from swarmnav.v1 import tensor_pb2


def _batch(agent_count: int = 4, size: int = 3) -> pb.StepBatch:
    obs = np.arange(agent_count * size, dtype=np.float32).reshape(agent_count, size)
    batch = pb.StepBatch(step_index=7)
    decision = batch.decision_steps
    decision.agent_ids.CopyFrom(to_tensor(np.arange(agent_count, dtype=np.int32)))
    decision.observations.CopyFrom(to_tensor(obs))
    decision.rewards.CopyFrom(to_tensor(np.linspace(0, 1, agent_count, dtype=np.float32)))
    decision.action_mask.CopyFrom(to_tensor(np.ones((agent_count, 6), dtype=bool)))
    terminal = batch.terminal_steps
    terminal.agent_ids.CopyFrom(to_tensor(np.array([3, 1], dtype=np.int32)))
    terminal.observations.CopyFrom(to_tensor(obs[[3, 1]] + 100))
    terminal.rewards.CopyFrom(to_tensor(np.array([1.0, -0.5], dtype=np.float32)))
    terminal.outcomes.extend([pb.OUTCOME_ARRIVED, pb.OUTCOME_TIMEOUT])
    terminal.interrupted.extend([False, True])
    for agent, outcome in ((3, pb.OUTCOME_ARRIVED), (1, pb.OUTCOME_TIMEOUT)):
        batch.trials.add(
            agent_id=agent, start=pb.Vec2(x=1, y=2), goal=pb.Vec2(x=3, y=4),
            shortest_length=5.5, travelled_distance=6.5, step_count=9, outcome=outcome,
        )  # fmt: skip
    batch.seen_agent_counts.CopyFrom(to_tensor(np.zeros(agent_count, dtype=np.int32)))
    return batch


def test_batch_decodes_every_field():
    batch = batch_from_proto(_batch())
    decision, terminal = batch.decision, batch.terminal
    assert len(decision) == 4 and list(decision) == [0, 1, 2, 3]
    assert decision.obs.dtype == np.float32 and decision.obs.shape == (4, 3)
    assert decision.action_mask.dtype == bool and decision.action_mask.shape == (4, 6)
    assert decision[2].obs.tolist() == [6.0, 7.0, 8.0]
    assert len(terminal) == 2 and terminal.agent_id_to_index == {3: 0, 1: 1}
    assert terminal.outcome.dtype == np.int8
    assert terminal[1].outcome is Outcome.TIMEOUT and terminal[1].interrupted
    assert terminal[3].reward == 1.0 and not terminal[3].interrupted
    assert terminal[3].obs.tolist() == [109.0, 110.0, 111.0]
    assert batch.step_index == 7


def test_trials_are_a_structured_array():
    trials = batch_from_proto(_batch()).trials
    assert trials.dtype == TRIAL_DTYPE
    assert trials["agent_id"].tolist() == [3, 1]
    assert trials["start"].tolist() == [[1.0, 2.0], [1.0, 2.0]]
    assert trials["goal"][0].tolist() == [3.0, 4.0]
    assert trials["shortest_length"][1] == 5.5 and trials["travelled_distance"][1] == 6.5
    assert trials["step_count"].tolist() == [9, 9]
    assert trials["outcome"].tolist() == [Outcome.ARRIVED, Outcome.TIMEOUT]


def test_arrays_are_read_only_views():
    decision = batch_from_proto(_batch()).decision
    with pytest.raises(ValueError):
        decision.obs[0, 0] = 1.0


def test_unknown_agent_id_is_a_key_error():
    with pytest.raises(KeyError):
        batch_from_proto(_batch()).decision[99]


def test_quantised_observations_decode_to_float32():
    message = _batch()
    low, high = np.zeros(3, np.float32), np.full(3, 20.0, np.float32)
    values = np.array([[0, 10, 20]] * 4, dtype=np.float32)
    message.decision_steps.observations.CopyFrom(quantize(values, low, high))
    obs = batch_from_proto(message).decision.obs
    assert obs.dtype == np.float32
    np.testing.assert_allclose(obs, values, atol=20 / 255)


def _spec(dtype: int = tensor_pb2.DATA_TYPE_FLOAT32) -> pb.BehaviorSpec:
    spec = pb.BehaviorSpec()
    spec.observation.fields.add(name="ray_distance", offset=0, size=2, low=0, high=1)
    spec.observation.fields.add(name="goal_distance", offset=2, size=1, low=0, high=1.5)
    spec.observation.size = 3
    spec.observation.dtype = dtype
    spec.action.action_names.extend(["navigate", "stay", "forward", "left", "right", "back"])
    return spec


def test_behavior_spec_bounds_and_fields():
    spec = behavior_spec_from_proto(_spec())
    assert spec.observation_size == 3 and spec.action_count == 6
    assert spec.observation_low.tolist() == [0, 0, 0]
    assert spec.observation_high.tolist() == [1, 1, 1.5]
    assert spec.field("goal_distance").slice == slice(2, 3)
    with pytest.raises(KeyError, match="ray_type"):
        spec.field("ray_type")


@pytest.mark.parametrize(
    ("wire", "decoded"),
    [
        (tensor_pb2.DATA_TYPE_FLOAT32, np.float32),
        (tensor_pb2.DATA_TYPE_FLOAT16, np.float16),
        (tensor_pb2.DATA_TYPE_UINT8, np.float32),
    ],
)
def test_behavior_spec_dtypes(wire: int, decoded: type):
    spec = behavior_spec_from_proto(_spec(wire))
    assert spec.observation_dtype == np.dtype(decoded)


def test_config_round_trips_through_the_message():
    values = {"ray_range": 15.0, "ray_count": 30, "turn_unit": "radians", "mask_a0": True,
              "observation": "paper", "rewards": {"arrival": 2.0}}  # fmt: skip
    message = pb.WorldConfig()
    fill_message(message, values, "config")
    assert message.turn_unit == pb.TURN_UNIT_RADIANS
    assert message.observation == pb.OBSERVATION_PRESET_PAPER
    assert message_to_dict(message) == values


@pytest.mark.parametrize(
    ("values", "error", "match"),
    [
        ({"ray_rnge": 1.0}, ValueError, r"config\.ray_rnge: unknown key"),
        ({"rewards": {"bonus": 1.0}}, ValueError, r"config\.rewards\.bonus: unknown key"),
        ({"ray_count": 2.5}, TypeError, r"config\.ray_count: expected an integer"),
        ({"ray_count": -1}, ValueError, r"config\.ray_count: -1 is out of range"),
        ({"ray_range": "far"}, TypeError, r"config\.ray_range: expected a number"),
        ({"mask_a0": 1}, TypeError, r"config\.mask_a0: expected a bool"),
        ({"turn_unit": "gradians"}, ValueError, r"config\.turn_unit: expected one of"),
        ({"rewards": 1.0}, TypeError, r"config\.rewards: expected a mapping"),
    ],
)
def test_bad_config_names_the_key(values: dict, error: type, match: str):
    with pytest.raises(error, match=match):
        fill_message(pb.WorldConfig(), values, "config")


def test_trial_records_have_one_dtype_in_the_client_and_the_simulator():
    from swarmnav_server.sim.metrics import TRIAL_DTYPE as SIM_TRIAL_DTYPE

    assert TRIAL_DTYPE == SIM_TRIAL_DTYPE
    assert TRIAL_DTYPE.names == ("agent_id", "start", "goal", "shortest_length", "travelled_distance",
                                 "step_count", "outcome")  # fmt: skip


def test_outcome_is_the_wire_enum_and_agrees_with_the_simulator():
    from swarmnav_server.sim.metrics import Outcome as SimOutcome

    assert {f"OUTCOME_{o.name}": int(o) for o in Outcome} == {
        name: number for name, number in pb.Outcome.items() if number != pb.OUTCOME_UNSPECIFIED
    }
    assert {o.name: int(o) for o in Outcome} == {o.name: int(o) for o in SimOutcome}
    assert batch_from_proto(_batch()).terminal[3].outcome is Outcome.ARRIVED
