"""Typed training config: YAML sections, command-line overrides, unknown keys rejected.

A config has five sections (``env``, ``model``, ``ppo``, ``run``, ``validation``); every field can be set
in YAML (``ppo: {learning_rate: 1e-4}``) and on the command line
(``--ppo.learning_rate 1e-4``). Defaults are the paper's Table 1.
"""

from __future__ import annotations

import argparse
import copy
import dataclasses
import math
import reprlib
import typing
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal

import yaml


class ConfigError(ValueError):
    """A config value or key is wrong; the message names it."""


@dataclass
class EnvConfig:
    """Where and what to collect from."""

    scenario: str = "basic"  # a scenario name the servers know
    agents: int = 80  # N per world
    worlds: int = 1  # W per session
    arena_size: float = 0.0  # side of the square arena; 0 = the scenario's
    sessions: int = 2  # sessions per server, stepped in turn so forward passes and round trips overlap
    observation_dtype: Literal["float32", "float16", "uint8"] = "float32"
    world: dict[str, Any] = field(default_factory=dict)  # WorldConfig overrides sent in Reset
    timeout_s: float = 30.0  # deadline of each gRPC call
    reconnect_timeout_s: float = 300.0  # how long a lost server may take to come back (0 = fail at once)


@dataclass
class ModelConfig:
    """Two MLPs, policy and value, of ``layers`` fully connected layers of ``hidden_units``."""

    hidden_units: int = 256
    layers: int = 4
    activation: Literal["tanh", "relu"] = "tanh"
    frame_stack: int = 3  # the input is each agent's last k observations (1 = the current one)
    a0_prior: float = 3.0  # initial logit of a0 over the other actions: start near the navigate policy


@dataclass
class PPOConfig:
    """PPO hyper-parameters (paper Table 1, ML-Agents defaults where the paper is silent)."""

    gamma: float = 0.99
    gae_lambda: float = 0.95
    clip: float = 0.1  # epsilon of the clipped surrogate
    learning_rate: float = 3e-4
    anneal_lr: bool = True  # decay linearly to 0 over run.total_steps
    buffer_size: int = 2048  # agent-steps collected per update
    batch_size: int = 2048  # agent-steps per gradient step
    epochs: int = 3
    value_coef: float = 0.5
    entropy_coef: float = 0.0005
    max_grad_norm: float = 0.5
    normalize_advantages: bool = True


@dataclass
class RunConfig:
    """Length, method, bookkeeping."""

    method: Literal["hybrid", "pure_rl"] = "hybrid"  # pure_rl masks a0 out (paper §4.2)
    total_steps: int = 5_000_000  # agent-steps
    seed: int = 0
    checkpoint_every: int = 50  # updates; a checkpoint is also written at the end
    torch_threads: int = 0  # 0 = torch's default
    max_minutes: float = 0.0  # stop after this wall time (0 = no limit); a checkpoint is written


@dataclass
class ValidationConfig:
    """In-process evaluation during training, which picks ``best.pt`` (not in the paper).

    Every ``every`` updates (and after the last) the current policy runs on each scenario
    of ``scenarios`` (name or YAML file → N), greedily or sampled at ``temperature`` (as
    ``swarmnav-eval --temperature``), until ``trials`` trials have ended or ``max_steps``
    steps have passed; trials still running then count as failures. The
    score is the mean success rate over the scenarios; ``best.pt`` is the checkpoint with
    the highest score. ``every`` = 0: no validation, and ``best.pt`` is the checkpoint with
    the highest (sampled) training success rate over the last 50 updates.
    """

    every: int = 0  # updates between validations; 0 = off
    scenarios: dict[str, int] = field(default_factory=lambda: {"basic": 80})
    trials: int = 2000  # per scenario
    max_steps: int = 5000  # per scenario
    worlds: int = 4  # worlds stepped side by side
    seed: int = 1_000_000  # the validation worlds' seed: the same at every validation
    temperature: float = 0.0  # 0 = greedy; T > 0 samples softmax(logits / T)


@dataclass
class TrainConfig:
    env: EnvConfig = field(default_factory=EnvConfig)
    model: ModelConfig = field(default_factory=ModelConfig)
    ppo: PPOConfig = field(default_factory=PPOConfig)
    run: RunConfig = field(default_factory=RunConfig)
    validation: ValidationConfig = field(default_factory=ValidationConfig)

    def __post_init__(self) -> None:
        validate(self)

    def to_dict(self) -> dict[str, Any]:
        return dataclasses.asdict(self)

    @classmethod
    def from_dict(cls, values: Any, source: str = "config") -> TrainConfig:
        """Build from nested mappings; an unknown section or key raises ConfigError."""
        if values is None:
            values = {}
        if not isinstance(values, dict):
            raise ConfigError(f"{source}: expected a mapping of sections, got {type(values).__name__}")
        sections = _section_types()
        unknown = sorted(set(values) - set(sections), key=repr)  # YAML keys may be of any type
        if unknown:
            raise ConfigError(f"{source}: unknown section {unknown[0]!r} (known: {', '.join(sections)})")
        return cls(
            **{name: _build_section(kind, values.get(name) or {}, name) for name, kind in sections.items()}
        )


def _section_types() -> dict[str, type]:
    """Section name → its dataclass, in TrainConfig's field order."""
    return typing.get_type_hints(TrainConfig)


def _build_section(section_type: type, values: Any, name: str) -> Any:
    if not isinstance(values, dict):
        raise ConfigError(f"{name}: expected a mapping, got {type(values).__name__}")
    known = {f.name: f for f in dataclasses.fields(section_type)}
    unknown = sorted(set(values) - set(known), key=repr)  # YAML keys may be of any type
    if unknown:
        key = unknown[0] if isinstance(unknown[0], str) and unknown[0].isidentifier() else repr(unknown[0])
        raise ConfigError(f"{name}.{key}: unknown key (known: {', '.join(known)})")
    hints = typing.get_type_hints(section_type)
    return section_type(**{key: _coerce(value, hints[key], f"{name}.{key}") for key, value in values.items()})


def _show(value: Any) -> str:
    """A short repr; a stand-in for ints too long for str() (YAML reads 0x and 5000 digits)."""
    try:
        return reprlib.repr(value)
    except ValueError:
        what = "an integer" if isinstance(value, int) else f"a {type(value).__name__} holding an integer"
        return f"{what} too long to show"


def _coerce(value: Any, hint: Any, name: str) -> Any:
    """Check ``value`` against a field's type; ints are accepted where floats are."""
    origin = typing.get_origin(hint)
    if origin is Literal:
        choices = typing.get_args(hint)
        if value not in choices:
            raise ConfigError(f"{name}: must be one of {', '.join(map(repr, choices))}, got {_show(value)}")
        return value
    if origin is dict or hint is dict:
        if not isinstance(value, dict):
            raise ConfigError(f"{name}: expected a mapping, got {_show(value)}")
        return dict(value)
    if hint is bool:
        if not isinstance(value, bool):
            raise ConfigError(f"{name}: expected true or false, got {_show(value)}")
        return value
    if hint is int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise ConfigError(f"{name}: expected an integer, got {_show(value)}")
        if not -(2**63) <= value < 2**63:
            raise ConfigError(f"{name}: must fit in 64 bits, got {_show(value)}")
        return value
    if hint is float:
        if isinstance(value, str):  # YAML 1.1 reads 1e-4 (no dot) as a string
            try:
                value = float(value)
            except ValueError:
                pass
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ConfigError(f"{name}: expected a number, got {_show(value)}")
        try:
            number = float(value)
        except OverflowError:  # an int too large for a float
            number = math.inf
        if not math.isfinite(number):
            raise ConfigError(f"{name}: expected a finite number, got {_show(value)}")
        return number
    if hint is str:
        if not isinstance(value, str):
            raise ConfigError(f"{name}: expected a string, got {_show(value)}")
        return value
    raise TypeError(f"{name}: unsupported field type {hint!r}")  # pragma: no cover


def validate(config: TrainConfig) -> None:
    """Range checks that types alone do not express."""
    positive_ints = {
        "env.agents": config.env.agents,
        "env.worlds": config.env.worlds,
        "env.sessions": config.env.sessions,
        "model.hidden_units": config.model.hidden_units,
        "model.layers": config.model.layers,
        "model.frame_stack": config.model.frame_stack,
        "ppo.buffer_size": config.ppo.buffer_size,
        "ppo.batch_size": config.ppo.batch_size,
        "ppo.epochs": config.ppo.epochs,
        "run.total_steps": config.run.total_steps,
        "run.checkpoint_every": config.run.checkpoint_every,
        "validation.trials": config.validation.trials,
        "validation.max_steps": config.validation.max_steps,
        "validation.worlds": config.validation.worlds,
    }
    for name, value in positive_ints.items():
        if value < 1:
            raise ConfigError(f"{name}: must be >= 1, got {value!r}")
    for name, value in {"ppo.gamma": config.ppo.gamma, "ppo.gae_lambda": config.ppo.gae_lambda}.items():
        if not 0.0 <= value <= 1.0:
            raise ConfigError(f"{name}: must be in [0, 1], got {value!r}")
    for name, value in {
        "ppo.clip": config.ppo.clip,
        "ppo.learning_rate": config.ppo.learning_rate,
        "env.timeout_s": config.env.timeout_s,
    }.items():
        if not value > 0.0:
            raise ConfigError(f"{name}: must be > 0, got {value!r}")
    for name, value in {
        "ppo.value_coef": config.ppo.value_coef,
        "ppo.entropy_coef": config.ppo.entropy_coef,
        "ppo.max_grad_norm": config.ppo.max_grad_norm,
        "run.max_minutes": config.run.max_minutes,
        "env.arena_size": config.env.arena_size,
        "env.reconnect_timeout_s": config.env.reconnect_timeout_s,
    }.items():
        if not value >= 0.0:
            raise ConfigError(f"{name}: must be >= 0, got {value!r}")
    if config.ppo.batch_size > config.ppo.buffer_size:
        buffer, batch = config.ppo.buffer_size, config.ppo.batch_size
        raise ConfigError(f"ppo.batch_size: must be <= ppo.buffer_size ({buffer}), got {batch}")
    if config.run.seed < 0 or config.run.torch_threads < 0:
        raise ConfigError("run.seed and run.torch_threads: must be >= 0")
    validate_validation(config.validation)


def validate_validation(validation: ValidationConfig) -> None:
    if validation.every < 0:
        raise ConfigError(f"validation.every: must be >= 0, got {validation.every!r}")
    if validation.seed < 0:
        raise ConfigError(f"validation.seed: must be >= 0, got {validation.seed!r}")
    if not validation.temperature >= 0.0:
        raise ConfigError(f"validation.temperature: must be >= 0, got {validation.temperature!r}")
    if validation.every and not validation.scenarios:
        raise ConfigError("validation.scenarios: at least one scenario is needed when validation.every > 0")
    for name, agents in validation.scenarios.items():
        if not isinstance(name, str) or not name:
            raise ConfigError(f"validation.scenarios: keys are scenario names or files, got {_show(name)}")
        if isinstance(agents, bool) or not isinstance(agents, int) or not 1 <= agents <= 10_000:
            got = _show(agents)
            raise ConfigError(f"validation.scenarios.{name}: N must be an integer in 1..10000, got {got}")


def load_config(
    path: str | Path | None, overrides: dict[str, Any] | None = None, base: dict[str, Any] | None = None
) -> TrainConfig:
    """Read a YAML file (or start from ``base``, or the defaults) and apply dotted overrides."""
    values: dict[str, Any] = copy.deepcopy(base) if base is not None else {}
    if path is not None:
        try:
            text = Path(path).read_text(encoding="utf-8")
        except OSError as error:
            raise ConfigError(f"--config: cannot read {path}: {error.strerror}") from None
        except UnicodeDecodeError as error:
            where = f"{error.reason} at byte {error.start}"
            raise ConfigError(f"--config: {path} is not UTF-8 text ({where})") from None
        try:
            values = yaml.safe_load(text) or {}
        except yaml.YAMLError as error:
            raise ConfigError(f"--config: {path} is not valid YAML: {error}") from None
        except RecursionError:
            raise ConfigError(f"--config: {path} is not valid YAML: nested too deeply") from None
        except Exception as error:  # PyYAML's constructors raise ValueError, KeyError, ... on bad scalars
            reason = f"{type(error).__name__}: {error}"
            raise ConfigError(f"--config: {path} is not valid YAML: {reason}") from None
        if not isinstance(values, dict):
            raise ConfigError(f"--config: {path} must hold a mapping of sections")
    for dotted, value in (overrides or {}).items():
        section, _, key = dotted.partition(".")
        values.setdefault(section, {})
        if not isinstance(values[section], dict):
            raise ConfigError(f"{section}: expected a mapping")
        values[section][key] = value
    return TrainConfig.from_dict(values, str(path) if path is not None else "config")


def add_override_arguments(parser: argparse.ArgumentParser) -> None:
    """One ``--section.key VALUE`` option per config field; values are read as YAML."""
    group = parser.add_argument_group("config overrides (YAML values, e.g. --ppo.learning_rate 1e-4)")
    for section, section_type in _section_types().items():
        for f in dataclasses.fields(section_type):
            group.add_argument(
                f"--{section}.{f.name}",
                dest=f"override:{section}.{f.name}",
                metavar="VALUE",
                default=None,
                type=_yaml_value,
            )


def overrides_from_args(args: argparse.Namespace) -> dict[str, Any]:
    return {
        dest.removeprefix("override:"): value
        for dest, value in vars(args).items()
        if dest.startswith("override:") and value is not None
    }


def _yaml_value(text: str) -> Any:
    try:
        return yaml.safe_load(text)
    except Exception:  # not YAML (PyYAML raises more than YAMLError): the text as it is
        return text


def dump_yaml(config: TrainConfig) -> str:
    return yaml.safe_dump(config.to_dict(), sort_keys=False)
