"""What the server tells: its limits, behaviour specs, world configs and the wire's enums.

The wire names are the single source here: the config fields mapped are those of
``swarmnav.v1.WorldConfig`` and ``RewardConfig`` (their descriptors), the enum tables are
built from the proto enums' value names, and `OUTCOME_WIRE` maps the simulator's
`Outcome` onto ``swarmnav.v1.Outcome`` by name. Each must match the simulator's
dataclass or enum field for field (tested); `NOT_ON_THE_WIRE` lists the exceptions.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from google.protobuf.descriptor import EnumDescriptor, FieldDescriptor
from swarmnav.v1 import simulator_pb2 as pb
from swarmnav.v1 import tensor_pb2

from ..sim.config import WorldConfig
from ..sim.kinematics import ACTION_NAMES
from ..sim.metrics import Outcome
from ..sim.observation import ObservationField, observation_layout
from ..sim.scenario import Scenario

#: 2: the velocity action mode (WorldConfig.action_mode, ActionBatch.velocities,
#: ActionSpec.continuous_size / max_speed / continuous_names).
PROTOCOL_VERSION = 2
#: The components of a velocity-mode action (ActionSpec.continuous_names).
VELOCITY_NAMES = ("vx", "vy")

#: `WorldConfig` fields that ``swarmnav.v1.WorldConfig`` does not carry, with the reason.
NOT_ON_THE_WIRE: Mapping[str, str] = {}


def enum_names(enum: EnumDescriptor) -> dict[int, str]:
    """Value → short lower-case name of a proto enum, without its zero value:
    ``{1: "degrees", 2: "radians"}`` for TurnUnit (the prefix is the zero value's name
    less ``UNSPECIFIED``)."""
    prefix = enum.values[0].name.removesuffix("UNSPECIFIED")
    return {v.number: v.name.removeprefix(prefix).lower() for v in enum.values[1:]}


def _fields_of(descriptor: Any, kind: int | None = None) -> tuple[str, ...]:
    """Names of ``descriptor``'s fields (of type ``kind`` when given), in field order."""
    return tuple(f.name for f in descriptor.fields if kind is None or f.type == kind)


_CONFIG = pb.WorldConfig.DESCRIPTOR
#: Config fields that are plain numbers or flags on the wire and in `WorldConfig`.
SCALAR_CONFIG_FIELDS = tuple(
    f.name for f in _CONFIG.fields if f.type not in (FieldDescriptor.TYPE_ENUM, FieldDescriptor.TYPE_MESSAGE)
)
#: Enum config fields: field name → {wire value: `WorldConfig` value}.
ENUM_CONFIG_FIELDS: dict[str, dict[int, str]] = {
    f.name: enum_names(f.enum_type) for f in _CONFIG.fields if f.type == FieldDescriptor.TYPE_ENUM
}
REWARD_TERMS = _fields_of(pb.RewardConfig.DESCRIPTOR)
#: The simulator's `Outcome` value → the wire's, matched by name (OUTCOME_<name>).
OUTCOME_WIRE = np.zeros(max(Outcome) + 1, np.uint8)
for _outcome in Outcome:
    OUTCOME_WIRE[_outcome] = pb.Outcome.Value(f"OUTCOME_{_outcome.name}")
assert OUTCOME_WIRE.max() < 0x80  # each packs as one varint byte (`encoding`)


@dataclass(frozen=True)
class Limits:
    """Server-wide limits (see the proto's `Limits`)."""

    max_sessions: int = 64
    max_agents_per_session: int = 10_000
    max_worlds_per_session: int = 64
    max_message_bytes: int = 64 << 20
    session_idle_timeout_seconds: float = 600.0

    def to_proto(self) -> pb.Limits:
        return pb.Limits(**{name: getattr(self, name) for name in _fields_of(pb.Limits.DESCRIPTOR)})


def action_spec(config: WorldConfig) -> pb.ActionSpec:
    """The ActionSpec of a session with ``config``: the six action names in discrete mode,
    a continuous size of 2 with its speed limit in velocity mode."""
    if config.action_mode == "velocity":
        return pb.ActionSpec(
            continuous_size=len(VELOCITY_NAMES), max_speed=config.speed, continuous_names=VELOCITY_NAMES
        )
    return pb.ActionSpec(action_names=ACTION_NAMES)


def behavior_spec(fields: Sequence[ObservationField], dtype: int, config: WorldConfig) -> pb.BehaviorSpec:
    """The BehaviorSpec of observations laid out as ``fields``, sent as ``dtype``, and the
    action space of ``config``."""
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
        action=action_spec(config),
    )


def world_config_to_proto(config: WorldConfig) -> pb.WorldConfig:
    """``config`` with every field set (safe_distance resolved to its value, 2 r by default)."""
    scalars: dict[str, Any] = {name: getattr(config, name) for name in SCALAR_CONFIG_FIELDS}
    scalars["safe_distance"] = config.collision_distance
    enums = {
        name: next(code for code, value in codes.items() if value == getattr(config, name))
        for name, codes in ENUM_CONFIG_FIELDS.items()
    }
    rewards = pb.RewardConfig(**{term: getattr(config.rewards, term) for term in REWARD_TERMS})
    return pb.WorldConfig(**scalars, **enums, rewards=rewards)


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
        default_behavior_spec=behavior_spec(
            observation_layout(default_config), tensor_pb2.DATA_TYPE_FLOAT32, default_config
        ),
        scenario_names=sorted(scenario_names),
        limits=limits.to_proto(),
        default_config=world_config_to_proto(default_config),
    )
