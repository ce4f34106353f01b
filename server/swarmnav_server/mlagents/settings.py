"""What one reset builds (`EnvSettings`), and how environment parameters change it.

EnvironmentParametersChannel values are floats under a key (samplers are drawn at each
reset); each accepted key overrides one setting from the next reset on
(`apply_parameter`):

- ``agents``: N, agents per world; ``worlds``: W (integers >= 1);
- ``seed``: the seed of the next reset (an integer >= 0); later resets draw from it;
- ``arena_size``: the side of the square arena;
- ``sensor_range``: ``ray_range``, the rays' reach;
- a `WorldConfig` number or flag by its name (every field but those in `NOT_PARAMETERS`),
  e.g. ``speed``, ``max_trial_steps``, ``mask_a0`` (flags: 1 = on, 0 = off; ``mask_a0`` 1
  is pure RL, 0 hybrid);
- ``reward_<term>`` for each `RewardConfig` term: ``reward_navigation``, ``reward_step``, ...

``ray_count`` and the observation preset are not parameters: they change the
observation's shape, which ML-Agents fixes when the behavior first appears; nor is
``action_mode`` (``--action-mode``), which fixes the action spec likewise.
"""

from __future__ import annotations

import dataclasses
import math
import typing
from dataclasses import dataclass
from typing import Any

from ..sim.config import RewardConfig, WorldConfig
from ..sim.scenario import Scenario

#: `WorldConfig` fields that are not parameters, with the reason.
NOT_PARAMETERS = {
    "ray_count": "it changes the observation's shape, fixed when the behavior first appears",
    "observation": "it changes the observation's shape, fixed when the behavior first appears",
    "turn_unit": "a name, not a number (turn_rate is read in the configured unit)",
    "a0_mode": "a name, not a number (path or orca: how a0 moves)",
    "rewards": "set term by term as reward_<term>",
    "action_mode": "it changes the action spec, fixed when the behavior first appears (--action-mode)",
}


def _config_parameters(kind: Any) -> tuple[str, ...]:
    """The `WorldConfig` fields (less `NOT_PARAMETERS`) of type ``kind``: bool, int or float."""
    types = typing.get_type_hints(WorldConfig)
    kinds = {bool: bool, int: int, float: float, float | None: float}
    fields = [f.name for f in dataclasses.fields(WorldConfig) if f.name not in NOT_PARAMETERS]
    unknown = [name for name in fields if types[name] not in kinds]
    if unknown:  # a new field: make it a parameter of one of these kinds, or list it above
        raise TypeError(f"WorldConfig.{unknown[0]}: no parameter kind for {types[unknown[0]]}")
    return tuple(name for name in fields if kinds[types[name]] is kind)


_CONFIG_FLOATS = _config_parameters(float)
_CONFIG_INTS = _config_parameters(int)
_CONFIG_FLAGS = _config_parameters(bool)  # 0 or 1
_REWARD_PREFIX = "reward_"
_ALIASES = {"sensor_range": "ray_range"}
MAX_SEED = 2**32 - 1


class ParameterError(ValueError):
    """An environment parameter has no setting or a value that setting refuses."""


@dataclass(frozen=True)
class EnvSettings:
    """The scenario and sizes of a reset, and its world config."""

    scenario: Scenario
    agents: int | None  # N; None = the scenario's
    worlds: int
    seed: int
    config: WorldConfig

    @property
    def agent_count(self) -> int:
        return self.scenario.agent_count if self.agents is None else self.agents

    def describe(self) -> str:
        return (
            f"scenario {self.scenario.name}, {self.worlds} world(s) x {self.agent_count} agents, "
            f"observation {self.config.observation}, mask_a0 {self.config.mask_a0}"
        )


def parameter_keys() -> tuple[str, ...]:
    """Every key `apply_parameter` accepts."""
    rewards = tuple(_REWARD_PREFIX + f.name for f in dataclasses.fields(RewardConfig))
    return ("agents", "worlds", "seed", "arena_size", *_ALIASES, *_CONFIG_FLOATS, *_CONFIG_INTS,
            *_CONFIG_FLAGS, *rewards)  # fmt: skip


def apply_parameter(settings: EnvSettings, key: str, value: float) -> EnvSettings:
    """``settings`` with parameter ``key`` set to ``value``.

    Raises:
        ParameterError: unknown key, or a value the setting refuses (the message says why).
    """
    try:
        return _apply(settings, _ALIASES.get(key, key), value)
    except ParameterError:
        raise
    except ValueError as exc:  # ConfigError, ScenarioError
        raise ParameterError(f"{key}: {exc}") from None


def _apply(settings: EnvSettings, key: str, value: float) -> EnvSettings:
    if key == "agents":
        return dataclasses.replace(settings, agents=_integer(key, value, 1))
    if key == "worlds":
        return dataclasses.replace(settings, worlds=_integer(key, value, 1))
    if key == "seed":
        return dataclasses.replace(settings, seed=_integer(key, value, 0, MAX_SEED))
    if key == "arena_size":
        return dataclasses.replace(settings, scenario=settings.scenario.with_arena_size(value))
    overrides: dict[str, Any]
    if key in _CONFIG_FLOATS:
        overrides = {key: float(value)}
    elif key in _CONFIG_INTS:
        overrides = {key: _integer(key, value, 1)}
    elif key in _CONFIG_FLAGS:
        if value not in (0.0, 1.0):
            raise ParameterError(f"{key}: must be 0 or 1, got {value:g}")
        overrides = {key: value == 1.0}
    elif key.startswith(_REWARD_PREFIX) and key[len(_REWARD_PREFIX) :] in {
        f.name for f in dataclasses.fields(RewardConfig)
    }:
        rewards = dataclasses.replace(settings.config.rewards, **{key[len(_REWARD_PREFIX) :]: float(value)})
        overrides = {"rewards": rewards}
    else:
        raise ParameterError(f"{key}: not a swarmnav parameter (known: {', '.join(parameter_keys())})")
    return dataclasses.replace(settings, config=settings.config.replace(**overrides))


def _integer(key: str, value: float, low: int, high: int | None = None) -> int:
    whole = math.isfinite(value) and value == int(value)
    if not (whole and value >= low and (high is None or value <= high)):
        bound = f">= {low}" if high is None else f"in [{low}, {high}]"
        raise ParameterError(f"{key}: must be an integer {bound}, got {value:g}")
    return int(value)
