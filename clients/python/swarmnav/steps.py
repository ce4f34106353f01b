"""Specs and agent batches as small dataclasses, built from protobuf by pure functions.

In the shape of ``mlagents_envs``: :class:`BehaviorSpec` says what a policy sees and may
do, :class:`DecisionSteps` holds the agents that must act now and :class:`TerminalSteps`
the agents whose trial just ended (an agent whose trial ended is re-initialised at once
and appears in both). Arrays are decoded with one ``from_tensor`` per tensor and are
read-only views of the response bytes; copy them to modify them.
"""

from __future__ import annotations

import enum
import numbers
from collections.abc import Iterator, Mapping, Sequence
from dataclasses import dataclass
from functools import cached_property
from typing import Any

import numpy as np
from google.protobuf.descriptor import FieldDescriptor
from google.protobuf.message import Message

from .tensors import NUMPY_DTYPES, from_tensor
from .v1 import simulator_pb2 as pb
from .v1 import tensor_pb2

Outcome = enum.IntEnum(
    "Outcome",
    {name.removeprefix("OUTCOME_"): number for name, number in pb.Outcome.items() if number},
    module=__name__,
)
Outcome.__doc__ = """How a trial ended: the wire enum ``swarmnav.v1.Outcome`` without its prefix
and its unset value (``Outcome.ARRIVED == simulator_pb2.OUTCOME_ARRIVED``)."""


#: One ended trial, as in ``swarmnav.v1.TrialRecord`` (lengths in world units).
TRIAL_DTYPE = np.dtype(
    [
        ("agent_id", np.int32),  # flat: world * agents per world + slot
        ("start", np.float64, (2,)),
        ("goal", np.float64, (2,)),
        ("shortest_length", np.float64),
        ("travelled_distance", np.float64),
        ("step_count", np.uint32),
        ("outcome", np.int8),
    ]
)


@dataclass(frozen=True)
class ObservationField:
    """A named slice ``obs[..., offset:offset + size]`` of the observation vector."""

    name: str
    offset: int
    size: int
    low: float
    high: float
    description: str

    @property
    def slice(self) -> slice:
        return slice(self.offset, self.offset + self.size)


@dataclass(frozen=True)
class BehaviorSpec:
    """Observation layout and action space of a session.

    Attributes:
        observation_fields: The fields in order; they tile ``[0, observation_size)``.
        observation_size: Length D of one observation vector.
        observation_dtype: dtype of ``DecisionSteps.obs`` as decoded (float32 for
            float32 and quantised uint8 sessions, float16 for float16 ones).
        wire_dtype: dtype the observations travel in.
        action_names: Action names in index order (a0 = navigate first); empty in
            velocity mode.
        continuous_size: Velocity mode: 2, one (vx, vy) per agent per step; 0 in discrete
            mode (as ``mlagents_envs``' ``ActionSpec.continuous_size``).
        max_speed: Velocity mode: the largest speed an agent moves at (v0, world units
            per step); a longer velocity is scaled down to it. 0 in discrete mode.
        continuous_names: Velocity mode: ``("vx", "vy")``.
    """

    observation_fields: tuple[ObservationField, ...]
    observation_size: int
    observation_dtype: np.dtype
    wire_dtype: np.dtype
    action_names: tuple[str, ...]
    continuous_size: int = 0
    max_speed: float = 0.0
    continuous_names: tuple[str, ...] = ()

    @property
    def action_count(self) -> int:
        """Discrete actions (6); 0 in velocity mode."""
        return len(self.action_names)

    @property
    def action_mode(self) -> str:
        """``"velocity"`` when agents send a (vx, vy) each, else ``"discrete"``
        (``config["action_mode"]`` of the reset)."""
        return "velocity" if self.continuous_size else "discrete"

    @cached_property
    def observation_low(self) -> np.ndarray:
        """float32 [D]: the smallest value of each observation element."""
        return self._bounds("low")

    @cached_property
    def observation_high(self) -> np.ndarray:
        """float32 [D]: the largest value of each observation element."""
        return self._bounds("high")

    def field(self, name: str) -> ObservationField:
        """The observation field called ``name``."""
        for field in self.observation_fields:
            if field.name == name:
                return field
        known = [f.name for f in self.observation_fields]
        raise KeyError(f"no observation field {name!r} (known: {known})")

    def _bounds(self, which: str) -> np.ndarray:
        bounds = np.zeros(self.observation_size, dtype=np.float32)
        for field in self.observation_fields:
            bounds[field.slice] = getattr(field, which)
        bounds.flags.writeable = False
        return bounds


@dataclass(frozen=True)
class Limits:
    """Server-wide limits; a request over one is refused with RESOURCE_EXHAUSTED."""

    max_sessions: int
    max_agents_per_session: int
    max_worlds_per_session: int
    max_message_bytes: int
    session_idle_timeout_seconds: float


@dataclass(frozen=True)
class ServerSpec:
    """What GetSpec returns: versions, the default behaviour spec, scenarios, limits."""

    protocol_version: int
    server_version: str
    default_behavior_spec: BehaviorSpec
    scenario_names: tuple[str, ...]
    limits: Limits
    default_config: dict[str, Any]


@dataclass(frozen=True)
class ScenarioInfo:
    """A scenario the server knows (``definition`` is its YAML document)."""

    name: str
    description: str
    default_agent_count: int
    arena_size: float
    definition: str


@dataclass(frozen=True, eq=False)
class DecisionStep:
    """One agent of a :class:`DecisionSteps`."""

    agent_id: int
    obs: np.ndarray
    reward: float
    action_mask: np.ndarray


class _AgentRows:
    """Indexing by agent id, shared by DecisionSteps and TerminalSteps."""

    agent_id: np.ndarray

    def __len__(self) -> int:
        return len(self.agent_id)

    def __iter__(self) -> Iterator[int]:
        return iter(self.agent_id.tolist())

    @cached_property
    def agent_id_to_index(self) -> dict[int, int]:
        """Row of each agent id in these arrays."""
        return {agent: index for index, agent in enumerate(self.agent_id.tolist())}


@dataclass(frozen=True, eq=False)
class DecisionSteps(_AgentRows):
    """Agents that must choose an action now: every agent, in agent-id order.

    Attributes:
        agent_id: int32 [A].
        obs: [A, D] in ``BehaviorSpec.observation_dtype``.
        reward: float32 [A], reward since the agent's last decision (0 right after a
            re-initialisation).
        action_mask: bool [A, 6], True where the action may be chosen (all True in
            velocity mode).
    """

    agent_id: np.ndarray
    obs: np.ndarray
    reward: np.ndarray
    action_mask: np.ndarray

    def __getitem__(self, agent_id: int) -> DecisionStep:
        index = self.agent_id_to_index[agent_id]
        return DecisionStep(
            agent_id=agent_id,
            obs=self.obs[index],
            reward=float(self.reward[index]),
            action_mask=self.action_mask[index],
        )


@dataclass(frozen=True, eq=False)
class TerminalStep:
    """One agent of a :class:`TerminalSteps`."""

    agent_id: int
    obs: np.ndarray
    reward: float
    outcome: Outcome
    interrupted: bool


@dataclass(frozen=True, eq=False)
class TerminalSteps(_AgentRows):
    """Agents whose trial ended in the last step, before their re-initialisation.

    Attributes:
        agent_id: int32 [k].
        obs: [k, D], the observation where the trial ended.
        reward: float32 [k], the last step's reward, with the arrival/collision term.
        outcome: int8 [k] of :class:`Outcome` values.
        interrupted: bool [k], True where the trial hit the step limit (timeout):
            bootstrap from the final observation instead of treating it as terminal.
    """

    agent_id: np.ndarray
    obs: np.ndarray
    reward: np.ndarray
    outcome: np.ndarray
    interrupted: np.ndarray

    def __getitem__(self, agent_id: int) -> TerminalStep:
        index = self.agent_id_to_index[agent_id]
        return TerminalStep(
            agent_id=agent_id,
            obs=self.obs[index],
            reward=float(self.reward[index]),
            outcome=Outcome(int(self.outcome[index])),
            interrupted=bool(self.interrupted[index]),
        )


@dataclass(frozen=True, eq=False)
class StepBatch:
    """Everything one Reset or Step returns."""

    decision: DecisionSteps
    terminal: TerminalSteps
    trials: np.ndarray  # TRIAL_DTYPE [k], in TerminalSteps order
    seen_agent_counts: np.ndarray  # int32 [A]: agents each agent's rays hit now
    step_index: int  # steps since the session's last Reset


def decoded_dtype(wire: int) -> np.dtype:
    """dtype of decoded observations sent as ``wire`` (quantised uint8 → float32)."""
    if wire in (tensor_pb2.DATA_TYPE_UINT8, tensor_pb2.DATA_TYPE_FLOAT32):
        return np.dtype(np.float32)
    return NUMPY_DTYPES[wire].newbyteorder("=")


def behavior_spec_from_proto(message: pb.BehaviorSpec) -> BehaviorSpec:
    observation = message.observation
    wire = observation.dtype or tensor_pb2.DATA_TYPE_FLOAT32
    return BehaviorSpec(
        observation_fields=tuple(
            ObservationField(f.name, f.offset, f.size, f.low, f.high, f.description)
            for f in observation.fields
        ),
        observation_size=observation.size,
        observation_dtype=decoded_dtype(wire),
        wire_dtype=NUMPY_DTYPES[wire].newbyteorder("="),
        action_names=tuple(message.action.action_names),
        continuous_size=message.action.continuous_size,
        max_speed=message.action.max_speed,
        continuous_names=tuple(message.action.continuous_names),
    )


def server_spec_from_proto(message: pb.GetSpecResponse) -> ServerSpec:
    limits = message.limits
    return ServerSpec(
        protocol_version=message.protocol_version,
        server_version=message.server_version,
        default_behavior_spec=behavior_spec_from_proto(message.default_behavior_spec),
        scenario_names=tuple(message.scenario_names),
        limits=Limits(
            max_sessions=limits.max_sessions,
            max_agents_per_session=limits.max_agents_per_session,
            max_worlds_per_session=limits.max_worlds_per_session,
            max_message_bytes=limits.max_message_bytes,
            session_idle_timeout_seconds=limits.session_idle_timeout_seconds,
        ),
        default_config=message_to_dict(message.default_config),
    )


def scenario_from_proto(message: pb.ScenarioInfo) -> ScenarioInfo:
    return ScenarioInfo(
        name=message.name,
        description=message.description,
        default_agent_count=message.default_agent_count,
        arena_size=message.arena_size,
        definition=message.definition,
    )


def decision_steps_from_proto(message: pb.DecisionSteps) -> DecisionSteps:
    return DecisionSteps(
        agent_id=from_tensor(message.agent_ids, "decision_steps.agent_ids"),
        obs=from_tensor(message.observations, "decision_steps.observations"),
        reward=from_tensor(message.rewards, "decision_steps.rewards"),
        action_mask=from_tensor(message.action_mask, "decision_steps.action_mask"),
    )


def terminal_steps_from_proto(message: pb.TerminalSteps) -> TerminalSteps:
    return TerminalSteps(
        agent_id=from_tensor(message.agent_ids, "terminal_steps.agent_ids"),
        obs=from_tensor(message.observations, "terminal_steps.observations"),
        reward=from_tensor(message.rewards, "terminal_steps.rewards"),
        outcome=np.fromiter(message.outcomes, np.int8, len(message.outcomes)),
        interrupted=np.fromiter(message.interrupted, bool, len(message.interrupted)),
    )


def trials_from_proto(records: Sequence[pb.TrialRecord]) -> np.ndarray:
    """TRIAL_DTYPE [k] from repeated ``TrialRecord`` (k is the few agents that ended)."""
    rows = [
        (r.agent_id, (r.start.x, r.start.y), (r.goal.x, r.goal.y), r.shortest_length,
         r.travelled_distance, r.step_count, r.outcome)
        for r in records
    ]  # fmt: skip
    return np.array(rows, dtype=TRIAL_DTYPE) if rows else np.zeros(0, dtype=TRIAL_DTYPE)


def batch_from_proto(message: pb.StepBatch) -> StepBatch:
    return StepBatch(
        decision=decision_steps_from_proto(message.decision_steps),
        terminal=terminal_steps_from_proto(message.terminal_steps),
        trials=trials_from_proto(message.trials),
        seen_agent_counts=from_tensor(message.seen_agent_counts, "seen_agent_counts"),
        step_index=message.step_index,
    )


# --- world config: plain dict <-> WorldConfig message -------------------------------


def _enum_prefix(field: FieldDescriptor) -> str:
    """``TURN_UNIT_`` for TurnUnit: the name of the zero value less ``UNSPECIFIED``."""
    return field.enum_type.values[0].name.removesuffix("UNSPECIFIED")


def message_to_dict(message: Message) -> dict[str, Any]:
    """The set fields of a config message; enums by short lower-case name ("degrees")."""
    values: dict[str, Any] = {}
    for field in message.DESCRIPTOR.fields:
        value = getattr(message, field.name)
        if field.type == FieldDescriptor.TYPE_MESSAGE:
            if message.HasField(field.name):
                values[field.name] = message_to_dict(value)
        elif field.type == FieldDescriptor.TYPE_ENUM:
            if value:
                name = field.enum_type.values_by_number[value].name
                values[field.name] = name.removeprefix(_enum_prefix(field)).lower()
        elif not field.has_presence or message.HasField(field.name):
            values[field.name] = value
    return values


def fill_message(message: Message, values: Mapping[str, Any], path: str) -> None:
    """Set ``values`` (plain data, as :func:`message_to_dict` gives) on ``message``.

    Raises:
        ValueError: an unknown key or an out-of-range value, named as ``path.key``.
        TypeError: a value of the wrong type, named likewise.
    """
    if not isinstance(values, Mapping):
        raise TypeError(f"{path}: expected a mapping, got {type(values).__name__}")
    fields = message.DESCRIPTOR.fields_by_name
    for key, value in values.items():
        name = f"{path}.{key}"
        field = fields.get(key)
        if field is None:
            raise ValueError(f"{name}: unknown key (known: {sorted(fields)})")
        if field.type == FieldDescriptor.TYPE_MESSAGE:
            fill_message(getattr(message, key), value, name)
        elif field.type == FieldDescriptor.TYPE_ENUM:
            setattr(message, key, _enum_number(field, value, name))
        elif field.type == FieldDescriptor.TYPE_BOOL:
            if not isinstance(value, bool | np.bool_):
                raise TypeError(f"{name}: expected a bool, got {value!r}")
            setattr(message, key, bool(value))
        elif field.cpp_type == FieldDescriptor.CPPTYPE_DOUBLE:
            if isinstance(value, bool) or not isinstance(value, numbers.Real):
                raise TypeError(f"{name}: expected a number, got {value!r}")
            setattr(message, key, float(value))
        else:
            if isinstance(value, bool) or not isinstance(value, numbers.Integral):
                raise TypeError(f"{name}: expected an integer, got {value!r}")
            try:
                setattr(message, key, int(value))
            except ValueError as error:
                raise ValueError(f"{name}: {value!r} is out of range ({error})") from None


def _enum_number(field: FieldDescriptor, value: Any, name: str) -> int:
    prefix = _enum_prefix(field)
    known = [v.name.removeprefix(prefix).lower() for v in field.enum_type.values[1:]]
    if isinstance(value, str):
        entry = field.enum_type.values_by_name.get(prefix + value.upper())
        if entry is not None and entry.number != 0:
            return entry.number
    raise ValueError(f"{name}: expected one of {known}, got {value!r}")
