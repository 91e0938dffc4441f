"""Decomposition of a cleanable region into sweep cells (thesis 2.2-2.3), map frame, metres.

``decompose_region(region, lane_spacing)`` is the pipeline:

1. Clean-up (``clean_polygon``): CCW shell, CW holes; duplicate and (nearly) collinear vertices
   dropped. The boundary moves outward by at most ``CLEAN_RTOL`` x diameter (rounding; the
   safety margin is never eaten) and inward by at most ``SIMPLIFY_FRACTION`` x lane spacing.
2. Holes (``split_holes``): cut to simple polygons along diagonals (two per hole).
3. Keil's minimal convex decomposition of each simple polygon (``keil_decomposition``): exact,
   a dynamic programme over vertex pairs, O(n r^2) pairs x splits for n vertices, r reflex.
   Hertel-Mehlhorn (``_hertel_mehlhorn``) is only a guarded fallback (slivers narrower than
   the tolerance, more than ``KEIL_MAX_VERTICES`` vertices); ``Decomposition.exact`` says so.
4. MSA merging (``usv_planner.merging``), then per cell the sweep angle of least altitude among
   the directions in which it is monotone (for a convex cell: Algorithm 1).

Tolerances: ``ANGLE_TOL`` (sine) decides straight vs reflex and strictness of diagonal cones;
diagonals must clear other vertices and edges by ``CLEAN_RTOL`` x diameter.
"""

from __future__ import annotations

import heapq
import math
from dataclasses import dataclass

import numpy as np
import shapely
from shapely.geometry import LineString, MultiLineString, MultiPolygon, Polygon
from shapely.geometry.polygon import orient
from shapely.ops import split

from usv_planner.merging import cell_cost, merge_adjacent_cells, merge_pieces
from usv_planner.sweep import exterior_xy, min_altitude_direction

CLEAN_RTOL = 1e-9
"""Clean-up tolerance relative to the region's diameter: vertices closer than this to their
neighbour, or to the line through their two neighbours, are dropped."""


@dataclass(frozen=True)
class Cell:
    """One sweep cell (map frame): convex, or a sweep-monotone merge of convex pieces.

    ``sweep_angle``: lane direction (rad, [0, pi), from +x CCW); ``altitude``: the cell's
    extent perpendicular to the lanes (m).
    """

    polygon: Polygon
    sweep_angle: float
    altitude: float


def _segment_distance(p: np.ndarray, a: np.ndarray, c: np.ndarray) -> np.ndarray:
    """Distances (m) of points ``p`` (K, 2) to the segment a-c."""
    ac = c - a
    den = float(ac @ ac)
    t = np.zeros(len(p)) if den == 0.0 else np.clip((p - a) @ ac / den, 0.0, 1.0)
    q = a + t[:, None] * ac
    return np.hypot(p[:, 0] - q[:, 0], p[:, 1] - q[:, 1])


def _clean_ring(xy: np.ndarray, tol: float, inward_tol: float | None = None) -> np.ndarray:
    """Drop duplicate and (nearly) collinear vertices of a closed ring (interior on its left).

    A vertex goes when the ring without it stays within ``tol`` (m) of the original (Hausdorff,
    counting every vertex dropped nearby so far). ``inward_tol`` (m, >= tol) is a looser bound
    for removals that only shrink the region (every original point concerned lies outside the
    new edge, as when cutting a convex corner), so the cleaned region never extends more than
    ``tol`` beyond the original and lies within ``inward_tol`` of it. Least-deviating vertices
    go first (a heap with lazy updates: O(n log n)); at least three are kept.
    """
    inward_tol = tol if inward_tol is None else max(tol, inward_tol)
    n = len(xy)
    pts = np.asarray(xy, dtype=float)
    prev = [(i - 1) % n for i in range(n)]
    nxt = [(i + 1) % n for i in range(n)]
    alive = [True] * n
    dropped: list[list[int]] = [[] for _ in range(n)]  # dropped[i]: originals between i, nxt[i]
    version = [0] * n

    def deviation(i: int) -> float:
        a, c = pts[prev[i]], pts[nxt[i]]
        cloud = pts[[i, *dropped[prev[i]], *dropped[i]]]
        dev = float(_segment_distance(cloud, a, c).max())
        if dev <= tol:
            return dev
        if dev > inward_tol:
            return math.inf
        ac = c - a
        length = math.hypot(ac[0], ac[1])
        if length == 0.0:
            return math.inf
        # Largest offset of the original points to the left of (inside) the new edge a -> c.
        outward = float((ac[0] * (cloud[:, 1] - a[1]) - ac[1] * (cloud[:, 0] - a[0])).max())
        return dev if outward / length <= tol else math.inf

    heap = [(deviation(i), i, 0) for i in range(n)]
    heapq.heapify(heap)
    count = n
    while heap and count > 3:
        dev, i, ver = heapq.heappop(heap)
        if not alive[i] or ver != version[i]:
            continue
        if dev == math.inf:
            break
        p, q = prev[i], nxt[i]
        dropped[p] = [*dropped[p], i, *dropped[i]]
        alive[i] = False
        nxt[p], prev[q] = q, p
        count -= 1
        for j in (p, q):
            version[j] += 1
            heapq.heappush(heap, (deviation(j), j, version[j]))
    start = next(i for i in range(n) if alive[i])
    order, i = [start], nxt[start]
    while i != start:
        order.append(i)
        i = nxt[i]
    return pts[order]


def clean_polygon(
    polygon: Polygon, tol: float | None = None, inward_tol: float | None = None
) -> Polygon:
    """The polygon with CCW shell, CW holes, and no duplicate or collinear vertices.

    ``tol`` (m, default ``CLEAN_RTOL`` x diameter): how far the boundary may move in any
    direction; ``inward_tol`` (m, default ``tol``): how far it may move into the region
    (see ``_clean_ring``). The area changes by at most ``inward_tol`` x perimeter / 2.
    """
    if tol is None:
        span = np.ptp(exterior_xy(polygon), axis=0)
        tol = CLEAN_RTOL * float(np.hypot(span[0], span[1]))
    polygon = orient(polygon, sign=1.0)
    shell = _clean_ring(exterior_xy(polygon), tol, inward_tol)
    holes = []
    for ring in polygon.interiors:
        h = np.asarray(ring.coords, dtype=float)[:-1, :2]
        holes.append(_clean_ring(h, tol, inward_tol))
    return orient(Polygon(shell, holes), sign=1.0)


def _hertel_mehlhorn(polygon: Polygon) -> list[Polygon]:
    """Convex pieces by Hertel-Mehlhorn: a constrained Delaunay triangulation, then one pass
    removing every diagonal whose two endpoints stay convex in the union (removal only widens
    angles, so a diagonal kept once stays needed). At most 4x the minimum piece count; handles
    holes. The guarded fallback of the exact programme."""
    tris = shapely.constrained_delaunay_triangles(polygon).geoms
    index: dict[tuple[float, float], int] = {}
    pieces: list[list[int] | None] = []
    for t in tris:
        xy = exterior_xy(orient(t, sign=1.0))
        pieces.append([index.setdefault((float(x), float(y)), len(index)) for x, y in xy])
    coords = np.zeros((len(index), 2))
    for (x, y), i in index.items():
        coords[i] = (x, y)

    def convex_at(prev: int, at: int, nxt: int) -> bool:
        a, b, c = coords[prev], coords[at], coords[nxt]
        u, v = b - a, c - b
        den = math.hypot(*u) * math.hypot(*v)
        return den == 0.0 or (u[0] * v[1] - u[1] * v[0]) / den >= -ANGLE_TOL

    owner: dict[tuple[int, int], int] = {}
    for pi, cyc in enumerate(pieces):
        for k in range(len(cyc)):
            owner[(cyc[k], cyc[(k + 1) % len(cyc)])] = pi
    for u, v in [e for e in owner if e[0] < e[1] and (e[1], e[0]) in owner]:
        pa, pb = owner[(u, v)], owner[(v, u)]
        if pa == pb:
            continue
        a, b = pieces[pa], pieces[pb]
        ia, ib = a.index(u), b.index(v)
        # a: ... u v ...; b: ... v u ...; merged: a from v round to u, then b between u and v.
        ring_a = a[ia + 1 :] + a[: ia + 1]  # starts at v, ends at u
        ring_b = b[ib + 1 :] + b[: ib + 1]  # starts at u, ends at v
        merged = ring_a + ring_b[1:-1]
        m = len(merged)
        iu, iv = merged.index(u), merged.index(v)
        if convex_at(merged[iu - 1], u, merged[(iu + 1) % m]) and convex_at(
            merged[iv - 1], v, merged[(iv + 1) % m]
        ):
            pieces[pa], pieces[pb] = merged, None
            del owner[(u, v)], owner[(v, u)]
            for k in range(m):
                owner[(merged[k], merged[(k + 1) % m])] = pa
    return [Polygon(coords[c]) for c in pieces if c is not None]


# --------------------------------------------------------------------------------------------
# Reflex vertices and diagonals
# --------------------------------------------------------------------------------------------


ANGLE_TOL = 1e-9
"""Sine of an angle below which a turn counts as straight (collinear within rounding)."""


def _turn_sines(xy: np.ndarray) -> np.ndarray:
    """sin of the turn at each vertex of a closed ring (>0 left turn, <0 right turn)."""
    e_in = xy - np.roll(xy, 1, axis=0)
    e_out = np.roll(xy, -1, axis=0) - xy
    cross = e_in[:, 0] * e_out[:, 1] - e_in[:, 1] * e_out[:, 0]
    norm = np.hypot(e_in[:, 0], e_in[:, 1]) * np.hypot(e_out[:, 0], e_out[:, 1])
    return cross / np.where(norm > 0.0, norm, 1.0)


def reflex_mask(xy: np.ndarray) -> np.ndarray:
    """Reflex vertices (interior angle > pi) of a ring whose interior is on its left.

    That is a CCW shell, or a CW hole (a convex corner of an island is reflex for the region
    around it). Turns whose sine is within ``ANGLE_TOL`` of 0 count as straight, not reflex.
    """
    return _turn_sines(np.asarray(xy, dtype=float)) < -ANGLE_TOL


def _signs(d: np.ndarray, tol: float) -> np.ndarray:
    return np.where(np.abs(d) <= tol, 0.0, np.sign(d))


def diagonal_matrix(xy: np.ndarray, reflex: np.ndarray, tol: float) -> np.ndarray:
    """valid[i, j]: segment ij is a diagonal of the simple CCW polygon ``xy`` with a reflex end.

    A diagonal runs strictly inside the polygon: it leaves both ends inside their interior
    angles (by more than ``ANGLE_TOL``) and passes no other vertex or edge closer than ``tol``
    (m). Only diagonals with a reflex endpoint are needed: in a minimal convex decomposition a
    diagonal between two convex vertices could be removed (the union stays convex).
    Vectorised over candidate ends and edges: O(r n^2) work for r reflex vertices.
    """
    xy = np.asarray(xy, dtype=float)
    n = len(xy)
    valid = np.zeros((n, n), dtype=bool)
    prv, nxt = np.roll(xy, 1, axis=0), np.roll(xy, -1, axis=0)
    u_all, w_all = nxt - xy, prv - xy  # outgoing edge, reversed incoming edge at each vertex
    lu, lw = np.hypot(*u_all.T), np.hypot(*w_all.T)
    ea, eb = xy, nxt  # edge k runs from vertex k to k + 1
    ed = eb - ea
    le = np.hypot(*ed.T)
    idx = np.arange(n)
    for i in np.flatnonzero(reflex):
        p = xy[i]
        d = xy - p
        length = np.hypot(*d.T)
        length[i] = 1.0
        # Cone at i (reflex): inside unless within the closed exterior angle.
        c1 = (u_all[i, 0] * d[:, 1] - u_all[i, 1] * d[:, 0]) / (lu[i] * length)
        c2 = (d[:, 0] * w_all[i, 1] - d[:, 1] * w_all[i, 0]) / (lw[i] * length)
        ok = (c1 > ANGLE_TOL) | (c2 > ANGLE_TOL)
        # Cone at j, direction j -> i = -d.
        e1 = (u_all[:, 0] * -d[:, 1] - u_all[:, 1] * -d[:, 0]) / (lu * length)
        e2 = (-d[:, 0] * w_all[:, 1] + d[:, 1] * w_all[:, 0]) / (lw * length)
        in_j = np.where(
            reflex, (e1 > ANGLE_TOL) | (e2 > ANGLE_TOL), (e1 > ANGLE_TOL) & (e2 > ANGLE_TOL)
        )
        ok &= in_j
        ok[[i, (i - 1) % n, (i + 1) % n]] = False
        js = np.flatnonzero(ok)
        if len(js) == 0:
            continue
        dj = d[js]  # (m, 2) diagonal vectors
        lj = length[js][:, None]
        ap = ea - p  # (n, 2)
        bp = eb - p
        s1 = _signs((dj[:, :1] * ap[None, :, 1] - dj[:, 1:] * ap[None, :, 0]) / lj, tol)
        s2 = _signs((dj[:, :1] * bp[None, :, 1] - dj[:, 1:] * bp[None, :, 0]) / lj, tol)
        s3 = _signs((ed[:, 0] * -ap[:, 1] + ed[:, 1] * ap[:, 0]) / le, tol)[None, :]
        qa = xy[js][:, None, :] - ea[None, :, :]
        s4 = _signs((ed[None, :, 0] * qa[:, :, 1] - ed[None, :, 1] * qa[:, :, 0]) / le, tol)
        hit = (s1 * s2 <= 0) & (s3 * s4 <= 0)
        collinear = (s1 == 0) & (s2 == 0)
        if collinear.any():
            ta = (dj[:, :1] * ap[None, :, 0] + dj[:, 1:] * ap[None, :, 1]) / lj
            tb = (dj[:, :1] * bp[None, :, 0] + dj[:, 1:] * bp[None, :, 1]) / lj
            overlap = (np.maximum(ta, tb) >= -tol) & (np.minimum(ta, tb) <= lj + tol)
            hit = np.where(collinear, overlap, hit)
        incident = (
            (idx[None, :] == i)
            | (idx[None, :] == (i - 1) % n)
            | (idx[None, :] == js[:, None])
            | (idx[None, :] == ((js - 1) % n)[:, None])
        )
        good = ~np.any(hit & ~incident, axis=1)
        valid[i, js[good]] = True
        valid[js[good], i] = True
    return valid


# --------------------------------------------------------------------------------------------
# Keil's minimal convex decomposition (dynamic programme over vertex pairs)
# --------------------------------------------------------------------------------------------

KEIL_MAX_VERTICES = 400
"""Above this many vertices (after clean-up) a non-convex simple polygon is decomposed by
Hertel-Mehlhorn (at most 4x the minimum) instead of the exact programme, to bound planning
time (measured here on shallow stars, the worst case seen: n = 200 in 0.4 s, 400 in 2.6 s,
600 in 8.5 s)."""


def _ccw_angle(ux: float, uy: float, vx: float, vy: float) -> float:
    """Counter-clockwise angle (rad, [0, 2 pi)) from vector u to vector v."""
    a = math.atan2(ux * vy - uy * vx, ux * vx + uy * vy)
    return a + 2.0 * math.pi if a < 0.0 else a


def _collinear_chains(
    xy: np.ndarray, reflex: np.ndarray, member: np.ndarray
) -> dict[int, list[tuple[tuple[int, int], tuple[int, ...]]]]:
    """For each reflex apex, the segments from it through >= 1 collinear vertex to a vertex k.

    Such a segment is no proper diagonal (it touches vertices), but it can be the side of a
    convex piece, subdivided by those vertices, e.g. the common base of a comb's teeth. Returns
    apex -> [((lo, hi), chain)] with chain = the vertex indices along the segment in increasing
    index order, every consecutive pair a polygon edge or a table diagonal (``member``).
    """
    n = len(xy)
    out: dict[int, list[tuple[tuple[int, int], tuple[int, ...]]]] = {}
    for a in np.flatnonzero(reflex).tolist():
        d = xy - xy[a]
        dist = np.hypot(d[:, 0], d[:, 1])
        ang = np.arctan2(d[:, 1], d[:, 0])
        others = np.array([v for v in range(n) if v != a])
        srt = others[np.argsort(ang[others], kind="stable")]
        groups: list[list[int]] = []
        for v in srt.tolist():
            if groups and abs(ang[v] - ang[groups[-1][-1]]) <= ANGLE_TOL:
                groups[-1].append(v)
            else:
                groups.append([v])
        if (
            len(groups) > 1
            and abs(ang[groups[0][0]] + 2 * math.pi - ang[groups[-1][-1]]) <= ANGLE_TOL
        ):
            groups[0] = groups.pop() + groups[0]
        for g in groups:
            if len(g) < 2:
                continue
            ray = sorted(g, key=lambda v: dist[v])
            for forward in (True, False):
                chain = [a]
                for v in ray:
                    if (v > chain[-1]) != forward:
                        break
                    lo, hi = min(chain[-1], v), max(chain[-1], v)
                    if not member[lo, hi]:
                        break
                    chain.append(v)
                    if len(chain) >= 3:
                        c = tuple(chain) if forward else tuple(reversed(chain))
                        out.setdefault(a, []).append(((c[0], c[-1]), c))
    return out


def keil_decomposition(xy: np.ndarray, tol: float, start: int = 0) -> list[list[int]]:
    """Minimum-size convex decomposition of the simple CCW polygon ``xy`` (K, 2) by diagonals.

    Returns the pieces as lists of vertex indices (each in CCW order). Exact: the piece count is
    the minimum over all decompositions whose cuts are diagonals (no Steiner points). ``start``
    picks the reflex vertex the programme is rooted at; different roots break ties between
    minimal decompositions differently.

    The programme (after Keil 1985; Keil & Snoeyink 2002). Vertices are renumbered so that 0 is
    reflex. For a diagonal (i, j), i < j, with a reflex end, P(i, j) is the sub-polygon
    i, i+1, ..., j closed by the diagonal; f(i, j) its minimum piece count. In a decomposition
    the piece Q containing ij has vertices i = q0 < q1 < ... < qm = j. If i is reflex, let
    k = q(m-1): Q is the triangle ikj (cost 1 + f(i,k) + f(k,j)), or the piece of ik in a
    decomposition of P(i, k) extended by j (cost f(i,k) + f(k,j)). If only j is reflex the
    mirror image peels k = q1 off the i end. A non-optimal decomposition of P(i, k) never helps
    (it costs at least the triangle option), so each pair keeps, over its *optimal*
    decompositions, the Pareto set of "narrowest" ij-pieces: the pairs (q1, q(m-1)) with
    non-dominated interior angles at i and at j (a narrower piece can be extended whenever a
    wider one can). Only diagonals with a reflex end enter (see ``diagonal_matrix``), so there
    are O(n r) pairs with O(n) split vertices each.
    """
    xy = np.asarray(xy, dtype=float)
    n = len(xy)
    reflex = reflex_mask(xy)
    if not reflex.any():
        return [list(range(n))]
    reflex_ids = np.flatnonzero(reflex)
    shift = int(reflex_ids[start % len(reflex_ids)])
    rxy = np.roll(xy, -shift, axis=0)
    rref = np.roll(reflex, -shift)
    diag = diagonal_matrix(rxy, rref, tol)
    member = np.triu(diag, 2)  # pairs (i, j), i < j, that are table entries
    member[np.arange(n - 1), np.arange(1, n)] = True  # polygon edges (f = 0, no piece)
    member[0, n - 1] = True  # the root: P(0, n-1) is the whole polygon
    pts = [(float(x), float(y)) for x, y in rxy]

    def orient_ok(a: int, b: int, c: int, strict: bool) -> bool:
        ax, ay = pts[a]
        bx, by = pts[b]
        cx, cy = pts[c]
        ux, uy, vx, vy = bx - ax, by - ay, cx - bx, cy - by
        s = (ux * vy - uy * vx) / (math.hypot(ux, uy) * math.hypot(vx, vy))
        return s > ANGLE_TOL if strict else s >= -ANGLE_TOL

    chains = _collinear_chains(rxy, rref, member)

    f: dict[tuple[int, int], int] = {}
    # pareto[(i, j)]: list of (angle_i, angle_j, a, b, back); a / b = neighbours of i / j in the
    # ij-piece; back = ("tri", k) | ("ext", k, idx into pareto[(i, k)]) | ("extl", k, idx)
    # | ("ctri", k, chain): a triangle whose side from the reflex apex to k passes through the
    # collinear vertices ``chain`` (the chord itself is then no proper diagonal).
    pareto: dict[tuple[int, int], list[tuple[float, float, int, int, tuple]]] = {}
    ii, jj = np.nonzero(member)
    order = np.argsort(jj - ii, kind="stable")
    for i, j in zip(ii[order].tolist(), jj[order].tolist(), strict=True):
        if j == i + 1:
            f[(i, j)] = 0
            continue
        peel_j = bool(rref[i])
        best = None
        cands: list[tuple[int, int, tuple]] = []

        def offer(cost: int, cand: tuple[int, int, tuple]) -> None:
            nonlocal best, cands
            if best is None or cost < best:
                best, cands = cost, [cand]
            elif cost == best:
                cands.append(cand)

        ks = np.flatnonzero(member[i, i + 1 : j] & member[i + 1 : j, j]) + i + 1
        for k in ks.tolist():
            if not orient_ok(i, k, j, strict=True):
                continue
            base = f[(i, k)] + f[(k, j)]
            if best is not None and base > best:
                continue
            extended = False
            if peel_j:
                for q, (_, _, a, b, _) in enumerate(pareto.get((i, k), ())):
                    if orient_ok(j, i, a, False) and orient_ok(b, k, j, False):
                        offer(base, (a, k, ("ext", k, q)))
                        extended = True
            else:
                for q, (_, _, a, b, _) in enumerate(pareto.get((k, j), ())):
                    if orient_ok(i, k, a, False) and orient_ok(b, j, i, False):
                        offer(base, (k, b, ("extl", k, q)))
                        extended = True
            if not extended:
                offer(base + 1, (k, k, ("tri", k)))
        # Triangles with a subdivided side from the reflex apex (collinear vertices on it).
        for key, chain in chains.get(i if peel_j else j, ()):
            k = key[1] if peel_j else key[0]
            if not i < k < j or not orient_ok(i, k, j, strict=True):
                continue
            if peel_j and not member[k, j] or not peel_j and not member[i, k]:
                continue
            links = [(chain[t], chain[t + 1]) for t in range(len(chain) - 1)]
            if any(link not in f for link in links):
                continue  # a link of the side holds no convex piece (see below)
            side = sum(f[link] for link in links)
            if peel_j:
                offer(1 + side + f[(k, j)], (chain[1], k, ("ctri", k, chain)))
            else:
                offer(1 + side + f[(i, k)], (k, chain[-2], ("ctri", k, chain)))
        if best is None:
            # No convex piece can hold ij: a near-degenerate chord the tolerance let through
            # (it cannot happen for a proper diagonal). Out of the table, so no longer pair
            # splits at it; if the root is lost this way the caller falls back (RuntimeError).
            member[i, j] = False
            continue
        f[(i, j)] = best
        xi, yi = pts[i]
        xj, yj = pts[j]
        scored = []
        for a, b, back in cands:
            ang_i = _ccw_angle(pts[a][0] - xi, pts[a][1] - yi, xj - xi, yj - yi)
            ang_j = _ccw_angle(xi - xj, yi - yj, pts[b][0] - xj, pts[b][1] - yj)
            scored.append((ang_i, ang_j, a, b, back))
        scored.sort(key=lambda s: (s[0], s[1]))
        front = []
        lowest_j = math.inf
        for s in scored:
            if s[1] < lowest_j - 1e-12:
                front.append(s)
                lowest_j = s[1]
        pareto[(i, j)] = front
    if (0, n - 1) not in f:
        raise RuntimeError("Keil programme found no decomposition (invalid polygon?)")

    def build(i: int, j: int, q: int, closed: list[list[int]]) -> list[int]:
        """The ij-piece (vertex list i..j) of Pareto choice q; other pieces go to ``closed``."""
        back = pareto[(i, j)][q][4]
        k = back[1]
        if back[0] == "tri":
            close_sub(i, k, closed)
            close_sub(k, j, closed)
            return [i, k, j]
        if back[0] == "ctri":
            chain = back[2]
            for t in range(len(chain) - 1):
                close_sub(chain[t], chain[t + 1], closed)
            if chain[0] == i:
                close_sub(k, j, closed)
                return list(chain) + [j]
            close_sub(i, k, closed)
            return [i] + list(chain)
        if back[0] == "ext":
            piece = build(i, k, back[2], closed)
            close_sub(k, j, closed)
            return piece + [j]
        close_sub(i, k, closed)
        return [i] + build(k, j, back[2], closed)

    def close_sub(a: int, b: int, closed: list[list[int]]) -> None:
        if b > a + 1:
            closed.append(build(a, b, 0, closed))

    pieces: list[list[int]] = []
    pieces.append(build(0, n - 1, 0, pieces))
    return [[(v + shift) % n for v in piece] for piece in pieces]


# --------------------------------------------------------------------------------------------
# Holes: reduction to simple polygons
# --------------------------------------------------------------------------------------------

_CUT_PATTERN = "1FFF0F212"  # DE-9IM: segment inside the polygon, touching its boundary at the ends


def _ring_vertices(polygon: Polygon) -> list[np.ndarray]:
    return [exterior_xy(polygon)] + [
        np.asarray(r.coords, float)[:-1, :2] for r in polygon.interiors
    ]


def _pick_cut(
    polygon: Polygon,
    starts: np.ndarray,
    targets: np.ndarray,
    target_reflex: np.ndarray,
    avoid: LineString | None,
) -> tuple[int, int] | None:
    """Shortest valid cut from one of ``starts`` to one of ``targets`` (reflex targets favoured).

    A cut is valid when it runs inside the polygon touching its boundary only at its ends and
    (if given) does not meet ``avoid`` except at a shared end. Returns (start, target) indices.
    """
    d = np.hypot(starts[:, None, 0] - targets[None, :, 0], starts[:, None, 1] - targets[None, :, 1])
    score = d * np.where(target_reflex, 0.5, 1.0)[None, :]
    flat = np.argsort(score, axis=None, kind="stable")
    for lo in range(0, len(flat), 64):
        batch = flat[lo : lo + 64]
        si, ti = np.unravel_index(batch, score.shape)
        segs = shapely.linestrings(np.stack([starts[si], targets[ti]], axis=1))
        ok = shapely.relate_pattern(segs, polygon, _CUT_PATTERN)
        for t in np.flatnonzero(ok):
            seg = segs[t]
            if avoid is not None:
                meet = seg.intersection(avoid)
                if not meet.is_empty and not (
                    meet.geom_type == "Point" and np.allclose(meet.coords[0], targets[ti[t]])
                ):
                    continue
            return int(si[t]), int(ti[t])
    return None


def split_holes(polygon: Polygon, opposite: bool = True) -> list[Polygon]:
    """Reduce a polygon with holes to simple polygons by cutting along diagonals.

    Reduction (documented choice; minimum convex partition with holes is NP-hard, Lingas 1982):
    repeatedly take the first hole H and cut the polygon along two non-crossing diagonals from
    two different reflex vertices of H (convex corners of the hole) to the same other ring
    (the shell or another hole), each the shortest such cut that is valid, preferring reflex
    targets (a cut between two reflex vertices resolves both). Two cuts to the shell split the
    polygon in two; two cuts to another hole split off the strip between them and join the two
    holes. Either way the number of holes drops by one, so this ends after at most 2h cuts.
    The second cut starts from a reflex vertex of H on the far side of H from the first one
    (``opposite``: direction from H's centroid at least 120 degrees away, relaxed to 90 and then
    to any if blocked) or merely a quarter of H's ring away (``opposite=False``); which works
    better depends on the region, so ``decompose_region`` tries both.
    The cuts are fixed diagonals of the final decomposition: each simple part is then
    decomposed exactly (Keil), so the piece count is minimal *given the cuts*, not overall.
    """
    out: list[Polygon] = []
    todo = [orient(polygon, sign=1.0)]
    while todo:
        p = todo.pop()
        if len(p.interiors) == 0:
            out.append(p)
            continue
        rings = _ring_vertices(p)
        hole = rings[1]
        h_reflex = np.flatnonzero(reflex_mask(hole))
        others = [0] + list(range(2, len(rings)))
        parts = None
        for target in sorted(
            others,
            key=lambda r: p.interiors[0].distance(p.exterior if r == 0 else p.interiors[r - 1]),
        ):
            t_xy = rings[target]
            t_ref = reflex_mask(t_xy)
            first = _pick_cut(p, hole[h_reflex], t_xy, t_ref, None)
            if first is None:
                continue
            a = h_reflex[first[0]]
            cut1 = LineString([hole[a], t_xy[first[1]]])
            # The second cut leaves the hole on its far side (seen from its centroid), so the
            # two parts each wrap half of it: the widest opening first, narrower if blocked.
            centre = hole.mean(axis=0)
            da = hole[a] - centre
            db = hole[h_reflex] - centre
            cosine = (db @ da) / (np.hypot(*db.T) * math.hypot(*da) + 1e-300)
            if opposite:
                choices = [cosine <= limit for limit in (-0.5, 0.0, 0.999)]
            else:
                gap = np.minimum((h_reflex - a) % len(hole), (a - h_reflex) % len(hole))
                choices = [gap >= max(1, min(len(hole) // 4, int(gap.max())))]
            second = None
            for choice in choices:
                far = h_reflex[choice & (h_reflex != a)]
                if len(far):
                    second = _pick_cut(p, hole[far], t_xy, t_ref, cut1)
                if second is not None:
                    break
            if second is None:
                continue
            cut2 = LineString([hole[far[second[0]]], t_xy[second[1]]])
            pieces = [g for g in split(p, MultiLineString([cut1, cut2])).geoms if g.area > 0]
            if len(pieces) >= 2 and abs(sum(g.area for g in pieces) - p.area) <= 1e-9 * p.area:
                parts = pieces
                break
        if parts is None:
            raise RuntimeError("no diagonal cut from a hole found")
        todo.extend(orient(g, sign=1.0) for g in parts if isinstance(g, Polygon))
    return out


# --------------------------------------------------------------------------------------------
# The pipeline
# --------------------------------------------------------------------------------------------


def _is_convex_ring(xy: np.ndarray) -> bool:
    return bool(np.all(_turn_sines(xy) >= -ANGLE_TOL))


def convex_pieces(polygon: Polygon, tol: float, start: int = 0) -> tuple[list[list[int]], bool]:
    """Keil pieces (vertex-index lists) of a clean simple CCW polygon, and whether exact.

    The pieces are checked (convex, areas add up); if the check fails (near-degenerate slivers
    narrower than ``tol``) or the polygon has more than ``KEIL_MAX_VERTICES`` vertices,
    Hertel-Mehlhorn pieces are returned instead (convex, at most 4x the minimum count) and the
    flag is False.
    """
    xy = exterior_xy(polygon)
    if not reflex_mask(xy).any():
        return [list(range(len(xy)))], True
    if len(xy) <= KEIL_MAX_VERTICES:
        try:
            pieces = keil_decomposition(xy, tol, start)
        except RuntimeError:  # tolerance rejected every diagonal of some piece (slivers)
            pieces = [list(range(len(xy)))]
        area = sum(Polygon(xy[p]).area for p in pieces)
        if all(_is_convex_ring(xy[p]) for p in pieces) and abs(area - polygon.area) <= (
            1e-9 * polygon.area
        ):
            return pieces, True
    index = {(float(x), float(y)): i for i, (x, y) in enumerate(xy)}
    hm = [
        [index[(float(x), float(y))] for x, y in exterior_xy(orient(q, sign=1.0))]
        for q in _hertel_mehlhorn(polygon)
    ]
    return hm, False


KEIL_STARTS = 4
"""Minimal decompositions are not unique and MSA merges some better than others: each simple
face is decomposed rooted at up to this many reflex vertices (spread round the ring) and the
merge with the fewest turns is kept..."""

KEIL_ALL_STARTS_MAX_REFLEX = 12
"""... or at every reflex vertex when it has at most this many ..."""

KEIL_STARTS_MAX_PIECES = 30
"""... unless the first decomposition has more pieces than this (planning time)."""

SIMPLIFY_FRACTION = 1e-3
"""Default inward clean-up tolerance as a fraction of the lane spacing (2 mm for 2 m lanes):
convex vertices this close to the chord of their neighbours are dropped (the region shrinks by
at most that much; it never grows by more than ``CLEAN_RTOL`` x diameter)."""


@dataclass(frozen=True)
class Decomposition:
    """Result of :func:`decompose_region_detailed`.

    ``cells``: the sweep cells; ``pieces``: convex pieces before merging; ``faces``: simple
    parts after hole reduction; ``exact``: every part got Keil's exact decomposition (False if
    a Hertel-Mehlhorn fallback was used somewhere).
    """

    cells: list[Cell]
    pieces: int
    faces: int
    exact: bool


def decompose_region_detailed(
    region: Polygon, lane_spacing: float, inward_tol: float | None = None
) -> Decomposition:
    """:func:`decompose_region` with statistics. ``inward_tol`` (m): see ``clean_polygon``
    (default ``SIMPLIFY_FRACTION`` x lane spacing)."""
    if not math.isfinite(lane_spacing) or lane_spacing <= 0.0:
        raise ValueError(f"lane_spacing must be a finite number > 0 m, got {lane_spacing}")
    if not isinstance(region, Polygon | MultiPolygon):
        raise ValueError(f"region must be a Polygon or MultiPolygon, got {region.geom_type}")
    if region.is_empty:
        return Decomposition([], 0, 0, True)
    if not region.is_valid:
        raise ValueError(f"region is not a valid polygon: {shapely.is_valid_reason(region)}")
    if region.area <= 0.0:
        return Decomposition([], 0, 0, True)
    if isinstance(region, MultiPolygon):
        parts = [decompose_region_detailed(g, lane_spacing, inward_tol) for g in region.geoms]
        return Decomposition(
            [c for p in parts for c in p.cells],
            sum(p.pieces for p in parts),
            sum(p.faces for p in parts),
            all(p.exact for p in parts),
        )
    if inward_tol is None:
        inward_tol = SIMPLIFY_FRACTION * lane_spacing
    span = np.ptp(exterior_xy(region), axis=0)
    tol = CLEAN_RTOL * float(np.hypot(span[0], span[1]))
    clean = clean_polygon(region, tol, inward_tol)
    if not clean.is_valid:  # the looser inward clean-up closed a narrow gap: be strict
        clean = clean_polygon(region, tol)
    best: tuple | None = None
    for opposite in (True, False) if clean.interiors else (True,):
        try:
            faces = split_holes(clean, opposite)
        except (RuntimeError, shapely.errors.GEOSException):  # no usable cut (degenerate holes)
            continue
        cells, n_pieces, exact = _cells_of_faces(faces, lane_spacing, tol)
        cost = _total_cost(cells, lane_spacing)
        if best is None or cost < best[0]:
            best = (cost, cells, n_pieces, len(faces), exact)
    if best is None:  # no diagonal cuts (degenerate holes): Hertel-Mehlhorn handles holes
        pieces = _hertel_mehlhorn(clean)
        cells = [(q, *min_altitude_direction(q)) for q in pieces]
        cells = merge_adjacent_cells(cells, lane_spacing, tol)
        best = (None, cells, len(pieces), 1, False)
    _, cells, n_pieces, n_faces, exact = best
    return Decomposition([Cell(p, theta, d) for p, theta, d in cells], n_pieces, n_faces, exact)


def _total_cost(cells: list[tuple[Polygon, float, float]], lane_spacing: float) -> tuple:
    costs = [cell_cost(d, lane_spacing) for _, _, d in cells]
    return tuple(sum(c[k] for c in costs) for k in range(3))


def _cells_of_faces(
    faces: list[Polygon], lane_spacing: float, tol: float
) -> tuple[list[tuple[Polygon, float, float]], int, bool]:
    """Keil + MSA per simple face, then greedy MSA across the cuts: (cells, pieces, exact)."""
    cells: list[tuple[Polygon, float, float]] = []
    n_pieces, exact = 0, True
    for face in faces:
        face = clean_polygon(face, tol)
        xy = exterior_xy(face)
        r = int(reflex_mask(xy).sum())
        best = None
        starts = r if r <= KEIL_ALL_STARTS_MAX_REFLEX else KEIL_STARTS
        for k in range(max(1, starts)):
            pieces, face_exact = convex_pieces(face, tol, start=(k * r) // max(1, starts))
            merged = merge_pieces(xy, pieces, lane_spacing)
            cost = _total_cost([(None, 0.0, mc.altitude) for mc in merged], lane_spacing)
            if best is None or cost < best[0]:
                best = (cost, pieces, face_exact, merged)
            if len(pieces) > KEIL_STARTS_MAX_PIECES or not face_exact:
                break
        _, pieces, face_exact, merged = best
        n_pieces += len(pieces)
        exact &= face_exact
        for mc in merged:
            cells.append((Polygon(xy[list(mc.vertices)]), mc.sweep_angle, mc.altitude))
    if len(faces) > 1:
        cells = merge_adjacent_cells(cells, lane_spacing, tol)
    return cells, n_pieces, exact


def decompose_region(region: Polygon, lane_spacing: float) -> list[Cell]:
    """Cells that tile ``region`` (map frame, m; may have holes), each with its sweep angle.

    Pipeline: clean-up (``clean_polygon``: duplicate and collinear vertices; the boundary moves
    outward by at most ``CLEAN_RTOL`` x diameter and inward by at most ``SIMPLIFY_FRACTION`` x
    ``lane_spacing``) -> hole reduction (``split_holes``) -> Keil's exact minimal convex
    decomposition of each simple part -> MSA merging (``usv_planner.merging``; ``lane_spacing``
    = w in m sets the turn count) within each part, then greedily across the hole cuts ->
    per-cell sweep angle and altitude (the least altitude among the directions for which the
    cell is monotone; for a convex cell that is Algorithm 1). A MultiPolygon is decomposed part
    by part. Raises ValueError (one line) for a lane spacing that is not a finite number > 0
    or a region that is not a valid (OGC) polygon.
    """
    return decompose_region_detailed(region, lane_spacing).cells
