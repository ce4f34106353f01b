"""The training loop: sessions → rollout → GAE → PPO update → logs and checkpoints.

A server that dies and comes back costs the rollout in progress, not the run: when a
step fails with UNAVAILABLE, NOT_FOUND (a restarted server does not know the session),
DEADLINE_EXCEEDED (a hung server: no answer within ``env.timeout_s``) or a broken
stream, the rollout is dropped, every session is reset (a new session where the
old one is gone), retrying with backoff for up to ``env.reconnect_timeout_s``, and the
rollout is collected again (sessions reset after a fault get seeds of their own, see
`session_seed`). A local server (no addresses) that died is started again on its
address. After that budget the run ends with `ReconnectTimeoutError` and a checkpoint
of the last completed update.
"""

from __future__ import annotations

import contextlib
import copy
import math
import sys
import time
from collections import deque
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Literal

import grpc
import numpy as np
import torch
from swarmnav import Client, SwarmnavError, UnavailableError

from .addresses import expand_addresses
from .advantages import gae
from .checkpoint import TrainState, read_checkpoint, remove_partial_writes, restore_state, save_checkpoint
from .config import TrainConfig, dump_yaml
from .device import CPU, resolve_device
from .local_server import LocalServer
from .mixture import Draw, ScenarioWindow, check_scenarios, draw
from .model import ActorCritic, action_size
from .ppo import ppo_update
from .reporting import Reporter, clock, trial_metrics
from .rollout import Collector, CollectStats, Rollout, StepError
from .threads import choose_threads, torch_threads
from .validation import EDP, SCORE, Validator, is_better
from .worlds import trained_world_config, world_overrides

CHECKPOINT_NAME = "checkpoint.pt"
CONFIG_NAME = "config.yaml"
BEST_NAME = "best.pt"  # the checkpoint with the best validation score (or recent training success)
#: Updates whose trials make the training figures (success rate, ...) and, without
#: validation, the window whose success rate picks ``best.pt``.
RECENT_UPDATES = 50
BEST_MIN_TRIALS = 200  # trials in the recent-updates window before a best is kept (without validation)
#: Step or reset failures after which a session is reopened: the server is down or
#: restarting, it does not know the session (restarted), it did not answer within the
#: deadline (hung, or stopped), or the step stream broke.
_CODE = grpc.StatusCode
RECONNECT_CODES = frozenset(
    {_CODE.UNAVAILABLE, _CODE.NOT_FOUND, _CODE.UNKNOWN, _CODE.CANCELLED, _CODE.DEADLINE_EXCEEDED}
)
BACKOFF_FIRST_S = 0.25  # wait before the second reconnect attempt; doubled after each
BACKOFF_MAX_S = 2.0
FAULT_SEED_STRIDE = 2_654_435_761  # ≈ 2**32 / golden ratio: reconnect seeds keep clear of checkpoint seeds


class ReconnectTimeoutError(UnavailableError):
    """A lost server did not come back within ``env.reconnect_timeout_s``."""


class _StopRequested(Exception):
    """``should_stop()`` said so while waiting for a lost server."""


@dataclass(frozen=True)
class TrainResult:
    """Where a run stands when `train` returns: the whole run's totals, and this session's."""

    updates: int  # updates of the whole run
    agent_steps: int  # agent-steps of the whole run
    seconds: float  # wall time of the whole run, over every session
    checkpoint: Path
    session_updates: int = 0  # updates of this session (this call)
    session_seconds: float = 0.0
    finished: bool = True  # run.total_steps reached; False: stopped early, --resume continues


def session_seed(run_seed: int, update: int, session: int, faults: int = 0) -> int:
    """Seed of one session's Reset at an update boundary.

    Resets happen at checkpoints (``faults`` = 0, so ``--resume`` continues exactly) and
    after this process's ``faults``-th lost rollout, whose seeds differ from every
    checkpoint's: a reconnect neither replays the episodes of a checkpoint reset nor
    those of an earlier reconnect at the same update.
    """
    return (run_seed * 1_000_003 + update * 7_919 + session + faults * FAULT_SEED_STRIDE) % 2**32


def reset_session(client: Client, config: TrainConfig, seed: int, scenario: Draw) -> None:
    """Reset one session with ``scenario`` (its name and N) and ``seed``."""
    client.reset(
        scenario.scenario,
        agent_count=scenario.agents,
        world_count=config.env.worlds,
        seed=seed,
        config=world_overrides(config),
        observation_dtype=config.env.observation_dtype,
        arena_size=config.env.arena_size or None,
    )


def reset_sessions(clients: Sequence[Client], config: TrainConfig, update: int) -> list[Draw]:
    """Reset every session at ``update``; returns what each drew (`mixture.draw`)."""
    draws = [draw(config.env, config.run.seed, update, index) for index in range(len(clients))]
    for index, (client, scenario) in enumerate(zip(clients, draws, strict=True)):
        reset_session(client, config, session_seed(config.run.seed, update, index), scenario)
    return draws


def log(message: str) -> None:
    print(f"swarmnav-train: {message}", file=sys.stderr, flush=True)


@contextlib.contextmanager
def open_sessions(
    config: TrainConfig, addresses: Sequence[str], client_settings: dict | None = None
) -> Iterator[tuple[list[Client], LocalServer | None]]:
    """``env.sessions`` streaming sessions on each address, and the local server
    started when there is none (else None).

    Addresses are ``HOST:PORT`` or ``dns:///NAME:PORT`` (one server per address the
    name resolves to; see `expand_addresses`). ``client_settings`` are `Client` keyword
    arguments for the remote servers' sessions (token_file, tls_ca, tls_server_name; no
    part of TrainConfig, so they never reach config.yaml or a checkpoint); the local
    server's clients take none (plaintext; a token only from the env, which the local
    server reads too).
    """
    addresses = expand_addresses(addresses)
    settings = dict(client_settings or {})
    local: LocalServer | None = None
    with contextlib.ExitStack() as stack:
        if not addresses:
            local = stack.enter_context(LocalServer())
            addresses, settings = [local.address], {}
        clients = []
        for address in addresses:
            for _ in range(config.env.sessions):
                client = Client(address, timeout=config.env.timeout_s, streaming=True, **settings)
                stack.callback(_close_quietly, client)
                clients.append(client)
        yield clients, local


def _close_quietly(client: Client) -> None:
    """Close a session; one on a server that is gone is dropped (or expires) there anyway."""
    with contextlib.suppress(SwarmnavError):
        client.close()


def make_state(
    config: TrainConfig, observation_size: int, action_count: int, device: torch.device = CPU
) -> TrainState:
    """A fresh learner: the weights drawn on the CPU from ``run.seed`` (the same on every
    device), then moved to ``device``, and its optimiser."""
    torch.manual_seed(config.run.seed)
    np.random.seed(config.run.seed % 2**32)
    model = ActorCritic(observation_size, action_count, config.model).to(device)
    optimizer = torch.optim.Adam(model.parameters(), lr=config.ppo.learning_rate, eps=1e-5)
    generator = torch.Generator().manual_seed(config.run.seed)
    return TrainState(model, optimizer, generator)


def learning_rate(config: TrainConfig, agent_steps: int) -> float:
    if not config.ppo.anneal_lr:
        return config.ppo.learning_rate
    return config.ppo.learning_rate * max(0.0, 1.0 - agent_steps / config.run.total_steps)


class TrainingLoop:
    """One learner over open sessions: collect, estimate advantages, update, report."""

    def __init__(
        self,
        config: TrainConfig,
        clients: list[Client],
        run_dir: Path,
        payload: dict | None,
        progress: bool | Literal["lines"],
        validator: Validator | None = None,
        local_server: LocalServer | None = None,
        device: torch.device = CPU,
    ) -> None:
        self.config, self.clients, self.run_dir, self.device = config, clients, run_dir, device
        self.validator, self.local_server = validator, local_server
        self.draws = reset_sessions(clients, config, 0)  # each session's scenario and N
        spec = clients[0].behavior_spec
        stack = config.model.frame_stack
        self.action_size = action_size(config.model)  # 0: action ids
        if spec.continuous_size != self.action_size:
            mode = "velocity" if spec.continuous_size else "discrete"
            raise ValueError(
                f"model.action_head: {config.model.action_head!r} does not fit the session's {mode} "
                f"action mode (continuous size {spec.continuous_size}); use "
                f"{'gaussian' if spec.continuous_size else 'categorical'}"
            )
        inputs = spec.observation_size * stack
        self.state = make_state(config, inputs, self.action_size or spec.action_count, device)
        if payload is not None:
            restore_state(payload, self.state)
            self.draws = reset_sessions(clients, config, self.state.update)
        # The model that acts in rollouts and validations: the learner itself on the CPU, else
        # a CPU copy of it, given the learner's weights after every update.
        self.acting = self.state.model if device == CPU else copy.deepcopy(self.state.model).to(CPU)
        self.collector = Collector(clients, self.acting, config.ppo.gamma, self.state.generator, stack)
        self.action_count = self.collector.mask_width  # the masks' width (also sent in velocity mode)
        self.rollout = self._fit_rollout(None)
        self.recent_trials: deque[np.ndarray] = deque(maxlen=RECENT_UPDATES)  # trials of the last updates
        mixed = list(config.env.mixture)
        self.scenario_window = ScenarioWindow(mixed, self.recent_trials.maxlen) if mixed else None
        self.recent_returns: deque[np.ndarray] = deque(maxlen=RECENT_UPDATES)
        history = payload.get("progress", []) if payload is not None else []
        self.best_success_rate = payload.get("best_success_rate", -1.0) if payload is not None else -1.0
        self.best_score = payload.get("best_validation_score", -1.0) if payload is not None else -1.0
        self.best_edp = payload.get("best_validation_edp", math.nan) if payload is not None else math.nan
        self.reporter = Reporter(
            run_dir, config.run.total_steps, self.state.agent_steps, progress, history, self.state.elapsed_s
        )
        self.faults = 0  # rollouts dropped because a session was lost
        self.should_stop: Callable[[], bool] = lambda: False
        self.session_updates = 0
        self.elapsed_before = self.state.elapsed_s  # the sessions before this one

    def run(self, max_updates: int | None, should_stop: Callable[[], bool]) -> None:
        """Update until the step budget, the time budget or ``max_updates`` is spent, or
        ``should_stop()`` (asked after each update) says so."""
        started = time.perf_counter()
        run, updates, start_steps = self.config.run, 0, self.state.agent_steps
        self.should_stop = should_stop
        try:
            while self.state.agent_steps < run.total_steps:
                agent_steps, figures = self.update()
                updates += 1
                self.session_updates = updates
                self.state.elapsed_s = self.reporter.elapsed()
                minutes = (time.perf_counter() - started) / 60
                stopping = should_stop()
                last = (
                    self.state.agent_steps >= run.total_steps
                    or (run.max_minutes > 0 and minutes >= run.max_minutes)
                    or (max_updates is not None and updates >= max_updates)
                    or stopping
                )
                figures.update(self.validate(last, stopping))
                self.reporter.log(self.state.update, agent_steps, figures)
                self.keep_best(figures)
                if updates == 1 and not last:
                    self.announce_best(time.perf_counter() - started, agent_steps - start_steps)
                if last or self.state.update % run.checkpoint_every == 0:
                    self.checkpoint(reset=not last)
                elif self.config.env.reset_every and self.state.update % self.config.env.reset_every == 0:
                    self.reset_all(faults=0)
                if last:
                    break
        except _StopRequested:  # asked to stop while a server was down: keep what is done
            self.save()
        except ReconnectTimeoutError as error:
            self.save()
            path = self.run_dir / CHECKPOINT_NAME
            details = f"{error.details}; {path} holds update {self.state.update}: --resume continues"
            raise ReconnectTimeoutError(error.code, details) from None
        finally:
            self.reporter.close()

    def update(self) -> tuple[int, dict[str, float]]:
        """One PPO update; returns the agent-steps so far and the figures to log."""
        config, state = self.config, self.state
        tick = time.perf_counter()
        lr = learning_rate(config, state.agent_steps)
        for group in state.optimizer.param_groups:
            group["lr"] = lr
        stats = self.collect()
        collected = time.perf_counter()
        r = self.rollout
        advantages, returns = gae(
            r.rewards, r.values, r.dones, r.last_values, config.ppo.gamma, config.ppo.gae_lambda
        )
        batch = r.batch(advantages, returns).to(self.device)
        losses = ppo_update(state.model, state.optimizer, batch, config.ppo, state.generator)
        if self.acting is not state.model:
            self.acting.load_state_dict(state.model.state_dict())
        done = time.perf_counter()
        state.update += 1
        state.agent_steps += stats.agent_steps
        self.recent_trials.append(stats.all_trials())
        self.recent_returns.append(stats.all_returns())
        scenarios = {}
        if self.scenario_window is not None:
            self.scenario_window.add(stats.trials, stats.trial_sessions, [d.scenario for d in self.draws])
            scenarios = self.scenario_window.figures()
        figures = {
            **trial_metrics(np.concatenate(self.recent_trials), np.concatenate(self.recent_returns)),
            "charts/step_reward": stats.reward_sum / max(stats.agent_steps, 1),
            "charts/learning_rate": lr,
            "charts/agent_steps_per_s": stats.agent_steps / (done - tick),
            "charts/collect_seconds": collected - tick,
            "charts/update_seconds": done - collected,
            **{f"losses/{k}": v for k, v in losses.as_dict().items()},
            **scenarios,
        }
        return state.agent_steps, figures

    def _fit_rollout(self, rollout: Rollout | None) -> Rollout:
        """``rollout`` if it fits the sessions' slots as they are now, else a new one of
        ``ceil(ppo.buffer_size / slots)`` steps (a mixture's draw changes the agent count)."""
        slots = self.collector.slot_count
        if rollout is not None and rollout.slots == slots:
            return rollout
        steps = math.ceil(self.config.ppo.buffer_size / slots)
        return Rollout.empty(steps, slots, self.collector.input_size, self.action_count, self.action_size)

    def collect(self) -> CollectStats:
        """One rollout. A lost session drops the rollout in progress; once every session
        is reset (reconnected) it is collected again from its start, so no transition
        spans a restart and the action draws are those the dropped rollout made."""
        generator = self.state.generator.get_state()
        while True:
            try:
                return self.collector.collect(self.rollout)
            except StepError as error:
                if error.code not in RECONNECT_CODES:
                    raise
                down = {error.target: time.monotonic()}
                log(f"{error.target} unavailable ({error}), reconnecting")
                self.state.generator.set_state(generator)
                self.faults += 1
                self.reset_all(self.faults, down)

    def reset_all(self, faults: int, down: dict[str, float] | None = None) -> None:
        """Reset every session with the seeds of this update and ``faults``, then the collector.

        A session whose server cannot be reached, or no longer knows it, is tried again
        with backoff (a new session where the old one is gone) until its server has been
        down ``env.reconnect_timeout_s``. ``down``: the servers lost so far, and since when.
        """
        down = {} if down is None else down
        config, update = self.config, self.state.update
        self.draws = [draw(config.env, config.run.seed, update, index) for index in range(len(self.clients))]
        for index, client in enumerate(self.clients):
            seed = session_seed(config.run.seed, update, index, faults)
            delay = BACKOFF_FIRST_S
            while True:
                known = bool(client.session_id)
                try:
                    reset_session(client, config, seed, self.draws[index])
                    break
                except SwarmnavError as error:
                    gone = error.code == _CODE.NOT_FOUND
                    if error.code not in RECONNECT_CODES or (gone and not known):
                        raise
                    if gone:  # the client has dropped the old id: the next reset opens a new session
                        continue
                    self._wait_for(client.target, error, down, delay)
                    delay = min(2 * delay, BACKOFF_MAX_S)
        for target, since in down.items():
            log(f"{target} reconnected after {time.monotonic() - since:.1f} s")
        self.collector.reset_state()
        self.rollout = self._fit_rollout(self.rollout)

    def _wait_for(self, target: str, error: SwarmnavError, down: dict[str, float], delay: float) -> None:
        """Sleep ``delay`` (less at the end of the budget) before the next attempt on ``target``."""
        if target not in down:
            down[target] = time.monotonic()
            log(f"{target} unavailable ({error}), reconnecting")
        self._restart_local_server(target)
        budget = self.config.env.reconnect_timeout_s
        left = budget - (time.monotonic() - down[target])
        if left <= 0:
            gave_up = f"{target} did not come back within {budget:g} s (env.reconnect_timeout_s)"
            if error.code == _CODE.DEADLINE_EXCEEDED:
                gave_up += f", each call waiting up to {self.config.env.timeout_s:g} s (env.timeout_s)"
            raise ReconnectTimeoutError(_CODE.UNAVAILABLE, f"{gave_up}: {error}")
        if self.should_stop():
            raise _StopRequested
        time.sleep(min(delay, left))

    def _restart_local_server(self, target: str) -> None:
        """Start the local server again if it is ``target`` and its process has ended."""
        local = self.local_server
        if local is None or target != local.address:
            return
        try:
            code = local.restart_if_exited()
        except RuntimeError as error:  # e.g. its port was taken meanwhile: tried again after the backoff
            log(f"{target}: the local server could not be restarted ({error})")
            return
        if code is not None:
            restart = f"restart {local.restarts}"
            log(f"{target}: the local server exited with code {code}; restarted it ({restart})")

    def validate(self, last: bool, stopping: bool = False) -> dict[str, float]:
        """The validation figures of this update: measured every ``validation.every``
        updates and after the last one, NaN otherwise (so every row has the columns).

        ``stopping`` (a stop request: SIGTERM, Ctrl-C) skips it, so the checkpoint is
        written at once, within a container's stop grace period.
        """
        if self.validator is None:
            return {}
        if not stopping and (last or self.state.update % self.config.validation.every == 0):
            return self.validator(self.acting)
        return dict.fromkeys(self.validator.figure_names(), math.nan)

    def keep_best(self, figures: dict[str, float]) -> None:
        """Save ``best.pt`` when the validation score is the highest yet (ties: the lower
        validation EDP); without validation, when the success rate over the last 50
        updates is."""
        if self.validator is not None:
            score, edp = figures[SCORE], figures[EDP]
            if is_better(score, edp, self.best_score, self.best_edp):  # False for NaN: not validated
                self.best_score, self.best_edp = score, edp
                save_checkpoint(self.run_dir / BEST_NAME, self.state, self.config, self._extra())
            return
        success = figures["charts/success_rate"]
        window_full = len(self.recent_trials) == self.recent_trials.maxlen
        if window_full and figures["charts/trials"] >= BEST_MIN_TRIALS and success > self.best_success_rate:
            self.best_success_rate = success
            save_checkpoint(self.run_dir / BEST_NAME, self.state, self.config, self._extra())

    def best_update(self, update_steps: int) -> int:
        """The update that will write the first ``best.pt``, given ``update_steps`` agent-steps
        an update: the first validation (or the last update, if sooner); without validation,
        the 50th update of this session at the earliest (which may be past the last)."""
        update = self.state.update
        last = update + math.ceil(max(self.config.run.total_steps - self.state.agent_steps, 0) / update_steps)
        if self.validator is not None:
            every = self.config.validation.every
            return min((update // every + 1) * every, last)
        return update + self.recent_trials.maxlen - len(self.recent_trials)

    def announce_best(self, seconds: float, update_steps: int) -> None:
        """After this session's first update: when ``best.pt`` will first be written, and
        about how long from now at this update's pace."""
        if (self.run_dir / BEST_NAME).exists():
            return
        best = self.best_update(max(update_steps, 1))
        left = (best - self.state.update) * seconds
        at = time.strftime("%H:%M", time.localtime(time.time() + left))
        what = "the first validation (which writes best.pt)"
        if self.validator is None:
            what = f"best.pt (the best training success over {RECENT_UPDATES} updates)"
        self.reporter.note(
            f"swarmnav-train: no best.pt yet: {what} comes at update {best}, "
            f"in about {clock(left)} (at about {at}) at {seconds:.1f} s an update"
        )

    def _extra(self) -> dict:
        return {
            "progress": self.reporter.history,
            "best_success_rate": self.best_success_rate,
            "best_validation_score": self.best_score,
            "best_validation_edp": self.best_edp,
        }

    def save(self) -> None:
        save_checkpoint(self.run_dir / CHECKPOINT_NAME, self.state, self.config, self._extra())

    def checkpoint(self, reset: bool) -> None:
        """Save; unless this is the end, re-seed the sessions so ``--resume`` continues exactly."""
        self.save()
        if reset:
            self.reset_all(faults=0)


def make_validator(config: TrainConfig) -> Validator | None:
    """The run's `Validator`, in the world config it trains in; None when validation is off."""
    if not config.validation.every:
        return None
    return Validator(config, trained_world_config(config))


def train(
    config: TrainConfig,
    run_dir: str | Path,
    addresses: Sequence[str] = (),
    *,
    resume: bool = False,
    progress: bool | Literal["lines"] = True,
    max_updates: int | None = None,
    should_stop: Callable[[], bool] = lambda: False,
    client_settings: dict | None = None,
) -> TrainResult:
    """Train until ``run.total_steps`` agent-steps (or ``run.max_minutes``, or
    ``max_updates`` more updates); returns where the final checkpoint is.

    With no ``addresses`` a local server is started (and stopped) for the run.
    ``progress``: True a progress bar, "lines" a log line every 10 updates, False none.
    ``client_settings``: token and TLS arguments of the remote servers' `Client`s (see
    `open_sessions`).
    """
    check_scenarios(config.env)  # first: a bad scenario name changes nothing
    device = resolve_device(config.run.device)  # and cuda where there is none
    validator = make_validator(config)  # a bad validation scenario too
    run_dir = Path(run_dir)
    run_dir.mkdir(parents=True, exist_ok=True)
    for name in (CHECKPOINT_NAME, BEST_NAME):
        remove_partial_writes(run_dir / name)
    payload = read_checkpoint(run_dir / CHECKPOINT_NAME) if resume else None
    (run_dir / CONFIG_NAME).write_text(dump_yaml(config), encoding="utf-8")
    pick = choose_threads(config.run.torch_threads)  # before the local server starts: it is not "other work"
    log(f"{pick.threads} torch thread(s) ({pick.reason}); the learner on {device} ({config.run.device})")
    with torch_threads(pick.threads), open_sessions(config, addresses, client_settings) as (
        clients, local_server,
    ):  # fmt: skip
        loop = TrainingLoop(config, clients, run_dir, payload, progress, validator, local_server, device)
        loop.run(max_updates, should_stop)
    state = loop.state
    return TrainResult(
        state.update,
        state.agent_steps,
        state.elapsed_s,
        run_dir / CHECKPOINT_NAME,
        session_updates=loop.session_updates,
        session_seconds=state.elapsed_s - loop.elapsed_before,
        finished=state.agent_steps >= config.run.total_steps,
    )
