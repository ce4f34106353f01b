"""Viewer frames against the World they are copied from: contents, tallies, scenes, feeding."""

from __future__ import annotations

import base64
import logging

import numpy as np
import pytest
from swarmnav_server.sim.kinematics import ACTION_NAMES
from swarmnav_server.sim.metrics import summarize
from swarmnav_server.sim.navmesh import NavMesh
from swarmnav_server.sim.scenario import builtin_scenarios
from swarmnav_server.sim.world import World
from swarmnav_server.viewer.frames import NO_ACTION, FrameFeed, Scene, Watch, frame_json, scene_json

pytestmark = pytest.mark.timeout(120)
SCENARIOS = builtin_scenarios()


def world_of(name: str = "basic", agents: int = 10, worlds: int = 2, seed: int = 3) -> World:
    world = World(SCENARIOS[name], agent_count=agents, world_count=worlds, seed=seed)
    return world


def mixed_actions(rng: np.random.Generator, total: int) -> np.ndarray:
    return np.where(rng.random(total) < 0.7, 0, rng.integers(1, 6, total)).astype(np.int64)


def test_a_frame_is_a_copy_of_its_worlds_state():
    world = world_of("random_obstacle", agents=10, worlds=2)
    feed = FrameFeed(min_interval=0.0)
    watch = feed.watch(1, agent=4)
    batch = world.reset()
    feed(world, batch, None, 0)
    frame = watch.take(feed)
    assert frame.step == 0 and frame.world == 1 and frame.agent_count == 10
    assert (frame.actions == NO_ACTION).all()
    rng = np.random.default_rng(0)
    for step in range(1, 40):
        actions = mixed_actions(rng, 20)
        batch = world.step(actions)
        feed(world, batch, actions, step)
        frame = watch.take(feed)
        assert frame is not None and frame.step == step
    n, rows = 10, slice(10, 20)
    np.testing.assert_allclose(frame.positions, world.positions[1], atol=1e-4)
    np.testing.assert_allclose(frame.headings, world.headings[1], atol=1e-6)
    np.testing.assert_allclose(frame.goals, world.goals[rows], atol=1e-4)
    np.testing.assert_array_equal(frame.actions, actions[rows])
    for a in range(n):
        flat = 10 + a
        expected = world.waypoints[flat, world.waypoint_next[flat] : world.waypoint_count[flat]]
        got = frame.path_points[frame.path_offsets[a] : frame.path_offsets[a + 1]]
        np.testing.assert_allclose(got, expected, atol=1e-4)
    assert set(frame.rays) == {4}
    distance, hit_agent = frame.rays[4]
    obs = batch.observations[14]
    np.testing.assert_allclose(distance, obs[:45] * world.config.ray_range, atol=1e-4)
    np.testing.assert_array_equal(hit_agent, obs[45:90] == 1)
    assert frame.layout is world.layouts[1]
    # Own copies: the next step leaves this frame as it was.
    kept = frame.positions.copy()
    world.step(np.zeros(20, np.int64))
    np.testing.assert_array_equal(frame.positions, kept)


def test_tallies_match_the_simulators_summary():
    world = world_of("basic", agents=16, worlds=2, seed=5)
    feed = FrameFeed(min_interval=0.0)
    watch = feed.watch(0)
    feed(world, world.reset(), None, 0)
    records = []
    rng = np.random.default_rng(1)
    for step in range(1, 400):
        actions = mixed_actions(rng, 32)
        batch = world.step(actions)
        records.append(batch.trials)
        feed(world, batch, actions, step)
        watch.take(feed)
    trials = np.concatenate(records)
    assert len(trials) > 20
    frame = feed.latest(0)
    for tally, chosen in ((frame.total, trials), (frame.tally, trials[trials["agent_id"] < 16])):
        expected, got = summarize(chosen), tally.as_dict()
        assert got["trials"] == expected.trials
        assert got["success_rate"] == pytest.approx(expected.success_rate)
        assert got["collision_rate"] == pytest.approx(expected.collision_rate)
        assert got["timeout"] == round(expected.timeout_rate * expected.trials)
        if np.isnan(expected.edp_mean):
            assert got["edp_mean"] is None
        else:
            assert got["edp_mean"] == pytest.approx(expected.edp_mean)
            assert got["edp_std"] == pytest.approx(expected.edp_std, abs=1e-9)


def test_the_scene_is_the_worlds_layout_and_navmesh_and_a_reset_starts_a_new_epoch():
    world = world_of("random_obstacle", agents=8, worlds=2, seed=2)
    feed = FrameFeed(min_interval=0.0)
    watch = feed.watch(1)
    feed(world, world.reset(), None, 0)
    first = watch.take(feed)
    scene = Scene.of(first)
    layout = world.layouts[1]
    assert scene.half_size == layout.half_size and len(scene.obstacles) == len(layout.obstacles) > 0
    navmesh = NavMesh.build(layout, world.config.nav_inflation)
    np.testing.assert_allclose(scene.triangles, navmesh.triangles, atol=1e-4)
    assert (scene.ray_count, scene.ray_range, scene.agent_count, scene.world_count) == (45, 20.0, 8, 2)
    for step in range(1, 30):
        batch = world.step(np.zeros(16, np.int64))
        feed(world, batch, np.zeros(16, np.int64), step)
    assert watch.take(feed).epoch == first.epoch  # steps keep the epoch
    world.reset(seed=9)  # new layouts: a new epoch, tallies from zero, a frame at once
    feed(world, None, None, 0)
    second = watch.take(feed)
    assert second.epoch == first.epoch + 1 and second.step == 0 and second.total.trials == 0
    assert second.layout is world.layouts[1] and second.layout is not first.layout


def test_frames_are_copied_only_when_asked_for_and_never_unwatched():
    world = world_of(agents=6, worlds=1)
    batch = world.reset()
    feed = FrameFeed(min_interval=0.0)
    actions = np.zeros(6, np.int64)
    for step in range(1, 20):  # nobody watches: nothing is copied
        batch = world.step(actions)
        feed(world, batch, actions, step)
    assert feed.published == 0 and feed.latest(0) is None and feed.calls == 19
    watch = feed.watch(0)
    for step in range(20, 40):  # watched but nobody takes: one copy, then the reader must ask
        batch = world.step(actions)
        feed(world, batch, actions, step)
    assert feed.published == 1 and feed.latest(0).step == 20
    assert watch.take(feed).step == 20  # taking asks for the next one
    batch = world.step(actions)
    feed(world, batch, actions, 40)
    assert feed.published == 2 and watch.take(feed).step == 40 and watch.take(feed) is None
    feed.unwatch(watch)
    assert not feed.watched


def test_a_copy_waits_for_min_interval():
    now = [0.0]
    world = world_of(agents=4, worlds=1)
    batch = world.reset()
    feed = FrameFeed(min_interval=0.05, clock=lambda: now[0])
    watch = feed.watch(0)
    actions = np.zeros(4, np.int64)
    for step in range(1, 11):
        now[0] += 0.01
        batch = world.step(actions)
        feed(world, batch, actions, step)
        watch.take(feed)
    assert feed.published == 2  # at t = 0.01 and 0.06


def test_a_reader_that_takes_less_often_counts_the_frames_it_missed():
    world = world_of(agents=4, worlds=1)
    batch = world.reset()
    feed = FrameFeed(min_interval=0.0)
    fast, slow = feed.watch(0), feed.watch(0, agent=1)
    actions = np.zeros(4, np.int64)
    for step in range(1, 31):
        batch = world.step(actions)
        feed(world, batch, actions, step)
        fast.take(feed)
        if step % 3 == 0:
            slow.take(feed)
    # 30 frames; the slow one took seq 3, 6, ..., 30: two missed before each but the first.
    assert fast.dropped == 0 and slow.dropped == 18
    assert set(feed.latest(0).rays) == {1}


def test_a_failing_publish_is_logged_once_and_never_raises(caplog):
    world = world_of(agents=4, worlds=1)
    batch = world.reset()
    feed = FrameFeed(min_interval=0.0)
    feed.watch(0, agent=2)
    broken = batch.__class__(**{**{f: getattr(batch, f) for f in batch.__slots__}, "observations": None})
    with caplog.at_level(logging.ERROR):
        feed(world, broken, None, 1)
        feed(world, broken, None, 2)
    assert sum("publishing a frame failed" in r.message for r in caplog.records) == 1
    feed(world, batch, None, 3)
    assert feed.latest(0).step == 3


def decode(text: str, dtype: str) -> np.ndarray:
    return np.frombuffer(base64.b64decode(text), dtype=dtype)


def test_the_wire_form_decodes_to_the_frame():
    world = world_of("four_wall", agents=30, worlds=1)
    feed = FrameFeed(min_interval=0.0)
    watch = feed.watch(0, agent=7)
    batch = world.reset()
    feed(world, batch, None, 0)
    assert watch.take(feed).step == 0
    actions = np.full(30, 2, np.int64)
    batch = world.step(actions)
    feed(world, batch, actions, 1)
    frame = watch.take(feed)
    wire = frame_json(frame, 7, watch.dropped)
    np.testing.assert_array_equal(decode(wire["pos"], "<f4").reshape(-1, 2), frame.positions)
    np.testing.assert_array_equal(decode(wire["act"], "i1"), np.full(30, 2))
    np.testing.assert_array_equal(decode(wire["pathOff"], "<i4"), frame.path_offsets)
    assert len(wire["rays"]["dist"]) == 45 and wire["rays"]["agent"] == 7
    assert frame_json(frame, 3, 0)["rays"] is None  # only the asked agent's rays travel
    scene = scene_json(Scene.of(frame), ACTION_NAMES)
    assert len(scene["obstacles"]) == 4 and scene["actions"][0] == "navigate"
    assert len(decode(scene["triangles"], "<f4")) == 6 * len(Scene.of(frame).triangles)


def test_watch_counts_nothing_before_its_first_frame():
    assert Watch(0, -1).dropped == 0
