"""The safe survey grid of one lane-region piece: the candidate that is always there.

Map frame, metres, angles in rad. One sweep angle for the whole piece; parallel lines at
spacing <= w cut where they leave the piece (``lines_at``), so a lane is split exactly where an
island, a dead zone or the shore interrupts it. Segments of one line whose gap can be crossed
by a short detour that makes no heading reversal are then joined into one *run*
(``join_runs``: a line over a small island or a jag is swept as one lane, as a survey grid
sweeps it, instead of ending a chain there), and runs shorter than a stated number of lane
spacings can be left out (``grid_routes``' ``drops``: the scraps beyond the spikes of a jagged
shore, which headland laps sweep). Consecutive lines' runs that overlap one
to one form a *chain* (a boustrophedon cell on the discrete lines), swept back and forth; two
lanes of a chain are joined by a straight link, or by an L along the shorter lane and across,
whichever lies in free space (else the chain ends there). Chains are visited nearest entry
first and joined by safe transits (straight where free space allows, else shortest paths).
A grid of one chain is also swept *middle-out* (``middle_out_routes``): from a middle line to
one extreme, a transit back to the line beyond the middle, and on to the other extreme. The
transit (half the chain's height, so longer than the counter's window of 3 w) turns the
heading without a reversal, so the chain costs one reversal fewer (the survey grid's
nearest-end join does the same where it enters a chain in its middle). A transit across to
the far side of the second half, where it is steep enough not to reverse, also lets a chain of
an odd number of lines leave on the side it was entered (swept plainly, it leaves on the other:
a reversal on the way back where home lies on the entry side).

Angles and grids come from a vectorised scan (``scan_grids``): for every 1-degree angle and
the directions of the longest edges, the number of lane segments (half the line crossings of
the boundary) on two line placements: ``"edges"`` (ceil(d/w) + 1 lines from one extreme to the
other: the width sweeps w/2 beyond both, where land or a dead zone is near) and ``"centred"``
(ceil(d/w) lines, the outer ones w/2 inside the extremes, as ground-station grids place them).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
import shapely
import shapely.affinity
from shapely.geometry import Polygon

from usv_planner.turns import count_reversals

EXTREME_INSET = 1e-3  # m: the "edges" placement keeps its outer lines this far inside
LONG_EDGES = 24  # directions of the longest edges scanned besides the 1-degree steps
MIN_SEGMENT = 1e-6  # m: shorter cuts are touching points, not lanes
#: The next chain is the entry nearest by distance + this many lane spacings per heading
#: reversal the connection makes (``_reverses``): a reversal is worth a short detour.
REVERSAL_COST = 8.0
#: Two segments of one line are joined into one run (``join_runs``) when the way across the gap
#: between them, straight or round the jag, island or pier in between, is at most this many
#: times the gap plus ``JOIN_DETOUR_W`` lane spacings and makes no heading reversal: the run is
#: swept as one lane, as a survey grid sweeps a line, instead of ending a chain at every jag.
JOIN_DETOUR_RATIO = 3.0
JOIN_DETOUR_W = 4.0
#: Chains of at least this many lines are also swept middle-out (``middle_out_routes``): each
#: half is then at least 4 lines high, so the transit between the halves is longer than the
#: counter's window (3 w) and turns without a reversal.
MIDDLE_OUT_MIN_ROWS = 8


@dataclass(frozen=True)
class Grid:
    """A line grid: ``angle`` (rad, [0, pi)), sweep-frame line heights (m), its scan count."""

    angle: float
    heights: np.ndarray
    placement: str
    segments: int


@dataclass(frozen=True)
class GridRoute:
    """A route through every chain of one grid (map frame, m): ``points`` (M, 2) and
    ``pieces`` (kind "lane" | "turn" | "transit", first, last index, inclusive)."""

    points: np.ndarray
    pieces: tuple[tuple[str, int, int], ...]
    lane_count: int
    lane_length: float
    other_length: float
    chains: int


def _rings(poly: Polygon) -> tuple[np.ndarray, np.ndarray]:
    rings = [np.asarray(r.coords)[:, :2] for r in [poly.exterior, *poly.interiors]]
    return np.concatenate([r[:-1] for r in rings]), np.concatenate([r[1:] for r in rings])


def _angles(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    d = b - a
    length = np.hypot(d[:, 0], d[:, 1])
    longest = np.argsort(-length)[:LONG_EDGES]
    edge = np.arctan2(d[longest, 1], d[longest, 0]) % math.pi
    return np.unique(np.round(np.concatenate([np.radians(np.arange(180.0)), edge]), 9))


def _heights(ymin: float, ymax: float, spacing: float, placement: str) -> np.ndarray:
    span = ymax - ymin
    if placement == "edges":
        n = max(int(math.ceil((span - 2 * EXTREME_INSET) / spacing - 1e-9)) + 1, 1)
        if n == 1 or span <= 2 * EXTREME_INSET:
            return np.array([0.5 * (ymin + ymax)])
        return np.linspace(ymin + EXTREME_INSET, ymax - EXTREME_INSET, n)
    n = max(int(math.ceil(span / spacing - 1e-9)), 1)
    step = span / n
    return ymin + (np.arange(n) + 0.5) * step


def scan_grids(poly: Polygon, spacing: float) -> list[Grid]:
    """Every scanned grid of ``poly`` (module doc), fewest lane segments first (ties: fewer
    lines, then the larger angle)."""
    a, b = _rings(poly)
    out = []
    for angle in _angles(a, b):
        nx, ny = -math.sin(angle), math.cos(angle)
        ya, yb = a[:, 0] * nx + a[:, 1] * ny, b[:, 0] * nx + b[:, 1] * ny
        lo, hi = np.minimum(ya, yb), np.maximum(ya, yb)
        ymin, ymax = float(lo.min()), float(hi.max())
        for placement in ("edges", "centred"):
            ys = _heights(ymin, ymax, spacing, placement)
            # crossings of each edge = lines in [lo, hi): counted with sorted heights
            count = np.searchsorted(ys, hi, side="left") - np.searchsorted(ys, lo, side="left")
            segments = int(count.sum()) // 2
            out.append(Grid(float(angle), ys, placement, max(segments, len(ys) > 0)))
    out.sort(key=lambda g: (g.segments, len(g.heights), -g.angle))
    return out


def best_grids(poly: Polygon, spacing: float, count: int = 2) -> list[Grid]:
    """The ``count`` best scanned grids with distinct angles, per placement."""
    picked: list[Grid] = []
    for g in scan_grids(poly, spacing):
        same = [p for p in picked if p.placement == g.placement]
        if len(same) < count and all(abs(p.angle - g.angle) > 1e-9 for p in same):
            picked.append(g)
    return picked


def lines_at(poly: Polygon, grid: Grid) -> list[np.ndarray]:
    """Per line (bottom to top), its segments inside ``poly`` as (k, 2) sweep-frame x ranges."""
    local = shapely.affinity.rotate(poly, -grid.angle, origin=(0, 0), use_radians=True)
    minx, _, maxx, _ = local.bounds
    ys = grid.heights
    n = len(ys)
    lines = shapely.linestrings(
        np.stack(
            [
                np.column_stack([np.full(n, minx - 1.0), ys]),
                np.column_stack([np.full(n, maxx + 1.0), ys]),
            ],
            1,
        )
    )
    shapely.prepare(local)
    out = []
    for cut in shapely.intersection(lines, local):
        xs = []
        for part in shapely.get_parts(cut):
            if part.geom_type != "LineString" or part.length <= MIN_SEGMENT:
                continue
            c = shapely.get_coordinates(part)[:, 0]
            xs.append((float(c.min()), float(c.max())))
        xs.sort()
        merged: list[list[float]] = []
        for x0, x1 in xs:  # pieces of one lane that meet at a boundary vertex
            if merged and x0 <= merged[-1][1] + 1e-9:
                merged[-1][1] = max(merged[-1][1], x1)
            else:
                merged.append([x0, x1])
        out.append(np.asarray(merged, dtype=float).reshape(-1, 2))
    return out


def _reverses(
    heading: np.ndarray | None,
    legs: np.ndarray,
    dist: np.ndarray,
    first: np.ndarray,
    spacing: float,
) -> np.ndarray:
    """Whether joining the current lane (unit ``heading``) by a straight leg (``legs``, length
    ``dist``) to an entry's first lane (unit ``first``) is a heading reversal as
    ``turns.count_reversals`` counts it: >= 150 deg of turning within 3 w (both bends count
    together when the leg is shorter than that). Vectorised over the entries."""
    if heading is None:
        return np.zeros(dist.shape)
    thr = math.radians(150.0)
    safe = np.maximum(dist, 1e-12)[..., None]
    t = np.where(dist[..., None] > 1e-9, legs / safe, first)

    def signed(u, v):
        return np.arctan2(u[..., 0] * v[..., 1] - u[..., 1] * v[..., 0], (u * v).sum(-1))

    a1 = signed(np.broadcast_to(heading, t.shape), t)
    a2 = signed(t, first)
    short = dist < 3.0 * spacing
    rev = (np.abs(a1) >= thr) | (np.abs(a2) >= thr) | (short & (np.abs(a1 + a2) >= thr))
    return rev.astype(float)


@dataclass
class _Chain:
    rows: list[int]  # line indices, bottom to top
    spans: list[tuple[float, float]]  # sweep-frame x range per row
    links: list[tuple[np.ndarray, np.ndarray]]  # (left, right) link polylines, row k -> k+1
    gaps: list[list[np.ndarray]] = field(default_factory=list)  # per row, join_runs' crossings


def join_runs(
    rows: list[np.ndarray],
    heights: np.ndarray,
    rot: np.ndarray,
    visible: Callable[[np.ndarray, np.ndarray], np.ndarray],
    paths: Callable[[np.ndarray], object] | None,
    spacing: float,
) -> tuple[list[np.ndarray], list[list[list[np.ndarray]]]]:
    """Consecutive segments of each line joined into runs where the crossing of the gap
    between them is cheap (``JOIN_DETOUR_RATIO``, ``JOIN_DETOUR_W``) and makes no reversal:
    the straight gap where free space holds it, else the shortest free-space path
    (``paths(points)``: a ``transit.Transits`` of all the gaps' ends, one graph search per
    grid). ``rot``: sweep frame -> map (map = sweep @ rot.T). Returns per line the runs' x
    ranges (k, 2) and per run its crossings, each a sweep-frame polyline from one segment's
    end to the next one's start."""
    gaps = [(k, j) for k, segs in enumerate(rows) for j in range(len(segs) - 1)]
    joined: dict[tuple[int, int], np.ndarray] = {}
    if gaps:
        a = np.array([[rows[k][j, 1], heights[k]] for k, j in gaps])
        b = np.array([[rows[k][j + 1, 0], heights[k]] for k, j in gaps])
        am, bm = a @ rot.T, b @ rot.T
        straight = visible(am, bm)
        for t in np.flatnonzero(straight):
            joined[gaps[t]] = np.array([a[t], b[t]])
        bent = np.flatnonzero(~straight)
        if len(bent) and paths is not None:
            tr = paths(np.vstack([am[bent], bm[bent]]))
            n = len(bent)
            step = np.array([spacing, 0.0])
            for u, t in enumerate(bent):
                limit = JOIN_DETOUR_RATIO * float(b[t, 0] - a[t, 0]) + JOIN_DETOUR_W * spacing
                if not tr.distance[u, n + u] <= limit:
                    continue
                way = tr.path(u, n + u) @ rot  # sweep frame
                ends = np.vstack([(a[t] - step)[None], way, (b[t] + step)[None]])
                if count_reversals(ends, spacing):
                    continue
                joined[gaps[t]] = way
    runs: list[np.ndarray] = []
    crossings: list[list[list[np.ndarray]]] = []
    for k, segs in enumerate(rows):
        spans: list[list[float]] = []
        row_gaps: list[list[np.ndarray]] = []
        for j in range(len(segs)):
            if j and (k, j - 1) in joined:
                spans[-1][1] = float(segs[j, 1])
                row_gaps[-1].append(joined[k, j - 1])
            else:
                spans.append([float(segs[j, 0]), float(segs[j, 1])])
                row_gaps.append([])
        runs.append(np.asarray(spans, dtype=float).reshape(-1, 2))
        crossings.append(row_gaps)
    return runs, crossings


def _link_options(p: np.ndarray, q: np.ndarray, left: bool) -> tuple[np.ndarray, np.ndarray]:
    """A straight link p -> q and an L (along the longer lane to above the shorter one's end,
    then across): both in the sweep frame."""
    x = max(p[0], q[0]) if left else min(p[0], q[0])
    return np.array([p, q]), np.array([p, [x, p[1]], [x, q[1]], q])


def chains_of(
    rows: list[np.ndarray],
    heights: np.ndarray,
    to_map: Callable[[np.ndarray], np.ndarray],
    visible: Callable[[np.ndarray, np.ndarray], np.ndarray],
    crossings: list[list[list[np.ndarray]]] | None = None,
) -> list[_Chain]:
    """Chains of consecutive lines' segments (module doc); ``visible(a, b)`` (map frame,
    vectorised) says whether segments lie in free space; ``crossings`` (``join_runs``): per
    line and segment, the gap crossings inside it."""
    chains: list[_Chain] = []
    open_: dict[int, int] = {}  # segment index on the previous row -> chain
    for k, segs in enumerate(rows):
        new_open: dict[int, int] = {}
        prev = rows[k - 1] if k else np.empty((0, 2))
        pairs = []
        if len(prev) and len(segs):
            ov = (prev[:, None, 0] < segs[None, :, 1]) & (segs[None, :, 0] < prev[:, None, 1])
            down, up = ov.sum(axis=1), ov.sum(axis=0)
            for i, j in zip(*np.nonzero(ov), strict=True):
                if down[i] == 1 and up[j] == 1 and i in open_:
                    pairs.append((int(i), int(j)))
        links = {}
        if pairs:
            opts = []
            for i, j in pairs:
                y0, y1 = heights[k - 1], heights[k]
                for side, left in ((0, True), (1, False)):
                    p = np.array([prev[i, side], y0])
                    q = np.array([segs[j, side], y1])
                    opts.append(_link_options(p, q, left))
            # straight links, then the three legs of the L links, all in one test (a leg
            # along a run joined across a gap can pass over the land in the gap)
            straight = [o[0] for o in opts]
            legs = [o[1][k : k + 2] for o in opts for k in range(3)]
            segs_map = np.array([to_map(s) for s in straight + legs])
            ok = visible(segs_map[:, 0], segs_map[:, 1])
            m = len(opts)
            l_ok = ok[m:].reshape(m, 3).all(axis=1)
            for t, (i, j) in enumerate(pairs):
                chosen = []
                for side in (0, 1):
                    u = 2 * t + side
                    if ok[u]:
                        chosen.append(opts[u][0])
                    elif l_ok[u]:
                        chosen.append(opts[u][1])
                    else:
                        chosen = []
                        break
                if chosen:
                    links[j] = (i, chosen)
        for j in range(len(segs)):
            span = (float(segs[j, 0]), float(segs[j, 1]))
            inside = crossings[k][j] if crossings is not None else []
            if j in links:
                i, (left, right) = links[j]
                c = chains[open_[i]]
                c.rows.append(k)
                c.spans.append(span)
                c.links.append((left, right))
                c.gaps.append(inside)
                new_open[j] = open_[i]
            else:
                chains.append(_Chain([k], [span], [], [inside]))
                new_open[j] = len(chains) - 1
        open_ = new_open
    return chains


def _chain_points(chain: _Chain, heights: np.ndarray, from_top: bool, rightward: bool):
    """Sweep-frame points of a chain's boustrophedon and its pieces (kind, first, last)."""
    n = len(chain.rows)
    order = list(range(n))[::-1] if from_top else list(range(n))
    pts: list[np.ndarray] = []
    pieces: list[tuple[str, int, int]] = []
    right = rightward
    for step, r in enumerate(order):
        x0, x1 = chain.spans[r]
        y = heights[chain.rows[r]]
        run = [np.array([x0, y]), np.array([x1, y])]
        crossings = list(chain.gaps[r]) if chain.gaps else []
        if not right:
            run = run[::-1]
            crossings = [g[::-1] for g in reversed(crossings)]
        if step:
            prev = order[step - 1]
            side = 1 if not right else 0  # the previous run ended on this side
            link = chain.links[min(prev, r)][side]
            if from_top:
                link = link[::-1]
            start = len(pts) - 1
            pts.extend(link[1:-1])
            pts.append(run[0])
            pieces.append(("turn", start, len(pts) - 1))
        else:
            pts.append(run[0])
        for gap in crossings:  # a lane up to the gap, the way across it
            start = len(pts) - 1
            pts.append(gap[0])
            pieces.append(("lane", start, len(pts) - 1))
            start = len(pts) - 1
            pts.extend(gap[1:])
            pieces.append(("transit", start, len(pts) - 1))
        start = len(pts) - 1
        pts.append(run[1])
        pieces.append(("lane", start, len(pts) - 1))
        right = not right
    return np.asarray(pts), pieces


def grid_route(
    poly: Polygon,
    grid: Grid,
    visible: Callable[[np.ndarray, np.ndarray], np.ndarray],
    transit: Callable[[np.ndarray, np.ndarray], np.ndarray],
    start: np.ndarray,
    paths: Callable[[np.ndarray], object] | None = None,
    join: bool = True,
) -> GridRoute | None:
    """The grid's route over ``poly`` from the chain entry nearest to ``start`` (map frame):
    chains nearest entry first, joined by ``transit(a, b)`` (a polyline a -> b in free space);
    ``join``: a line's segments joined into runs first (``join_runs``, crossings by
    ``paths``). None when the grid cuts no lane."""
    routes = grid_routes(poly, grid, visible, transit, [start], paths, join)[0]
    return routes[0] if routes else None


def grid_routes(
    poly: Polygon,
    grid: Grid,
    visible: Callable[[np.ndarray, np.ndarray], np.ndarray],
    transit: Callable[[np.ndarray, np.ndarray], np.ndarray],
    starts: list[np.ndarray],
    paths: Callable[[np.ndarray], object] | None = None,
    join: bool = True,
    drops: tuple[float, ...] = (0.0,),
    middle_out: bool = False,
) -> list[list[GridRoute]]:
    """``grid_route`` from each of ``starts``, per level of ``drops`` (lane spacings: runs
    shorter are left out, ``_without_fragments``), the lines cut and joined once. A level that
    leaves out nothing more than the one before gives []; every level gives [] when the grid
    cuts no lane. ``middle_out``: a level of one chain of at least ``MIDDLE_OUT_MIN_ROWS``
    lines also gives its two ``middle_out_routes`` after the starts' routes."""
    rows = lines_at(poly, grid)
    c, s = math.cos(grid.angle), math.sin(grid.angle)
    rot = np.array([[c, -s], [s, c]])

    def to_map(p: np.ndarray) -> np.ndarray:
        return np.asarray(p) @ rot.T

    crossings = None
    spacing = float(np.min(np.diff(grid.heights))) if len(grid.heights) > 1 else 1.0
    if join:
        rows, crossings = join_runs(rows, grid.heights, rot, visible, paths, spacing)
    out: list[list[GridRoute]] = []
    last = -1
    for drop in drops:
        kept_rows, kept_cross = _without_fragments(rows, crossings, drop * spacing)
        count = sum(len(r) for r in kept_rows)
        chains = chains_of(kept_rows, grid.heights, to_map, visible, kept_cross)
        if not chains or count == last:
            out.append([])
            continue
        last = count
        routes = [_route_chains(chains, grid, to_map, transit, np.asarray(st)) for st in starts]
        if middle_out and len(chains) == 1 and len(chains[0].rows) >= MIDDLE_OUT_MIN_ROWS:
            routes += middle_out_routes(chains[0], grid, to_map, transit, spacing)
        out.append(routes)
    return out


def _part(chain: _Chain, first: int, stop: int) -> _Chain:
    """Rows ``first`` .. ``stop - 1`` of a chain, with their links and gap crossings."""
    gaps = chain.gaps[first:stop] if chain.gaps else []
    return _Chain(
        chain.rows[first:stop], chain.spans[first:stop], chain.links[first : stop - 1], gaps
    )


def middle_out_routes(
    chain: _Chain, grid: Grid, to_map, transit, spacing: float
) -> list[GridRoute]:
    """A chain swept middle-out (module doc), entered from the left and from the right: per
    entry side, of the four ways (which half first, the side the second half is entered on:
    a transit up the side the first half left on, or across to the other) the one with the
    fewest reversals (``turns.count_reversals``), then leaving on the side it entered (the
    transit across turns it back without a reversal where it is steep enough), then the
    shortest."""
    n = len(chain.rows)
    low, high = _part(chain, 0, n // 2), _part(chain, n // 2, n)
    ways = [((low, True), (high, False)), ((high, False), (low, True))]
    lane_dir = to_map(np.array([1.0, 0.0]))
    out = []
    for first_rightward in (True, False):  # entered on the left, on the right
        best = None
        for (first, first_top), (second, second_top) in ways:
            for second_rightward in (True, False):
                legs = [(first, first_top, first_rightward), (second, second_top, second_rightward)]
                route = _assemble(legs, grid, to_map, transit)
                last_dx = float((route.points[-1] - route.points[-2]) @ lane_dir)
                same_side = (last_dx < 0) == first_rightward
                length = route.lane_length + route.other_length
                key = (count_reversals(route.points, spacing), not same_side, length)
                if best is None or key < best[0]:
                    best = (key, route)
        out.append(best[1])
    return out


def _without_fragments(rows, crossings, shortest: float):
    """Runs shorter than ``shortest`` (m) left out: the scraps a line cuts beyond a spike of
    a jagged shore, each otherwise a chain of its own (a headland lap sweeps them)."""
    out_rows, out_cross = [], []
    for k, runs in enumerate(rows):
        keep = (runs[:, 1] - runs[:, 0]) >= shortest
        if shortest <= 0:
            keep[:] = True
        if len(runs) and not keep.any():
            keep[np.argmax(runs[:, 1] - runs[:, 0])] = True  # a line keeps its longest run
        out_rows.append(runs[keep])
        if crossings is not None:
            out_cross.append([g for g, kp in zip(crossings[k], keep, strict=True) if kp])
        else:
            out_cross.append([[] for kp in keep if kp])
    return out_rows, out_cross


class _RouteBuilder:
    """Chains' boustrophedons appended one after another, joined by transits (map frame)."""

    def __init__(self, grid: Grid, to_map, transit) -> None:
        self.grid, self.to_map, self.transit = grid, to_map, transit
        self.pts: list[np.ndarray] = []
        self.pieces: list[tuple[str, int, int]] = []
        self.lanes = 0
        self.lane_len = 0.0

    def add(self, chain: _Chain, from_top: bool, rightward: bool) -> np.ndarray:
        """Append a chain entered at (``from_top``, ``rightward``); its map points."""
        local, cpieces = _chain_points(chain, self.grid.heights, from_top, rightward)
        chain_map = self.to_map(local)
        pts, pieces = self.pts, self.pieces
        if pts:
            leg = self.transit(pts[-1], chain_map[0])
            start_i = len(pts) - 1
            pts.extend(leg[1:-1])
            pts.append(chain_map[0])
            if len(pts) - 1 > start_i:
                pieces.append(("transit", start_i, len(pts) - 1))
        offset = len(pts) - 1 if pts else 0
        pts.extend(chain_map[1:] if pts else chain_map)
        for kind, a, b in cpieces:
            pieces.append((kind, a + offset, b + offset))
            if kind == "lane":
                self.lanes += 1
                self.lane_len += float(np.hypot(*(chain_map[b] - chain_map[a])))
        return chain_map

    def route(self, chains: int) -> GridRoute:
        points = np.asarray(self.pts)
        total = float(np.hypot(*np.diff(points, axis=0).T).sum()) if len(points) > 1 else 0.0
        return GridRoute(
            points, tuple(self.pieces), self.lanes, self.lane_len, total - self.lane_len, chains
        )


def _assemble(legs, grid: Grid, to_map, transit) -> GridRoute:
    """The route through ``legs`` (chain, from_top, rightward) in that order."""
    builder = _RouteBuilder(grid, to_map, transit)
    for chain, from_top, rightward in legs:
        builder.add(chain, from_top, rightward)
    return builder.route(len(legs))


def _route_chains(chains, grid, to_map, transit, start) -> GridRoute:
    """Chains nearest entry first from ``start`` (``grid_route``)."""
    # the four entries of every chain, in the map frame
    routes = {}
    entries = np.zeros((len(chains), 4, 2))
    for ci, ch in enumerate(chains):
        for e, (top, rightward) in enumerate(
            ((False, True), (False, False), (True, True), (True, False))
        ):
            r = ch.rows[-1] if top else ch.rows[0]
            x0, x1 = ch.spans[-1] if top else ch.spans[0]
            entries[ci, e] = to_map(np.array([x0 if rightward else x1, grid.heights[r]]))
            routes[ci, e] = (top, rightward)
    left = np.ones(len(chains), bool)
    pos = np.asarray(start, dtype=float)
    # the first lane's direction (map frame) of every entry: +-x' of the sweep frame
    first_dir = np.array(
        [
            [
                to_map(np.array([1.0 if rt else -1.0, 0.0]))
                for _, rt in (routes[ci, e] for e in range(4))
            ]
            for ci in range(len(chains))
        ]
    )
    heading = None
    spacing = float(np.min(np.diff(grid.heights))) if len(grid.heights) > 1 else 1.0
    builder = _RouteBuilder(grid, to_map, transit)
    while left.any():
        d = np.hypot(*(entries - pos).transpose(2, 0, 1))
        cost = d + REVERSAL_COST * spacing * _reverses(
            heading, entries - pos, d, first_dir, spacing
        )
        cost[~left] = np.inf
        ci, e = np.unravel_index(int(np.argmin(cost)), cost.shape)
        left[ci] = False
        chain_map = builder.add(chains[ci], *routes[ci, e])
        pos = chain_map[-1]
        last = chain_map[-1] - chain_map[-2] if len(chain_map) > 1 else None
        if last is not None and np.hypot(*last) > 1e-9:
            heading = last / np.hypot(*last)
    return builder.route(len(chains))
