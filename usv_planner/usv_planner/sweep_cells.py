"""Sweep cells: the cells of a boustrophedon sweep at one angle, merged while monotone.

Map frame, metres, angles in rad. ``boustrophedon_cells`` is Choset's boustrophedon cell
decomposition for lanes at a given angle (cells split at the critical vertices where a lane's
cross-section splits or merges). ``sweep_decomposition`` is the planner's second candidate
decomposition next to Keil + MSA (see ``api``): the region's boustrophedon cells at its best
single angle, merged greedily while the union stays monotone and the lane count does not
grow, then each cell at its least-altitude monotone direction. On regions with holes it keeps
the lanes of a single-angle sweep shared across the hole, which Keil's diagonals (no Steiner
points) cannot. ``grid_decompositions`` is the third: the whole region at one angle on one
line grid (``grid_scan`` picks the angles and grid offsets with the fewest lane segments), its
boustrophedon cells merged while monotone, so a lane is split only where a hole or notch
interrupts it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
import shapely
import shapely.affinity
from shapely.geometry import LineString, Polygon
from shapely.geometry.polygon import orient

from usv_planner.lanes import EDGE_INSET, NotMonotoneError, is_exposed, lane_count, sweep_lanes
from usv_planner.sweep import best_monotone_direction, exterior_xy, is_monotone

#: m a lane-normal backtrack allowed in a merged cell: the slabs are cut 0.1 mm either side of
#: each critical vertex, which leaves notches of that size.
MONOTONE_TOL = 1e-3
MAX_SWEEP_CELLS = 40
GRID_PHASES = 8  # offsets of the line grid tried per angle (grid_scan)
GRID_TRIES = 4  # grids with the fewest lane segments built as candidate decompositions


@dataclass(frozen=True)
class SweepCell:
    """A cell with its lane direction (rad, [0, pi)) and altitude (m)."""

    polygon: Polygon
    sweep_angle: float
    altitude: float
    lane_heights: tuple[float, ...] | None = None  # sweep-frame lane grid (lanes.sweep_lanes)


@dataclass
class SweepMemo:
    """What the sweep decompositions of one region share: its boustrophedon cells per angle
    (None: more than ``MAX_SWEEP_CELLS``) and, per angle, ``merge_monotone``'s unions."""

    cells_at: dict = field(default_factory=dict)
    unions_at: dict = field(default_factory=dict)

    def cells(self, region: Polygon, angle: float) -> list[Polygon] | None:
        if angle not in self.cells_at:
            cells = boustrophedon_cells(region, angle)
            self.cells_at[angle] = cells if len(cells) <= MAX_SWEEP_CELLS else None
        return self.cells_at[angle]

    def unions(self, angle: float) -> dict:
        return self.unions_at.setdefault(angle, {})


def polygons_of(geom) -> list[Polygon]:
    """The non-empty polygons of a (multi)polygon or collection."""
    if geom is None or geom.is_empty:
        return []
    if isinstance(geom, Polygon):
        return [geom]
    out: list[Polygon] = []
    for g in getattr(geom, "geoms", []):
        out.extend(polygons_of(g))
    return out


def rotate_map(geom, angle: float):
    return shapely.affinity.rotate(geom, angle, origin=(0, 0), use_radians=True)


def candidate_angles(poly: Polygon) -> np.ndarray:
    rings = [np.asarray(r.coords) for r in [poly.exterior, *poly.interiors]]
    edges = np.concatenate([np.diff(r, axis=0) for r in rings])
    edges = edges[np.hypot(edges[:, 0], edges[:, 1]) > 1e-6]
    edge_angles = np.arctan2(edges[:, 1], edges[:, 0]) % math.pi
    return np.unique(np.round(np.concatenate([edge_angles, np.radians(np.arange(180))]), 9))


def survey_heights(poly: Polygon, angle: float, spacing: float) -> np.ndarray:
    """Sweep-frame heights (m) of a single-angle sweep's lines: ceil(d / w) + 1 lines from
    1 mm inside the lowest to 1 mm inside the highest point of ``poly``."""
    _, ymin, _, ymax = rotate_map(poly, -angle).bounds
    return _survey_ys(ymin, ymax, spacing)


def _survey_ys(ymin: float, ymax: float, spacing: float) -> np.ndarray:
    n = lane_count(ymax - ymin - 2e-3, spacing)
    return np.array([0.5 * (ymin + ymax)]) if n == 1 else np.linspace(ymin + 1e-3, ymax - 1e-3, n)


def survey_lines(poly: Polygon, angle: float, spacing: float) -> list[list[np.ndarray]]:
    """Lane segments of lines at ``angle`` over ``poly``: per line (bottom to top), the
    segments in the line's sweep-frame x order, each (2, 2) in the sweep frame."""
    local = rotate_map(poly, -angle)
    minx, _, maxx, _ = local.bounds
    ys = survey_heights(poly, angle, spacing)
    n = len(ys)
    lines = shapely.linestrings(
        np.stack(
            [
                np.column_stack([np.full(n, minx - 1), ys]),
                np.column_stack([np.full(n, maxx + 1), ys]),
            ],
            1,
        )
    )
    out = []
    for y, cut in zip(ys, shapely.intersection(lines, local), strict=True):
        segs = [
            g for g in getattr(cut, "geoms", [cut]) if isinstance(g, LineString) and g.length > 1e-6
        ]
        xs = sorted(
            (np.asarray(g.coords)[:, 0].min(), np.asarray(g.coords)[:, 0].max()) for g in segs
        )
        out.append([np.array([[a, y], [b, y]]) for a, b in xs])
    return out


def best_single_angle(poly: Polygon, spacing: float) -> float:
    """The angle (rad, [0, pi)) whose single-angle sweep (``survey_heights``) has the fewest
    lane segments (ties: the larger angle), over 1-degree steps and every edge direction. A
    line's segments are half its crossings with the boundary (vectorised)."""
    rings = [np.asarray(r.coords)[:, :2] for r in [poly.exterior, *poly.interiors]]
    a = np.concatenate([r[:-1] for r in rings])
    b = np.concatenate([r[1:] for r in rings])
    best = None
    for angle in candidate_angles(poly):
        angle = float(angle)
        nx, ny = -math.sin(angle), math.cos(angle)
        ya, yb = a[:, 0] * nx + a[:, 1] * ny, b[:, 0] * nx + b[:, 1] * ny
        ymin, ymax = float(ya.min()), float(ya.max())
        ys = _survey_ys(ymin, ymax, spacing)
        count = int(((ya[:, None] < ys) != (yb[:, None] < ys)).sum()) // 2
        key = (count, -angle)
        if best is None or key < best[0]:
            best = (key, angle)
    return best[1]


def _critical_heights(local: Polygon) -> list[float]:
    """Heights of vertices where a horizontal line's cross-section splits or merges."""
    out = []
    for ring in [local.exterior, *local.interiors]:
        pts = np.asarray(ring.coords)[:-1]
        # a tiny shear breaks ties along edges parallel to the lanes (one end becomes the
        # extremum); the height reported is the vertex's own
        y = pts[:, 1] + 1e-9 * pts[:, 0]
        prev, nxt = np.roll(y, 1), np.roll(y, -1)
        crit = ((prev > y) & (nxt > y)) | ((prev < y) & (nxt < y))
        out.extend(pts[crit, 1])
    return sorted(set(np.round(out, 9)))


def boustrophedon_cells(poly: Polygon, angle: float) -> list[Polygon]:
    """Choset's boustrophedon decomposition of ``poly`` for lanes at ``angle`` (map frame)."""
    local = orient(rotate_map(poly, -angle), 1.0)
    minx, ymin, maxx, ymax = local.bounds
    # cut just either side of each critical vertex: a slab edge through the vertex would
    # leave the two sides of a hole touching there, as one piece
    eps = 1e-4
    inner = [h + d for h in _critical_heights(local) for d in (-eps, eps)]
    cuts = [ymin, *sorted(h for h in inner if ymin + eps < h < ymax - eps), ymax]
    slabs: list[list[Polygon]] = []
    for a, b in zip(cuts[:-1], cuts[1:], strict=True):
        box = shapely.box(minx - 1, a, maxx + 1, b)
        slabs.append([p for p in polygons_of(local.intersection(box)) if p.area > 1e-9])
    # merge pieces of consecutive slabs that meet one-to-one (no split or merge event there)
    cells: list[Polygon] = []
    open_cells: list[tuple[Polygon, Polygon]] = []  # (growing cell, its top slab piece)
    for slab in slabs:
        new_open = []
        below = [top for _, top in open_cells]
        for piece in slab:
            touch = [k for k, t in enumerate(below) if t.intersection(piece).length > 1e-6]
            if len(touch) == 1:
                k = touch[0]
                ups = [q for q in slab if below[k].intersection(q).length > 1e-6]
                if len(ups) == 1:
                    cell = shapely.union_all([open_cells[k][0], piece])
                    new_open.append((cell, piece))
                    below[k] = Polygon()
                    continue
            new_open.append((piece, piece))
        for k, (cell, _) in enumerate(open_cells):
            if not below[k].is_empty:
                cells.append(cell)
        open_cells = new_open
    cells.extend(cell for cell, _ in open_cells)
    out = []
    for c in cells:
        for p in polygons_of(c):
            out.append(orient(rotate_map(p.simplify(1e-9), angle), 1.0))
    return out


def _altitude(poly: Polygon, angle: float) -> float:
    local = rotate_map(poly, -angle)
    return local.bounds[3] - local.bounds[1]


def _lanes_needed(cell: Polygon, angle: float, spacing: float, exposed, heights=None) -> float:
    """Lanes ``sweep_lanes`` puts in the cell (inf if some lane would cross it twice)."""
    try:
        return len(sweep_lanes(cell, angle, spacing, exposed, heights))
    except NotMonotoneError:
        return math.inf


def _monotone_union(a: Polygon, b: Polygon, angle: float) -> Polygon | None:
    """The union of two adjacent cells if it is one polygon without holes, monotone for
    ``angle`` (``MONOTONE_TOL``); else None."""
    if a.intersection(b).length <= 1e-6:
        return None
    union = shapely.union_all([a, b])
    if not isinstance(union, Polygon) or union.interiors:
        return None
    union = orient(union.simplify(1e-7), 1.0)
    return union if is_monotone(union, angle, tol=MONOTONE_TOL) else None


def merge_monotone(
    cells: list[Polygon],
    angle: float,
    spacing: float,
    exposed=None,
    heights=None,
    unions: dict | None = None,
) -> list[Polygon]:
    """Greedily merge adjacent cells while the union stays monotone for ``angle`` and its
    lanes (as ``sweep_lanes`` places them, on the grid ``heights`` if given) are no more than
    the two cells'; biggest saving first (ties: the first pair in list order).

    Each pair is judged once: a merge changes only the pairs with the new cell (the greedy
    loop re-judged every pair per merge, quadratic in the cells per merge). ``unions``: a
    cache of ``_monotone_union`` by the two cells' WKB, shared by the calls on one region's
    cells at one angle (the grids of ``grid_decompositions`` differ only in ``heights``)."""
    cells = [orient(c, 1.0) for c in cells]
    costs = [_lanes_needed(c, angle, spacing, exposed, heights) for c in cells]
    keys = list(range(len(cells)))  # a cell's serial number: the pairs' cache key
    judged: dict[tuple[int, int], tuple[Polygon, float] | None] = {}
    serial = len(cells)

    def judge(i: int, j: int) -> tuple[Polygon, float] | None:
        if unions is None:
            union = _monotone_union(cells[i], cells[j], angle)
        else:
            key = (cells[i].wkb, cells[j].wkb)
            if key not in unions:
                unions[key] = _monotone_union(cells[i], cells[j], angle)
            union = unions[key]
        if union is None:
            return None
        return union, _lanes_needed(union, angle, spacing, exposed, heights)

    while len(cells) > 1:
        best = None
        for i in range(len(cells)):
            for j in range(i + 1, len(cells)):
                pair = (keys[i], keys[j])
                if pair not in judged:
                    judged[pair] = judge(i, j)
                found = judged[pair]
                if found is None:
                    continue
                saving = costs[i] + costs[j] - found[1]
                if saving >= 0 and (best is None or saving > best[0]):
                    best = (saving, i, j, found)
        if best is None:
            break
        _, i, j, (union, lanes) = best
        cells = [c for k, c in enumerate(cells) if k not in (i, j)] + [union]
        costs = [c for k, c in enumerate(costs) if k not in (i, j)] + [lanes]
        keys = [c for k, c in enumerate(keys) if k not in (i, j)] + [serial]
        serial += 1
    return cells


def _own_angle(cell: Polygon, angle: float, spacing: float, exposed) -> SweepCell:
    """The cell at the sweep's angle, or at its least-altitude monotone direction if that
    needs fewer lanes."""
    own = SweepCell(cell, angle % math.pi, _altitude(cell, angle))
    best = best_monotone_direction(exterior_xy(cell), tol=MONOTONE_TOL)
    if best is None:
        return own
    other = SweepCell(cell, best[0] % math.pi, best[1])
    n_own = _lanes_needed(cell, own.sweep_angle, spacing, exposed)
    n_other = _lanes_needed(cell, other.sweep_angle, spacing, exposed)
    return other if n_other < n_own else own


def sweep_decomposition(
    region: Polygon,
    lane_spacing: float,
    exposed=None,
    merge: bool = True,
    angle: float | None = None,
    memo: SweepMemo | None = None,
) -> list[SweepCell] | None:
    """The planner's sweep candidate (module doc): boustrophedon cells at the region's best
    single angle, merged while monotone (``merge``), each at its better direction.
    ``exposed``: as for ``lanes.sweep_lanes``; ``angle``: the sweep's (default
    ``best_single_angle``); ``memo``: shared with the region's other sweep decompositions.
    None when the sweep splits the region into more than ``MAX_SWEEP_CELLS`` cells (a
    meandering region: no match for Keil + MSA, and the greedy merge is quadratic)."""
    if angle is None:
        angle = best_single_angle(region, lane_spacing)
    memo = SweepMemo() if memo is None else memo
    cells = memo.cells(region, angle)
    if cells is None:
        return None
    if merge:
        cells = merge_monotone(cells, angle, lane_spacing, exposed, unions=memo.unions(angle))
    return [_own_angle(c, angle, lane_spacing, exposed) for c in cells]


def grid_scan(
    poly: Polygon, spacing: float, phases: int = GRID_PHASES
) -> list[tuple[int, float, float]]:
    """Line grids over ``poly``: (lane segments, angle rad, first line height m), fewest
    segments first (ties: larger angle, lower first line).

    For every candidate angle (1-degree steps and every edge direction) the grid has
    n = ceil(d / w) lines at spacing w over the altitude d, with its first line at one of
    ``phases`` offsets that keep both outer lines within w/2 of the extremes (so the width
    reaches them). A line's segments are half its crossings with the boundary (vectorised
    over every angle and offset)."""
    rings = [np.asarray(r.coords)[:, :2] for r in [poly.exterior, *poly.interiors]]
    a = np.concatenate([r[:-1] for r in rings])
    b = np.concatenate([r[1:] for r in rings])
    out = []
    frac = (np.arange(phases) + 0.5) / phases
    for angle in candidate_angles(poly):
        angle = float(angle)
        nx, ny = -math.sin(angle), math.cos(angle)
        ya, yb = a[:, 0] * nx + a[:, 1] * ny, b[:, 0] * nx + b[:, 1] * ny
        ymin, ymax = float(min(ya.min(), yb.min())), float(max(ya.max(), yb.max()))
        d = ymax - ymin
        n = max(1, math.ceil(d / spacing - 1e-9))
        lo = max(ymin, ymax - 0.5 * spacing - (n - 1) * spacing)
        hi = min(ymin + 0.5 * spacing, ymax - (n - 1) * spacing)
        y0 = lo + max(hi - lo, 0.0) * frac  # (P,)
        ys = y0[:, None] + spacing * np.arange(n)[None, :]  # (P, n)
        crossings = (ya[:, None, None] < ys[None]) != (yb[:, None, None] < ys[None])
        segments = crossings.sum(axis=(0, 2)) // 2  # (P,)
        out.extend((int(c), angle, float(y)) for c, y in zip(segments, y0, strict=True))
    out.sort(key=lambda t: (t[0], -t[1], t[2]))
    return out


@dataclass(frozen=True)
class ExposedEdge:
    """An edge of a region whose outside band (w/2 wide) is mostly exposed: to be swept beyond
    the region (land or a dead zone there). Map frame; the region's interior is on the left
    of a -> b."""

    a: np.ndarray
    b: np.ndarray
    direction: float  # rad, [0, pi)
    length: float  # m


def exposed_edges(region: Polygon, spacing: float, exposed) -> list[ExposedEdge]:
    """The exposed edges of ``region`` (longer than w/10), longest first."""
    if exposed is None or exposed.is_empty:
        return []
    region = orient(region, 1.0)  # interior on the left of every ring's edges
    rings = [np.asarray(r.coords)[:, :2] for r in [region.exterior, *region.interiors]]
    a = np.concatenate([r[:-1] for r in rings])
    b = np.concatenate([r[1:] for r in rings])
    length = np.hypot(*(b - a).T)
    keep = length > 0.1 * spacing
    a, b, length = a[keep], b[keep], length[keep]
    if len(a) == 0:
        return []
    # single-sided buffer with a negative distance: the band on the right, outside the region
    lines = shapely.linestrings(np.stack([a, b], 1))
    bands = shapely.buffer(lines, -0.5 * spacing, single_sided=True)
    area = shapely.area(shapely.intersection(bands, exposed))
    hit = np.flatnonzero(area > 0.5 * 0.5 * spacing * length)  # half the band exposed
    d = b - a
    direction = np.arctan2(d[:, 1], d[:, 0]) % math.pi
    out = [ExposedEdge(a[k], b[k], float(direction[k]), float(length[k])) for k in hit]
    return sorted(out, key=lambda e: -e.length)


def _fill(breaks: list[float], spacing: float) -> np.ndarray:
    """Lines at every break height and evenly spaced at <= w between consecutive breaks."""
    breaks = sorted({round(v, 9) for v in breaks})
    if len(breaks) == 1:
        return np.array(breaks)
    parts = [
        np.linspace(a, b, max(lane_count(b - a, spacing), 2))
        for a, b in zip(breaks[:-1], breaks[1:], strict=True)
    ]
    return np.unique(np.round(np.concatenate(parts), 9))


def _edge_heights(edges: list[ExposedEdge], angle: float) -> list[float]:
    """Sweep-frame heights (m) of lanes just inside the exposed edges parallel to ``angle``."""
    t = np.array([math.cos(angle), math.sin(angle)])
    n = np.array([-math.sin(angle), math.cos(angle)])
    inset = 2.0 * EDGE_INSET
    out = []
    for e in edges:
        if abs(math.sin(e.direction - angle)) < 1e-6:
            # interior on the left: above an edge running along +t, below one along -t
            out.append(float(e.a @ n) + (inset if (e.b - e.a) @ t > 0 else -inset))
    return out


def forced_heights(
    region: Polygon, angle: float, spacing: float, exposed, edges: list[ExposedEdge] | None = None
) -> tuple[float, ...]:
    """Sweep-frame heights (m) of one line grid over ``region`` at ``angle`` that sweeps the
    bands the region leaves exposed: a line just inside every exposed edge parallel to the
    lanes (beside a net or a dock), at an exposed extreme the extreme itself, at a free one
    w/2 inside it, and between consecutive such heights evenly spaced lines at <= w (the
    lane placement of ``lanes.sweep_lanes``, for the whole region at once)."""
    local = orient(rotate_map(region, -angle), 1.0)
    _, ymin, _, ymax = local.bounds
    half = 0.5 * spacing
    inset = 2.0 * EDGE_INSET
    has_exposed = exposed is not None and not exposed.is_empty
    lo_exp = has_exposed and is_exposed(local, exposed, angle, ymin, ymin + half, half)
    hi_exp = has_exposed and is_exposed(local, exposed, angle, ymax - half, ymax, half)
    lo = ymin + (inset if lo_exp else half)
    hi = ymax - (inset if hi_exp else half)
    if hi - lo <= inset:
        return (0.5 * (ymin + ymax),)
    edges = exposed_edges(region, spacing, exposed) if edges is None else edges
    forced = [y for y in _edge_heights(edges, angle) if lo < y < hi]
    return tuple(float(y) for y in _fill([lo, *forced, hi], spacing))


def forced_scan(
    region: Polygon, spacing: float, exposed, edges: list[ExposedEdge]
) -> list[tuple[int, float]]:
    """(lane segments, angle rad) of the ``forced_heights`` grids at every candidate angle,
    fewest first (ties: larger angle). A scan: an extreme counts as exposed when a vertex
    within w/2 of it lies within w/2 of ``exposed`` (the grid built afterwards uses the exact
    test), and segments are half the crossings with the boundary."""
    rings = [np.asarray(r.coords)[:, :2] for r in [region.exterior, *region.interiors]]
    a = np.concatenate([r[:-1] for r in rings])
    b = np.concatenate([r[1:] for r in rings])
    half = 0.5 * spacing
    inset = 2.0 * EDGE_INSET
    if exposed is not None and not exposed.is_empty:
        near = shapely.distance(shapely.points(a), exposed) < half
    else:
        near = np.zeros(len(a), bool)
    out = []
    for angle in candidate_angles(region):
        angle = float(angle)
        nx, ny = -math.sin(angle), math.cos(angle)
        ya, yb = a[:, 0] * nx + a[:, 1] * ny, b[:, 0] * nx + b[:, 1] * ny
        ymin, ymax = float(ya.min()), float(ya.max())
        lo = ymin + (inset if np.any(near & (ya <= ymin + half)) else half)
        hi = ymax - (inset if np.any(near & (ya >= ymax - half)) else half)
        if hi - lo <= inset:
            ys = np.array([0.5 * (ymin + ymax)])
        else:
            forced = [y for y in _edge_heights(edges, angle) if lo < y < hi]
            ys = _fill([lo, *forced, hi], spacing)
        crossings = (ya[:, None] < ys[None]) != (yb[:, None] < ys[None])
        out.append((int(crossings.sum()) // 2, angle))
    out.sort(key=lambda t: (t[0], -t[1]))
    return out


def _grid_candidate(
    region: Polygon, angle: float, heights: tuple[float, ...], spacing: float, memo: SweepMemo
) -> list[SweepCell] | None:
    """The region's boustrophedon cells at ``angle`` merged while monotone, on one grid."""
    cells = memo.cells(region, angle)
    if cells is None:
        return None
    merged = merge_monotone(cells, angle, spacing, heights=heights, unions=memo.unions(angle))
    return [SweepCell(c, angle % math.pi, _altitude(c, angle), heights) for c in merged]


def _distinct_angles(scans, count: int) -> list:
    picked: list = []
    for scan in scans:
        if all(abs(scan[1] - p[1]) > 1e-9 for p in picked):
            picked.append(scan)
        if len(picked) >= count:
            break
    return picked


def grid_decompositions(
    region: Polygon,
    lane_spacing: float,
    tries: int = GRID_TRIES,
    exposed=None,
    memo: SweepMemo | None = None,
) -> list[list[SweepCell]]:
    """Single-angle sweeps as cells, one candidate per line grid. Each candidate is the
    region's boustrophedon cells at the grid's angle, merged while monotone (and the grid
    lanes do not grow), every cell keeping that angle and the one grid, so a lane interrupted
    by a hole or notch is split there and nowhere else. The grids: the ``tries`` of
    ``grid_scan`` with the fewest lane segments (distinct angles), and the ``tries`` of
    ``forced_scan`` (grids that also sweep the bands ``exposed`` beyond the region). Grids
    whose sweep makes more than ``MAX_SWEEP_CELLS`` cells are skipped (a meandering region:
    no match for Keil + MSA). ``memo``: shared with the region's other sweep
    decompositions."""
    memo = SweepMemo() if memo is None else memo
    out = []
    for _, angle, y0 in _distinct_angles(grid_scan(region, lane_spacing), tries):
        _, ymin, _, ymax = rotate_map(region, -angle).bounds
        n = max(1, math.ceil((ymax - ymin) / lane_spacing - 1e-9))
        heights = tuple(float(y0 + lane_spacing * k) for k in range(n))
        cand = _grid_candidate(region, angle, heights, lane_spacing, memo)
        if cand is not None:
            out.append(cand)
    if exposed is None or exposed.is_empty:
        return out
    edges = exposed_edges(region, lane_spacing, exposed)
    for _, angle in _distinct_angles(forced_scan(region, lane_spacing, exposed, edges), tries):
        heights = forced_heights(region, angle, lane_spacing, exposed, edges)
        cand = _grid_candidate(region, angle, heights, lane_spacing, memo)
        if cand is not None:
            out.append(cand)
    return out
