"""NavMesh: free-space meshing, point location, paper-cost A* + funnel, batched planning."""

from __future__ import annotations

import heapq
import math

import numpy as np
import pytest
import shapely
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st
from swarmnav_server.sim.layout import Layout
from swarmnav_server.sim.navmesh import NavMesh

H = 100.0  # arena half size
D = 1.05  # inflation: agent radius 1 + nav margin 0.05
SETTINGS = settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.filter_too_much])


def rect(x0: float, y0: float, x1: float, y1: float) -> np.ndarray:
    return np.array([[x0, y0], [x1, y0], [x1, y1], [x0, y1]], dtype=np.float64)


def mesh_of(*obstacles: np.ndarray, inflation: float = D) -> NavMesh:
    return NavMesh.build(Layout(H, tuple(obstacles)), inflation)


def wrap(p: np.ndarray, centre: np.ndarray, radius: float, q: np.ndarray) -> float:
    """Shortest length from p to the point q of a disc's circle, hugging the disc."""
    v, w = p - centre, q - centre
    turn = math.acos(np.dot(v, w) / (np.linalg.norm(v) * np.linalg.norm(w)))
    reach = math.acos(radius / np.linalg.norm(v))  # angle p-centre-tangent point
    assert turn > reach, "the path must wrap the disc"
    return math.sqrt(np.dot(v, v) - radius**2) + radius * (turn - reach)


def visibility_length(free: shapely.Geometry, s: np.ndarray, g: np.ndarray) -> float:
    """Brute-force shortest path in the polygonal domain: A* over the visibility graph of its
    vertices (every vertex of a round buffer is a corner a path may bend at), guided by the
    straight-line distance to ``g`` (a consistent heuristic: the first pop of ``g`` is exact)."""
    rings = [
        np.asarray(ring.coords)[:-1]
        for part in shapely.get_parts(free)
        for ring in (part.exterior, *part.interiors)
    ]
    nodes = np.vstack([s, g, *rings])
    region = free.buffer(1e-7)  # segments along the boundary count as inside
    shapely.prepare(region)
    to_goal = np.linalg.norm(nodes - nodes[1], axis=1)
    dist = np.full(len(nodes), np.inf)
    dist[0] = 0.0
    done = np.zeros(len(nodes), dtype=bool)
    heap = [(to_goal[0], 0)]
    while heap:
        u = heapq.heappop(heap)[1]
        if u == 1:
            return float(dist[1])
        if done[u]:
            continue
        done[u] = True
        du = dist[u]
        lines = shapely.linestrings(np.stack([np.broadcast_to(nodes[u], nodes.shape), nodes], 1))
        step = np.linalg.norm(nodes - nodes[u], axis=1)
        better = ~done & (du + step < dist)
        better[better] = shapely.covers(region, lines[better])
        dist[better] = du + step[better]
        for v in np.flatnonzero(better).tolist():
            heapq.heappush(heap, (dist[v] + to_goal[v], v))
    return math.inf


def paper_corridor(mesh: NavMesh, s: np.ndarray, g: np.ndarray) -> list[int]:
    """Reference A* over triangles with the paper's cost (paper §3.3.3), in plain Python."""
    tri = mesh.triangles
    sides: dict[frozenset, list[tuple[int, int]]] = {}
    for t in range(len(tri)):
        for k in range(3):
            sides.setdefault(frozenset((tuple(tri[t, k]), tuple(tri[t, (k + 1) % 3]))), []).append((t, k))
    across = {a: b[0] for pair in sides.values() if len(pair) == 2 for a, b in (pair, pair[::-1])}
    t0, t1 = mesh.locate(np.array([s, g])).tolist()
    cost, entry, parent, closed = {t0: 0.0}, {t0: s}, {t0: -1}, set()
    heap = [(0.0, t0)]
    while heap[0][1] != t1:
        u = heapq.heappop(heap)[1]
        if u in closed:
            continue
        closed.add(u)
        for k in range(3):
            v = across.get((u, k), -1)
            if v < 0 or v in closed:
                continue
            mid = (tri[u, k] + tri[u, (k + 1) % 3]) / 2  # the out-edge of u, in-edge of v
            g_v = cost[u] + math.dist(entry[u], mid)  # u's cost: in-edge midpoint to out-edge's
            h_v = math.dist(tri[v].mean(axis=0), g)  # barycentre to the target
            if v == t1:  # the goal stands in for the goal triangle's out-edge midpoint
                g_v, h_v = g_v + math.dist(mid, g), 0.0
            if g_v < cost.get(v, math.inf):
                cost[v], entry[v], parent[v] = g_v, mid, u
                heapq.heappush(heap, (g_v + h_v, v))
    corridor = [t1]
    while parent[corridor[-1]] >= 0:
        corridor.append(parent[corridor[-1]])
    return corridor[::-1]


def free_points(mesh: NavMesh, raw: list[tuple[float, float]]) -> np.ndarray:
    pts = np.array(raw, dtype=np.float64).reshape(-1, 2)
    return pts[mesh.locate(pts) >= 0]


def polyline_length(path: np.ndarray) -> float:
    return float(np.linalg.norm(np.diff(path, axis=0), axis=1).sum())


rectangles = st.lists(
    st.tuples(st.floats(-80, 80), st.floats(-80, 80), st.floats(1, 40), st.floats(1, 40)).map(
        lambda r: rect(r[0] - r[2] / 2, r[1] - r[3] / 2, r[0] + r[2] / 2, r[1] + r[3] / 2)
    ),
    min_size=1,
    max_size=6,
)
points = st.lists(st.tuples(st.floats(-H, H), st.floats(-H, H)), min_size=12, max_size=12)


@st.composite
def convex_polygons(draw: st.DrawFn) -> list[np.ndarray]:
    """Convex obstacles with corners at any angle, counter-clockwise."""
    shapes = []
    for _ in range(draw(st.integers(1, 6))):
        centre = np.array(draw(st.tuples(st.floats(-80, 80), st.floats(-80, 80))))
        offsets = draw(st.lists(st.tuples(st.floats(-20, 20), st.floats(-20, 20)), min_size=3))
        hull = shapely.convex_hull(shapely.multipoints(centre + np.array(offsets)))
        assume(hull.geom_type == "Polygon" and hull.area > 1)
        shapes.append(np.asarray(shapely.orient_polygons(hull).exterior.coords)[:-1])
    return shapes


@st.composite
def border_walls(draw: st.DrawFn) -> list[np.ndarray]:
    """Walls that each touch the arena border: their free space has no holes."""
    walls = []
    for _ in range(draw(st.integers(1, 5))):
        side = draw(st.integers(0, 3))
        at = draw(st.floats(-80, 80))
        reach = draw(st.floats(10, 150))
        half = draw(st.floats(0.5, 5))
        lo, hi = -H, -H + reach
        box = (at - half, lo, at + half, hi) if side % 2 == 0 else (lo, at - half, hi, at + half)
        wall = rect(*box)
        walls.append(-wall if side >= 2 else wall)  # sides 2, 3: from the opposite border
    return walls


def test_empty_arena_path_is_the_straight_segment() -> None:
    mesh = mesh_of()
    start, goal = np.array([-50.0, -30.0]), np.array([60.0, 40.0])
    path = mesh.find_path(start, goal)
    np.testing.assert_array_equal(path, [start, goal])
    assert mesh.path_length(start, goal) == pytest.approx(math.dist(start, goal), abs=1e-9)
    near = np.array([-50.0, -29.0])
    assert mesh.locate(np.array([start, near])).tolist()[0] >= 0
    np.testing.assert_array_equal(mesh.find_path(start, near), [start, near])


def test_free_space_is_the_arena_shrunk_by_the_inflation() -> None:
    mesh = mesh_of()
    h = H - D
    assert mesh.free_space.equals(shapely.box(-h, -h, h, h))
    a, b, c = mesh.triangles[:, 0], mesh.triangles[:, 1], mesh.triangles[:, 2]
    area = ((b - a)[:, 0] * (c - a)[:, 1] - (b - a)[:, 1] * (c - a)[:, 0]) / 2
    assert (area > 0).all()  # counter-clockwise
    assert area.sum() == pytest.approx((2 * h) ** 2, rel=1e-12)


def test_path_around_the_lower_end_of_a_wall_matches_the_analytic_length() -> None:
    wall = rect(-1, -50, 1, H)  # touches the top border: the only way is below y = -50
    mesh = mesh_of(wall)
    start, goal = np.array([-20.0, 0.0]), np.array([20.0, 0.0])
    path = mesh.find_path(start, goal)
    assert path[:, 1].min() < -50 - D + 0.01

    def around(radius: float) -> float:  # hug both rounded corners, cross the flat bottom
        corner = np.array([-1.0, -50.0])
        return 2 * wrap(start, corner, radius, corner - [0, radius]) + 2.0

    # The polygonal buffer never comes closer than D and stays inside discs of 1.01 D.
    length = mesh.path_length(start, goal)
    assert around(D) - 1e-9 <= length <= around(1.01 * D)
    assert length == pytest.approx(polyline_length(path), rel=1e-12)
    assert around(1.01 * D) / around(D) < 1.0005  # the bound is tight


def test_path_through_a_gap_matches_the_analytic_length() -> None:
    left_wall, right_wall = rect(-H, -1, 10, 1), rect(20, -1, H, 1)  # gap: 10 < x < 20
    mesh = mesh_of(left_wall, right_wall)
    start, goal = np.array([-30.0, -40.0]), np.array([-30.0, 40.0])
    path = mesh.find_path(start, goal)
    crossing = path[np.argmin(np.abs(path[:, 1]))]
    assert 10 + D <= crossing[0] < 20 - D

    def around(radius: float) -> float:  # hug the left wall's two right corners
        corner = np.array([10.0, -1.0])
        return 2 * wrap(start, corner, radius, corner + [radius, 0]) + 2.0

    assert around(D) - 1e-9 <= mesh.path_length(start, goal) <= around(1.01 * D)


def test_enclosed_region_is_unreachable() -> None:
    ring = (
        rect(-20, -20, 20, -18),
        rect(18, -20, 20, 20),
        rect(-20, 18, 20, 20),
        rect(-20, -20, -18, 20),
    )
    mesh = mesh_of(*ring)
    inside, outside = np.array([0.0, 0.0]), np.array([50.0, 50.0])
    labels = mesh.component_of(np.array([inside, outside]))
    assert labels.min() >= 0 and labels[0] != labels[1]
    assert mesh.find_path(inside, outside) is None
    assert mesh.path_length(outside, inside) == math.inf
    assert mesh.path_length(inside, [5.0, -5.0]) == pytest.approx(math.dist(inside, [5, -5]))


def test_a_wall_across_the_arena_splits_it() -> None:
    mesh = mesh_of(rect(-1, -H, 1, H))
    a, b = np.array([-50.0, 0.0]), np.array([50.0, 0.0])
    assert len(set(mesh.component_of(np.array([a, b])).tolist())) == 2
    assert mesh.find_path(a, b) is None
    assert mesh.path_length(a, b) == math.inf


def test_goal_outside_free_space_is_unreachable() -> None:
    mesh = mesh_of(rect(-10, -10, 10, 10))
    start = np.array([-50.0, 0.0])
    for goal in ([0.0, 0.0], [10.5, 0.0], [H - 0.5, 0.0], [300.0, 0.0]):
        assert mesh.find_path(start, goal) is None
        assert mesh.path_length(start, goal) == math.inf
    assert mesh.component_of(np.array([[0.0, 0.0], [300.0, 0.0]])).tolist() == [-1, -1]


@pytest.mark.parametrize("start", [[11.02, 3.0], [0.0, 5.0], [-H + 0.5, -H + 0.5], [-150.0, 0.0]])
def test_start_outside_free_space_snaps_to_the_nearest_free_point(start: list[float]) -> None:
    obstacle = rect(-10, -10, 10, 10)
    mesh = mesh_of(obstacle)
    start = np.array(start)
    goal = np.array([50.0, 50.0])
    assert mesh.locate(start[None])[0] == -1
    path = mesh.find_path(start, goal)
    np.testing.assert_array_equal(path[0], start)
    snapped = path[1]
    assert mesh.locate(snapped[None])[0] >= 0
    assert math.dist(start, snapped) == pytest.approx(
        shapely.distance(mesh.free_space, shapely.Point(start)), abs=1e-9
    )
    rest = mesh.path_length(snapped, goal)
    assert mesh.path_length(start, goal) == pytest.approx(math.dist(start, snapped) + rest)


def test_points_must_be_k_by_2_and_finite() -> None:
    mesh = mesh_of()
    with pytest.raises(ValueError, match="points"):
        mesh.locate(np.zeros(3))
    with pytest.raises(ValueError, match="starts"):
        mesh.plan_paths(np.array([[np.nan, 0.0]]), np.zeros((1, 2)))
    with pytest.raises(ValueError, match="goals"):
        mesh.plan_paths(np.zeros((2, 2)), np.zeros((1, 2)))
    with pytest.raises(ValueError, match="inflation"):
        NavMesh.build(Layout(H), -1.0)


def test_no_free_space_means_nothing_is_reachable() -> None:
    mesh = NavMesh.build(Layout(1.0), 1.05)
    assert mesh.triangle_count == 0
    assert mesh.locate(np.zeros((1, 2))).tolist() == [-1]
    waypoints, offsets, lengths = mesh.plan_paths(np.zeros((1, 2)), np.zeros((1, 2)))
    assert len(waypoints) == 0 and offsets.tolist() == [0, 0] and lengths.tolist() == [math.inf]


@SETTINGS
@given(rectangles | convex_polygons(), st.floats(0.3, 3), points)
def test_every_path_segment_keeps_the_inflation_from_obstacles(obstacles, d, raw) -> None:
    mesh = mesh_of(*obstacles, inflation=d)
    pts = free_points(mesh, raw)
    assume(len(pts) >= 2)
    blocked = shapely.union_all([shapely.Polygon(o) for o in obstacles])
    limit = H - d + 1e-9
    for s, g in zip(pts[:-1], pts[1:], strict=True):
        path = mesh.find_path(s, g)
        if path is None:
            assert len(set(mesh.component_of(np.array([s, g])).tolist())) == 2
            continue
        assert np.abs(path).max() <= limit
        segments = shapely.linestrings(np.stack([path[:-1], path[1:]], axis=1))
        assert shapely.distance(segments, blocked).min() >= d - 1e-6


@SETTINGS
@given(rectangles, points)
def test_paths_are_never_shorter_than_the_true_shortest_path(obstacles, raw) -> None:
    mesh = mesh_of(*obstacles)
    pts = free_points(mesh, raw)
    assume(len(pts) >= 2)
    s, g = pts[0], pts[1]
    length, best = mesh.path_length(s, g), visibility_length(mesh.free_space, s, g)
    assert (length == math.inf) == (best == math.inf)
    if best < math.inf:
        assert length >= math.dist(s, g) - 1e-9
        assert length >= best - 1e-6


@SETTINGS
@given(border_walls(), points)
def test_without_holes_the_path_is_the_true_shortest_path(walls, raw) -> None:
    """Without holes the corridor between two triangles is unique, so the funnel is exact."""
    mesh = mesh_of(*walls)
    assume(all(not part.interiors for part in shapely.get_parts(mesh.free_space)))
    pts = free_points(mesh, raw)
    assume(len(pts) >= 2)
    for s, g in zip(pts[:-1], pts[1:], strict=True):
        best = visibility_length(mesh.free_space, s, g)
        assert mesh.path_length(s, g) == pytest.approx(best, rel=1e-9, abs=1e-9)


def test_paths_follow_the_paper_cost_corridor_on_random_rectangle_maps() -> None:
    """The path is the shortest one through the corridor the paper's A* picks. With holes
    that cost can lead round the wrong side of an obstacle; on random rectangle maps that
    is rare and bounded (measured here: mean excess 1.3 %, 91 % of paths within 1 % of
    the optimum, worst 47 %)."""
    rng = np.random.default_rng(1)
    excess = []
    for _ in range(60):
        obstacles = []
        for _ in range(rng.integers(1, 9)):
            centre, size = rng.uniform(-80, 80, 2), rng.uniform(2, 50, 2)
            obstacles.append(rect(*(centre - size / 2), *(centre + size / 2)))
        mesh = mesh_of(*obstacles)
        pts = free_points(mesh, rng.uniform(-H, H, (400, 2)).tolist())
        for s, g in zip(pts[0:10:2], pts[1:10:2], strict=True):
            best = visibility_length(mesh.free_space, s, g)
            if best == math.inf:
                continue
            length = mesh.path_length(s, g)
            sleeve = shapely.union_all(shapely.polygons(mesh.triangles[paper_corridor(mesh, s, g)]))
            assert length == pytest.approx(visibility_length(sleeve, s, g), rel=1e-9)
            excess.append(length / best - 1)
    excess = np.array(excess)
    assert len(excess) > 250
    assert excess.min() >= -1e-9
    assert excess.mean() < 0.02
    assert (excess < 0.01).mean() > 0.85
    assert excess.max() < 0.6


@SETTINGS
@given(rectangles, st.integers(0, 2**32 - 1))
def test_locate_agrees_with_the_free_space_polygon(obstacles, seed) -> None:
    mesh = mesh_of(*obstacles)
    pts = np.random.default_rng(seed).uniform(-H - 5, H + 5, (300, 2))
    geoms = shapely.points(pts)
    clear = shapely.distance(shapely.boundary(mesh.free_space), geoms) > 1e-6
    tri = mesh.locate(pts)
    inside = shapely.contains(mesh.free_space, geoms)
    np.testing.assert_array_equal((tri >= 0)[clear], inside[clear])
    found = tri >= 0
    assert shapely.intersects(shapely.polygons(mesh.triangles[tri[found]]), geoms[found]).all()


@SETTINGS
@given(rectangles, points)
def test_batched_plans_equal_one_by_one_plans(obstacles, raw) -> None:
    mesh = mesh_of(*obstacles)
    pts = np.array(raw, dtype=np.float64)  # inside, outside and band points alike
    starts, goals = pts[:6], pts[6:]
    waypoints, offsets, lengths = mesh.plan_paths(starts, goals)
    assert offsets[0] == 0 and offsets[-1] == len(waypoints)
    for k, (s, g) in enumerate(zip(starts, goals, strict=True)):
        path, piece = mesh.find_path(s, g), waypoints[offsets[k] : offsets[k + 1]]
        if path is None:
            assert len(piece) == 0 and lengths[k] == math.inf
        else:
            np.testing.assert_array_equal(piece, path)
            assert lengths[k] == mesh.path_length(s, g)
            assert lengths[k] == pytest.approx(polyline_length(path), rel=1e-12, abs=1e-12)
            np.testing.assert_array_equal(path[[0, -1]], [s, g])
