"""The batch encoder: its bytes are the protobuf serialization of the same message."""

from __future__ import annotations

import numpy as np
import pytest
from swarmnav.tensors import NUMPY_DTYPES, from_tensor, quantize, to_tensor
from swarmnav.v1 import simulator_pb2 as pb
from swarmnav.v1 import tensor_pb2
from swarmnav_server.service.encoding import OBSERVATION_DTYPES, BatchEncoder
from swarmnav_server.sim.config import WorldConfig
from swarmnav_server.sim.metrics import TRIAL_DTYPE, Outcome
from swarmnav_server.sim.observation import observation_layout
from swarmnav_server.sim.world import StepBatch

FIELDS = observation_layout(WorldConfig())


def sim_batch(obs: np.ndarray, terminal: int = 0) -> StepBatch:
    count = len(obs)
    outcomes = np.array([list(Outcome)[i % len(Outcome)] for i in range(terminal)], np.int8)
    trials = np.zeros(terminal, dtype=TRIAL_DTYPE)
    trials["agent_id"] = 3 + np.arange(terminal)  # world 1 of 3 agents each
    trials["start"] = np.arange(2 * terminal).reshape(terminal, 2) * 0.25
    trials["shortest_length"] = 7.5
    trials["step_count"] = 11
    trials["outcome"] = outcomes
    return StepBatch(
        decision_agents=np.arange(count, dtype=np.int32),
        observations=obs,
        rewards=np.full(count, 0.5, np.float32),
        action_mask=np.ones((count, 6), bool),
        terminal_agents=np.arange(terminal, dtype=np.int32),
        terminal_observations=obs[:terminal],
        terminal_rewards=np.ones(terminal, np.float32),
        outcomes=outcomes,
        interrupted=outcomes == Outcome.TIMEOUT,
        trials=trials,
        seen_agents=np.arange(count, dtype=np.int32),
    )


def reference(batch: StepBatch, encoder: BatchEncoder, step_index: int) -> pb.StepBatch:
    """The message the encoder's bytes must serialize, built field by field with the tensor helpers."""

    def observations(values: np.ndarray) -> tensor_pb2.Tensor:
        if encoder.dtype == tensor_pb2.DATA_TYPE_UINT8:
            return quantize(values, encoder.low, encoder.high)
        return to_tensor(values.astype(NUMPY_DTYPES[encoder.dtype]))

    def wire(outcome: int) -> int:
        return pb.Outcome.Value(f"OUTCOME_{Outcome(outcome).name}")

    message = pb.StepBatch(step_index=step_index, seen_agent_counts=to_tensor(batch.seen_agents))
    decision, terminal = message.decision_steps, message.terminal_steps
    decision.agent_ids.CopyFrom(to_tensor(batch.decision_agents))
    decision.observations.CopyFrom(observations(batch.observations))
    decision.rewards.CopyFrom(to_tensor(batch.rewards))
    decision.action_mask.CopyFrom(to_tensor(batch.action_mask))
    terminal.agent_ids.CopyFrom(to_tensor(batch.terminal_agents))
    terminal.observations.CopyFrom(observations(batch.terminal_observations))
    terminal.rewards.CopyFrom(to_tensor(batch.terminal_rewards))
    terminal.outcomes.extend(wire(o) for o in batch.outcomes)
    terminal.interrupted.extend(batch.interrupted.tolist())
    for row in batch.trials:
        message.trials.add(
            agent_id=int(row["agent_id"]), start=pb.Vec2(x=row["start"][0], y=row["start"][1]),
            goal=pb.Vec2(x=row["goal"][0], y=row["goal"][1]), shortest_length=row["shortest_length"],
            travelled_distance=row["travelled_distance"], step_count=int(row["step_count"]),
            outcome=wire(row["outcome"]),
        )  # fmt: skip
    return message


@pytest.mark.parametrize("dtype", OBSERVATION_DTYPES)
@pytest.mark.parametrize(("terminal", "step_index"), [(0, 0), (0, 5), (4, 7), (6, 300)])
def test_encoded_batches_are_the_serialized_message(dtype, terminal, step_index):
    encoder = BatchEncoder(FIELDS, dtype, agent_count=3)
    rng = np.random.default_rng(1)
    obs = rng.uniform(encoder.low - 0.1, encoder.high + 0.1, size=(6, len(encoder.low)))
    batch = sim_batch(obs.astype(np.float32), terminal=terminal)
    expected = reference(batch, encoder, step_index)
    for _ in range(2):  # the second time from the encoder's caches
        assert encoder.encode(batch, step_index) == expected.SerializeToString()
        response = encoder.encode_response(batch, step_index)
        assert response == pb.StepResponse(batch=expected).SerializeToString()
        assert pb.StreamStepsResponse.FromString(response).batch == expected


@pytest.mark.parametrize(
    ("dtype", "tolerance"),
    [(tensor_pb2.DATA_TYPE_FLOAT32, 0.0), (tensor_pb2.DATA_TYPE_FLOAT16, 1e-3),
     (tensor_pb2.DATA_TYPE_UINT8, None)],
)  # fmt: skip
def test_observations_decode_back_within_the_dtype_precision(dtype, tolerance):
    encoder = BatchEncoder(FIELDS, dtype, agent_count=3)
    rng = np.random.default_rng(0)
    obs = rng.uniform(encoder.low, encoder.high, size=(3, len(encoder.low))).astype(np.float32)
    message = pb.StepBatch.FromString(encoder.encode(sim_batch(obs, terminal=2), 7))
    assert message.decision_steps.observations.dtype == dtype
    decoded = from_tensor(message.decision_steps.observations).astype(np.float32)
    bound = (encoder.high - encoder.low) / 255 / 2 + 1e-6 if tolerance is None else tolerance
    assert decoded.shape == obs.shape
    assert np.all(np.abs(decoded - obs) <= bound)
    terminal = from_tensor(message.terminal_steps.observations).astype(np.float32)
    assert np.all(np.abs(terminal - obs[:2]) <= bound)
    assert message.step_index == 7
    assert list(message.terminal_steps.outcomes) == [pb.OUTCOME_ARRIVED, pb.OUTCOME_COLLIDED_AGENT]
    assert [t.agent_id for t in message.trials] == [3, 4]


def test_constant_tensors_are_framed_once_while_the_arrays_stay():
    encoder = BatchEncoder(FIELDS, tensor_pb2.DATA_TYPE_FLOAT32, agent_count=4)
    batch = sim_batch(np.zeros((4, len(encoder.low)), np.float32))
    first = encoder.encode(batch, 1)
    cached = encoder._constants[4][1]
    second = pb.StepBatch.FromString(encoder.encode(batch, 2))
    assert encoder._constants[4][1] is cached
    assert pb.StepBatch.FromString(first).decision_steps == second.decision_steps
    assert from_tensor(second.decision_steps.action_mask).shape == (4, 6)
    changed = sim_batch(np.zeros((4, len(encoder.low)), np.float32))
    changed.action_mask[1, 2] = False  # a new array object: framed anew
    mask = from_tensor(pb.StepBatch.FromString(encoder.encode(changed, 3)).decision_steps.action_mask)
    assert mask[1, 2] == False and mask.sum() == 23  # noqa: E712
