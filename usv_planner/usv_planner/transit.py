"""Shortest transits through free water: a reduced visibility graph on the eroded free space.

Free space (map frame, m) = water − islands − dead zones, eroded by the safety distance, so any
path inside it keeps the boat's centre at least that far from land, islands and dead zones.
A shortest path between two points in a polygonal domain bends only at reflex vertices of the
domain, and only along lines tangent to the boundary there (bitangents). The graph therefore
has as nodes the reflex vertices plus the query points, and as edges the visible segments that
are tangent at every reflex vertex they touch; shortest paths come from scipy's Dijkstra.
"""

from __future__ import annotations

import numpy as np
import shapely
import shapely.ops
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components, dijkstra
from shapely.geometry import MultiPolygon, Point, Polygon
from shapely.geometry.polygon import orient

VISIBILITY_SLACK = 1e-6  # m: a segment along the boundary still counts as inside
_CHUNK = 20_000  # segments per vectorised visibility test
#: At most this many reflex vertices carry the graph: above it (a jagged natural shore has
#: thousands) the graph is built on a copy of the free space shrunk by g and simplified within
#: g/2, g doubling from ``GRAPH_SHRINK_M`` until it has few enough. Its vertices lie inside the
#: free space and every edge is still tested against the true free space, so paths stay safe;
#: they are at most about 2 g longer than the exact shortest paths per bend.
MAX_GRAPH_VERTICES = 300
GRAPH_SHRINK_M = 0.25
#: Graph components of at most this many vertices get their non-tangent visible edges too
#: (``FreeSpace._rejoin``).
REJOIN_MAX = 8


def _polygons(geom) -> list[Polygon]:
    if isinstance(geom, Polygon):
        return [] if geom.is_empty else [geom]
    if isinstance(geom, MultiPolygon):
        return [g for g in geom.geoms if not g.is_empty]
    return [g for g in getattr(geom, "geoms", []) if isinstance(g, Polygon) and not g.is_empty]


def reflex_vertices(poly: Polygon) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Reflex vertices of a polygon (interior on the left of every ring after orienting).

    Returns (vertices (K, 2), previous neighbours (K, 2), next neighbours (K, 2)).
    """
    poly = orient(poly, 1.0)
    out_v, out_p, out_n = [], [], []
    for ring in [poly.exterior, *poly.interiors]:
        pts = np.asarray(ring.coords)[:-1]
        if len(pts) < 3:
            continue
        prev = np.roll(pts, 1, axis=0)
        nxt = np.roll(pts, -1, axis=0)
        cross = (pts[:, 0] - prev[:, 0]) * (nxt[:, 1] - pts[:, 1]) - (pts[:, 1] - prev[:, 1]) * (
            nxt[:, 0] - pts[:, 0]
        )
        mask = cross < -1e-12
        out_v.append(pts[mask])
        out_p.append(prev[mask])
        out_n.append(nxt[mask])
    if not out_v:
        empty = np.empty((0, 2))
        return empty, empty, empty
    return np.concatenate(out_v), np.concatenate(out_p), np.concatenate(out_n)


def _reflex_count(geom) -> int:
    return sum(len(reflex_vertices(p)[0]) for p in _polygons(geom))


def _tangent_at(u: np.ndarray, v: np.ndarray, prev: np.ndarray, nxt: np.ndarray) -> np.ndarray:
    """True where line u->v is tangent at vertex u (both neighbours of u on one side)."""
    d = v - u
    c1 = d[:, 0] * (prev[:, 1] - u[:, 1]) - d[:, 1] * (prev[:, 0] - u[:, 0])
    c2 = d[:, 0] * (nxt[:, 1] - u[:, 1]) - d[:, 1] * (nxt[:, 0] - u[:, 0])
    return c1 * c2 >= -1e-12


class FreeSpace:
    """Shortest collision-free paths in a polygonal free space (map frame, m).

    ``free`` is the already-eroded free space (Polygon or MultiPolygon). ``slack`` (m): the
    segments ``visible`` accepts, and the legs from query points into the graph, may reach
    this far beyond it (the planner's outline tolerance: lanes on a simplified outline); the
    graph's own edges stay inside ``free``.
    """

    def __init__(self, free, slack: float = 0.0, max_vertices: int = MAX_GRAPH_VERTICES) -> None:
        self._max_vertices = max_vertices
        self._paths: dict[bytes, np.ndarray] = {}  # path_between's answers, by their ends
        self._bridge_paths: dict[bytes, np.ndarray | None] = {}  # _bridges' local paths
        self._sight: dict[bytes, np.ndarray] = {}  # _seen_vertices' answers, by the point
        self._local = False  # True for _local_path's spaces (no bridges: no recursion)
        self._slack = slack
        self.polygons = _polygons(free)
        self.geometry = MultiPolygon(self.polygons) if self.polygons else MultiPolygon()
        self._test = self.geometry.buffer(VISIBILITY_SLACK, join_style="mitre")
        shapely.prepare(self._test)
        self._strict = self._test
        self._parts = [p.buffer(VISIBILITY_SLACK, join_style="mitre") for p in self.polygons]
        for part in self._parts:
            shapely.prepare(part)
        parts = [reflex_vertices(p) for p in self._graph_polygons()]
        if parts:
            self.vertices = np.concatenate([p[0] for p in parts])
            self._prev = np.concatenate([p[1] for p in parts])
            self._next = np.concatenate([p[2] for p in parts])
        else:
            self.vertices = self._prev = self._next = np.empty((0, 2))
        self._vv_edges = self._vertex_edges()
        if slack > 0:
            self._test = self.geometry.buffer(slack + VISIBILITY_SLACK, quad_segs=2)
            shapely.prepare(self._test)

    def _graph_polygons(self) -> list[Polygon]:
        """The polygons whose reflex vertices are the graph's nodes (see MAX_GRAPH_VERTICES)."""
        out = []
        for poly in self.polygons:
            shrink = GRAPH_SHRINK_M
            current = poly
            while _reflex_count(current) > self._max_vertices and shrink < 64.0:
                inner = _polygons(poly.buffer(-shrink, join_style="mitre").simplify(0.5 * shrink))
                current = MultiPolygon(inner) if inner else Polygon()
                if current.is_empty:
                    break
                shrink *= 2.0
            out.extend(_polygons(current) if not isinstance(current, Polygon) else [current])
        return [p for p in out if not p.is_empty]

    def component(self, xy: np.ndarray) -> int:
        """Index of the free-space component that covers point xy, or -1."""
        pt = Point(xy)
        for k, part in enumerate(self._parts):  # strict
            if part.covers(pt):
                return k
        return -1

    def path_between(self, a: np.ndarray, b: np.ndarray) -> np.ndarray:
        """A shortest free-space polyline a -> b (m): the straight segment where visible.
        Answers are kept by their ends: the planner asks for the same transits between chain
        ends for every grid variant and start (measured: most of a jagged lake's CPU)."""
        a, b = np.asarray(a, float).reshape(2), np.asarray(b, float).reshape(2)
        key = a.tobytes() + b.tobytes()
        hit = self._paths.get(key)
        if hit is None:
            hit = self._paths[key] = self._path_between(a, b)
        return hit.copy()

    def _path_between(self, a: np.ndarray, b: np.ndarray) -> np.ndarray:
        if bool(self.visible(a[None], b[None])[0]):
            return np.array([a, b])
        paths = self.shortest_paths(np.array([a, b]))
        if np.isfinite(paths.distance[0, 1]):
            return paths.path(0, 1)
        # an end within the slack outside the free space: via its nearest point inside
        a_in, b_in = self.inside_point(a), self.inside_point(b)
        paths = self.shortest_paths(np.array([a_in, b_in]))
        if np.isfinite(paths.distance[0, 1]):
            middle = paths.path(0, 1)
        else:
            middle = self._local_path(a_in, b_in)
        return np.vstack([a[None], middle, b[None]])

    def _local_path(self, a: np.ndarray, b: np.ndarray) -> np.ndarray:
        """A shortest path on the exact free space around a and b (the coarse graph can miss
        a pocket of a jagged shore): boxes growing from twice their distance."""
        span = max(float(np.hypot(*(b - a))), 1.0)
        for grow in (2.0, 6.0, 20.0):
            lo, hi = np.minimum(a, b) - grow * span, np.maximum(a, b) + grow * span
            local = self.geometry.intersection(shapely.box(*lo, *hi))
            space = FreeSpace(local, self._slack, max_vertices=4 * self._max_vertices)
            space._local = True
            paths = space.shortest_paths(np.array([a, b]))
            if np.isfinite(paths.distance[0, 1]):
                return paths.path(0, 1)
        raise ValueError("no collision-free path between two points of the free space")

    def inside_point(self, xy: np.ndarray) -> np.ndarray:
        """xy if the free space covers it, else the nearest point just inside it (m)."""
        xy = np.asarray(xy, float)
        if self.component(xy) >= 0 or not self.polygons:
            return xy
        pt = Point(xy)
        poly = min(self.polygons, key=lambda g: g.distance(pt))
        inner = _polygons(poly.buffer(-1e-4, join_style="mitre"))
        target = min(inner, key=lambda g: g.distance(pt)) if inner else poly
        return np.asarray(shapely.ops.nearest_points(target, pt)[0].coords[0])

    def visible(self, a: np.ndarray, b: np.ndarray) -> np.ndarray:
        """Vectorised: True where segment a[k] -> b[k] lies in the free space (with the
        slack)."""
        a = np.atleast_2d(a)
        b = np.atleast_2d(b)
        out = np.zeros(len(a), dtype=bool)
        for s in range(0, len(a), _CHUNK):
            seg = np.stack([a[s : s + _CHUNK], b[s : s + _CHUNK]], axis=1)
            same = np.all(seg[:, 0] == seg[:, 1], axis=1)
            lines = shapely.linestrings(seg[~same]) if (~same).any() else []
            res = np.ones(len(seg), dtype=bool)
            if len(lines):
                res[~same] = shapely.covers(self._test, lines)
            if same.any():
                res[same] = shapely.covers(self._test, shapely.points(seg[same, 0]))
            out[s : s + _CHUNK] = res
        return out

    def _vertex_edges(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        n = len(self.vertices)
        if n < 2:
            return np.empty(0, int), np.empty(0, int), np.empty(0)
        i, j = np.triu_indices(n, 1)
        u, v = self.vertices[i], self.vertices[j]
        keep = _tangent_at(u, v, self._prev[i], self._next[i]) & _tangent_at(
            v, u, self._prev[j], self._next[j]
        )
        i, j = i[keep], j[keep]
        vis = self.visible(self.vertices[i], self.vertices[j])  # strict: before the slack
        i, j = i[vis], j[vis]
        i, j = self._rejoin(i, j)
        return i, j, np.hypot(*(self.vertices[i] - self.vertices[j]).T)

    def _rejoin(self, i: np.ndarray, j: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Tangent edges (i, j) plus, for every graph component of at most ``REJOIN_MAX``
        vertices, its visible edges to all other vertices, tangent or not: on a shrunk and
        simplified copy of a jagged shore a few vertices (nearly collinear neighbours) pass
        no tangent test to the rest, and a query point that sees only them was cut off from
        the graph (measured: a 258-vertex graph in 3 pieces; every such transit fell back to
        an exact local graph, ~1 s each). Any visible segment is a valid edge."""
        n = len(self.vertices)
        if n < 2:
            return i, j
        graph = coo_matrix((np.ones(len(i)), (i, j)), shape=(n, n))
        count, label = connected_components(graph, directed=False)
        if count == 1:
            return i, j
        size = np.bincount(label)
        lonely = np.flatnonzero(size[label] <= REJOIN_MAX)
        if not len(lonely):
            return i, j
        u = np.repeat(lonely, n)
        v = np.tile(np.arange(n), len(lonely))
        other = label[u] != label[v]
        u, v = u[other], v[other]
        vis = self.visible(self.vertices[u], self.vertices[v])
        return np.concatenate([i, u[vis]]), np.concatenate([j, v[vis]])

    def shortest_paths(self, points: np.ndarray) -> Transits:
        """All-pairs shortest paths between query points (K, 2); see :class:`Transits`."""
        points = np.asarray(points, dtype=float).reshape(-1, 2)
        k, n = len(points), len(self.vertices)
        rows, cols, w = [self._vv_edges[0] + k], [self._vv_edges[1] + k], [self._vv_edges[2]]
        seeing = np.empty(0, int)  # query points that see a vertex
        # Query point -> reflex vertex: tangent at the vertex and visible.
        if n and k:
            seen = [self._seen_vertices(p) for p in points]
            qi = np.repeat(np.arange(k), [len(v) for v in seen])
            vj = np.concatenate(seen)
            seeing = qi
            rows.append(qi)
            cols.append(vj + k)
            w.append(np.hypot(*(points[qi] - self.vertices[vj]).T))
        # Query point -> query point: direct line of sight.
        if k > 1:
            a, b = np.triu_indices(k, 1)
            vis = self.visible(points[a], points[b])
            a, b = a[vis], b[vis]
            rows.append(a)
            cols.append(b)
            w.append(np.hypot(*(points[a] - points[b]).T))
        extra: list = []
        for attempt in range(2):
            rows_a, cols_a, w_a = np.concatenate(rows), np.concatenate(cols), np.concatenate(w)
            # Coincident points: a tiny positive weight keeps the edge in the sparse graph.
            w_a = np.maximum(w_a, 1e-12)
            size = k + n + len(extra)
            graph = coo_matrix((w_a, (rows_a, cols_a)), shape=(size, size)).tocsr()
            dist, pred = dijkstra(
                graph, directed=False, indices=np.arange(k), return_predecessors=True
            )
            # A local space (from _local_path) does not bridge again: that recursed forever.
            if attempt or self._local or np.all(np.isfinite(dist[:, :k])):
                break
            cut_off = np.flatnonzero(~np.all(np.isfinite(dist[:, :k]), axis=1))
            extra, bridged = self._bridges(points, np.setdiff1d(cut_off, seeing), rows, cols, w)
            if not bridged:
                break
        nodes = np.vstack([points, self.vertices, *([np.asarray(extra)] if extra else [])])
        return Transits(points, nodes, dist, pred)

    def _seen_vertices(self, xy: np.ndarray) -> np.ndarray:
        """Indices (ascending) of the graph vertices a query point sees along a line tangent
        at the vertex. Kept by the point: the planner asks for transits between the same
        chain ends for every grid variant and start (measured: most of the visibility tests
        of a jagged lake's plan)."""
        key = np.ascontiguousarray(xy, dtype=float).tobytes()
        hit = self._sight.get(key)
        if hit is None:
            q = np.broadcast_to(np.asarray(xy, float), self.vertices.shape)
            keep = np.flatnonzero(_tangent_at(self.vertices, q, self._prev, self._next))
            vis = self.visible(q[keep], self.vertices[keep])
            hit = self._sight[key] = keep[vis]
        return hit

    def _bridges(self, points: np.ndarray, lonely: np.ndarray, rows, cols, w) -> tuple[list, int]:
        """Query points ``lonely`` that see no graph vertex and miss some other query point
        (a pocket of a jagged shore the coarse graph misses): each is joined to its nearest
        vertex (without vertices: to the nearest other query point) by an exact local
        shortest path (``_local_path``), its inner points extra nodes, its edges appended to
        rows, cols, w. Returns the extra nodes' coordinates and how many points were joined."""
        k, n = len(points), len(self.vertices)
        extra: list[np.ndarray] = []
        bridged = 0
        for q in lonely:
            if n:
                v = int(np.argmin(np.hypot(*(self.vertices - points[q]).T)))
                end, end_id = self.vertices[v], k + v
            else:
                d = np.hypot(*(points - points[q]).T)
                d[q] = np.inf
                if not np.isfinite(d).any():
                    continue
                end_id = int(np.argmin(d))
                end = points[end_id]
            key = points[q].tobytes() + end.tobytes()
            if key not in self._bridge_paths:  # the same pocket point, asked with others
                try:
                    self._bridge_paths[key] = self._local_path(points[q], end)
                except ValueError:
                    self._bridge_paths[key] = None
            poly = self._bridge_paths[key]
            if poly is None:
                continue
            ids = [int(q)]
            for pt in poly[1:-1]:
                ids.append(k + n + len(extra))
                extra.append(pt)
            ids.append(end_id)
            chain = np.asarray([points[q], *poly[1:-1], end])
            rows.append(np.asarray(ids[:-1]))
            cols.append(np.asarray(ids[1:]))
            w.append(np.hypot(*np.diff(chain, axis=0).T))
            bridged += 1
        return extra, bridged


class Transits:
    """Shortest paths between K query points: ``distance[i, j]`` (m, inf if unreachable)."""

    def __init__(self, points, nodes, dist, pred) -> None:
        self.points = points
        self._nodes = nodes
        self._dist = dist
        self._pred = pred
        k = len(points)
        self.distance = dist[:, :k]

    def end_legs(self) -> tuple[np.ndarray, np.ndarray]:
        """Unit directions (K, K, 2) of the first and of the last leg of every path i -> j
        (zero where i == j or j cannot be reached)."""
        k = len(self.points)
        pred = self._pred[:, :k]  # pred[i, j]: the node before j on the way from i
        ok = (pred >= 0) & np.isfinite(self.distance)
        rows = np.broadcast_to(np.arange(k)[:, None], (k, k))
        cols = rows.T
        before_end = np.where(ok, pred, cols)
        after_start = np.where(ok.T, pred.T, rows)  # the graph is undirected
        first = self._nodes[after_start] - self.points[rows]
        last = self.points[cols] - self._nodes[before_end]

        def unit(d: np.ndarray) -> np.ndarray:
            norm = np.hypot(d[..., 0], d[..., 1])[..., None]
            return np.where(norm > 1e-12, d / np.maximum(norm, 1e-12), 0.0)

        return unit(first), unit(last)

    def path(self, i: int, j: int) -> np.ndarray:
        """The polyline (M, 2) from query point i to query point j; raises if unreachable."""
        if not np.isfinite(self.distance[i, j]):
            raise ValueError(f"no collision-free path from point {i} to point {j}")
        idx = [j]
        while idx[-1] != i:
            idx.append(int(self._pred[i, idx[-1]]))
        return self._nodes[idx[::-1]]
