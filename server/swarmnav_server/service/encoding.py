"""The simulator's StepBatches as serialized ``swarmnav.v1.StepBatch`` messages.

One encoder writes the batch of every Reset and Step (`BatchEncoder`). It writes the
protobuf framing itself and copies each large array once, straight from the simulator's
arrays, into the bytes; those are the bytes ``SerializeToString`` gives for the same
message (tested). What does not change from step to step (agent ids, action mask, an
empty TerminalSteps, each tensor's header) is framed once per session and reused.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from swarmnav.tensors import NUMPY_DTYPES
from swarmnav.v1 import simulator_pb2 as pb
from swarmnav.v1 import tensor_pb2

from ..sim.observation import ObservationField
from ..sim.world import StepBatch
from .spec import OUTCOME_WIRE

FLOAT32, FLOAT16 = tensor_pb2.DATA_TYPE_FLOAT32, tensor_pb2.DATA_TYPE_FLOAT16
UINT8, INT32, BOOL = tensor_pb2.DATA_TYPE_UINT8, tensor_pb2.DATA_TYPE_INT32, tensor_pb2.DATA_TYPE_BOOL
#: The observation dtypes a session may ask for.
OBSERVATION_DTYPES = (FLOAT32, FLOAT16, UINT8)
# Serialized bytes per agent besides its observations: id, reward, mask, seen count,
# and, when its trial ends, reward, outcome, interrupted and a TrialRecord.
_BYTES_PER_AGENT = 4 + 4 + 6 + 4 + 4 + 2 + 2 + 100


def batch_bytes_bound(agents: int, observation_size: int, dtype: int) -> int:
    """An upper bound on a serialized StepBatch of ``agents`` (every trial ending at once)."""
    per_agent = 2 * observation_size * NUMPY_DTYPES[dtype].itemsize + _BYTES_PER_AGENT
    return 4096 + 16 * observation_size + agents * per_agent


def _varint(value: int) -> bytes:
    """``value`` >= 0 as a protobuf base-128 varint."""
    out = bytearray()
    while value > 0x7F:
        out.append((value & 0x7F) | 0x80)
        value >>= 7
    out.append(value)
    return bytes(out)


def _size(piece: bytes | np.ndarray) -> int:
    return piece.nbytes if isinstance(piece, np.ndarray) else len(piece)


def _framed(number: int, pieces: list) -> list:
    """``pieces`` (bytes and contiguous arrays, one message's content) as field ``number``
    of wire type LEN: the tag and the length, then the pieces."""
    return [_varint(number << 3 | 2) + _varint(sum(_size(p) for p in pieces)), *pieces]


def _packed(number: int, values: np.ndarray) -> list:
    """A packed repeated field of values in [0, 128) (one varint byte each): nothing when empty."""
    return _framed(number, [values.astype(np.uint8)]) if len(values) else []


class _TensorFrames:
    """The serialized Tensor fields around an array's data, cached by shape.

    ``frame(array)`` gives [bytes before the data, the array, bytes after it]: dtype and
    shape (fields 1, 2), the data's tag and length (field 3), then ``suffix`` (fields 4
    and 5 of a quantised tensor) — the order and form protobuf serializes them in.
    """

    def __init__(self, code: int, suffix: bytes = b"") -> None:
        self.code = code
        self.suffix = suffix
        self._prefixes: dict[tuple[int, ...], bytes] = {}

    def frame(self, array: np.ndarray) -> list:
        prefix = self._prefixes.get(array.shape)
        if prefix is None:
            head = tensor_pb2.Tensor(dtype=self.code, shape=array.shape).SerializeToString()
            nbytes = array.size * NUMPY_DTYPES[self.code].itemsize
            prefix = head + (b"\x1a" + _varint(nbytes) if nbytes else b"")
            self._prefixes[array.shape] = prefix
        data = np.ascontiguousarray(array, dtype=NUMPY_DTYPES[self.code])
        return [prefix, data, self.suffix] if data.size else [prefix, self.suffix]


class BatchEncoder:
    """Writes the simulator's StepBatches as serialized StepBatch messages for one session.

    Holds the observation dtype and the per-element [low, high] bounds for uint8
    quantisation, and caches the framing of what does not change from step to step:
    the agent ids and the action mask (the World returns the same array objects) and
    an empty TerminalSteps.
    """

    def __init__(self, fields: Sequence[ObservationField], dtype: int, agent_count: int) -> None:
        self.dtype = dtype
        self.agent_count = agent_count
        self.low = np.concatenate([np.full(f.size, f.low, np.float32) for f in fields])
        self.high = np.concatenate([np.full(f.size, f.high, np.float32) for f in fields])
        # Framed constant fields, by field number: (the array they encode, bytes).
        self._constants: dict[int, tuple[np.ndarray, bytes]] = {}
        self._no_terminal: bytes | None = None  # an empty TerminalSteps, framed once
        self._floats = _TensorFrames(FLOAT32)
        self._ints = _TensorFrames(INT32)
        if dtype == UINT8:
            span = np.where(self.high > self.low, self.high - self.low, 1.0).astype(np.float32)
            self._scale = (span / 255.0).astype(np.float32)
            bounds = tensor_pb2.Tensor(scale=self._scale.tolist(), offset=self.low.tolist())
            self._obs = _TensorFrames(UINT8, bounds.SerializeToString())
        else:
            self._obs = _TensorFrames(dtype)

    def encode(self, batch: StepBatch, step_index: int) -> bytes:
        """The serialized StepBatch message of ``batch`` (a ResetResponse's ``batch``)."""
        return b"".join(self._batch(batch, step_index))

    def encode_response(self, batch: StepBatch, step_index: int) -> bytes:
        """The serialized StepResponse (or StreamStepsResponse: the same bytes) of ``batch``."""
        return b"".join(_framed(1, self._batch(batch, step_index)))

    def _batch(self, batch: StepBatch, step_index: int) -> list:
        """The StepBatch's fields in field order, as bytes and arrays to join."""
        decision = [
            *self._constant(1, batch.decision_agents, INT32),
            *_framed(2, self._observations(batch.observations)),
            *_framed(3, self._floats.frame(batch.rewards)),
            *self._constant(4, batch.action_mask, BOOL),
        ]
        content = _framed(1, decision)
        if len(batch.terminal_agents):
            content.extend(self._terminal(batch))
            content.append(trials_bytes(batch.trials))  # field 3
        else:
            if self._no_terminal is None:
                self._no_terminal = b"".join(self._terminal(batch))
            content.append(self._no_terminal)
        content.extend(_framed(4, self._ints.frame(batch.seen_agents)))
        if step_index:
            content.append(b"\x28" + _varint(step_index))
        return content

    def _terminal(self, batch: StepBatch) -> list:
        """Field 2, TerminalSteps."""
        return _framed(2, [
            *_framed(1, self._ints.frame(batch.terminal_agents)),
            *_framed(2, self._observations(batch.terminal_observations)),
            *_framed(3, self._floats.frame(batch.terminal_rewards)),
            *_packed(4, OUTCOME_WIRE[batch.outcomes]),
            *_packed(5, batch.interrupted),
        ])  # fmt: skip

    def _observations(self, observations: np.ndarray) -> list:
        """An observation Tensor's content: quantised for uint8, else as is."""
        if self.dtype == UINT8:
            clipped = np.clip(observations, self.low, self.high)
            observations = np.rint((clipped - self.low) / self._scale).astype(np.uint8)
        return self._obs.frame(observations)

    def _constant(self, number: int, array: np.ndarray, code: int) -> list:
        cached = self._constants.get(number)
        if cached is None or cached[0] is not array:
            cached = (array, b"".join(_framed(number, _TensorFrames(code).frame(array))))
            self._constants[number] = cached
        return [cached[1]]


def trials_bytes(trials: np.ndarray) -> bytes:
    """Field 3 of a StepBatch: one TrialRecord per row of ``trials`` (a TRIAL_DTYPE array)."""
    message = pb.StepBatch()
    columns = zip(
        trials["agent_id"].tolist(), trials["start"].tolist(), trials["goal"].tolist(),
        trials["shortest_length"].tolist(), trials["travelled_distance"].tolist(),
        trials["step_count"].tolist(), OUTCOME_WIRE[trials["outcome"]].tolist(),
        strict=True,
    )  # fmt: skip
    add = message.trials.add
    for agent_id, (sx, sy), (gx, gy), shortest, travelled, steps, outcome in columns:
        record = add(
            agent_id=agent_id, shortest_length=shortest, travelled_distance=travelled,
            step_count=steps, outcome=outcome,
        )  # fmt: skip
        start, goal = record.start, record.goal
        start.x, start.y, goal.x, goal.y = sx, sy, gx, gy
    return message.SerializeToString()
