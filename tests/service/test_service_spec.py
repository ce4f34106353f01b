"""The config and spec mapping: the wire's fields and enums against the simulator's."""

from __future__ import annotations

import dataclasses
import typing

import numpy as np
from swarmnav.v1 import simulator_pb2 as pb
from swarmnav_server.service import spec
from swarmnav_server.service.requests import world_config_from_proto
from swarmnav_server.sim.config import RewardConfig, WorldConfig
from swarmnav_server.sim.metrics import Outcome


def names(descriptor) -> set[str]:
    return {f.name for f in descriptor.fields}


def test_every_world_config_field_is_on_the_wire_by_its_name():
    fields = {f.name for f in dataclasses.fields(WorldConfig)}
    assert set(spec.NOT_ON_THE_WIRE) <= fields
    assert fields - set(spec.NOT_ON_THE_WIRE) == names(pb.WorldConfig.DESCRIPTOR)
    assert {f.name for f in dataclasses.fields(RewardConfig)} == set(spec.REWARD_TERMS)
    assert {f.name for f in dataclasses.fields(spec.Limits)} == names(pb.Limits.DESCRIPTOR)


def test_enum_config_fields_take_the_dataclass_values():
    types = typing.get_type_hints(WorldConfig)
    assert set(spec.ENUM_CONFIG_FIELDS) == {"turn_unit", "observation", "action_mode", "a0_mode"}
    for name, codes in spec.ENUM_CONFIG_FIELDS.items():
        assert tuple(codes.values()) == typing.get_args(types[name]), name
    assert spec.ENUM_CONFIG_FIELDS["turn_unit"][pb.TURN_UNIT_RADIANS] == "radians"
    assert spec.ENUM_CONFIG_FIELDS["action_mode"][pb.ACTION_MODE_VELOCITY] == "velocity"


def test_outcomes_map_by_name_onto_the_wire_enum():
    for outcome in Outcome:
        assert pb.Outcome.Name(int(spec.OUTCOME_WIRE[outcome])) == f"OUTCOME_{outcome.name}"
    reached = {int(code) for code in spec.OUTCOME_WIRE[[int(o) for o in Outcome]]}
    assert reached == set(pb.Outcome.values()) - {pb.OUTCOME_UNSPECIFIED}
    # The trainer reads the client's trial records (wire values) with the simulator's enum.
    assert all(spec.OUTCOME_WIRE[outcome] == outcome for outcome in Outcome)
    unused = np.setdiff1d(np.arange(len(spec.OUTCOME_WIRE)), [int(o) for o in Outcome])
    assert (spec.OUTCOME_WIRE[unused] == pb.OUTCOME_UNSPECIFIED).all()


def test_default_config_round_trips_with_every_field_set():
    message = spec.world_config_to_proto(WorldConfig())
    for name in spec.SCALAR_CONFIG_FIELDS:
        assert message.HasField(name), name
    assert message.turn_unit == pb.TURN_UNIT_DEGREES
    assert message.observation == pb.OBSERVATION_PRESET_DEFAULT
    assert message.action_mode == pb.ACTION_MODE_DISCRETE
    for term in spec.REWARD_TERMS:
        assert message.rewards.HasField(term)
    back = world_config_from_proto(message, WorldConfig())
    assert back.replace(safe_distance=None) == WorldConfig()
    assert back.collision_distance == WorldConfig().collision_distance
    other = WorldConfig(turn_unit="radians", observation="paper", mask_a0=True, ray_count=12, a0_mode="orca")
    assert world_config_from_proto(spec.world_config_to_proto(other), WorldConfig()) == other.replace(
        safe_distance=other.collision_distance
    )


def test_limits_go_on_the_wire_field_by_field():
    limits = spec.Limits(max_sessions=3, max_agents_per_session=7, max_worlds_per_session=2,
                         max_message_bytes=1000, session_idle_timeout_seconds=1.5)  # fmt: skip
    message = limits.to_proto()
    sent = {f.name: getattr(message, f.name) for f in pb.Limits.DESCRIPTOR.fields}
    assert sent == dataclasses.asdict(limits)
