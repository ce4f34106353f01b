"""What the viewer draws, copied out of a session's `World` without holding its steps back.

A `FrameFeed` is one session's feed. Only while a viewer watches the session is the feed
the session's ``observer``: the session then calls it after each reset and step, inside
the session lock it holds anyway. The call tallies the trials that just ended (a few
array operations when any did) and, when a reader has asked for a frame since the last
copy (and at most every ``min_interval`` seconds), copies what a frame needs of each
watched world — positions, headings, goals, last actions, the rest of each agent's path,
the rays of the agents a viewer selected — into that world's latest-frame slot: a
reference swap, no lock, no queue. Readers (the HTTP streams) take the slots at their
own pace and ask for the next frame as they take one; a reader that lags asks less
often, so the steps in between are never copied (dropped), and it never makes the
publisher wait. Frames one reader missed because another asked are counted as dropped.

Static data, the `Scene` of a world (arena, obstacles, navmesh triangles), is built on
the reader's side once per reset: from the frame's layout and config, which a reset
replaces but never mutates, so no lock is needed for it.
"""

from __future__ import annotations

import base64
import logging
import math
import threading
import time
from collections.abc import Callable, Iterable
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..sim.config import WorldConfig
from ..sim.layout import Layout
from ..sim.metrics import Outcome, extra_distance
from ..sim.navmesh import NavMesh
from ..sim.world import StepBatch, World

log = logging.getLogger(__name__)

NO_ACTION = -1  # the actions of a frame before the first step after a reset
#: Columns of `Tally.counts`: arrived, collided with an agent, with a static edge, timed
#: out (an `Outcome` value minus 1).
ARRIVED, COLLIDED_AGENT, COLLIDED_STATIC, TIMEOUT = (int(o) - 1 for o in Outcome)
DEFAULT_MIN_INTERVAL = 1 / 60  # at most this often a step copies a frame (readers take <= 30 fps)


@dataclass(frozen=True)
class Tally:
    """Trials ended in one world (or all) since the feed began watching or the last reset."""

    counts: np.ndarray  # int64 (4,): arrived, collided agent, collided static, timeout
    edp_sum: float  # sum of EDP over arrived trials
    edp_sq: float  # sum of EDP squared

    @property
    def trials(self) -> int:
        return int(self.counts.sum())

    def as_dict(self) -> dict[str, Any]:
        """Counts and the paper's rates (None where no trial ended)."""
        n, arrived = self.trials, int(self.counts[ARRIVED])
        collided = int(self.counts[COLLIDED_AGENT] + self.counts[COLLIDED_STATIC])
        mean = self.edp_sum / arrived if arrived else None
        std = math.sqrt(max(self.edp_sq / arrived - mean * mean, 0.0)) if mean is not None else None
        return {
            "trials": n, "arrived": arrived, "collided": collided, "timeout": int(self.counts[TIMEOUT]),
            "success_rate": arrived / n if n else None, "collision_rate": collided / n if n else None,
            "edp_mean": mean, "edp_std": std,
        }  # fmt: skip


@dataclass(frozen=True)
class Frame:
    """One world of a session after one step, as the viewer draws it (own copies)."""

    seq: int  # the feed's publish count when this frame was copied
    epoch: int  # bumped by every reset: a new epoch has a new `Scene`
    world: int
    step: int  # the session's step index (0 after a reset)
    time: float  # time.monotonic() of the copy
    positions: np.ndarray  # float32 (N, 2)
    headings: np.ndarray  # float32 (N,), radians counter-clockwise from +x
    goals: np.ndarray  # float32 (N, 2)
    actions: np.ndarray  # int8 (N,): the last step's actions, NO_ACTION after a reset
    path_points: np.ndarray  # float32 (P, 2): each agent's remaining waypoints, agent after agent
    path_offsets: np.ndarray  # int32 (N + 1,): agent i's points are path_points[off[i]:off[i+1]]
    rays: dict[int, tuple[np.ndarray, np.ndarray]]  # agent -> (distance float32 (R,), hit-agent bool (R,))
    tally: Tally  # this world's trials
    total: Tally  # every world's trials
    tally_since: int  # the step the tallies start after
    layout: Layout  # shared with the world (never mutated): the scene's source
    navmesh: NavMesh  # likewise
    config: WorldConfig
    scenario: str
    world_count: int

    @property
    def agent_count(self) -> int:
        return len(self.headings)


@dataclass(frozen=True)
class Scene:
    """The static part of a world for one epoch: what a viewer draws under the agents."""

    epoch: int
    world: int
    world_count: int
    agent_count: int
    scenario: str
    half_size: float
    obstacles: tuple[np.ndarray, ...]  # (K, 2) polygons
    triangles: np.ndarray  # float32 (T, 3, 2): the navmesh
    agent_radius: float
    arrival_radius: float
    ray_count: int
    ray_range: float

    @classmethod
    def of(cls, frame: Frame) -> Scene:
        """The scene of ``frame``'s world: its layout and the navmesh the World plans on."""
        cfg = frame.config
        return cls(
            frame.epoch, frame.world, frame.world_count, frame.agent_count, frame.scenario,
            frame.layout.half_size, frame.layout.obstacles, frame.navmesh.triangles.astype(np.float32),
            cfg.agent_radius, cfg.arrival_radius, cfg.ray_count, cfg.ray_range,
        )  # fmt: skip


class Watch:
    """One viewer's interest in a feed: a world and the agent whose rays it shows (or -1)."""

    __slots__ = ("world", "agent", "last_seq", "dropped")

    def __init__(self, world: int, agent: int) -> None:
        self.world, self.agent = world, agent
        self.last_seq = 0
        self.dropped = 0  # frames published for this world that this viewer never read

    def take(self, feed: FrameFeed) -> Frame | None:
        """The newest frame of its world if it has not had it yet, counting the ones it
        skipped; asks the feed for the next one."""
        frame = feed.latest(self.world)
        feed.request()
        if frame is None or frame.seq == self.last_seq:
            return None
        if self.last_seq and frame.seq > self.last_seq + 1:
            self.dropped += frame.seq - self.last_seq - 1
        self.last_seq = frame.seq
        return frame


class FrameFeed:
    """One session's latest frames; callable as the session's observer.

    Args:
        min_interval: a step copies a frame only when one was asked for and the last
            copy is at least this old (a reset copies whenever a world is watched).
        clock: the time source of frames and the throttle.
    """

    def __init__(
        self, min_interval: float = DEFAULT_MIN_INTERVAL, clock: Callable[[], float] = time.monotonic
    ) -> None:
        self.min_interval = min_interval
        self._clock = clock
        self._lock = threading.Lock()  # for watchers only; the publisher never takes it
        self._watches: list[Watch] = []
        self._targets: tuple[tuple[int, frozenset[int]], ...] = ()  # (world, agents with rays)
        self._slots: dict[int, Frame] = {}
        self._layouts: list[Layout] | None = None
        self._epoch = 0
        self._last_copy = -math.inf
        self._wanted = True
        self._counts = np.zeros((0, 4), np.int64)
        self._edp = np.zeros((0, 2))
        self._tally_since = 0
        self._failed = False
        self.published = 0  # frames copied (publish calls that copied)
        self.calls = 0  # publish calls
        self.publish_seconds = 0.0  # time spent in publish, copies and tallies together

    # ------------------------------------------------------------- watchers' side

    def watch(self, world: int, agent: int = -1) -> Watch:
        """Register a viewer of ``world`` (and of ``agent``'s rays, when >= 0)."""
        handle = Watch(world, agent)
        with self._lock:
            self._watches.append(handle)
            self._retarget()
        return handle

    def unwatch(self, handle: Watch) -> None:
        with self._lock:
            if handle in self._watches:
                self._watches.remove(handle)
            self._retarget()

    @property
    def watched(self) -> bool:
        return bool(self._targets)

    def latest(self, world: int) -> Frame | None:
        return self._slots.get(world)

    def request(self) -> None:
        """Ask for a frame at the next step (a flag the publisher clears when it copies)."""
        self._wanted = True

    def _retarget(self) -> None:
        worlds: dict[int, set[int]] = {}
        for handle in self._watches:
            agents = worlds.setdefault(handle.world, set())
            if handle.agent >= 0:
                agents.add(handle.agent)
        self._targets = tuple((w, frozenset(a)) for w, a in sorted(worlds.items()))
        self._last_copy = -math.inf  # a new viewer gets a frame at the next step
        self._wanted = True

    # ------------------------------------------------------------- publisher's side

    def start(self, step: int) -> None:
        """Begin tallying afresh (the first viewer came; call it under the session lock)."""
        self._counts[:] = 0
        self._edp[:] = 0.0
        self._tally_since = step
        self._last_copy = -math.inf
        self._wanted = True

    def __call__(self, world: World, batch: StepBatch | None, actions: np.ndarray | None, step: int) -> None:
        """The session's observer: after a reset (``actions`` None) or a step, under its lock.

        Never raises: a failure is logged once and the step goes on undisturbed.
        """
        started = time.perf_counter()
        try:
            self._publish(world, batch, actions, step)
        except Exception:
            if not self._failed:
                self._failed = True
                log.exception("viewer: publishing a frame failed (further failures not logged)")
        finally:
            self.calls += 1
            self.publish_seconds += time.perf_counter() - started

    def _publish(self, world: World, batch: StepBatch | None, actions: np.ndarray | None, step: int) -> None:
        if world.layouts is not self._layouts:  # a reset: new scene, tallies start again
            self._layouts = world.layouts
            self._epoch += 1
            self._counts = np.zeros((world.world_count, 4), np.int64)
            self._edp = np.zeros((world.world_count, 2))
            self._tally_since = step
            self._slots = {}
            self._last_copy = -math.inf
            self._wanted = True
        if batch is not None and len(batch.trials):
            self._count(batch.trials, world.agent_count)
        targets = self._targets
        if not targets or not self._wanted:
            return
        now = self._clock()
        if now - self._last_copy < self.min_interval:
            return
        self._last_copy = now
        self.published += 1
        for w, agents in targets:
            if w < world.world_count:
                self._slots[w] = self._copy(world, batch, actions, step, now, w, agents)
        self._wanted = False

    def _count(self, trials: np.ndarray, agent_count: int) -> None:
        column = trials["outcome"].astype(np.int64) - 1
        worlds = trials["agent_id"] // agent_count
        np.add.at(self._counts, (worlds, column), 1)
        arrived = trials[column == ARRIVED]
        if len(arrived):
            edp = extra_distance(arrived)
            np.add.at(self._edp, (worlds[column == ARRIVED], 0), edp)
            np.add.at(self._edp, (worlds[column == ARRIVED], 1), edp * edp)

    def _copy(
        self,
        world: World,
        batch: StepBatch | None,
        actions: np.ndarray | None,
        step: int,
        now: float,
        w: int,
        agents: frozenset[int],
    ) -> Frame:
        n = world.agent_count
        rows = slice(w * n, (w + 1) * n)
        count, start = world.waypoint_count[rows], world.waypoint_next[rows]
        slots = np.arange(world.waypoints.shape[1])
        remaining = (slots >= start[:, None]) & (slots < count[:, None])
        offsets = np.zeros(n + 1, np.int32)
        np.cumsum(remaining.sum(axis=1), out=offsets[1:])
        acts = np.full(n, NO_ACTION, np.int8) if actions is None else actions[rows].astype(np.int8)
        rays = {}
        if batch is not None and agents:
            fields = {f.name: f for f in world.spec.observation_fields}
            dist, kind = fields["ray_distance"], fields["ray_type"]
            for agent in agents:
                if 0 <= agent < n:
                    obs = batch.observations[w * n + agent]
                    distance = obs[dist.offset : dist.offset + dist.size] * world.config.ray_range
                    hit_agent = obs[kind.offset : kind.offset + kind.size] > 0.5
                    rays[agent] = (distance.astype(np.float32), hit_agent)
        counts, edp = self._counts, self._edp
        return Frame(
            seq=self.published, epoch=self._epoch, world=w, step=step, time=now,
            positions=world.positions[w].astype(np.float32), headings=world.headings[w].astype(np.float32),
            goals=world.goals[rows].astype(np.float32), actions=acts,
            path_points=world.waypoints[rows][remaining].astype(np.float32), path_offsets=offsets,
            rays=rays, tally=Tally(counts[w].copy(), float(edp[w, 0]), float(edp[w, 1])),
            total=Tally(counts.sum(axis=0), float(edp[:, 0].sum()), float(edp[:, 1].sum())),
            tally_since=self._tally_since, layout=world.layouts[w], navmesh=world.navmesh(w),
            config=world.config,
            scenario=world.scenario.name, world_count=world.world_count,
        )  # fmt: skip


# ----------------------------------------------------------------- wire form (JSON)


def _b64(array: np.ndarray, dtype: str) -> str:
    """Little-endian bytes of ``array`` as ``dtype``, base64 (a typed array on the page)."""
    return base64.b64encode(np.ascontiguousarray(array, dtype=dtype).tobytes()).decode("ascii")


def scene_json(scene: Scene, action_names: Iterable[str]) -> dict[str, Any]:
    return {
        "epoch": scene.epoch, "world": scene.world, "worlds": scene.world_count,
        "agents": scene.agent_count, "scenario": scene.scenario, "halfSize": scene.half_size,
        "obstacles": [np.round(poly, 3).ravel().tolist() for poly in scene.obstacles],
        "triangles": _b64(scene.triangles, "<f4"), "radius": scene.agent_radius,
        "arrival": scene.arrival_radius, "rayCount": scene.ray_count, "rayRange": scene.ray_range,
        "actions": list(action_names),
    }  # fmt: skip


def frame_json(frame: Frame, agent: int, dropped: int) -> dict[str, Any]:
    """``frame`` for one viewer: the rays of ``agent`` only, and its own drop count."""
    rays = frame.rays.get(agent)
    return {
        "seq": frame.seq, "epoch": frame.epoch, "world": frame.world, "step": frame.step,
        "t": round(frame.time, 4), "n": frame.agent_count, "dropped": dropped,
        "pos": _b64(frame.positions, "<f4"), "head": _b64(frame.headings, "<f4"),
        "goal": _b64(frame.goals, "<f4"), "act": _b64(frame.actions, "i1"),
        "pathPts": _b64(frame.path_points, "<f4"), "pathOff": _b64(frame.path_offsets, "<i4"),
        "rays": None if rays is None else {
            "agent": agent, "dist": np.round(rays[0].astype(np.float64), 3).tolist(),
            "agentHit": rays[1].tolist(),
        },
        "tally": frame.tally.as_dict(), "total": frame.total.as_dict(), "since": frame.tally_since,
    }  # fmt: skip
