"""`Player`: a swarmnav world behaving as a Unity player does for mlagents_envs.

The life of a connection (communication API 1.5.0):

1. call #1 sends the academy's name, versions and capabilities; the response holds the
   trainer's seed (used unless ``--seed`` was given) and versions;
2. call #2 sends nothing; its response is the first command;
3. then each response is a command: RESET builds a new `World` from the settings and
   the environment parameters received so far; STEP applies the actions to the world
   as it stands; QUIT, a status other than 200, or a closed connection ends the loop.
   Every reset or step is answered by the next call, with the agents' infos (the brain
   parameters the first time) and the side-channel stats of the trials that ended.
"""

from __future__ import annotations

import logging
from collections.abc import Callable

import numpy as np
from google.protobuf import any_pb2
from google.protobuf.message import DecodeError

from ..sim.metrics import Outcome, extra_distance
from ..sim.observation import observation_size
from ..sim.spawning import SpawnError
from ..sim.world import StepBatch, World
from . import side_channels as sc
from .communicator import TRAINER_MAX_RECEIVE_BYTES, Communicator
from .messages import ActionError, AgentInfoWriter, initialization_output, read_actions, read_velocities
from .proto import command_pb2, training_analytics_pb2, unity_rl_input_pb2
from .settings import MAX_SEED, EnvSettings, ParameterError, apply_parameter, parameter_keys

LOG = logging.getLogger(__name__)
DEFAULT_BEHAVIOR_NAME = "Navigator?team=0"
# Stats keys (per ended trial, averaged by the trainer over its summary period).
SUCCESS_KEY = "Swarmnav/Success Rate"
COLLISION_KEY = "Swarmnav/Collision Rate"
TIMEOUT_KEY = "Swarmnav/Timeout Rate"
EDP_KEY = "Swarmnav/EDP"
# A reset's message may at most grow by this factor in a step (every agent ended: a done
# entry each, plus its stats), and must still reach the trainer.
_STEP_GROWTH = 2.5


class PlayerError(RuntimeError):
    """The player cannot go on (bad settings at start, or the trainer broke the protocol)."""


def stats_of(trials: np.ndarray) -> list[tuple[str, float, int]]:
    """One AVERAGE sample per ended trial for each rate (0 or 1), and its EDP if it arrived.

    Averaged by the trainer over a summary period, they are that period's success,
    collision and timeout rates and its mean EDP (`sim.metrics` definitions).
    """
    outcome = trials["outcome"]
    arrived = outcome == Outcome.ARRIVED
    collided = (outcome == Outcome.COLLIDED_AGENT) | (outcome == Outcome.COLLIDED_STATIC)
    timeout = outcome == Outcome.TIMEOUT
    stats = []
    for a, c, t in zip(arrived.tolist(), collided.tolist(), timeout.tolist(), strict=True):
        stats += [(SUCCESS_KEY, float(a), sc.AVERAGE), (COLLISION_KEY, float(c), sc.AVERAGE),
                  (TIMEOUT_KEY, float(t), sc.AVERAGE)]  # fmt: skip
    stats += [(EDP_KEY, float(e), sc.AVERAGE) for e in extra_distance(trials[arrived]).tolist()]
    return stats


def is_mlagents_trainer(mlagents_version: str) -> bool:
    """Whether training analytics with this ``mlagents_version`` come from ``mlagents-learn``.

    mlagents_envs' own analytics channel (the low-level API) sends "Custom".
    """
    return mlagents_version not in ("", "Custom")


class Player:
    """Serves RESET / STEP for one trainer connection.

    Args:
        settings: what a reset builds before any environment parameter (CLI values).
        seed_given: False: the trainer's handshake seed replaces ``settings.seed``.
        behavior_name: the one behavior's name (the ``agentInfos`` key).
        package_version: sent in the handshake (logged by the trainer).
        send_stats: write StatsSideChannel messages; None ("auto"): only to ML-Agents'
            trainer (``mlagents-learn``, which always listens on that channel), known by
            the training-analytics message it sends with the first reset. A trainer that
            does not register a StatsSideChannel (a low-level API script, whose analytics
            name the trainer "Custom") would log a warning for every record.
    """

    def __init__(
        self,
        settings: EnvSettings,
        seed_given: bool,
        behavior_name: str = DEFAULT_BEHAVIOR_NAME,
        package_version: str = "",
        send_stats: bool | None = None,
    ) -> None:
        self._base = settings
        self._seed_given = seed_given
        self._behavior_name = behavior_name
        self._package_version = package_version
        self._auto_stats = send_stats is None
        self._send_stats = bool(send_stats)
        self._parameters: dict[str, sc.Parameter] = {}
        self._sampler_rngs: dict[str, np.random.Generator] = {}
        self._reseed(settings.seed)
        self._accepted = settings  # the settings of the last world built
        self._world: World | None = None
        self._writer: AgentInfoWriter | None = None
        self._first_batch: StepBatch | None = None  # the current world's reset batch
        self._previous: StepBatch | None = None  # what the trainer answers to
        self._announced = False
        self._replaced_actions = 0
        self._handlers: dict[object, Callable[[bytes], None]] = {
            sc.ENVIRONMENT_PARAMETERS: self._on_environment_parameter,
            sc.ENGINE_CONFIGURATION: self._on_engine_configuration,
            sc.TRAINING_ANALYTICS: self._on_training_analytics,
        }

    # ------------------------------------------------------------------ settings

    def check(self) -> None:
        """Build and step the start settings' world once (compiles the kernels, checks the size).

        Raises:
            PlayerError: the settings cannot be built, or their messages are too large.
        """
        problem = self._build(self._base, self._base.seed, warm_up=True)
        if problem:
            raise PlayerError(f"cannot build {self._base.describe()}: {problem}")

    def _build(self, settings: EnvSettings, seed: int, warm_up: bool = False) -> str:
        """Make ``settings`` the current world; why they cannot serve (empty: they can)."""
        total = settings.agent_count * settings.worlds
        floor = total * observation_size(settings.config) * 4  # the float data alone
        if floor * _STEP_GROWTH > TRAINER_MAX_RECEIVE_BYTES:
            return f"{total} agents make more than {floor} bytes per reset, too many for mlagents_envs"
        try:
            world = World(
                settings.scenario, settings.config, agent_count=settings.agent_count,
                world_count=settings.worlds, seed=seed,
            )  # fmt: skip
            batch = world.reset()
        except (ValueError, SpawnError) as exc:
            return str(exc)
        spec = world.spec
        velocity = settings.config.action_mode == "velocity"
        writer = AgentInfoWriter(
            self._behavior_name, settings.config.observation, spec.observation_size, velocity
        )
        size = writer.output(batch).ByteSize()
        if size * _STEP_GROWTH > TRAINER_MAX_RECEIVE_BYTES:
            return (
                f"{spec.total_agents} agents make {size} bytes per reset, too close to the "
                f"{TRAINER_MAX_RECEIVE_BYTES} bytes mlagents_envs receives"
            )
        if warm_up:
            if velocity:
                world.step(np.zeros((spec.total_agents, 2)))
            else:
                world.step(np.full(spec.total_agents, 2 if settings.config.mask_a0 else 0))
        self._world, self._writer, self._accepted = world, writer, settings
        self._first_batch = batch
        return ""

    def _reseed(self, seed: int) -> None:
        self._next_seed = seed
        self._seeds = np.random.default_rng(seed)

    def _settings_now(self) -> EnvSettings:
        settings = self._base
        for key, parameter in list(self._parameters.items()):
            if isinstance(parameter, sc.SamplerParameter):
                value = parameter.draw(self._sampler_rngs[key])
            else:
                value = parameter.value
            try:
                settings = apply_parameter(settings, key, value)
            except ParameterError as exc:
                LOG.warning("environment parameter refused, dropped: %s", exc)
                del self._parameters[key]
        return settings

    # ------------------------------------------------------------------ commands

    def reset(self) -> StepBatch:
        """A new world from the settings and the parameters received so far."""
        seed = self._next_seed
        self._next_seed = int(self._seeds.integers(MAX_SEED + 1))
        settings = self._settings_now()
        problem = self._build(settings, seed)
        if problem:
            kept = self._accepted.describe()
            LOG.error("cannot build %s: %s; keeping %s", settings.describe(), problem, kept)
            problem = self._build(self._accepted, seed)
            if problem:
                raise PlayerError(f"cannot rebuild {self._accepted.describe()}: {problem}")
        LOG.info("reset, seed %d: %s", seed, self._accepted.describe())
        assert self._first_batch is not None
        return self._first_batch

    def step(self, rl_input: unity_rl_input_pb2.UnityRLInputProto) -> StepBatch:
        """Apply the trainer's actions (one per deciding agent, agent-id order)."""
        world, previous = self._world, self._previous
        assert world is not None and previous is not None
        count, config = world.spec.total_agents, world.config
        try:
            if config.action_mode == "velocity":
                actions, replaced = read_velocities(rl_input, self._behavior_name, count, config.speed)
            else:
                actions, replaced = read_actions(rl_input, self._behavior_name, count, previous.action_mask)
        except ActionError as exc:
            raise PlayerError(str(exc)) from None
        if replaced:
            if not self._replaced_actions:
                what = (
                    "without 2 finite continuous actions were replaced by (0, 0) (stay)"
                    if config.action_mode == "velocity"
                    else "out of range or masked (a0 in pure-RL mode) were replaced by a1 (stay)"
                )
                once = "this warning is given once, the count is logged at close"
                LOG.warning("%d action(s) %s; %s", replaced, what, once)
            self._replaced_actions += replaced
        return world.step(actions)

    # ------------------------------------------------------------------ the link

    def serve(self, communicator: Communicator) -> None:
        """The handshake, then commands until the trainer closes (returns) or fails (raises)."""
        response = communicator.exchange(initialization_output(self._package_version))
        if response is None:
            return
        init = response.unity_input.rl_initialization_input
        LOG.info(
            "connected to mlagents_envs %s (communication API %s), seed %d",
            init.package_version or "?", init.communication_version or "?", init.seed,
        )
        if not self._seed_given:
            self._base = apply_parameter(self._base, "seed", float(init.seed & MAX_SEED))
            self._reseed(self._base.seed)
        response = communicator.exchange()
        while response is not None:
            rl_input = response.unity_input.rl_input
            self._read_side_channel(rl_input.side_channel)
            if rl_input.command == command_pb2.QUIT:
                LOG.info("QUIT received")
                break
            if rl_input.command == command_pb2.RESET or not self._announced:
                batch = self.reset()
            else:
                batch = self.step(rl_input)
            self._previous = batch
            stats = sc.join_records(sc.stats_records(stats_of(batch.trials))) if self._send_stats else b""
            assert self._writer is not None
            output = self._writer.output(batch, side_channel=stats, announce=not self._announced)
            self._announced = True
            response = communicator.exchange(output)
        if self._replaced_actions:
            LOG.warning("%d action(s) were replaced by stay (a1, or (0, 0)) in all", self._replaced_actions)

    # ------------------------------------------------------------------ side channels

    def _read_side_channel(self, data: bytes) -> None:
        try:
            records = sc.split_records(data)
        except sc.SideChannelError as exc:
            LOG.warning("side channel ignored: %s", exc)
            return
        for record in records:
            handler = self._handlers.get(record.channel)
            if handler is None:
                LOG.warning("unknown side channel %s ignored (%d bytes)", record.channel, len(record.payload))
                continue
            try:
                handler(record.payload)
            except sc.SideChannelError as exc:
                LOG.warning("side channel message ignored: %s", exc)

    def _on_environment_parameter(self, payload: bytes) -> None:
        parameter = sc.parse_environment_parameter(payload)
        key = parameter.key
        if key not in parameter_keys():
            LOG.warning("environment parameter %r ignored: not a swarmnav parameter (known: %s)",
                        key, ", ".join(parameter_keys()))  # fmt: skip
            return
        if key == "seed":
            if not isinstance(parameter, sc.FloatParameter):
                LOG.warning("environment parameter 'seed' ignored: a sampler cannot set the seed")
                return
            try:
                seed = apply_parameter(self._base, "seed", parameter.value).seed
            except ParameterError as exc:
                LOG.warning("environment parameter refused: %s", exc)
                return
            LOG.info("environment parameter seed = %d: the next reset's seed", seed)
            self._reseed(seed)
            return
        self._parameters[key] = parameter
        if isinstance(parameter, sc.SamplerParameter):
            self._sampler_rngs[key] = np.random.default_rng(parameter.seed & MAX_SEED)
        LOG.info("environment parameter %s from the next reset on", parameter)

    def _on_engine_configuration(self, payload: bytes) -> None:
        name, values = sc.parse_engine_configuration(payload)
        LOG.debug("engine configuration %s = %s ignored (no frames to render)", name, values)

    def _on_training_analytics(self, payload: bytes) -> None:
        info = training_analytics_pb2.TrainingEnvironmentInitialized()
        try:
            unpacked = any_pb2.Any.FromString(payload).Unpack(info)
        except DecodeError:
            raise sc.SideChannelError("training analytics: not a google.protobuf.Any") from None
        if not unpacked:
            return
        LOG.info("trainer: mlagents %s, mlagents_envs %s, python %s, torch %s",
                 info.mlagents_version, info.mlagents_envs_version, info.python_version,
                 info.torch_version)  # fmt: skip
        if self._auto_stats:
            self._send_stats = is_mlagents_trainer(info.mlagents_version)
            LOG.info("StatsSideChannel messages %s (--stats auto)", "on" if self._send_stats else "off")
