"""protobuf ⇄ numpy/domain conversion and request validation.

Pure functions, plus two per-session codecs that only cache: `ActionDecoder` (checks
actions against the last DecisionSteps) and `BatchEncoder` (writes StepBatch messages).
Everything a request carries is checked here before the simulator sees it; each refusal
is a `RequestError` with a gRPC status code and a message that starts with the field.
Tensors are written with one ``tobytes`` per array; tensors that do not change between
steps (agent ids, action mask, an empty TerminalSteps) are encoded once per session and
copied into each response. `BatchEncoder.encode_response` writes a Step response's bytes
directly: the protobuf framing of the large tensors is written here and their data
copied once, straight from the simulator's arrays, into the reply (the bytes are those
``SerializeToString`` gives for the same message; tested).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import grpc
import numpy as np
from swarmnav.tensors import NUMPY_DTYPES, TensorError, from_tensor, quantize
from swarmnav.v1 import simulator_pb2 as pb
from swarmnav.v1 import tensor_pb2

from ..sim.config import ConfigError, RewardConfig, WorldConfig
from ..sim.kinematics import ACTION_COUNT, ACTION_NAMES
from ..sim.observation import ObservationField, observation_layout
from ..sim.scenario import (
    MAX_ARENA_SIZE,
    MAX_FILE_BYTES,
    Scenario,
    ScenarioError,
    load_yaml,
    parse_scenario,
)
from ..sim.world import StepBatch

DataType = tensor_pb2.DataType
PROTOCOL_VERSION = 1
# YAML parsing is the slow part of a Reset with an inline scenario (~0.4 s per 256 KiB
# of hostile YAML with libyaml, holding the GIL): a real scenario takes a few KiB.
MAX_INLINE_SCENARIO_BYTES = min(MAX_FILE_BYTES, 256 << 10)
FLOAT32, FLOAT16 = DataType.DATA_TYPE_FLOAT32, DataType.DATA_TYPE_FLOAT16
UINT8, INT8 = DataType.DATA_TYPE_UINT8, DataType.DATA_TYPE_INT8
INT32, INT64 = DataType.DATA_TYPE_INT32, DataType.DATA_TYPE_INT64
BOOL = DataType.DATA_TYPE_BOOL
OBSERVATION_DTYPES = (FLOAT32, FLOAT16, UINT8)
ACTION_DTYPES = (INT8, UINT8, INT32, INT64)
TURN_UNITS = {pb.TURN_UNIT_DEGREES: "degrees", pb.TURN_UNIT_RADIANS: "radians"}
OBSERVATION_PRESETS = {
    pb.OBSERVATION_PRESET_DEFAULT: "default",
    pb.OBSERVATION_PRESET_PAPER: "paper",
}
_SCALAR_CONFIG_FIELDS = (
    "agent_radius", "speed", "turn_rate", "max_trial_steps", "safe_distance", "arrival_radius",
    "ray_count", "ray_range", "mask_a0", "nav_margin", "min_trip_length", "mask_blocked_moves",
    "mask_contact_moves",
)  # fmt: skip
_REWARD_TERMS = ("navigation", "collision", "arrival", "step", "crowding")
# Serialized bytes per agent besides its observations: id, reward, mask, seen count,
# and, when its trial ends, reward, outcome, interrupted and a TrialRecord.
_BYTES_PER_AGENT = 4 + 4 + 6 + 4 + 4 + 2 + 2 + 100


class RequestError(Exception):
    """A refused request: the gRPC status code and a message naming the field."""

    def __init__(self, code: grpc.StatusCode, message: str) -> None:
        super().__init__(message)
        self.code = code
        self.message = message


def invalid(message: str) -> RequestError:
    return RequestError(grpc.StatusCode.INVALID_ARGUMENT, message)


def exhausted(message: str) -> RequestError:
    return RequestError(grpc.StatusCode.RESOURCE_EXHAUSTED, message)


def dtype_name(code: int) -> str:
    """``DATA_TYPE_FLOAT32`` for 1; the number itself for a value the enum lacks."""
    try:
        return DataType.Name(code)
    except ValueError:
        return str(code)


# ---------------------------------------------------------------------- spec, limits


@dataclass(frozen=True)
class Limits:
    """Server-wide limits (see the proto's `Limits`)."""

    max_sessions: int = 64
    max_agents_per_session: int = 10_000
    max_worlds_per_session: int = 64
    max_message_bytes: int = 64 << 20
    session_idle_timeout_seconds: float = 600.0

    def to_proto(self) -> pb.Limits:
        return pb.Limits(
            max_sessions=self.max_sessions,
            max_agents_per_session=self.max_agents_per_session,
            max_worlds_per_session=self.max_worlds_per_session,
            max_message_bytes=self.max_message_bytes,
            session_idle_timeout_seconds=self.session_idle_timeout_seconds,
        )


def behavior_spec(
    fields: Sequence[ObservationField], dtype: int, action_names: Sequence[str] = ACTION_NAMES
) -> pb.BehaviorSpec:
    """The BehaviorSpec of observations laid out as ``fields``, sent as ``dtype``."""
    last = fields[-1]
    return pb.BehaviorSpec(
        observation=pb.ObservationSpec(
            fields=[
                pb.ObservationField(
                    name=f.name, offset=f.offset, size=f.size, low=f.low, high=f.high,
                    description=f.description,
                )  # fmt: skip
                for f in fields
            ],
            size=last.offset + last.size,
            dtype=dtype,
        ),
        action=pb.ActionSpec(action_names=list(action_names)),
    )


def world_config_to_proto(config: WorldConfig) -> pb.WorldConfig:
    """``config`` with every field set (safe_distance resolved to its value, 2 r by default)."""
    units = {name: code for code, name in TURN_UNITS.items()}
    presets = {name: code for code, name in OBSERVATION_PRESETS.items()}
    scalars: dict[str, Any] = {name: getattr(config, name) for name in _SCALAR_CONFIG_FIELDS}
    scalars["safe_distance"] = config.collision_distance
    rewards = pb.RewardConfig(**{term: getattr(config.rewards, term) for term in _REWARD_TERMS})
    return pb.WorldConfig(
        **scalars,
        turn_unit=units[config.turn_unit],
        observation=presets[config.observation],
        rewards=rewards,
    )


def world_config_from_proto(message: pb.WorldConfig, base: WorldConfig) -> WorldConfig:
    """``base`` with the fields that ``message`` sets (field ``config`` of a ResetRequest).

    Raises:
        RequestError: INVALID_ARGUMENT for an unknown enum value or a value out of range.
    """
    overrides: dict[str, Any] = {
        name: getattr(message, name) for name in _SCALAR_CONFIG_FIELDS if message.HasField(name)
    }
    if message.turn_unit:
        overrides["turn_unit"] = _enum_value(message.turn_unit, TURN_UNITS, "config.turn_unit")
    if message.observation:
        overrides["observation"] = _enum_value(
            message.observation, OBSERVATION_PRESETS, "config.observation"
        )
    if message.HasField("rewards"):
        given = message.rewards
        terms = {t: getattr(given, t) for t in _REWARD_TERMS if given.HasField(t)}
        if terms:
            base_terms = {t: getattr(base.rewards, t) for t in _REWARD_TERMS}
            overrides["rewards"] = RewardConfig(**{**base_terms, **terms})
    if not overrides:
        return base
    try:
        return base.replace(**overrides)
    except ConfigError as exc:
        raise invalid(f"config.{exc}") from None


def _enum_value(value: int, known: Mapping[int, str], field: str) -> str:
    if value not in known:
        allowed = ", ".join(f"{code} ({name})" for code, name in known.items())
        raise invalid(f"{field}: unknown value {value} (known: 0 = server default, {allowed})")
    return known[value]


def scenario_info(scenario: Scenario, definition: str) -> pb.ScenarioInfo:
    return pb.ScenarioInfo(
        name=scenario.name,
        description=scenario.description,
        default_agent_count=scenario.agent_count,
        arena_size=scenario.arena_size,
        definition=definition,
    )


def get_spec_response(
    server_version: str, default_config: WorldConfig, scenario_names: Sequence[str], limits: Limits
) -> pb.GetSpecResponse:
    return pb.GetSpecResponse(
        protocol_version=PROTOCOL_VERSION,
        server_version=server_version,
        default_behavior_spec=behavior_spec(observation_layout(default_config), FLOAT32),
        scenario_names=sorted(scenario_names),
        limits=limits.to_proto(),
        default_config=world_config_to_proto(default_config),
    )


# ---------------------------------------------------------------------- reset


@dataclass(frozen=True)
class ResetParams:
    """A validated ResetRequest, in domain terms."""

    scenario: Scenario
    agent_count: int  # N per world
    world_count: int
    seed: int
    config: WorldConfig
    observation_dtype: int  # a DataType of OBSERVATION_DTYPES


def reset_params(
    request: pb.ResetRequest,
    scenarios: Mapping[str, Scenario],
    base_config: WorldConfig,
    limits: Limits,
) -> ResetParams:
    """Validate a ResetRequest against the known scenarios and the limits.

    Raises:
        RequestError: INVALID_ARGUMENT for a bad field, RESOURCE_EXHAUSTED over a limit.
    """
    scenario = _scenario(request, scenarios)
    arena_size = request.arena_size
    if arena_size != 0 and not (math.isfinite(arena_size) and 0 < arena_size <= MAX_ARENA_SIZE):
        raise invalid(
            f"arena_size: must be in (0, {MAX_ARENA_SIZE:g}] (0 = the scenario's), got {arena_size}"
        )
    config = world_config_from_proto(request.config, base_config)
    dtype = request.observation_dtype or FLOAT32
    if dtype not in OBSERVATION_DTYPES:
        names = ", ".join(DataType.Name(code) for code in OBSERVATION_DTYPES)
        raise invalid(f"observation_dtype: must be one of {names}, got {dtype_name(dtype)}")
    agent_count = request.agent_count or scenario.agent_count
    world_count = request.world_count or 1
    if world_count > limits.max_worlds_per_session:
        raise exhausted(
            f"world_count: {world_count} is over the limit of {limits.max_worlds_per_session} "
            "worlds per session (max_worlds_per_session)"
        )
    total = agent_count * world_count
    if total > limits.max_agents_per_session:
        raise exhausted(
            f"agent_count: {agent_count} agents x {world_count} worlds = {total} is over the limit "
            f"of {limits.max_agents_per_session} agents per session (max_agents_per_session)"
        )
    obs_size = sum(f.size for f in observation_layout(config))
    needed = batch_bytes_bound(total, obs_size, dtype)
    if needed > limits.max_message_bytes:
        raise exhausted(
            f"agent_count: a batch of {total} agents with {obs_size} {dtype_name(dtype)} "
            f"observations may take {needed} bytes, over max_message_bytes "
            f"{limits.max_message_bytes}"
        )
    scenario = _sized(scenario, agent_count, arena_size)
    return ResetParams(scenario, agent_count, world_count, request.seed, config, dtype)


def batch_bytes_bound(agents: int, observation_size: int, dtype: int) -> int:
    """An upper bound on a serialized StepBatch of ``agents`` (every trial ending at once)."""
    per_agent = 2 * observation_size * NUMPY_DTYPES[dtype].itemsize + _BYTES_PER_AGENT
    return 4096 + 16 * observation_size + agents * per_agent


def _sized(scenario: Scenario, agent_count: int, arena_size: float) -> Scenario:
    """``scenario`` with the request's N and arena side, validated together."""
    changes: dict[str, Any] = {}
    if agent_count != scenario.agent_count:
        changes["agent_count"] = agent_count
    if arena_size != 0 and arena_size != scenario.arena_size:
        changes["arena_size"] = float(arena_size)
    if not changes:
        return scenario
    fields = ", ".join(name for name in ("agent_count", "arena_size") if name in changes)
    try:
        return dataclasses.replace(scenario, **changes)
    except ScenarioError as exc:
        raise invalid(f"{fields}: {public_message(exc, scenario)}") from None


def public_message(exc: Exception, scenario: Scenario) -> str:
    """``exc``'s message with a built-in scenario's file path (server-side) replaced by its name."""
    text = str(exc)
    return text if scenario.source == "inline_scenario" else text.replace(scenario.source, scenario.name)


def _scenario(request: pb.ResetRequest, scenarios: Mapping[str, Scenario]) -> Scenario:
    which = request.WhichOneof("scenario")
    if which == "scenario_name":
        name = request.scenario_name
        if name not in scenarios:
            known = ", ".join(sorted(scenarios))
            raise invalid(f"scenario_name: unknown scenario {name[:100]!r} (known: {known})")
        return scenarios[name]
    if which == "inline_scenario":
        return parse_inline_scenario(request.inline_scenario)
    raise invalid("scenario: set scenario_name or inline_scenario")


def parse_inline_scenario(text: str) -> Scenario:
    """A scenario from YAML or JSON text (field ``inline_scenario``)."""
    size = len(text.encode("utf-8"))
    if size > MAX_INLINE_SCENARIO_BYTES:
        raise exhausted(
            f"inline_scenario: {size} bytes is over the limit of {MAX_INLINE_SCENARIO_BYTES}"
        )
    try:
        return parse_scenario(load_yaml(text, "inline_scenario"), source="inline_scenario")
    except ScenarioError as exc:
        raise invalid(str(exc)) from None
    except RecursionError:
        raise invalid("inline_scenario: nested too deeply") from None


# ---------------------------------------------------------------------- actions


class ActionDecoder:
    """Decodes and checks ActionBatches against one DecisionSteps' ids and action mask.

    Args:
        ids: int32 (A,), the agent ids of the last DecisionSteps, ascending.
        mask: bool (A, 6), the action mask of the last DecisionSteps.
        reason: (row, action) → why the mask rules the action out (`World.mask_reason`);
            None: the message names the agent only.
    """

    def __init__(
        self, ids: np.ndarray, mask: np.ndarray, reason: Callable[[int, int], str] | None = None
    ) -> None:
        self.ids = ids
        self.mask = mask
        self.reason = reason
        # The mask is usually one row repeated: then a 6-entry lookup checks every action.
        uniform = len(mask) == 0 or bool((mask == mask[0]).all())
        self._row = mask[0] if len(mask) else np.ones(ACTION_COUNT, bool)
        self._check = None if uniform and self._row.all() else ("row" if uniform else "full")

    def __call__(self, batch: pb.ActionBatch) -> np.ndarray:
        """The actions of ``batch`` (field ``actions``) as int64 in the order of ``ids``.

        Raises:
            RequestError: INVALID_ARGUMENT naming ``actions.actions`` or ``actions.agent_ids``.
        """
        ids, count = self.ids, len(self.ids)
        tensor = batch.actions
        if not batch.HasField("actions"):
            raise invalid(f"actions.actions: required, {count} actions expected")
        if tensor.dtype not in ACTION_DTYPES:
            names = ", ".join(DataType.Name(code) for code in ACTION_DTYPES)
            got = dtype_name(tensor.dtype)
            raise invalid(f"actions.actions.dtype: must be one of {names}, got {got}")
        if tensor.scale or tensor.offset:
            raise invalid("actions.actions.scale: must be empty for actions")
        if len(tensor.shape) != 1 or tensor.shape[0] != count:
            raise invalid(
                f"actions.actions.shape: expected [{count}] (one action per agent of the last "
                f"DecisionSteps), got {list(tensor.shape)}"
            )
        raw = _decode(tensor, "actions.actions")
        # Viewed as unsigned, negative values are huge: one comparison checks [0, 6).
        if (raw.view(raw.dtype.str.replace("i", "u")) >= ACTION_COUNT).any():
            bad = int(np.flatnonzero((raw < 0) | (raw >= ACTION_COUNT))[0])
            raise invalid(
                f"actions.actions[{bad}]: {raw[bad]} is not an action index in [0, {ACTION_COUNT})"
            )
        actions = raw.astype(np.int64)
        given = _decode(batch.agent_ids, "actions.agent_ids") if batch.HasField("agent_ids") else None
        if given is not None:
            actions = _reorder(actions, given, ids, batch.agent_ids)
        if self._check is not None:
            if self._check == "row":
                allowed = self._row[actions]
            else:
                allowed = self.mask[np.arange(count), actions]
            if not allowed.all():
                bad = int(np.flatnonzero(~allowed)[0])
                position = bad if given is None else int(np.flatnonzero(given == ids[bad])[0])
                name = ACTION_NAMES[actions[bad]]
                why = f": {self.reason(bad, int(actions[bad]))}" if self.reason is not None else ""
                raise invalid(
                    f"actions.actions[{position}]: action {actions[bad]} ({name}) is masked "
                    f"for agent {ids[bad]}{why}"
                )
        return actions


def decode_actions(batch: pb.ActionBatch, ids: np.ndarray, mask: np.ndarray) -> np.ndarray:
    """`ActionDecoder` ``(ids, mask)`` applied to ``batch`` once."""
    return ActionDecoder(ids, mask)(batch)


def _reorder(
    actions: np.ndarray, given: np.ndarray, ids: np.ndarray, tensor: tensor_pb2.Tensor
) -> np.ndarray:
    """``actions`` (one per ``given`` id) rearranged into the order of ``ids``."""
    if tensor.dtype != INT32:
        got = dtype_name(tensor.dtype)
        raise invalid(f"actions.agent_ids.dtype: must be DATA_TYPE_INT32, got {got}")
    if given.shape != ids.shape:
        raise invalid(f"actions.agent_ids.shape: expected [{len(ids)}], got {list(tensor.shape)}")
    if np.array_equal(given, ids):
        return actions
    order = np.argsort(given, kind="stable")
    if not np.array_equal(given[order], ids):
        raise invalid(f"actions.agent_ids: {_id_mismatch(given, ids)}")
    return actions[order]


def _id_mismatch(given: np.ndarray, ids: np.ndarray) -> str:
    unknown = np.setdiff1d(given, ids)
    if unknown.size:
        return f"id {int(unknown[0])} is not one of the {len(ids)} ids of the last DecisionSteps"
    values, counts = np.unique(given, return_counts=True)
    return f"id {int(values[counts > 1][0])} appears more than once"


def _decode(tensor: tensor_pb2.Tensor, field: str) -> np.ndarray:
    try:
        return from_tensor(tensor, field)
    except TensorError as exc:
        raise invalid(str(exc)) from None


# ---------------------------------------------------------------------- step batches


def write_tensor(target: tensor_pb2.Tensor, array: np.ndarray, code: int) -> None:
    """Fill the empty Tensor ``target`` with ``array`` as wire type ``code`` (one tobytes)."""
    target.dtype = code
    target.shape.extend(array.shape)
    target.data = np.asarray(array, dtype=NUMPY_DTYPES[code]).tobytes()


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


class _TensorFrames:
    """The serialized Tensor fields around an array's data, cached by shape and dtype.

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
    """Writes the simulator's StepBatches into StepBatch messages for one session.

    Holds the observation dtype and the per-element [low, high] bounds for uint8
    quantisation, and caches the encoding of what does not change from step to step: the
    agent ids and the action mask (the World returns the same array objects) and an empty
    TerminalSteps.
    """

    def __init__(self, fields: Sequence[ObservationField], dtype: int, agent_count: int) -> None:
        self.dtype = dtype
        self.agent_count = agent_count
        self.low = np.concatenate([np.full(f.size, f.low, np.float32) for f in fields])
        self.high = np.concatenate([np.full(f.size, f.high, np.float32) for f in fields])
        self._constants: dict[str, tuple[np.ndarray, tensor_pb2.Tensor]] = {}
        self._no_terminal: pb.TerminalSteps | None = None  # an empty TerminalSteps, encoded once
        # `encode_response`: framed constant fields, by key (the array they encode, bytes).
        self._framed: dict[str, tuple[Any, bytes]] = {}
        self._floats = _TensorFrames(FLOAT32)
        self._ints = _TensorFrames(INT32)
        if dtype == UINT8:
            span = np.where(self.high > self.low, self.high - self.low, 1.0).astype(np.float32)
            self._scale = (span / 255.0).astype(np.float32)
            bounds = tensor_pb2.Tensor(scale=self._scale.tolist(), offset=self.low.tolist())
            self._obs = _TensorFrames(UINT8, bounds.SerializeToString())
        else:
            self._obs = _TensorFrames(dtype)

    def encode_response(self, batch: StepBatch, step_index: int) -> bytes:
        """The serialized StepResponse (or StreamStepsResponse: the same bytes) of ``batch``.

        Equal to ``SerializeToString()`` of a response whose batch `write` filled, built
        with one copy of each large array into the returned bytes.
        """
        decision = [
            *self._framed_constant("agent_ids", 1, batch.decision_agents, INT32),
            *_framed(2, self._obs.frame(self._wire_observations(batch.observations))),
            *_framed(3, self._floats.frame(batch.rewards)),
            *self._framed_constant("action_mask", 4, batch.action_mask, BOOL),
        ]
        content = _framed(1, decision)
        if len(batch.terminal_agents):
            terminal = pb.StepBatch()
            self._terminal(batch, terminal.terminal_steps)
            write_trials(batch.trials, terminal)
            content.append(terminal.SerializeToString())  # fields 2 and 3
        else:
            cached = self._framed.get("no_terminal")
            if cached is None:
                empty = pb.StepBatch()
                self._terminal(batch, empty.terminal_steps)
                cached = (None, empty.SerializeToString())
                self._framed["no_terminal"] = cached
            content.append(cached[1])
        content.extend(_framed(4, self._ints.frame(batch.seen_agents)))
        if step_index:
            content.append(b"\x28" + _varint(step_index))
        return b"".join(_framed(1, content))

    def _wire_observations(self, observations: np.ndarray) -> np.ndarray:
        """The observation array as it travels: quantised for uint8, else as is."""
        if self.dtype != UINT8:
            return observations
        clipped = np.clip(observations, self.low, self.high)
        return np.rint((clipped - self.low) / self._scale).astype(np.uint8)

    def _framed_constant(self, key: str, number: int, array: np.ndarray, code: int) -> list:
        cached = self._framed.get(key)
        if cached is None or cached[0] is not array:
            frames = _TensorFrames(code).frame(array)
            cached = (array, b"".join(_framed(number, frames)))
            self._framed[key] = cached
        return [cached[1]]

    def write(self, batch: StepBatch, step_index: int, target: pb.StepBatch) -> None:
        """Fill the empty message ``target`` with ``batch``."""
        decision = target.decision_steps
        self._constant("agent_ids", batch.decision_agents, INT32, decision.agent_ids)
        self._observations(batch.observations, decision.observations)
        write_tensor(decision.rewards, batch.rewards, FLOAT32)
        self._constant("action_mask", batch.action_mask, BOOL, decision.action_mask)
        if len(batch.terminal_agents):
            self._terminal(batch, target.terminal_steps)
            write_trials(batch.trials, target)
        else:
            if self._no_terminal is None:
                self._no_terminal = pb.TerminalSteps()
                self._terminal(batch, self._no_terminal)
            target.terminal_steps.CopyFrom(self._no_terminal)
        write_tensor(target.seen_agent_counts, batch.seen_agents, INT32)
        target.step_index = step_index

    def _terminal(self, batch: StepBatch, terminal: pb.TerminalSteps) -> None:
        write_tensor(terminal.agent_ids, batch.terminal_agents, INT32)
        self._observations(batch.terminal_observations, terminal.observations)
        write_tensor(terminal.rewards, batch.terminal_rewards, FLOAT32)
        terminal.outcomes.extend(batch.outcomes.tolist())
        terminal.interrupted.extend(batch.interrupted.tolist())

    def _observations(self, observations: np.ndarray, target: tensor_pb2.Tensor) -> None:
        if self.dtype == UINT8:
            target.CopyFrom(quantize(observations, self.low, self.high))
        else:
            write_tensor(target, observations, self.dtype)

    def _constant(self, key: str, array: np.ndarray, code: int, target: tensor_pb2.Tensor) -> None:
        cached = self._constants.get(key)
        if cached is None or cached[0] is not array:
            tensor = tensor_pb2.Tensor()
            write_tensor(tensor, array, code)
            cached = (array, tensor)
            self._constants[key] = cached
        target.CopyFrom(cached[1])


def write_trials(trials: np.ndarray, target: pb.StepBatch) -> None:
    """Append one TrialRecord per row of ``trials`` (a TRIAL_DTYPE array)."""
    ids = trials["agent_id"].tolist()
    columns = zip(
        ids, trials["start"].tolist(), trials["goal"].tolist(), trials["shortest_length"].tolist(),
        trials["travelled_distance"].tolist(), trials["step_count"].tolist(), trials["outcome"].tolist(),
        strict=True,
    )  # fmt: skip
    add = target.trials.add
    for agent_id, (sx, sy), (gx, gy), shortest, travelled, steps, outcome in columns:
        record = add(
            agent_id=agent_id, shortest_length=shortest, travelled_distance=travelled,
            step_count=steps, outcome=outcome,
        )  # fmt: skip
        start, goal = record.start, record.goal
        start.x, start.y, goal.x, goal.y = sx, sy, gx, gy
