"""What the client asks, checked: ResetRequests into `ResetParams`, ActionBatches into actions.

Everything a request carries is checked here before the simulator sees it; each refusal
is a `RequestError` with a gRPC status code and a message that starts with the field.
The action values themselves (index range, mask) are checked once, by the simulator's
step, which changes nothing when it refuses; `ActionDecoder.refusal` then names the
request's field, the agent and the reason. A velocity-mode session's velocities are
checked here whole (form, finiteness): the simulator scales each down to v0.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

import grpc
import numpy as np
from swarmnav.tensors import TensorError, from_tensor
from swarmnav.v1 import simulator_pb2 as pb
from swarmnav.v1 import tensor_pb2

from ..sim.config import ConfigError, RewardConfig, WorldConfig
from ..sim.kinematics import ACTION_NAMES
from ..sim.observation import observation_layout
from ..sim.scenario import (
    MAX_ARENA_SIZE,
    MAX_FILE_BYTES,
    Scenario,
    ScenarioError,
    load_yaml,
    parse_scenario,
)
from .encoding import FLOAT32, INT32, OBSERVATION_DTYPES, batch_bytes_bound
from .spec import ENUM_CONFIG_FIELDS, REWARD_TERMS, SCALAR_CONFIG_FIELDS, Limits

DataType = tensor_pb2.DataType
# YAML parsing is the slow part of a Reset with an inline scenario (~0.4 s per 256 KiB
# of hostile YAML with libyaml, holding the GIL): a real scenario takes a few KiB.
MAX_INLINE_SCENARIO_BYTES = min(MAX_FILE_BYTES, 256 << 10)
ACTION_DTYPES = (DataType.DATA_TYPE_INT8, DataType.DATA_TYPE_UINT8, INT32, DataType.DATA_TYPE_INT64)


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


# ---------------------------------------------------------------------- config


def world_config_from_proto(message: pb.WorldConfig, base: WorldConfig) -> WorldConfig:
    """``base`` with the fields that ``message`` sets (field ``config`` of a ResetRequest).

    Raises:
        RequestError: INVALID_ARGUMENT for an unknown enum value or a value out of range.
    """
    overrides: dict[str, Any] = {
        name: getattr(message, name) for name in SCALAR_CONFIG_FIELDS if message.HasField(name)
    }
    for name, known in ENUM_CONFIG_FIELDS.items():
        if value := getattr(message, name):
            overrides[name] = _enum_value(value, known, f"config.{name}")
    if message.HasField("rewards"):
        given = message.rewards
        terms = {t: getattr(given, t) for t in REWARD_TERMS if given.HasField(t)}
        if terms:
            base_terms = {t: getattr(base.rewards, t) for t in REWARD_TERMS}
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


#: The tensor of ActionBatch each action mode reads, and the one it refuses.
_MODE_FIELDS = {False: ("actions", "velocities"), True: ("velocities", "actions")}


class ActionDecoder:
    """Decodes ActionBatches for one DecisionSteps' ids; explains the ones the simulator refuses.

    Args:
        ids: int32 (A,), the agent ids of the last DecisionSteps, ascending.
        mask: bool (A, action count), the action mask of the last DecisionSteps.
        reason: (row, action) → why the mask rules the action out (`World.mask_reason`);
            None: the message names the agent only.
        velocity: the session is in velocity mode: batches carry ``velocities``, float32
            (A, 2), and no ``actions``.
    """

    def __init__(
        self,
        ids: np.ndarray,
        mask: np.ndarray,
        reason: Callable[[int, int], str] | None = None,
        velocity: bool = False,
    ) -> None:
        self.ids = ids
        self.mask = mask
        self.reason = reason
        self.velocity = velocity

    def __call__(self, batch: pb.ActionBatch) -> np.ndarray:
        """The actions of ``batch`` in the order of ``ids``: int64 (A,) from field ``actions``
        or, in velocity mode, float32 (A, 2) from field ``velocities``.

        Checks the tensors' form, the ids and the velocities' finiteness, not the action
        indices (`refusal` explains those).

        Raises:
            RequestError: INVALID_ARGUMENT naming ``actions.actions``, ``actions.velocities``
                or ``actions.agent_ids``.
        """
        ids, count = self.ids, len(self.ids)
        wanted, other = _MODE_FIELDS[self.velocity]
        mode = "velocity" if self.velocity else "discrete"
        if batch.HasField(other):
            raise invalid(
                f"actions.{other}: this session is in {mode} mode (config.action_mode): send "
                f"actions.{wanted}, not actions.{other}"
            )
        if not batch.HasField(wanted):
            raise invalid(f"actions.{wanted}: required in {mode} mode, {count} {wanted} expected")
        if self.velocity:
            values = _velocities(batch.velocities, count)
        else:
            field = "actions.actions"
            _check_form(batch.actions, field, ACTION_DTYPES, [count], "one action per agent")
            values = _decode(batch.actions, field).astype(np.int64)
        if batch.HasField("agent_ids"):
            given = _decode(batch.agent_ids, "actions.agent_ids")
            values = _reorder(values, given, ids, batch.agent_ids)
        return values

    def refusal(self, batch: pb.ActionBatch, actions: np.ndarray) -> RequestError | None:
        """Why ``actions`` (``self(batch)``) break the index range or the mask, naming the
        position in ``batch``, the action and the agent; None when they do not."""
        if self.velocity:
            return None
        count = self.mask.shape[1]
        position = np.arange(len(actions))
        if batch.HasField("agent_ids"):  # row i of ``actions`` came from position[i]
            position = np.argsort(from_tensor(batch.agent_ids), kind="stable")
        out = np.flatnonzero((actions < 0) | (actions >= count))
        if out.size:
            bad = int(out[np.argmin(position[out])])
            return invalid(
                f"actions.actions[{position[bad]}]: {actions[bad]} is not an action index in [0, {count})"
            )
        masked = np.flatnonzero(~self.mask[np.arange(len(actions)), actions])
        if not masked.size:
            return None
        bad = int(masked[np.argmin(position[masked])])
        action = int(actions[bad])
        why = f": {self.reason(bad, action)}" if self.reason is not None else ""
        return invalid(
            f"actions.actions[{position[bad]}]: action {action} ({ACTION_NAMES[action]}) is masked "
            f"for agent {self.ids[bad]}{why}"
        )


def _check_form(
    tensor: tensor_pb2.Tensor, field: str, dtypes: tuple[int, ...], shape: list[int], what: str
) -> None:
    """Refuse ``tensor`` unless it has one of ``dtypes``, no quantisation and ``shape``."""
    if tensor.dtype not in dtypes:
        names = ", ".join(DataType.Name(code) for code in dtypes)
        got = dtype_name(tensor.dtype)
        raise invalid(f"{field}.dtype: must be {'one of ' if len(dtypes) > 1 else ''}{names}, got {got}")
    if tensor.scale or tensor.offset:
        raise invalid(f"{field}.scale: must be empty for actions")
    if list(tensor.shape) != shape:
        raise invalid(
            f"{field}.shape: expected {shape} ({what} of the last DecisionSteps), got {list(tensor.shape)}"
        )


def _velocities(tensor: tensor_pb2.Tensor, count: int) -> np.ndarray:
    """Field ``actions.velocities``: float32 (count, 2), every value finite, in request order."""
    field = "actions.velocities"
    _check_form(tensor, field, (FLOAT32,), [count, 2], "one (vx, vy) per agent")
    values = _decode(tensor, field)
    finite = np.isfinite(values).all(axis=1)
    if not finite.all():
        bad = int(np.flatnonzero(~finite)[0])
        raise invalid(f"{field}[{bad}]: {values[bad].tolist()} is not finite")
    return values


def _reorder(
    actions: np.ndarray, given: np.ndarray, ids: np.ndarray, tensor: tensor_pb2.Tensor
) -> np.ndarray:
    """``actions`` (one row per ``given`` id) rearranged into the order of ``ids``."""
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
