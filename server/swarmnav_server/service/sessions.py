"""Sessions: one `World` each, stepped under its own lock, kept in a bounded store.

A session is created by a Reset with no id and is *ready* once a Reset has built its
world. A session that is not ready (its first Reset is still running or failed, or a
step failed inside the simulator) refuses steps with FAILED_PRECONDITION until a Reset
succeeds. Sessions idle longer than the timeout are dropped, lazily on access and by a
periodic sweep (`SessionStore.start_reaper`); a session in use is never dropped. The
sweep also cancels open streams (`SessionStore.watch_stream`) idle past the timeout,
which frees the worker thread each one holds.
"""

from __future__ import annotations

import logging
import threading
import time
import uuid
from collections.abc import Callable, Iterator
from contextlib import contextmanager

import grpc
import numpy as np
from swarmnav.v1 import simulator_pb2 as pb

from ..sim.spawning import SpawnError
from ..sim.world import MASKED_BY_LAST_STEP, StepBatch, World
from .encoding import BatchEncoder
from .requests import ActionDecoder, RequestError, ResetParams, public_message
from .spec import behavior_spec

log = logging.getLogger(__name__)


class Session:
    """One client's worlds; every method takes the session lock."""

    def __init__(
        self, session_id: str, clock: Callable[[], float] = time.monotonic, owner: str = ""
    ) -> None:
        self.id = session_id
        self.owner = owner  # the label of the token that created it ("" without auth)
        self.lock = threading.Lock()
        self.last_used = clock()
        self._world: World | None = None
        self._encoder: BatchEncoder | None = None
        self._decoder = ActionDecoder(np.zeros(0, np.int32), np.zeros((0, 0), bool))
        self._step_index = 0
        self._broken = ""
        self._velocity = False  # the world's config.action_mode is "velocity"
        #: Called under the lock after each reset and step as (world, batch, actions or None,
        #: step index) while something (the viewer's frame feed) watches; must not raise.
        self.observer: Callable[[World, StepBatch, np.ndarray | None, int], None] | None = None

    @property
    def world(self) -> World | None:
        """The current world (None until a Reset succeeds); read its arrays under `lock`."""
        return self._world

    @property
    def step_index(self) -> int:
        return self._step_index

    def reset(self, params: ResetParams, response: pb.ResetResponse) -> None:
        """Build a new world from ``params`` and fill ``response``; on failure nothing changes.

        Raises:
            RequestError: INVALID_ARGUMENT when the world cannot be built as asked.
        """
        with self.lock:
            try:
                world = World(
                    params.scenario, params.config, agent_count=params.agent_count,
                    world_count=params.world_count, seed=params.seed,
                )  # fmt: skip
                batch = world.reset()
            except (ValueError, SpawnError) as exc:  # ScenarioError, ConfigError among them
                raise RequestError(
                    grpc.StatusCode.INVALID_ARGUMENT,
                    f"scenario: cannot build {params.scenario.name!r} with this agent_count, "
                    f"arena_size and config: {public_message(exc, params.scenario)}",
                ) from None
            fields = world.spec.observation_fields
            encoder = BatchEncoder(fields, params.observation_dtype, world.agent_count)
            spec = behavior_spec(fields, params.observation_dtype, params.config)
            response.session_id = self.id
            response.behavior_spec.CopyFrom(spec)
            response.batch.MergeFromString(encoder.encode(batch, 0))
            self._world, self._encoder = world, encoder
            self._step_index = 0
            self._broken = ""
            self._velocity = params.config.action_mode == "velocity"
            self._remember(batch)
            if (observer := self.observer) is not None:  # one read: a viewer may unset it
                observer(world, batch, None, 0)

    def step(self, actions: pb.ActionBatch, target: pb.StepBatch) -> None:
        """Apply ``actions`` and fill the empty message ``target`` with the next batch.

        Raises: as `step_response`.
        """
        target.MergeFrom(pb.StepResponse.FromString(self.step_response(actions)).batch)

    def step_response(self, actions: pb.ActionBatch) -> bytes:
        """Apply ``actions``; the serialized StepResponse (= StreamStepsResponse) of the next batch.

        Raises:
            RequestError: FAILED_PRECONDITION before a successful Reset; INVALID_ARGUMENT
                for bad actions (the session is then unchanged).
        """
        with self.lock:
            world, encoder = self._world, self._encoder
            if world is None or encoder is None:
                reason = self._broken or "it has not been successfully reset"
                raise RequestError(
                    grpc.StatusCode.FAILED_PRECONDITION,
                    f"session_id: session {self.id} cannot step: {reason}; call Reset first",
                )
            decoder = self._decoder
            acts = decoder(actions)
            try:
                batch = world.step(acts)  # checks indices against the range and the mask
            except ValueError as exc:  # World.step validates before it mutates anything
                refusal = decoder.refusal(actions, acts)
                if refusal is None:
                    refusal = RequestError(grpc.StatusCode.INVALID_ARGUMENT, f"actions.{exc}")
                raise refusal from None
            except BaseException as exc:
                self._break(exc)
                raise
            try:
                self._step_index += 1
                response = encoder.encode_response(batch, self._step_index)
                self._remember(batch)
            except BaseException as exc:
                self._break(exc)
                raise
            if (observer := self.observer) is not None:  # velocities are no action indices: None
                observer(world, batch, None if self._velocity else acts, self._step_index)
            return response

    def _break(self, exc: BaseException) -> None:
        """After a failure inside a step the world's state is unknown: demand a Reset."""
        self._world = self._encoder = None
        self._broken = f"its step {self._step_index + 1} failed ({type(exc).__name__}: {exc})"

    def _mask_reason(self, row: int, action: int) -> str:
        """Why the mask of the last batch rules ``action`` out for decision row ``row``
        (every agent decides at every step, so the row is the world's agent index)."""
        world = self._world
        return world.mask_reason(row, action) if world is not None else MASKED_BY_LAST_STEP

    def _remember(self, batch: StepBatch) -> None:
        """The ids and mask the next actions must match (usually the same arrays again)."""
        decoder = self._decoder
        if (
            batch.decision_agents is not decoder.ids
            or batch.action_mask is not decoder.mask
            or decoder.velocity != self._velocity
        ):
            self._decoder = ActionDecoder(
                batch.decision_agents, batch.action_mask, self._mask_reason, self._velocity
            )


class StreamWatch:
    """An open stream's idle clock: `idle` when it waits on its client, `busy` while it steps."""

    __slots__ = ("cancel", "idle_since", "_clock")

    def __init__(self, cancel: Callable[[], object], clock: Callable[[], float]) -> None:
        self.cancel = cancel
        self._clock = clock
        self.idle_since: float | None = clock()

    def idle(self) -> None:
        self.idle_since = self._clock()

    def busy(self) -> None:
        self.idle_since = None


class SessionStore:
    """The open sessions, bounded in number, expiring after ``idle_timeout`` seconds idle."""

    def __init__(
        self,
        max_sessions: int,
        idle_timeout: float,
        clock: Callable[[], float] = time.monotonic,
    ) -> None:
        self.max_sessions = max_sessions
        self.idle_timeout = idle_timeout
        self._clock = clock
        self._sessions: dict[str, Session] = {}
        self._streams: set[StreamWatch] = set()
        self._lock = threading.Lock()
        self._stop = threading.Event()
        self._reaper: threading.Thread | None = None

    def __len__(self) -> int:
        with self._lock:
            return len(self._sessions)

    def open_sessions(self) -> list[Session]:
        """The sessions open now, oldest first (nothing is marked as used)."""
        with self._lock:
            return list(self._sessions.values())

    def create(self, owner: str = "") -> Session:
        """A new, not yet ready session of ``owner`` under a fresh random id (uuid4: 122
        bits from os.urandom, unguessable).

        Raises:
            RequestError: RESOURCE_EXHAUSTED when max_sessions are open.
        """
        with self._lock:
            self._sweep_locked()
            if len(self._sessions) >= self.max_sessions:
                raise RequestError(
                    grpc.StatusCode.RESOURCE_EXHAUSTED,
                    f"session_id: no new session: {len(self._sessions)} of max_sessions "
                    f"{self.max_sessions} are open; close one or wait for idle ones to expire",
                )
            session = Session(uuid.uuid4().hex, self._clock, owner)
            self._sessions[session.id] = session
            return session

    def get(self, session_id: str, owner: str = "") -> Session:
        """The open session ``session_id``, marked as used now.

        Raises:
            RequestError: NOT_FOUND for an unknown, closed or expired session, and for
                one of another owner (the same answer: it does not exist for the caller).
        """
        now = self._clock()
        with self._lock:
            session = self._sessions.get(session_id)
            if session is not None and self._expired(session, now):
                del self._sessions[session_id]
                session = None
            if session is None or session.owner != owner:
                raise RequestError(grpc.StatusCode.NOT_FOUND, self._unknown(session_id))
            session.last_used = now
            return session

    def touch(self, session: Session) -> None:
        """Mark ``session`` as used now (after a long operation)."""
        session.last_used = self._clock()

    def close(self, session_id: str, owner: str = "") -> None:
        """Drop a session. Raises RequestError NOT_FOUND when ``owner`` has no such session open."""
        with self._lock:
            session = self._sessions.get(session_id)
            if session is None or session.owner != owner:
                raise RequestError(grpc.StatusCode.NOT_FOUND, self._unknown(session_id))
            del self._sessions[session_id]

    def discard(self, session: Session) -> None:
        """Drop ``session`` if it is still the one stored under its id."""
        with self._lock:
            if self._sessions.get(session.id) is session:
                del self._sessions[session.id]

    def reset(self, params: ResetParams, session_id: str = "", owner: str = "") -> pb.ResetResponse:
        """Reset session ``session_id`` in place, or a new one when it is empty.

        A failed Reset leaves an existing session as it was and creates no new one.
        """
        fresh = not session_id
        session = self.create(owner) if fresh else self.get(session_id, owner)
        response = pb.ResetResponse()
        try:
            session.reset(params, response)
        except BaseException:
            if fresh:
                self.discard(session)
            raise
        finally:
            self.touch(session)
        return response

    def step(
        self, session_id: str, actions: pb.ActionBatch, target: pb.StepBatch, owner: str = ""
    ) -> None:
        """Step session ``session_id`` (see `Session.step`)."""
        response = self.step_response(session_id, actions, owner)
        target.MergeFrom(pb.StepResponse.FromString(response).batch)

    def step_response(self, session_id: str, actions: pb.ActionBatch, owner: str = "") -> bytes:
        """Step session ``session_id``; the serialized response (see `Session.step_response`)."""
        session = self.get(session_id, owner)
        try:
            return session.step_response(actions)
        finally:
            self.touch(session)

    @property
    def open_streams(self) -> int:
        with self._lock:
            return len(self._streams)

    @contextmanager
    def watch_stream(self, cancel: Callable[[], object]) -> Iterator[StreamWatch]:
        """Track an open stream while the block runs; `sweep` calls ``cancel`` once it has
        been idle longer than the timeout."""
        watch = StreamWatch(cancel, self._clock)
        with self._lock:
            self._streams.add(watch)
        try:
            yield watch
        finally:
            with self._lock:
                self._streams.discard(watch)

    def sweep(self) -> int:
        """Drop every expired session that is not in use and cancel idle streams; returns
        how many sessions were dropped."""
        with self._lock:
            dropped = self._sweep_locked()
            now = self._clock()
            idle = [
                w for w in self._streams
                if w.idle_since is not None and now - w.idle_since > self.idle_timeout
            ]  # fmt: skip
            self._streams.difference_update(idle)
        for watch in idle:
            log.info("cancelling a stream idle for more than %g s", self.idle_timeout)
            watch.cancel()
        return dropped

    def start_reaper(self, interval: float | None = None) -> None:
        """Sweep in a daemon thread every ``interval`` s (default: a quarter of the timeout)."""
        if self._reaper is not None:
            return
        period = interval or min(max(self.idle_timeout / 4, 0.05), 30.0)
        self._stop.clear()

        def run() -> None:
            while not self._stop.wait(period):
                dropped = self.sweep()
                if dropped:
                    log.info("dropped %d idle session(s)", dropped)

        self._reaper = threading.Thread(target=run, name="swarmnav-session-reaper", daemon=True)
        self._reaper.start()

    def stop_reaper(self) -> None:
        self._stop.set()
        if self._reaper is not None:
            self._reaper.join()
            self._reaper = None

    def _expired(self, session: Session, now: float) -> bool:
        """Idle past the timeout and not in use (a long step or reset holds the lock)."""
        return now - session.last_used > self.idle_timeout and not session.lock.locked()

    def _sweep_locked(self) -> int:
        now = self._clock()
        dropped = 0
        for session_id, session in list(self._sessions.items()):
            if self._expired(session, now) and session.lock.acquire(blocking=False):
                try:
                    del self._sessions[session_id]
                    dropped += 1
                finally:
                    session.lock.release()
        return dropped

    def _unknown(self, session_id: str) -> str:
        return (
            f"session_id: no open session {session_id[:64]!r} (never created, closed, or "
            f"expired after {self.idle_timeout:g} s idle)"
        )
