"""`SwarmnavMultiAgentEnv`: one swarmnav session as an RLlib ``MultiAgentEnv`` (new API stack)."""

from __future__ import annotations

import atexit
import contextlib
import threading
from collections import Counter
from collections.abc import Mapping, Sequence
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces
from ray.rllib.env.multi_agent_env import MultiAgentEnv

from ..client import Client
from ..errors import DeadlineExceededError, SwarmnavError, UnavailableError
from ..gymnasium import action_space
from ..steps import Outcome
from .servers import SpawnedServer, pick_addresses, server_command_from

__all__ = ["OBS_KEY", "MASK_KEY", "SwarmnavMultiAgentEnv", "agent_name", "parse_agent_name"]

OBS_KEY = "observations"
MASK_KEY = "action_mask"
_RESET_KEYS = ("scenario", "agent_count", "world_count", "config", "observation_dtype",
               "inline_scenario", "arena_size")  # fmt: skip
_CLIENT_KEYS = ("timeout", "retries", "streaming", "backoff", "token", "token_file", "tls_ca",
                "tls_server_name")  # fmt: skip
_OWN_KEYS = ("servers", "server_command", "server_args", "server_startup_timeout", "episode_steps", "seed")
DEFAULT_SERVER_STARTUP_TIMEOUT_S = 180.0
DEFAULT_EPISODE_STEPS = 1000


def agent_name(slot: int, trial: int) -> str:
    """The RLlib agent id of agent slot ``slot``'s ``trial``-th trial in an episode: ``a{slot}t{trial}``."""
    return f"a{slot}t{trial}"


def parse_agent_name(name: str) -> tuple[int, int]:
    """``(slot, trial)`` of an id made by `agent_name`."""
    slot, _, trial = name[1:].partition("t")
    return int(slot), int(trial)


class _LocalServers:
    """The servers this process started, one per (command, args), shared by its envs and
    started again when one has exited (an env made after its server died gets a new one)."""

    def __init__(self) -> None:
        self._lock = threading.Lock()
        self._servers: dict[tuple[str, ...], SpawnedServer] = {}
        atexit.register(self.stop_all)

    def get(
        self, command: Sequence[str], extra_args: Sequence[str], startup_timeout_s: float
    ) -> SpawnedServer:
        key = (*command, "\0", *extra_args)
        with self._lock:
            server = self._servers.get(key)
            if server is None or server.process.poll() is not None:
                if server is not None:
                    server.stop()
                server = SpawnedServer(command, extra_args=extra_args, startup_timeout_s=startup_timeout_s)
                self._servers[key] = server
            return server

    def stop_all(self) -> None:
        with self._lock:
            for server in self._servers.values():
                server.stop()
            self._servers.clear()


LOCAL_SERVERS = _LocalServers()


class SwarmnavMultiAgentEnv(MultiAgentEnv):
    """A swarmnav session of W worlds × N agents; every agent acts every step.

    Agent ids and episodes. The simulator re-initialises an agent in the step its trial
    ends, while RLlib never lets a done agent act again in the same episode; so each trial
    is an agent of its own: agent slot ``i`` (flat id ``world * N + slot`` on the server)
    acts as ``a{i}t0`` from reset, and when that trial ends (`agent_name`):

    - ``a{i}t0`` is reported with the ended trial's last observation and reward, and
      ``terminateds`` True (arrival or collision) or ``truncateds`` True (timeout: the step
      limit, so the value is bootstrapped); its info holds ``outcome`` (an `Outcome` name),
      ``shortest_length``, ``travelled_distance`` and ``step_count``;
    - in the same step ``a{i}t1`` appears with the new trial's first observation (and no
      reward), and acts from the next step on.

    An RLlib episode is ``episode_steps`` steps of the whole session: at its last step
    every agent still in a trial is truncated (``__all__`` too) and no new trial starts;
    ``reset()`` then re-initialises every agent with a fresh server seed. It also ends
    (``__all__`` truncated, no new trial) at a step where every slot's trial ends at once:
    RLlib declares a multi-agent episode done once all its agents are, and would drop the
    new trials' agents of that step. ``agents`` after a step holds every id that step
    reports on (an ended trial's until the next step), and is empty once the episode is over.

    Each observation is a dict: ``observations`` (one frame, float32 [D], as the server
    sends it; frames are stacked by `FrameStack`) and ``action_mask`` (float32 [A], 1 =
    allowed; all 1 for an ended trial's last observation, where no action is taken).

    Env config (``config.environment(env_config={...})``):

    - ``servers``: addresses, ``HOST:PORT`` or ``dns:///NAME:PORT``; env runner k (its
      ``worker_index``, 1-based) uses ``servers[(k - 1 + vector_index) % len]`` and fails
      over to the others in list order when that one does not answer. Without it the env
      starts ``swarmnav-server --host 127.0.0.1 --port 0`` on its own node, one per
      process (``server_command``: the command, default env ``SWARMNAV_SERVER_COMMAND``
      or ``swarmnav-server``; ``server_args``: further options such as ``--token-file``;
      ``server_startup_timeout``: seconds to wait for it to listen, default 180).
    - ``scenario``, ``agent_count``, ``world_count``, ``config``, ``observation_dtype``,
      ``inline_scenario``, ``arena_size``: as for :meth:`swarmnav.Client.reset`.
    - ``timeout``, ``retries``, ``streaming``, ``backoff``, ``token``, ``token_file``,
      ``tls_ca``, ``tls_server_name``: as for :class:`swarmnav.Client` (token and TLS).
    - ``episode_steps`` (default 1000) and ``seed`` (the server seeds are drawn from it,
      the env runner's index and the sub-env's).
    """

    def __init__(self, config: Mapping[str, Any] | None = None) -> None:
        super().__init__()
        # RLlib's EnvContext: a dict with the env runner's and the sub-env's index as attributes.
        self.worker_index = int(getattr(config, "worker_index", 0))
        self.vector_index = int(getattr(config, "vector_index", 0))
        config = dict(config or {})
        unknown = sorted(set(config) - set(_RESET_KEYS) - set(_CLIENT_KEYS) - set(_OWN_KEYS))
        if unknown:
            raise ValueError(f"env_config: unknown keys {unknown}; known: "
                             f"{sorted(_RESET_KEYS + _CLIENT_KEYS + _OWN_KEYS)}")  # fmt: skip
        self.episode_steps = config.get("episode_steps", DEFAULT_EPISODE_STEPS)
        if isinstance(self.episode_steps, bool) or not isinstance(self.episode_steps, int) \
                or self.episode_steps < 1:  # fmt: skip
            raise ValueError(f"episode_steps: must be an integer >= 1, got {self.episode_steps!r}")
        seed = config.get("seed", 0)
        self._rng = np.random.default_rng([int(seed), self.worker_index, self.vector_index])
        self._reset_args = {key: config[key] for key in _RESET_KEYS if key in config}
        client_args = {key: config[key] for key in _CLIENT_KEYS if key in config}
        startup_timeout = config.get("server_startup_timeout", DEFAULT_SERVER_STARTUP_TIMEOUT_S)
        if isinstance(startup_timeout, bool) or not isinstance(startup_timeout, (int, float)) \
                or not startup_timeout > 0:  # fmt: skip
            raise ValueError(f"server_startup_timeout: must be a number > 0, got {startup_timeout!r}")
        self.server: SpawnedServer | None = None
        servers = config.get("servers")
        if servers:
            addresses = pick_addresses(servers, self.worker_index, self.vector_index)
        else:
            self.server = LOCAL_SERVERS.get(
                server_command_from(config.get("server_command")), list(config.get("server_args", ())),
                startup_timeout,
            )  # fmt: skip
            addresses = [self.server.address]
        self.client = self._connect(addresses, client_args)
        spec = self.client.behavior_spec
        self.slots = len(self.client.get_steps()[0])
        low, high = spec.observation_low.astype(np.float32), spec.observation_high.astype(np.float32)
        self._clip = (low, high) if spec.wire_dtype == np.uint8 else None
        self._mask_size = spec.action_count or spec.continuous_size
        self.agent_space = spaces.Dict({
            OBS_KEY: spaces.Box(low, high, dtype=np.float32),
            MASK_KEY: spaces.Box(0.0, 1.0, (self._mask_size,), np.float32),
        })  # fmt: skip
        self.agent_action_space = action_space(spec)
        self.possible_agents = [agent_name(slot, 0) for slot in range(self.slots)]
        self.agents = []
        self.observation_spaces = dict.fromkeys(self.possible_agents, self.agent_space)
        self.action_spaces = dict.fromkeys(self.possible_agents, self.agent_action_space)
        self._names = list(self.possible_agents)
        self._trials = np.zeros(self.slots, np.int64)
        self._steps = 0
        self._no_mask = np.ones(self._mask_size, np.float32)
        self.agent_steps = 0
        self.outcomes: Counter[str] = Counter()

    # --- spaces: every trial of every slot shares one ---------------------------------

    def get_observation_space(self, agent_id: Any) -> gym.Space:
        return self.agent_space

    def get_action_space(self, agent_id: Any) -> gym.Space:
        return self.agent_action_space

    @property
    def server_pid(self) -> int | None:
        """The pid of the server this env started (None with ``servers``)."""
        return None if self.server is None else self.server.pid

    # --- episodes ---------------------------------------------------------------------

    def reset(
        self, *, seed: int | None = None, options: dict | None = None
    ) -> tuple[dict[str, dict[str, np.ndarray]], dict[str, dict]]:
        """Re-initialise every agent (server seed ``seed``, else drawn); trials restart at ``t0``."""
        if seed is not None:
            self._rng = np.random.default_rng(seed)
        server_seed = seed if seed is not None else int(self._rng.integers(2**32))
        self.client.reset(seed=server_seed, **self._reset_args)
        self._names = list(self.possible_agents)
        self._trials[:] = 0
        self._steps = 0
        self.agents = list(self._names)
        decision, _ = self.client.get_steps()
        obs = self._frames(decision.obs)
        observations = {
            name: {OBS_KEY: obs[slot], MASK_KEY: decision.action_mask[slot].astype(np.float32)}
            for slot, name in enumerate(self._names)
        }
        return observations, {}

    def step(self, action_dict: Mapping[str, Any]) -> tuple[dict, dict, dict, dict, dict]:
        """One step of every agent; see the class docstring for trials and ids."""
        self.client.set_actions(self._action_array(action_dict))
        decision, terminal = self.client.step()
        self._steps += 1
        # RLlib ends a multi-agent episode once every agent in it is done, whatever agents
        # appear in that step: so the episode ends too when every slot's trial ends at once.
        every_trial_ended = len(np.unique(terminal.agent_id)) == self.slots
        over = self._steps >= self.episode_steps or every_trial_ended
        obs, masks = self._frames(decision.obs), decision.action_mask.astype(np.float32)
        observations: dict[str, dict[str, np.ndarray]] = {}
        rewards: dict[str, float] = {}
        terminateds: dict[str, bool] = {"__all__": False}
        truncateds: dict[str, bool] = {"__all__": over}
        infos: dict[str, dict[str, Any]] = {}
        ended = np.zeros(self.slots, bool)
        if len(terminal):
            final = self._frames(terminal.obs)
            records = {int(r["agent_id"]): r for r in self.client.trials}
            for row, slot in enumerate(terminal.agent_id.tolist()):
                name = self._names[slot]
                ended[slot] = True
                observations[name] = {OBS_KEY: final[row], MASK_KEY: self._no_mask}
                rewards[name] = float(terminal.reward[row])
                interrupted = bool(terminal.interrupted[row])
                terminateds[name], truncateds[name] = not interrupted, interrupted
                infos[name] = _trial_info(records.get(slot), int(terminal.outcome[row]))
                self.outcomes[infos[name]["outcome"]] += 1
                self._trials[slot] += 1
                self._names[slot] = agent_name(slot, int(self._trials[slot]))
        for slot, name in enumerate(self._names):
            if ended[slot] and over:
                continue  # the episode ends here: the new trial's agent never appears
            observations[name] = {OBS_KEY: obs[slot], MASK_KEY: masks[slot]}
            if not ended[slot]:
                rewards[name] = float(decision.reward[slot])
                terminateds[name], truncateds[name] = False, over
        self.agent_steps += self.slots
        # Every id this step reports on, the ended trials' with the successors': RLlib's env
        # check wants each key of a step's dicts in `agents` (none once the episode is over).
        self.agents = [] if over else list(observations)
        return observations, rewards, terminateds, truncateds, infos

    def close(self) -> None:
        """Close the session (the server this process started keeps serving its other envs)."""
        with contextlib.suppress(SwarmnavError):
            self.client.close()

    # --- internals --------------------------------------------------------------------

    def _connect(self, addresses: Sequence[str], client_args: Mapping[str, Any]) -> Client:
        """A client with a session on the first address that answers."""
        failures = []
        for address in addresses:
            client = Client(address, **client_args)
            try:
                client.reset(seed=0, **self._reset_args)
                return client
            except (UnavailableError, DeadlineExceededError) as error:
                failures.append(f"{address}: {error}")
                with contextlib.suppress(SwarmnavError):
                    client.close()
            except BaseException:
                with contextlib.suppress(SwarmnavError):
                    client.close()
                raise
        raise ConnectionError("no swarmnav server answered: " + "; ".join(failures))

    def _action_array(self, action_dict: Mapping[str, Any]) -> np.ndarray:
        try:
            values = [action_dict[name] for name in self._names]
        except KeyError as error:
            raise ValueError(f"actions: no action for agent {error.args[0]!r}") from None
        if len(action_dict) != len(values):
            unknown = sorted(set(action_dict) - set(self._names))
            raise ValueError(f"actions: agents not acting now {unknown[:5]}")
        return np.asarray(values)

    def _frames(self, obs: np.ndarray) -> np.ndarray:
        """A float32 copy (the client's arrays are read-only views), clipped if quantised."""
        array = np.asarray(obs, np.float32)
        return np.clip(array, *self._clip) if self._clip is not None else array.copy()


def _trial_info(record: np.void | None, outcome: int) -> dict[str, Any]:
    info: dict[str, Any] = {"outcome": Outcome(outcome).name}
    if record is not None:
        info.update(
            shortest_length=float(record["shortest_length"]),
            travelled_distance=float(record["travelled_distance"]),
            step_count=int(record["step_count"]),
        )
    return info
