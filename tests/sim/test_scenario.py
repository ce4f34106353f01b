"""Scenario files: the builtin maps, every validation refusal, layouts with random obstacles."""

from __future__ import annotations

import math
import textwrap
from pathlib import Path

import numpy as np
import pytest
from shapely.geometry import LineString, Polygon, box
from swarmnav_server.sim.config import WorldConfig
from swarmnav_server.sim.scenario import (
    MAX_RANDOM_OBSTACLES,
    MAX_VERTICES,
    CircleSpawn,
    GroupsSpawn,
    OppositeEdgesSpawn,
    ScenarioError,
    UniformSpawn,
    builtin_scenarios,
    load_scenario,
    parse_scenario,
)
from swarmnav_server.sim.spawning import Spawner

REPO = Path(__file__).resolve().parents[2]
CONFIG = WorldConfig()


def write(tmp_path: Path, text: str, name: str = "bad.yaml") -> Path:
    path = tmp_path / name
    path.write_text(textwrap.dedent(text))
    return path


def test_builtin_scenarios_load_with_the_paper_values() -> None:
    found = builtin_scenarios()
    assert sorted(found) == [
        "basic",
        "circle_transport",
        "cross_road",
        "doorways",  # held out for validation during training, in no paper table
        "four_wall",
        "group_swap",  # likewise
        "pillars",  # likewise
        "procedural",  # a new map at every reset, for training
        "random_obstacle",
    ]
    counts = {name: s.agent_count for name, s in found.items()}
    assert counts == {
        "basic": 80,
        "circle_transport": 20,
        "cross_road": 80,
        "doorways": 80,
        "four_wall": 30,
        "group_swap": 30,
        "pillars": 80,
        "procedural": 40,
        "random_obstacle": 80,
    }
    assert all(s.arena_size == 200.0 for name, s in found.items() if name != "procedural")
    assert found["procedural"].arena_size == 120.0 and found["procedural"].procedural is not None
    assert isinstance(found["basic"].spawn, UniformSpawn)
    assert isinstance(found["cross_road"].spawn, OppositeEdgesSpawn)
    assert isinstance(found["random_obstacle"].spawn, OppositeEdgesSpawn)
    assert isinstance(found["doorways"].spawn, OppositeEdgesSpawn) and len(found["doorways"].obstacles) == 11
    assert found["random_obstacle"].random_obstacles is not None
    assert found["circle_transport"].spawn == CircleSpawn(radius=80.0)
    four_wall = found["four_wall"]
    assert isinstance(four_wall.spawn, GroupsSpawn) and len(four_wall.obstacles) == 4
    assert four_wall.group_counts(30) == (15, 15)
    assert all(s.source.endswith(f"{name}.yaml") for name, s in found.items())


def test_builtin_scenarios_follow_the_environment_variable(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    write(tmp_path, "name: only\nagents: 3\n", "only.yaml")
    monkeypatch.setenv("SWARMNAV_SCENARIOS", str(tmp_path))
    assert list(builtin_scenarios()) == ["only"]
    monkeypatch.setenv("SWARMNAV_SCENARIOS", str(tmp_path / "missing"))
    with pytest.raises(FileNotFoundError, match="SWARMNAV_SCENARIOS"):
        builtin_scenarios()


def test_four_walls_stand_between_the_groups() -> None:
    scenario = load_scenario(REPO / "scenarios" / "four_wall.yaml")
    walls = [Polygon(v) for v in scenario.obstacles]
    diagonal = LineString([(90, 90), (-90, -90)]).buffer(2.0)
    assert not any(w.intersects(diagonal) for w in walls), "the diagonal runs through the gaps"
    for axis in (LineString([(90, 0), (-90, 0)]), LineString([(0, 90), (0, -90)])):
        assert sum(w.intersects(axis) for w in walls) == 2
    for region in (box(80, 80, 100, 100), box(-100, -100, -80, -80)):
        assert not any(w.intersects(region) for w in walls)


# (yaml body, field path, reason) — each must be refused with all three in the message.
BAD_FILES = [
    ("name: x\nagnets: 3\n", "agnets", "unknown key (known: name, description, arena"),
    ("name: x\narena: {size: 200, shape: round}\n", "arena.shape", "unknown key (known: size)"),
    (
        "name: x\nspawn: {kind: uniform, regon: [0, 0, 1, 1]}\n",
        "spawn.regon",
        "unknown key (known: kind, region, goal_region)",
    ),
    (
        "name: x\nspawn: {kind: circle, depth: 3}\n",
        "spawn.depth",
        "unknown key (known: kind, radius)",
    ),
    (
        "name: x\nobstacles: [{rect: [0, 0, 1, 1], colour: red}]\n",
        "obstacles[0].colour",
        "unknown key",
    ),
    ("name: x\nagents: many\n", "agents", "must be an integer"),
    ("name: x\nagents: 2.5\n", "agents", "must be an integer"),
    ("name: x\nagents: true\n", "agents", "must be an integer"),
    ("name: x\nagents: 0\n", "agents", "must be in [1,"),
    ("name: x\narena: {size: [1]}\n", "arena.size", "must be a number"),
    ("name: x\narena: {size: .inf}\n", "arena.size", "must be finite"),
    ("name: x\narena: {size: -5}\n", "arena.size", "must be > 0"),
    ("name: x\nobstacles: {rect: [0, 0, 1, 1]}\n", "obstacles", "must be a list"),
    (
        "name: x\nobstacles: [{polygon: [[0, 0], [1, .nan], [0, 1]]}]\n",
        "obstacles[0].polygon[1][1]",
        "must be finite",
    ),
    (
        "name: x\nobstacles: [{polygon: [[0, 0], [1, 0]]}]\n",
        "obstacles[0].polygon",
        "at least 3 vertices",
    ),
    (
        "name: x\nobstacles: [{polygon: [[0, 0], [10, 10], [10, 0], [0, 10]]}]\n",
        "obstacles[0].polygon",
        "self-intersecting polygon",
    ),
    (
        "name: x\nobstacles: [{polygon: [[0, 0], [4, 0], [4, 0], [0, 4]]}]\n",
        "obstacles[0].polygon[2]",
        "repeated vertex",
    ),
    ("name: x\nobstacles: [{rect: [5, 0, 1, 1]}]\n", "obstacles[0].rect", "xmin < xmax"),
    (
        "name: x\nobstacles: [{rect: [0, 0, 1, 1], polygon: [[0, 0], [1, 0], [0, 1]]}]\n",
        "obstacles[0]",
        "exactly one of polygon, rect",
    ),
    (
        "name: x\nobstacles: [{rect: [0, 0, 1, 1]}, {rect: [90, 90, 110, 95]}]\n",
        "obstacles[1]",
        "outside the arena",
    ),
    (
        "name: x\nspawn: {kind: uniform, region: [-120, 0, 0, 10]}\n",
        "spawn.region",
        "outside the arena",
    ),
    (
        "name: x\nspawn: {kind: uniform, goal_region: [0, 0, 10, 101]}\n",
        "spawn.goal_region",
        "outside the arena",
    ),
    (
        """\
        name: x
        obstacles: [{rect: [-20, -20, 20, 20]}]
        spawn: {kind: uniform, region: [-10, -10, 10, 10]}
        """,
        "spawn.region",
        "spawn region inside an obstacle",
    ),
    (
        """\
        name: x
        agents: 4
        obstacles: [{rect: [78, 78, 100, 100]}]
        spawn:
          kind: groups
          groups:
            - {region: [-100, -100, -80, -80], goal_region: [80, 80, 100, 100]}
        """,
        "spawn.groups[0].goal_region",
        "goal region inside an obstacle",
    ),
    (
        """\
        name: x
        agents: 100
        spawn: {kind: groups, groups: [{region: [80, 80, 100, 100], goal_region: [-10, -10, 10, 10]}]}
        """,
        "spawn.groups[0].region",
        "100 agents cannot fit",
    ),
    (
        "name: x\nagents: 5000\n",
        "spawn.region",
        "5000 agents cannot fit",
    ),
    (
        "name: x\nagents: 300\nspawn: {kind: circle, radius: 80}\n",
        "spawn.radius",
        "300 slots on a circle of radius 80 are closer than 2.5",
    ),
    (
        "name: x\nagents: 10\nobstacles: [{rect: [75, -5, 85, 5]}]\nspawn: {kind: circle}\n",
        "spawn.radius",
        "circle passes within 1.1 of an obstacle",
    ),
    ("name: x\nspawn: {kind: circle, radius: 99.5}\n", "spawn.radius", "circle passes within"),
    ("name: x\nspawn: {kind: spiral}\n", "spawn.kind", "must be one of uniform, opposite_edges"),
    ("name: x\nspawn: {region: [0, 0, 1, 1]}\n", "spawn.kind", "missing"),
    ("name: x\nspawn: {kind: opposite_edges, depth: 150}\n", "spawn.depth", "deeper than half"),
    (
        """\
        name: x
        agents: 30
        spawn:
          kind: groups
          groups:
            - {count: 10, region: [80, 80, 100, 100], goal_region: [-100, -100, -80, -80]}
            - {count: 10, region: [-100, -100, -80, -80], goal_region: [80, 80, 100, 100]}
        """,
        "spawn.groups",
        "group counts sum to 20 but the world has 30 agents",
    ),
    (
        "name: x\nspawn: {kind: groups, groups: [{region: [0, 0, 10, 10]}]}\n",
        "spawn.groups[0].goal_region",
        "missing",
    ),
    (
        "name: x\nrandom_obstacles: {count: 3, size: [20, 10]}\n",
        "random_obstacles.size",
        "min <= max",
    ),
    (
        "name: x\nrandom_obstacles: {count: 3, size: [10, 300]}\n",
        "random_obstacles.size",
        "longer than the arena side",
    ),
    (
        "name: x\nrandom_obstacles: {count: 3, size: [1, 2], keep_clear: [[0, 0, 200, 1]]}\n",
        "random_obstacles.keep_clear[0]",
        "outside the arena",
    ),
    (
        f"name: x\nrandom_obstacles: {{count: {MAX_RANDOM_OBSTACLES + 1}, size: [1, 2]}}\n",
        "random_obstacles.count",
        f"must be in [0, {MAX_RANDOM_OBSTACLES}]",
    ),
    ("name: x\nrandom_obstacles:\n", "random_obstacles", "must be a mapping, got None"),
    ("agents: 3\n", "name", "missing"),
    ("name: two words\n", "name", "letters, digits"),
    ("- name: x\n", "<top level>", "must be a mapping"),
    ("name: x\nagents: [3\n", "<top level>", "invalid YAML"),
]


@pytest.mark.parametrize(("body", "field", "reason"), BAD_FILES)
def test_bad_files_are_refused_naming_file_field_and_reason(
    tmp_path: Path, body: str, field: str, reason: str
) -> None:
    path = write(tmp_path, body)
    with pytest.raises(ScenarioError) as caught:
        load_scenario(path)
    message = str(caught.value)
    assert message.startswith(f"{path}: {field}: "), message
    assert reason in message, message


def test_inline_data_names_its_source() -> None:
    with pytest.raises(ScenarioError, match=r"^<inline>: arena\.size: must be a number"):
        parse_scenario({"name": "x", "arena": {"size": "big"}})
    with pytest.raises(ScenarioError, match=r"^net: agents: must be an integer"):
        parse_scenario({"name": "x", "agents": None}, source="net")


def test_hostile_inline_data_is_bounded() -> None:
    square = [[0, 0], [1, 0], [1, 1], [0, 1]]
    many = [{"polygon": square} for _ in range(MAX_VERTICES // 4 + 1)]
    with pytest.raises(ScenarioError, match=r"^<inline>: obstacles: must have 0 to 1000 entries"):
        parse_scenario({"name": "x", "obstacles": many})
    ring = [[50 * math.cos(t), 50 * math.sin(t)] for t in np.linspace(0, 6.28, 3000)]
    rings = [{"polygon": ring} for _ in range(4)]
    with pytest.raises(ScenarioError, match=r"obstacles\[3\]\.polygon: .*10000 vertices in all"):
        parse_scenario({"name": "x", "obstacles": rings})
    with pytest.raises(ScenarioError, match="must be finite"):
        parse_scenario({"name": "x", "arena": {"size": 10**400}})
    with pytest.raises(ScenarioError, match=r"spawn\.groups: must have 1 to 100 entries"):
        parse_scenario({"name": "x", "spawn": {"kind": "groups", "groups": [{}] * 101}})
    with pytest.raises(ScenarioError, match=r"^<inline>: 'a+\.\.\.a+': unknown key"):
        parse_scenario({"name": "x", "a" * 10_000: 1})


def test_polygons_are_stored_counter_clockwise() -> None:
    clockwise = [[0, 0], [0, 10], [10, 10], [10, 0], [0, 0]]
    scenario = parse_scenario({"name": "x", "obstacles": [{"polygon": clockwise}]})
    (vertices,) = scenario.fixed_layout().obstacles
    assert vertices.dtype == np.float64 and vertices.shape == (4, 2)
    assert Polygon(vertices).exterior.is_ccw
    (rect,) = parse_scenario({"name": "x", "obstacles": [{"rect": [0, 0, 2, 1]}]}).obstacles
    assert rect == ((0.0, 0.0), (2.0, 0.0), (2.0, 1.0), (0.0, 1.0))


def test_spawner_refuses_more_agents_than_fit_naming_file_and_field() -> None:
    scenario = load_scenario(REPO / "scenarios" / "four_wall.yaml")
    with pytest.raises(ScenarioError) as caught:
        Spawner(scenario, scenario.layout(np.random.default_rng(0), CONFIG), CONFIG, 400)
    message = str(caught.value)
    assert "four_wall.yaml: spawn.groups[0].region: 200 agents cannot fit" in message


def test_with_arena_size_scales_a_uniform_scenario() -> None:
    basic = load_scenario(REPO / "scenarios" / "basic.yaml")
    small = basic.with_arena_size(50)
    assert small.arena_size == 50 and small.arena_rect == (-25, -25, 25, 25)
    assert basic.arena_size == 200
    layout = small.layout(np.random.default_rng(0), CONFIG)
    assert layout.half_size == 25
    starts, goals, _ = Spawner(small, layout, CONFIG, 80).sample(
        np.random.default_rng(1), np.arange(80), np.empty((0, 2))
    )
    for points in (starts, goals):
        assert np.all(np.abs(points) <= 25 - CONFIG.nav_inflation)
    assert np.abs(goals).max() > 20
    with pytest.raises(ScenarioError, match=r"basic\.yaml: spawn\.region: 80 agents cannot fit"):
        basic.with_arena_size(20)
    walls = load_scenario(REPO / "scenarios" / "four_wall.yaml")
    with pytest.raises(ScenarioError, match=r"four_wall\.yaml: obstacles\[0\]: outside the arena"):
        walls.with_arena_size(80)


def test_fixed_layout_holds_the_file_obstacles() -> None:
    walls = load_scenario(REPO / "scenarios" / "four_wall.yaml")
    layout = walls.layout(np.random.default_rng(0), CONFIG)
    assert layout.half_size == 100 and len(layout.obstacles) == 4
    assert all(Polygon(v).exterior.is_ccw for v in layout.obstacles)


def test_random_obstacles_are_drawn_from_the_rng_inside_the_arena() -> None:
    scenario = load_scenario(REPO / "scenarios" / "random_obstacle.yaml")
    spec = scenario.random_obstacles
    assert spec is not None
    first = scenario.layout(np.random.default_rng(7), CONFIG)
    again = scenario.layout(np.random.default_rng(7), CONFIG)
    other = scenario.layout(np.random.default_rng(8), CONFIG)
    assert len(first.obstacles) == spec.count
    assert all(np.array_equal(a, b) for a, b in zip(first.obstacles, again.obstacles, strict=True))
    assert not np.array_equal(first.obstacles[0], other.obstacles[0])
    keep = [box(*r) for r in spec.keep_clear]
    for rect in first.obstacles:
        shape = Polygon(rect)
        assert shape.exterior.is_ccw
        assert np.all(np.abs(rect) <= 100)
        width, height = np.ptp(rect, axis=0)
        assert spec.size[0] <= width <= spec.size[1] and spec.size[0] <= height <= spec.size[1]
        assert all(shape.intersection(k).area == 0 for k in keep)


def test_random_rectangles_never_fill_the_spawn_regions() -> None:
    scenario = parse_scenario(
        {
            "name": "crowded",
            "agents": 40,
            "random_obstacles": {"count": 40, "size": [15, 40]},
            "spawn": {
                "kind": "groups",
                "groups": [
                    {"region": [-30, -30, 0, 0], "goal_region": [0, 0, 30, 30]},
                    {"region": [0, 0, 30, 30], "goal_region": [-30, -30, 0, 0]},
                ],
            },
        }
    )
    for seed in range(10):
        n = 40 if seed < 5 else 110  # a world may ask for more agents than the file
        layout = scenario.layout(np.random.default_rng(seed), CONFIG, agent_count=n)
        assert len(layout.obstacles) == 40
        Spawner(scenario, layout, CONFIG, n).sample(
            np.random.default_rng(seed), np.arange(n), np.empty((0, 2))
        )


def test_random_rectangles_keep_off_the_circle() -> None:
    scenario = parse_scenario(
        {
            "name": "ring",
            "agents": 20,
            "random_obstacles": {"count": 30, "size": [5, 20]},
            "spawn": {"kind": "circle", "radius": 60},
        }
    )
    layout = scenario.layout(np.random.default_rng(3), CONFIG)
    circle = Polygon(
        [(60 * math.cos(t), 60 * math.sin(t)) for t in np.linspace(0, 2 * math.pi, 2000)]
    ).exterior
    assert min(circle.distance(Polygon(v)) for v in layout.obstacles) >= CONFIG.nav_inflation


def test_impossible_random_obstacles_are_refused() -> None:
    scenario = parse_scenario(
        {"name": "x", "agents": 1, "random_obstacles": {"count": 5, "size": [199, 200]}}
    )
    with pytest.raises(ScenarioError, match=r"^<inline>: random_obstacles\.count: placed only 0"):
        scenario.layout(np.random.default_rng(0), CONFIG)


def test_the_documented_example_loads(tmp_path: Path) -> None:
    readme = (REPO / "scenarios" / "README.md").read_text()
    example = readme.split("```yaml\n")[1].split("```")[0]
    scenario = load_scenario(write(tmp_path, example, "corridor.yaml"))
    assert scenario.name == "corridor" and scenario.group_counts(24) == (12, 12)
    layout = scenario.layout(np.random.default_rng(0), CONFIG)
    assert len(layout.obstacles) == 6
    Spawner(scenario, layout, CONFIG, 24).sample(np.random.default_rng(0), np.arange(24), np.empty((0, 2)))
