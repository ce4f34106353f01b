"""Navigation mesh of a layout's free space: constrained Delaunay triangles, A*, funnel.

Paper §3.3.3. Free space is the arena shrunk by ``inflation`` minus every obstacle
buffered by ``inflation``; it is cut into triangles by a constrained Delaunay
triangulation. A* runs over triangles with the paper's cost: a triangle costs the
distance from the midpoint of its in-edge to the midpoint of its out-edge (the start
point stands in for the start triangle's in-edge, the goal point for the goal
triangle's out-edge), and its estimate is the distance from its barycentre to the goal.
A funnel pass (string pulling) then turns the corridor of triangles into waypoints.

The query path (``locate``, ``plan_paths``) is compiled with numba over plain arrays.
"""

from __future__ import annotations

import math

import numpy as np
import shapely
from numba import njit

from .layout import Layout

QUAD_SEGS = 8  # segments per quarter circle of the round obstacle buffer
_EPS = 1e-9  # length tolerance of the point-in-triangle and equal-point tests


class NavMesh:
    """Triangulated free space with batched shortest-path queries.

    Attributes:
        triangles: ``(T, 3, 2)`` float64 triangle vertices, counter-clockwise.
        components: ``(T,)`` int64 connected-component label of each triangle.
        free_space: the free space as a shapely (multi)polygon.
    """

    def __init__(self, triangles: np.ndarray, components: np.ndarray, free_space: shapely.Geometry):
        self.triangles = np.ascontiguousarray(triangles, dtype=np.float64).reshape(-1, 3, 2)
        self.components = np.ascontiguousarray(components, dtype=np.int64)
        self.free_space = free_space
        self._neighbours = _neighbours(self.triangles)
        self._boundary = np.flatnonzero(self._neighbours.ravel() < 0).astype(np.int64)
        self._locator = (self.triangles, *_bucket_grid(self.triangles))

    @classmethod
    def build(cls, layout: Layout, inflation: float) -> NavMesh:
        """Mesh the free space of ``layout`` for agents kept ``inflation`` from obstacles.

        The round obstacle buffer is a polygon whose chords cut inside the true offset;
        each obstacle's buffer distance is scaled up until its boundary is nowhere
        closer than ``inflation`` to the obstacle.

        Args:
            layout: arena and obstacles.
            inflation: clearance kept from the border and from every obstacle (>= 0).
        """
        d = float(inflation)
        if not (math.isfinite(d) and d >= 0):
            raise ValueError(f"inflation: must be a finite number >= 0, got {inflation!r}")
        h = layout.half_size - d
        arena = shapely.box(-h, -h, h, h) if h > 0 else shapely.Polygon()
        obstacles = np.array([shapely.Polygon(o) for o in layout.obstacles], dtype=object)
        if d > 0 and len(obstacles):
            buffers = shapely.buffer(obstacles, d, quad_segs=QUAD_SEGS)
            clearance = shapely.distance(shapely.boundary(buffers), obstacles)
            obstacles = shapely.buffer(obstacles, d * d / clearance, quad_segs=QUAD_SEGS)
        free = shapely.difference(arena, shapely.union_all(obstacles))
        parts = [p for p in shapely.get_parts(free) if p.geom_type == "Polygon" and p.area > 0]
        triangles, components = [np.empty((0, 3, 2))], [np.empty(0, dtype=np.int64)]
        for label, part in enumerate(parts):
            cells = shapely.get_parts(shapely.constrained_delaunay_triangles(part))
            tri = shapely.get_coordinates(cells).reshape(-1, 4, 2)[:, :3]
            triangles.append(tri)
            components.append(np.full(len(tri), label, dtype=np.int64))
        tri = np.concatenate(triangles) + 0.0  # + 0.0 turns -0.0 into 0.0 for vertex matching
        (ax, ay), (bx, by), (cx, cy) = tri[:, 0].T, tri[:, 1].T, tri[:, 2].T
        clockwise = (bx - ax) * (cy - ay) - (by - ay) * (cx - ax) < 0
        tri[clockwise] = tri[clockwise][:, [0, 2, 1]]
        return cls(tri, np.concatenate(components), shapely.union_all(parts))

    @property
    def triangle_count(self) -> int:
        """Number of triangles T."""
        return len(self.triangles)

    def locate(self, points: np.ndarray) -> np.ndarray:
        """Triangle index of each ``(k, 2)`` point, ``-1`` outside free space."""
        return _locate_all(_points(points, "points"), self._locator)

    def component_of(self, points: np.ndarray) -> np.ndarray:
        """Connected-component label of each ``(k, 2)`` point, ``-1`` outside free space."""
        tri = self.locate(points)
        return np.where(tri >= 0, self.components[tri], -1)

    def find_path(self, start: np.ndarray, goal: np.ndarray) -> np.ndarray | None:
        """Waypoints ``(M, 2)`` from ``start`` to ``goal``, or None when unreachable.

        A start outside free space is first joined to its nearest point of free space
        (that point is the second waypoint); a goal outside free space is unreachable.
        """
        waypoints, _, lengths = self.plan_paths(np.reshape(start, (1, 2)), np.reshape(goal, (1, 2)))
        return None if math.isinf(lengths[0]) else waypoints

    def path_length(self, start: np.ndarray, goal: np.ndarray) -> float:
        """Length of ``find_path(start, goal)``; ``math.inf`` when unreachable."""
        return float(self.plan_paths(np.reshape(start, (1, 2)), np.reshape(goal, (1, 2)))[2][0])

    @property
    def planner_arrays(self) -> tuple:
        """The arrays compiled callers pass to :func:`plan_compiled` (neighbours,
        components, boundary, locator)."""
        return (self._neighbours, self.components, self._boundary, self._locator)

    def plan_paths(self, starts: np.ndarray, goals: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Plan ``k`` paths at once.

        Args:
            starts: ``(k, 2)`` start points.
            goals: ``(k, 2)`` goal points.

        Returns:
            ``(waypoints, offsets, lengths)``: every path's waypoints concatenated
            ``(M, 2)`` float64, path ``i`` being ``waypoints[offsets[i]:offsets[i + 1]]``
            (empty when unreachable); ``offsets`` int64 ``(k + 1,)``; ``lengths`` float64
            ``(k,)``, ``inf`` when unreachable.
        """
        s, g = _points(starts, "starts"), _points(goals, "goals")
        if len(s) != len(g):
            raise ValueError(f"goals: expected {len(s)} points to match starts, got {len(g)}")
        return _plan(s, g, self._neighbours, self.components, self._boundary, self._locator)


def _points(points: np.ndarray, name: str) -> np.ndarray:
    pts = np.asarray(points, dtype=np.float64)
    if pts.ndim != 2 or pts.shape[1] != 2:
        raise ValueError(f"{name}: expected shape (k, 2), got {pts.shape}")
    return pts


def _neighbours(triangles: np.ndarray) -> np.ndarray:
    """``(T, 3)`` neighbour across edge ``k`` = (vertex k, vertex k+1), ``-1`` on the boundary."""
    t = len(triangles)
    _, vertex = np.unique(triangles.reshape(-1, 2), axis=0, return_inverse=True)
    a = vertex.reshape(t, 3)
    b = np.roll(a, -1, axis=1)
    key = (np.minimum(a, b) * (3 * t) + np.maximum(a, b)).ravel()
    order = np.argsort(key, kind="stable")
    shared = key[order[1:]] == key[order[:-1]]
    i, j = order[:-1][shared], order[1:][shared]
    neighbours = np.full(3 * t, -1, dtype=np.int64)
    neighbours[i], neighbours[j] = j // 3, i // 3
    return neighbours.reshape(t, 3)


def _bucket_grid(triangles: np.ndarray) -> tuple[np.ndarray, float, int, np.ndarray, np.ndarray]:
    """A square grid of about T cells, each listing the triangles that touch it (CSR)."""
    if not len(triangles):
        return np.zeros(2), 1.0, 1, np.zeros(2, dtype=np.int64), np.zeros(0, dtype=np.int64)
    pts = triangles.reshape(-1, 2)
    lo, hi = pts.min(axis=0), pts.max(axis=0)
    n = math.ceil(math.sqrt(len(triangles)))
    cell = max(float((hi - lo).max()) / n, _EPS)
    ix, iy = np.meshgrid(np.arange(n), np.arange(n))
    x0, y0 = lo[0] + ix.ravel() * cell, lo[1] + iy.ravel() * cell
    pad = 1e3 * _EPS  # a point within tolerance of a triangle finds it in its cell
    boxes = shapely.box(x0 - pad, y0 - pad, x0 + cell + pad, y0 + cell + pad)
    cells, tris = shapely.STRtree(shapely.polygons(triangles)).query(boxes, predicate="intersects")
    order = np.argsort(cells, kind="stable")
    start = np.zeros(n * n + 1, dtype=np.int64)
    start[1:] = np.cumsum(np.bincount(cells, minlength=n * n))
    return lo.astype(np.float64), cell, n, start, tris[order].astype(np.int64)


# ---------------------------------------------------------------- compiled query path


@njit(cache=True)
def _in_triangle(tri, t, x, y):
    for k in range(3):
        ax, ay = tri[t, k, 0], tri[t, k, 1]
        ex, ey = tri[t, (k + 1) % 3, 0] - ax, tri[t, (k + 1) % 3, 1] - ay
        if ex * (y - ay) - ey * (x - ax) < -_EPS * math.hypot(ex, ey):
            return False
    return True


@njit(cache=True)
def _locate(x, y, tri, origin, cell, n, cell_start, cell_triangles):
    fx, fy = (x - origin[0]) / cell, (y - origin[1]) / cell
    if not (-1.0 <= fx <= n + 1.0 and -1.0 <= fy <= n + 1.0):
        return -1
    i, j = min(max(int(math.floor(fx)), 0), n - 1), min(max(int(math.floor(fy)), 0), n - 1)
    c = j * n + i
    for s in range(cell_start[c], cell_start[c + 1]):
        if _in_triangle(tri, cell_triangles[s], x, y):
            return cell_triangles[s]
    return -1


@njit(cache=True)
def _locate_all(points, locator):
    if not np.isfinite(points).all():
        raise ValueError("points: must be finite")
    out = np.empty(len(points), dtype=np.int64)
    for p in range(len(points)):
        out[p] = _locate(points[p, 0], points[p, 1], *locator)
    return out


@njit(cache=True)
def _snap(x, y, tri, boundary):
    """Nearest point of free space to (x, y): (triangle, px, py) on a boundary edge."""
    best, bt, bx, by = np.inf, -1, x, y
    for e in boundary:
        t, k = e // 3, e % 3
        ax, ay = tri[t, k, 0], tri[t, k, 1]
        ex, ey = tri[t, (k + 1) % 3, 0] - ax, tri[t, (k + 1) % 3, 1] - ay
        ee = ex * ex + ey * ey
        u = 0.0 if ee == 0.0 else min(max(((x - ax) * ex + (y - ay) * ey) / ee, 0.0), 1.0)
        px, py = ax + u * ex, ay + u * ey
        dd = (px - x) ** 2 + (py - y) ** 2
        if dd < best:
            best, bt, bx, by = dd, t, px, py
    return bt, bx, by


@njit(cache=True)
def _heap_push(keys, nodes, size, key, node):
    i = size
    while i > 0:
        up = (i - 1) // 2
        if keys[up] <= key:
            break
        keys[i], nodes[i] = keys[up], nodes[up]
        i = up
    keys[i], nodes[i] = key, node
    return size + 1


@njit(cache=True)
def _heap_pop(keys, nodes, size):
    """Drop the root (read ``nodes[0]`` first); returns the new size."""
    size -= 1
    key, node = keys[size], nodes[size]
    i = 0
    while True:
        c = 2 * i + 1
        if c >= size:
            break
        if c + 1 < size and keys[c + 1] < keys[c]:
            c += 1
        if keys[c] >= key:
            break
        keys[i], nodes[i] = keys[c], nodes[c]
        i = c
    keys[i], nodes[i] = key, node
    return size


@njit(cache=True)
def _astar(tri, nbr, t0, sx, sy, t1, gx, gy, cost, parent, entry, closed, keys, nodes):
    """Paper-cost A* from triangle t0 (point s) to t1 (point g); fills ``parent``."""
    cost[:] = np.inf
    closed[:] = False
    cost[t0], parent[t0], entry[t0, 0], entry[t0, 1] = 0.0, -1, sx, sy
    # np.int64(0), not 0: numba compiles a callee again for each literal argument (Literal[int](0))
    size = _heap_push(keys, nodes, np.int64(0), 0.0, t0)
    while size > 0:
        u = nodes[0]
        size = _heap_pop(keys, nodes, size)
        if u == t1:
            return True
        if closed[u]:
            continue
        closed[u] = True
        for k in range(3):
            v = nbr[u, k]
            if v < 0 or closed[v]:
                continue
            mx = 0.5 * (tri[u, k, 0] + tri[u, (k + 1) % 3, 0])
            my = 0.5 * (tri[u, k, 1] + tri[u, (k + 1) % 3, 1])
            g = cost[u] + math.hypot(mx - entry[u, 0], my - entry[u, 1])
            if v == t1:
                g += math.hypot(gx - mx, gy - my)
                h = 0.0
            else:
                ox = (tri[v, 0, 0] + tri[v, 1, 0] + tri[v, 2, 0]) / 3.0
                oy = (tri[v, 0, 1] + tri[v, 1, 1] + tri[v, 2, 1]) / 3.0
                h = math.hypot(gx - ox, gy - oy)
            if g < cost[v]:
                cost[v], parent[v], entry[v, 0], entry[v, 1] = g, u, mx, my
                size = _heap_push(keys, nodes, size, g + h, v)
    return False


@njit(cache=True)
def _cross(ax, ay, bx, by, cx, cy):
    """> 0 when c lies left of the ray a -> b."""
    return (bx - ax) * (cy - ay) - (by - ay) * (cx - ax)


@njit(cache=True)
def _append(out, m, x, y):
    if abs(out[m - 1, 0] - x) <= _EPS and abs(out[m - 1, 1] - y) <= _EPS:
        return m
    out[m, 0], out[m, 1] = x, y
    return m + 1


@njit(cache=True)
def _funnel(left, right, n, out, m):
    """Simple stupid funnel over portals 0..n-1 (0 = start, n-1 = goal, both degenerate).

    Appends the corners to ``out`` after ``out[m - 1]`` (the start); returns the new
    point count.
    """
    ax, ay = left[0, 0], left[0, 1]
    lx, ly, rx, ry = ax, ay, ax, ay
    apex_i = left_i = right_i = 0
    i = 1
    while i < n:
        plx, ply, prx, pry = left[i, 0], left[i, 1], right[i, 0], right[i, 1]
        if _cross(ax, ay, rx, ry, prx, pry) >= 0.0:  # the right side does not widen
            same = abs(ax - rx) <= _EPS and abs(ay - ry) <= _EPS
            if same or _cross(ax, ay, lx, ly, prx, pry) < 0.0:
                rx, ry, right_i = prx, pry, i
            else:  # the right side crosses the left: the left vertex is a corner
                ax, ay, apex_i = lx, ly, left_i
                m = _append(out, m, ax, ay)
                lx, ly, rx, ry, left_i, right_i = ax, ay, ax, ay, apex_i, apex_i
                i = apex_i + 1
                continue
        if _cross(ax, ay, lx, ly, plx, ply) <= 0.0:  # the left side does not widen
            same = abs(ax - lx) <= _EPS and abs(ay - ly) <= _EPS
            if same or _cross(ax, ay, rx, ry, plx, ply) > 0.0:
                lx, ly, left_i = plx, ply, i
            else:  # the left side crosses the right: the right vertex is a corner
                if right_i == n - 1:  # that vertex is the goal
                    break
                ax, ay, apex_i = rx, ry, right_i
                m = _append(out, m, ax, ay)
                lx, ly, rx, ry, left_i, right_i = ax, ay, ax, ay, apex_i, apex_i
                i = apex_i + 1
                continue
        i += 1
    return m


@njit(cache=True)
def _plan_one(s, g, nbr, comp, boundary, locator, work, out, m):
    """Append the path from s to g to ``out`` at row m; returns (new row count, length)."""
    tri = locator[0]
    cost, parent, entry, closed, keys, nodes, corridor, left, right = work
    sx, sy, gx, gy = s[0], s[1], g[0], g[1]
    t1 = _locate(gx, gy, *locator)
    if t1 < 0:
        return m, np.inf
    first = m
    out[m, 0], out[m, 1] = sx, sy
    m += 1
    t0 = _locate(sx, sy, *locator)
    if t0 < 0:
        t0, sx, sy = _snap(sx, sy, tri, boundary)
        m = _append(out, m, sx, sy)
    if comp[t0] != comp[t1]:
        return first, np.inf
    if not _astar(tri, nbr, t0, sx, sy, t1, gx, gy, cost, parent, entry, closed, keys, nodes):
        return first, np.inf
    c, t = 0, t1
    while t >= 0:
        corridor[c], t, c = t, parent[t], c + 1
    left[0, 0], left[0, 1], right[0, 0], right[0, 1] = sx, sy, sx, sy
    for q in range(1, c):  # portal from corridor[c - q] into corridor[c - q - 1]
        a, b = corridor[c - q], corridor[c - q - 1]
        e = 0 if nbr[a, 0] == b else (1 if nbr[a, 1] == b else 2)
        right[q, 0], right[q, 1] = tri[a, e, 0], tri[a, e, 1]
        left[q, 0], left[q, 1] = tri[a, (e + 1) % 3, 0], tri[a, (e + 1) % 3, 1]
    left[c, 0], left[c, 1], right[c, 0], right[c, 1] = gx, gy, gx, gy
    m = _funnel(left, right, c + 1, out, m)
    out[m, 0], out[m, 1] = gx, gy
    m += 1
    length = 0.0
    for w in range(first + 1, m):
        length += math.hypot(out[w, 0] - out[w - 1, 0], out[w, 1] - out[w - 1, 1])
    return m, length


@njit(cache=True)
def plan_compiled(starts, goals, planner):
    """`NavMesh.plan_paths` for compiled callers; ``planner`` is `NavMesh.planner_arrays`."""
    nbr, comp, boundary, locator = planner
    return _plan(starts, goals, nbr, comp, boundary, locator)


@njit(cache=True)
def _plan(starts, goals, nbr, comp, boundary, locator):
    if not np.isfinite(starts).all():
        raise ValueError("starts: must be finite")
    if not np.isfinite(goals).all():
        raise ValueError("goals: must be finite")
    k, t_count = len(starts), len(locator[0])
    work = (
        np.empty(t_count),  # cost
        np.empty(t_count, dtype=np.int64),  # parent
        np.empty((t_count, 2)),  # entry point
        np.empty(t_count, dtype=np.bool_),  # closed
        np.empty(3 * t_count + 1),  # heap keys
        np.empty(3 * t_count + 1, dtype=np.int64),  # heap nodes
        np.empty(t_count, dtype=np.int64),  # corridor
        np.empty((t_count + 1, 2)),  # portal left ends
        np.empty((t_count + 1, 2)),  # portal right ends
    )
    out = np.empty((k * (t_count + 3), 2))
    offsets = np.zeros(k + 1, dtype=np.int64)
    lengths = np.empty(k)
    m = np.int64(0)  # as in _astar
    for p in range(k):
        m, lengths[p] = _plan_one(starts[p], goals[p], nbr, comp, boundary, locator, work, out, m)
        offsets[p + 1] = m
    return out[:m].copy(), offsets, lengths
