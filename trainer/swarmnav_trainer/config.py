"""Typed training config: YAML sections, command-line overrides, unknown keys rejected.

A config has five sections (``env``, ``model``, ``ppo``, ``run``, ``validation``); every field can be set
in YAML (``ppo: {learning_rate: 1e-4}``) and on the command line
(``--ppo.learning_rate 1e-4``). Defaults are the paper's Table 1. A YAML file may build on
another with ``base: FILE`` (see `read_config_file`). Each field's doc is given where it is
defined, ``setting(default, doc)``, and shown by ``--help`` and the config reference.
"""

from __future__ import annotations

import argparse
import copy
import dataclasses
import difflib
import math
import re
import reprlib
import typing
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal, NoReturn

import yaml

#: ``run.device``'s accepted values; whether CUDA is there is checked when a run starts
#: (`device.resolve_device`), so that a GPU run's checkpoint config loads anywhere.
DEVICE_PATTERN = re.compile(r"auto|cpu|cuda(:[0-9]+)?")


class ConfigError(ValueError):
    """A config value or key is wrong; the message names it."""


def setting(
    default: Any = dataclasses.MISSING, doc: str = "", *, factory: Callable[[], Any] | None = None
) -> Any:
    """A config field and its documentation, which ``--help`` and the config reference show.

    ``factory`` builds a mutable default (a mapping) afresh for each config.
    """
    if factory is not None:
        return field(default_factory=factory, metadata={"doc": doc})
    return field(default=default, metadata={"doc": doc})


@dataclass
class EnvConfig:
    """Where and what to collect from."""

    scenario: str = setting("basic", "the training scenario: a name the servers know (scenarios/NAME.yaml)")
    agents: int = setting(80, "agents per world (N)")
    mixture: dict[str, Any] = setting(
        doc="train on several scenarios: name → {weight: W, agents: N or [LO, HI]}; at every reset "
        "each session draws one (by weight) and its N (uniform in LO..HI), its worlds sharing them; "
        "set, env.scenario and env.agents stay at their defaults (empty = env.scenario, env.agents)",
        factory=dict,
    )
    reset_every: int = setting(
        0,
        "updates between session resets, which start new trials (and mixture draws); 0 = at "
        "checkpoints only (sessions are reset at every checkpoint either way)",
    )
    worlds: int = setting(1, "worlds per session (W)")
    arena_size: float = setting(0.0, "side of the square arena; 0 = the scenario's")
    sessions: int = setting(
        2, "sessions per server, stepped in turn so that forward passes and round trips overlap"
    )
    observation_dtype: Literal["float32", "float16", "uint8"] = setting(
        "float32", "the observations' type on the wire: smaller types trade precision for bytes"
    )
    world: dict[str, Any] = setting(
        doc="WorldConfig overrides sent in Reset (e.g. {turn_unit: radians}); a checkpoint is "
        "evaluated in this world too",
        factory=dict,
    )
    timeout_s: float = setting(30.0, "deadline of each gRPC call, in seconds")
    reconnect_timeout_s: float = setting(
        300.0, "how long a lost server may take to come back, in seconds (0 = fail at once)"
    )


@dataclass
class ModelConfig:
    """Two MLPs, policy and value, of ``layers`` fully connected layers of ``hidden_units``."""

    hidden_units: int = setting(256, "units of each fully connected layer")
    layers: int = setting(4, "fully connected layers of each MLP")
    activation: Literal["tanh", "relu"] = setting("tanh", "the hidden layers' activation")
    frame_stack: int = setting(3, "the input is each agent's last k observations (1 = the current one)")
    a0_prior: float = setting(
        3.0, "initial logit of a0 over the other actions: training starts near the navigate policy"
    )
    action_head: Literal["categorical", "gaussian"] = setting(
        "categorical",
        "categorical: one of the six actions (the paper's); gaussian: a velocity (vx, vy) from a "
        "diagonal Gaussian with a learned, state-independent log-std (for sessions in velocity mode)",
    )


@dataclass
class PPOConfig:
    """PPO hyper-parameters (paper Table 1, ML-Agents defaults where the paper is silent)."""

    gamma: float = setting(0.99, "discount factor (gamma)")
    gae_lambda: float = setting(0.95, "lambda of generalised advantage estimation")
    clip: float = setting(0.1, "epsilon of the clipped surrogate")
    learning_rate: float = setting(3e-4, "Adam's learning rate (at the start, with anneal_lr)")
    anneal_lr: bool = setting(True, "decay the learning rate linearly to 0 over run.total_steps")
    buffer_size: int = setting(2048, "agent-steps collected per update")
    batch_size: int = setting(2048, "agent-steps per gradient step (at most buffer_size)")
    epochs: int = setting(3, "passes over each update's agent-steps")
    value_coef: float = setting(0.5, "weight of the value loss")
    entropy_coef: float = setting(0.0005, "weight of the entropy bonus")
    max_grad_norm: float = setting(0.5, "gradients are clipped to this global norm (0 = not clipped)")
    normalize_advantages: bool = setting(True, "normalise the advantages of each minibatch")


@dataclass
class RunConfig:
    """Length, method, bookkeeping."""

    method: Literal["hybrid", "pure_rl"] = setting(
        "hybrid", "hybrid: a0 (the navigate policy's action) and five moves; pure_rl: a0 masked out (§4.2)"
    )
    total_steps: int = setting(5_000_000, "agent-steps to train for")
    seed: int = setting(0, "seeds the weights, the action sampling and every session's worlds")
    checkpoint_every: int = setting(50, "updates between checkpoints; one is also written at the end")
    torch_threads: int = setting(
        0, "torch's intra-op threads; 0 = one per core idle when the run starts (at most torch's default)"
    )
    device: str = setting(
        "auto",
        "where the model and the PPO update run: auto (CUDA when available, else CPU), cpu, cuda or "
        "cuda:K; rollouts are gathered on the CPU, checkpoints hold CPU tensors",
    )
    max_minutes: float = setting(0.0, "stop after this wall time, with a checkpoint written (0 = no limit)")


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

    every: int = setting(0, "updates between validations; 0 = off")
    scenarios: dict[str, int] = setting(
        doc="the maps validated on: scenario name or YAML file → N agents", factory=lambda: {"basic": 80}
    )
    trials: int = setting(2000, "trials per scenario")
    max_steps: int = setting(5000, "steps per scenario, after which the trials still running fail")
    worlds: int = setting(4, "worlds stepped side by side")
    seed: int = setting(1_000_000, "the validation worlds' seed: the same at every validation")
    temperature: float = setting(0.0, "0 = greedy; T > 0 samples softmax(logits / T)")


@dataclass
class TrainConfig:
    """A whole training run's settings, one section each."""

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
        sections = section_types()
        unknown = sorted(set(values) - set(sections), key=repr)  # YAML keys may be of any type
        if unknown:
            raise ConfigError(f"{source}: {unknown_section(unknown[0])}")
        return cls(
            **{name: _build_section(kind, values.get(name) or {}, name) for name, kind in sections.items()}
        )


def section_types() -> dict[str, type]:
    """Section name → its dataclass, in TrainConfig's field order."""
    return typing.get_type_hints(TrainConfig)


def _build_section(section_type: type, values: Any, name: str) -> Any:
    if not isinstance(values, dict):
        raise ConfigError(f"{name}: expected a mapping, got {type(values).__name__}")
    known = {f.name: f for f in dataclasses.fields(section_type)}
    unknown = sorted(set(values) - set(known), key=repr)  # YAML keys may be of any type
    if unknown:
        raise ConfigError(unknown_key(name, unknown[0]))
    hints = typing.get_type_hints(section_type)
    return section_type(**{key: _coerce(value, hints[key], f"{name}.{key}") for key, value in values.items()})


def _known(name: Any, known: list[str]) -> str:
    """``(known: a, b, c)``, led by the closest known name when ``name`` looks misspelled."""
    close = difflib.get_close_matches(name, known, n=1) if isinstance(name, str) else []
    hint = f"did you mean {close[0]}? " if close else ""
    return f"({hint}known: {', '.join(known)})"


def unknown_section(section: Any) -> str:
    """The message for a section TrainConfig does not have, listing those it has."""
    return f"unknown section {section!r} {_known(section, list(section_types()))}"


def unknown_key(section: str, key: Any) -> str:
    """The message for a key ``section`` does not have, listing those it has."""
    shown = key if isinstance(key, str) and key.isidentifier() else repr(key)
    known = [f.name for f in dataclasses.fields(section_types()[section])]
    return f"{section}.{shown}: unknown key {_known(key, known)}"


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
    if not DEVICE_PATTERN.fullmatch(config.run.device):
        choices = "auto, cpu, cuda or cuda:K (K a device index)"
        raise ConfigError(f"run.device: must be {choices}, got {_show(config.run.device)}")
    if config.env.reset_every < 0:
        raise ConfigError(f"env.reset_every: must be >= 0, got {config.env.reset_every!r}")
    validate_action_head(config)
    validate_mixture(config.env)
    validate_validation(config.validation)


def validate_action_head(config: TrainConfig) -> None:
    """A Gaussian head acts in velocity mode, a categorical one in discrete mode: when
    ``env.world.action_mode`` is set, ``model.action_head`` must fit it."""
    mode = config.env.world.get("action_mode")
    if mode is None:
        return
    fits = "gaussian" if mode == "velocity" else "categorical"
    if config.model.action_head != fits:
        head = config.model.action_head
        raise ConfigError(
            f"model.action_head: {head!r} does not act in env.world.action_mode {_show(mode)} (use {fits!r})"
        )


MAX_AGENTS = 10_000  # N of one world, as validation.scenarios allows


@dataclass(frozen=True)
class MixtureEntry:
    """One scenario of ``env.mixture``: its weight and its range of N (both ends included)."""

    scenario: str
    weight: float
    agents: tuple[int, int]


def mixture_entries(env: EnvConfig) -> list[MixtureEntry]:
    """``env.mixture`` checked and in order; empty when not used.

    Raises:
        ConfigError: naming the entry and key that is wrong.
    """
    entries = []
    for name, spec in env.mixture.items():
        if not isinstance(name, str) or not name:
            raise ConfigError(f"env.mixture: keys are scenario names, got {_show(name)}")
        where = f"env.mixture.{name}"
        if not isinstance(spec, dict):
            expected = "a mapping {weight: W, agents: N or [LO, HI]}"
            raise ConfigError(f"{where}: expected {expected}, got {_show(spec)}")
        unknown = sorted(set(spec) - {"weight", "agents"}, key=repr)
        if unknown:
            raise ConfigError(f"{where}.{unknown[0]}: unknown key (known: weight, agents)")
        if "agents" not in spec:
            raise ConfigError(f"{where}.agents: missing (N, or [LO, HI] to draw N from)")
        weight = _coerce(spec.get("weight", 1.0), float, f"{where}.weight")
        if not weight > 0.0:
            raise ConfigError(f"{where}.weight: must be > 0, got {weight!r}")
        entries.append(MixtureEntry(name, weight, _agent_range(spec["agents"], f"{where}.agents")))
    return entries


def _agent_range(value: Any, where: str) -> tuple[int, int]:
    """N or [LO, HI] as (LO, HI), each in 1..MAX_AGENTS and LO <= HI."""
    bounds = value if isinstance(value, list) else [value]
    if len(bounds) not in (1, 2) or not all(isinstance(b, int) and not isinstance(b, bool) for b in bounds):
        raise ConfigError(f"{where}: expected an integer N or a list [LO, HI], got {_show(value)}")
    low, high = bounds[0], bounds[-1]
    if not 1 <= low <= high <= MAX_AGENTS:
        raise ConfigError(f"{where}: N must be in 1..{MAX_AGENTS} (LO <= HI), got {_show(value)}")
    return low, high


def validate_mixture(env: EnvConfig) -> None:
    """The mixture's entries; with one, env.scenario and env.agents must be left at their defaults."""
    if not mixture_entries(env):
        return
    defaults = {f.name: f.default for f in dataclasses.fields(EnvConfig)}
    for key in ("scenario", "agents"):
        value = getattr(env, key)
        if value != defaults[key]:
            raise ConfigError(
                f"env.{key}: the mixture names the scenarios and their N: leave env.{key} at its "
                f"default ({defaults[key]!r}) when env.mixture is set, got {_show(value)}"
            )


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


BASE_KEY = "base"  # a config file's key naming the file it builds on


def merge(base: dict[Any, Any], child: dict[Any, Any]) -> dict[Any, Any]:
    """``child`` over ``base``: nested mappings merge key by key; lists and scalars replace."""
    merged = dict(base)
    for key, value in child.items():
        below = merged.get(key)
        merged[key] = merge(below, value) if isinstance(value, dict) and isinstance(below, dict) else value
    return merged


def _read_mapping(path: Path, label: str) -> dict[Any, Any]:
    """A YAML file's top-level mapping; errors start with ``label`` (``--config`` or ``FILE: base``)."""
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as error:
        raise ConfigError(f"{label}: cannot read {path}: {error.strerror}") from None
    except UnicodeDecodeError as error:
        where = f"{error.reason} at byte {error.start}"
        raise ConfigError(f"{label}: {path} is not UTF-8 text ({where})") from None
    try:
        values = yaml.safe_load(text) or {}
    except yaml.YAMLError as error:
        raise ConfigError(f"{label}: {path} is not valid YAML: {error}") from None
    except RecursionError:
        raise ConfigError(f"{label}: {path} is not valid YAML: nested too deeply") from None
    except Exception as error:  # PyYAML's constructors raise ValueError, KeyError, ... on bad scalars
        reason = f"{type(error).__name__}: {error}"
        raise ConfigError(f"{label}: {path} is not valid YAML: {reason}") from None
    if not isinstance(values, dict):
        raise ConfigError(f"{label}: {path} must hold a mapping of sections")
    return values


def read_config_file(path: str | Path) -> dict[Any, Any]:
    """A config file's sections, resolved: its ``base:`` file (relative to it) first, then its own.

    Bases may have bases of their own. A missing base, a cycle or a base that is not a
    file name raises ConfigError naming the file and its ``base`` key.
    """
    return _resolve(Path(path), "--config", [])


def _resolve(path: Path, label: str, chain: list[tuple[Path, Path]]) -> dict[Any, Any]:
    """``path``'s resolved sections; ``chain``: the (resolved, as shown) files that build on it."""
    values = _read_mapping(path, label)
    if BASE_KEY not in values:
        return values
    base = values.pop(BASE_KEY)
    if not isinstance(base, str) or not base:
        got = _show(base)
        raise ConfigError(f"{path}: {BASE_KEY}: expected a file name (relative to the file), got {got}")
    base_path = path.parent / base
    chain = [*chain, (path.resolve(), path)]
    try:
        resolved, exists = base_path.resolve(), base_path.exists()
    except (OSError, ValueError) as error:  # a name too long, a NUL byte
        reason = error.strerror if isinstance(error, OSError) else str(error)
        raise ConfigError(f"{path}: {BASE_KEY}: cannot read {_show(base)}: {reason}") from None
    if resolved in {earlier for earlier, _ in chain}:
        cycle = " -> ".join(str(shown) for _, shown in [*chain, (None, base_path)])
        raise ConfigError(f"{path}: {BASE_KEY}: cycle {cycle}")
    if not exists:
        raise ConfigError(f"{path}: {BASE_KEY}: {base_path} does not exist")
    inherited = _resolve(base_path, f"{path}: {BASE_KEY}", chain)
    try:
        return merge(inherited, values)
    except RecursionError:  # YAML aliases can make a mapping that holds itself
        raise ConfigError(f"{path}: {BASE_KEY}: {base_path} and {path} merge too deeply") from None


def load_config(
    path: str | Path | None, overrides: dict[str, Any] | None = None, base: dict[str, Any] | None = None
) -> TrainConfig:
    """Read a config file (its ``base:`` chain resolved), or start from ``base`` (a whole config's
    mapping, e.g. a checkpoint's), or the defaults; then apply dotted overrides, which replace
    a key's whole value.
    """
    values: dict[str, Any] = copy.deepcopy(base) if base is not None else {}
    if path is not None:
        values = read_config_file(path)
    for dotted, value in (overrides or {}).items():
        section, _, key = dotted.partition(".")
        values.setdefault(section, {})
        if not isinstance(values[section], dict):
            raise ConfigError(f"{section}: expected a mapping")
        values[section][key] = value
    return TrainConfig.from_dict(values, str(path) if path is not None else "config")


@dataclass(frozen=True)
class FieldDoc:
    """What the help text and the config reference say about one field."""

    section: str
    name: str
    kind: str  # "integer", "number", "one of a, b", ...
    default: str  # as YAML
    doc: str


def as_yaml(value: Any) -> str:
    """``value`` written as one line of YAML, as a config file or override would give it."""
    return yaml.safe_dump(value, default_flow_style=True, width=math.inf).removesuffix("\n...\n").strip()


def _kind(hint: Any) -> str:
    if typing.get_origin(hint) is Literal:
        return "one of " + ", ".join(map(str, typing.get_args(hint)))
    if typing.get_origin(hint) is dict or hint is dict:
        return "mapping"
    return {bool: "true / false", int: "integer", float: "number", str: "string"}[hint]


def field_docs() -> Iterator[FieldDoc]:
    """Every field of every section, in TrainConfig's order, with its type, default and doc."""
    defaults = TrainConfig().to_dict()
    for section, section_type in section_types().items():
        hints = typing.get_type_hints(section_type)
        for f in dataclasses.fields(section_type):
            default = as_yaml(defaults[section][f.name])
            yield FieldDoc(section, f.name, _kind(hints[f.name]), default, f.metadata.get("doc", ""))


def add_override_arguments(parser: argparse.ArgumentParser) -> None:
    """One ``--section.key VALUE`` option per config field, its help the field's doc; values are
    read as YAML. A misspelled ``--section.key`` is refused with the section's known keys."""
    group = parser.add_argument_group("config overrides (YAML values, e.g. --ppo.learning_rate 1e-4)")
    for item in field_docs():
        kind = f"; {item.kind}" if item.kind.startswith("one of") else ""
        group.add_argument(
            f"--{item.section}.{item.name}",
            dest=f"override:{item.section}.{item.name}",
            metavar="VALUE",
            default=None,
            type=_yaml_value,
            help=f"{item.doc}{kind} (default: {item.default})".replace("%", "%%"),
        )
    _refuse_unknown_overrides(parser)


def _refuse_unknown_overrides(parser: argparse.ArgumentParser) -> None:
    """Have ``parser`` name the known keys when an unrecognised argument looks like ``--section.key``."""
    report = parser.error

    def error(message: str) -> NoReturn:
        if message.startswith("unrecognized arguments: "):
            for word in message.removeprefix("unrecognized arguments: ").split():
                dotted = word.partition("=")[0].removeprefix("--")
                section, dot, key = dotted.partition(".")
                if word.startswith("--") and dot:
                    if section in section_types():
                        report(f"--{unknown_key(section, key)}")
                    report(f"{word}: {unknown_section(section)}")
        report(message)

    parser.error = error  # type: ignore[method-assign]  # parse_args reports through self.error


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
    """The resolved config (every field, no ``base:`` key), as a run's ``config.yaml`` holds it:
    the run can be repeated from it alone, whatever the files it came from say later."""
    return yaml.safe_dump(config.to_dict(), sort_keys=False)
