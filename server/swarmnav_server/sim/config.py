"""Typed world configuration: the paper's values are the defaults."""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from typing import Any, Literal

OBSERVATION_PRESETS = ("default", "paper")
TURN_UNITS = ("degrees", "radians")
#: How agents act: the paper's six discrete actions, or a velocity (vx, vy) per agent.
ACTION_MODES = ("discrete", "velocity")
#: Options that mask discrete actions: meaningless, and refused, in velocity mode.
ACTION_MASK_OPTIONS = ("mask_a0", "mask_blocked_moves", "mask_contact_moves")
A0_MODES = ("path", "orca")  # how a0 moves: follow the navmesh path, or ORCA toward its next waypoint
#: The largest length a config may hold (the largest arena side): anything longer means
#: nothing and overflows squared distances.
MAX_LENGTH = 100_000.0
LENGTH_FIELDS = (
    "agent_radius", "speed", "safe_distance", "arrival_radius", "ray_range", "nav_margin",
    "min_trip_length",
)  # fmt: skip
MAX_REWARD = 1e6  # |a reward term|: keeps every float32 reward finite


class ConfigError(ValueError):
    """A configuration value is unknown or out of range; the message names the field."""


@dataclass(frozen=True)
class RewardConfig:
    """Reward terms (paper §3.3.5); each is added in the step it applies to."""

    navigation: float = 0.00005  # r0: the agent chose a0 this step
    collision: float = -0.5  # r_negative: the agent's trial ended in a collision
    arrival: float = 1.0  # r_positive: the agent reached its goal
    step: float = -0.0001  # r_penalty: every step
    crowding: float = 0.0  # not in the paper: every step the agent ends within d_safe + 2 v0 of another


@dataclass(frozen=True)
class WorldConfig:
    """Physical and sensing parameters of a world (DESIGN.md, "The world").

    Lengths are in world units, times in steps (dt = 1). Headings are stored in
    radians, counter-clockwise from +x; ``turn_rate`` is read in ``turn_unit``.
    """

    agent_radius: float = 1.0  # r
    speed: float = 1.0  # v0, distance per step for a0, a2 and a5
    turn_rate: float = 1.0  # w0, per step for a3 / a4, in `turn_unit`
    turn_unit: Literal["degrees", "radians"] = "degrees"  # Unity's basic angle unit
    max_trial_steps: int = 10000  # T
    safe_distance: float | None = None  # d_safe; None means 2 r
    arrival_radius: float = 1.0  # arrival when the centre is this close to the goal
    ray_count: int = 45
    ray_range: float = 20.0  # sensor reach, measured from the agent's centre
    observation: Literal["default", "paper"] = "default"
    mask_a0: bool = False  # the "pure RL" baseline: a0 is not offered
    mask_blocked_moves: bool = False  # mask a2 / a5 where they would hit a static obstacle
    mask_contact_moves: bool = False  # mask a0 / a2 / a5 that could end in contact with an agent
    a0_mode: Literal["path", "orca"] = "path"  # a0 follows the path, or moves by ORCA toward its waypoint
    nav_margin: float = 0.05  # extra inflation of obstacles for the navmesh, beyond r
    min_trip_length: float = 5.0  # shortest start-to-goal path a sampler accepts
    rewards: RewardConfig = field(default_factory=RewardConfig)
    #: "discrete": `World.step` takes action indices; "velocity": (A, 2) velocities.
    action_mode: Literal["discrete", "velocity"] = "discrete"

    def __post_init__(self) -> None:
        positive = ("agent_radius", "speed", "arrival_radius", "ray_range")
        for name in positive:
            value = getattr(self, name)
            if not (isinstance(value, int | float) and math.isfinite(value) and value > 0):
                raise ConfigError(f"{name}: must be a finite number > 0, got {value!r}")
        for name in ("turn_rate", "nav_margin", "min_trip_length"):
            value = getattr(self, name)
            if not (isinstance(value, int | float) and math.isfinite(value) and value >= 0):
                raise ConfigError(f"{name}: must be a finite number >= 0, got {value!r}")
        if self.turn_unit not in TURN_UNITS:
            raise ConfigError(f"turn_unit: must be one of {TURN_UNITS}, got {self.turn_unit!r}")
        if self.observation not in OBSERVATION_PRESETS:
            raise ConfigError(f"observation: must be one of {OBSERVATION_PRESETS}, got {self.observation!r}")
        if not isinstance(self.max_trial_steps, int) or self.max_trial_steps < 1:
            raise ConfigError(f"max_trial_steps: must be an integer >= 1, got {self.max_trial_steps!r}")
        if not isinstance(self.ray_count, int) or not 1 <= self.ray_count <= 360:
            raise ConfigError(f"ray_count: must be an integer in [1, 360], got {self.ray_count!r}")
        if self.safe_distance is not None and not (
            isinstance(self.safe_distance, int | float)
            and math.isfinite(self.safe_distance)
            and self.safe_distance > 0
        ):
            raise ConfigError(f"safe_distance: must be a finite number > 0, got {self.safe_distance!r}")
        if self.a0_mode not in A0_MODES:
            raise ConfigError(f"a0_mode: must be one of {A0_MODES}, got {self.a0_mode!r}")
        if self.a0_mode == "orca" and self.mask_contact_moves is True:
            raise ConfigError(
                "a0_mode: 'orca' cannot be combined with mask_contact_moves, which judges a0 on its path move"
            )
        for name in ACTION_MASK_OPTIONS:
            if not isinstance(getattr(self, name), bool):
                raise ConfigError(f"{name}: must be a boolean, got {getattr(self, name)!r}")
        if self.action_mode not in ACTION_MODES:
            raise ConfigError(f"action_mode: must be one of {ACTION_MODES}, got {self.action_mode!r}")
        if self.action_mode == "velocity":
            if self.a0_mode != "path":
                raise ConfigError(
                    "a0_mode: velocity mode has no a0; must be 'path' with action_mode 'velocity'"
                )
            for name in ACTION_MASK_OPTIONS:
                if getattr(self, name):
                    raise ConfigError(
                        f"{name}: masks discrete actions; must be false with action_mode 'velocity'"
                    )
        if not isinstance(self.rewards, RewardConfig):
            raise ConfigError(f"rewards: must be a RewardConfig, got {self.rewards!r}")
        for term in dataclasses.fields(RewardConfig):
            value = getattr(self.rewards, term.name)
            if not (isinstance(value, int | float) and math.isfinite(value)):
                raise ConfigError(f"rewards.{term.name}: must be a finite number, got {value!r}")
            if abs(value) > MAX_REWARD:
                raise ConfigError(
                    f"rewards.{term.name}: must be in [-{MAX_REWARD:g}, {MAX_REWARD:g}], got {value:g}"
                )
        for name in LENGTH_FIELDS:
            value = getattr(self, name)
            if value is not None and value > MAX_LENGTH:
                raise ConfigError(
                    f"{name}: must be at most {MAX_LENGTH:g} (the largest arena side), got {value:g}"
                )

    @property
    def collision_distance(self) -> float:
        """d_safe: centres closer than this collide."""
        return 2.0 * self.agent_radius if self.safe_distance is None else float(self.safe_distance)

    @property
    def turn_rate_radians(self) -> float:
        """w0 converted to radians."""
        return math.radians(self.turn_rate) if self.turn_unit == "degrees" else float(self.turn_rate)

    @property
    def nav_inflation(self) -> float:
        """How far the navmesh keeps agent centres from obstacles."""
        return self.agent_radius + self.nav_margin

    def replace(self, **overrides: Any) -> WorldConfig:
        """A copy with `overrides` applied (nested ``rewards`` may be a dict)."""
        return WorldConfig.from_dict({**self.to_dict(), **overrides})

    def to_dict(self) -> dict[str, Any]:
        return dataclasses.asdict(self)

    @classmethod
    def from_dict(cls, values: dict[str, Any]) -> WorldConfig:
        """Build from plain data; unknown keys are refused by name."""
        known = {f.name for f in dataclasses.fields(cls)}
        unknown = sorted(set(values) - known)
        if unknown:
            raise ConfigError(f"{unknown[0]}: unknown world config key (known: {sorted(known)})")
        values = dict(values)
        rewards = values.get("rewards")
        if isinstance(rewards, dict):
            reward_keys = {f.name for f in dataclasses.fields(RewardConfig)}
            bad = sorted(set(rewards) - reward_keys)
            if bad:
                raise ConfigError(f"rewards.{bad[0]}: unknown reward term (known: {sorted(reward_keys)})")
            values["rewards"] = RewardConfig(**rewards)
        elif rewards is not None and not isinstance(rewards, RewardConfig):
            raise ConfigError(f"rewards: must be a mapping, got {rewards!r}")
        return cls(**values)
