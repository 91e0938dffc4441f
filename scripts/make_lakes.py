#!/usr/bin/env python3
"""Seeded random lakes: mission files (config/missions/README.md) the planner was not tuned on.

    scripts/run.sh python scripts/make_lakes.py --seed S --count K --out DIR

Lake k of seed S is drawn from ``numpy.random.default_rng([S, k])`` alone, so one lake can be
regenerated without the others. Every lake has a natural shoreline (a smooth basin, dendritic
arms, 500-3,000 vertices jagged at 0.5-5 m, scaled down on small lakes) and a random mix of:

- ``shore``: targets that follow the shore (sharing its jagged edge), ``arm``: a target filling
  a dendritic arm, ``open``: targets in open water, some with islands inside;
- ``islands``: 5-15 islands (jagged blobs), some inside targets (the target gets a hole with a
  0-3 m standoff);
- ``marina``: a main dock with 10-30 finger piers (dead zones) over a basin target;
- ``net``: a net (thin dead zone) that splits a target in two;
- ``spiral``: a spiral channel target; ``sliver``: a strip 0.6-2.5 lane spacings wide; ``neck``:
  two basins joined by a neck 0.8-2.5 lane spacings wide; ``zigzag``: a target with a
  2,000-vertex zigzag edge (1,000 reflex vertices);
- lane spacing 1.5-5 m, extent 50 m - 2 km (log-uniform), datum anywhere in +-60 deg latitude.

Each file is checked with the planner's own mission reader (all ten validity rules), and home
must reach the targets: at least ``HOME_REACH`` of the cleanable area the safety distance
leaves (1 m, the planner's default) must lie in the part of the free water, eroded by as
much, that holds home (a net across the whole lake, or a jagged neck, can cut home off). A
draw that breaks a rule is redrawn (the attempt number is part of the lake's random stream).
Sizes are kept to at most ``MAX_LANE_KM`` km of lanes (cleanable area / spacing) per lake, so
that the corpus stays quick to plan and score. Prints one JSON line per lake written.
"""

from __future__ import annotations

import argparse
import json
import math
import pathlib
import sys

import numpy as np
import shapely
import shapely.affinity
import shapely.ops
from shapely.geometry import LineString, Point, Polygon

from usv_common.geodesy import LocalFrame
from usv_planner.mission import DEFAULT_SAFETY_DISTANCE, MissionError, parse_mission

MAX_LANE_KM = 12.0  # km of lanes (cleanable area / lane spacing) per lake, at most
MAX_ATTEMPTS = 12
HOME_REACH = 0.995  # of the eroded cleanable area in home's part of the eroded free water
INGREDIENTS = (
    "shore",
    "arm",
    "open",
    "islands",
    "marina",
    "net",
    "spiral",
    "sliver",
    "neck",
    "zigzag",
)


def _polys(geom) -> list[Polygon]:
    if geom is None or geom.is_empty:
        return []
    if isinstance(geom, Polygon):
        return [geom]
    out = []
    for g in getattr(geom, "geoms", []):
        out.extend(_polys(g))
    return out


def _largest(geom) -> Polygon | None:
    ps = _polys(geom)
    return max(ps, key=lambda p: p.area) if ps else None


def _blob(rng, centre, radius: float, n: int, rough: float = 0.25) -> Polygon:
    """A star-shaped smooth blob (low harmonics) of mean radius ``radius`` (m), n vertices."""
    t = np.linspace(0, 2 * math.pi, n, endpoint=False)
    r = np.ones(n)
    for k in range(2, 6):
        r += rough / k * rng.uniform(-1, 1) * np.cos(k * t + rng.uniform(0, 2 * math.pi))
    r = radius * np.clip(r, 0.35, None)
    return Polygon(np.column_stack([centre[0] + r * np.cos(t), centre[1] + r * np.sin(t)]))


def _jag(poly: Polygon, rng, vertices: int, amplitude: float) -> Polygon | None:
    """The exterior resampled to ``vertices`` points, each moved along the normal by up to
    ``amplitude`` m (a jagged natural edge); None if that breaks the polygon."""
    ring = LineString(poly.exterior.coords)
    s = np.linspace(0, ring.length, vertices, endpoint=False)
    pts = shapely.get_coordinates(shapely.line_interpolate_point(ring, s))
    tangent = np.roll(pts, -1, axis=0) - np.roll(pts, 1, axis=0)
    normal = np.column_stack([tangent[:, 1], -tangent[:, 0]])
    normal /= np.maximum(np.hypot(*normal.T), 1e-12)[:, None]
    noise = rng.uniform(-1, 1, vertices) * amplitude
    noise += 0.5 * amplitude * np.convolve(rng.uniform(-1, 1, vertices), np.ones(5) / 5, "same")
    out = Polygon(pts + normal * noise[:, None])
    return out if out.is_valid else None


class Lake:
    """One lake under construction (map frame, metres)."""

    def __init__(self, rng: np.random.Generator, index: int) -> None:
        self.rng = rng
        self.extent = float(math.exp(rng.uniform(math.log(50), math.log(2000))))
        self.spacing = float(round(rng.uniform(1.5, 5.0), 2))
        self.kinds: list[str] = []
        self.targets: list[tuple[str, Polygon]] = []
        self.dead: list[tuple[str, str, Polygon]] = []
        self.islands: list[Polygon] = []
        self.index = index

    # -- shoreline ------------------------------------------------------------------------
    def shoreline(self, arms: int) -> None:
        rng, e = self.rng, self.extent
        basin = _blob(rng, (0.0, 0.0), 0.32 * e, 240, rough=0.5)
        basin = shapely.affinity.scale(basin, 1.0, rng.uniform(0.45, 1.0))
        parts = [basin]
        self.arm_lines: list[tuple[LineString, float]] = []
        for _ in range(arms):
            # a dendritic arm: a wandering channel from the basin edge, with side branches
            a = rng.uniform(0, 2 * math.pi)
            start = np.array(
                basin.exterior.interpolate(rng.uniform(0, 1), normalized=True).coords[0]
            )
            width = max(rng.uniform(0.03, 0.07) * e, 4 * self.spacing)
            length = rng.uniform(0.25, 0.45) * e
            pts = [start - 0.05 * e * np.array([math.cos(a), math.sin(a)])]
            for _ in range(6):
                a += rng.uniform(-0.5, 0.5)
                pts.append(pts[-1] + length / 6 * np.array([math.cos(a), math.sin(a)]))
            main = LineString(pts)
            parts.append(main.buffer(width / 2, cap_style="round", quad_segs=6))
            self.arm_lines.append((main, width))
            for k in (2, 4):
                b = a + rng.choice([-1, 1]) * rng.uniform(0.6, 1.2)
                root = np.asarray(pts[k])
                branch = LineString(
                    [root, root + 0.5 * length / 2 * np.array([math.cos(b), math.sin(b)])]
                )
                parts.append(branch.buffer(0.6 * width / 2, cap_style="round", quad_segs=6))
        shape = _largest(shapely.union_all(parts).buffer(0.02 * e).buffer(-0.02 * e))
        amplitude = min(rng.uniform(0.5, 5.0), 0.004 * e + 0.3)
        n = int(rng.integers(500, 3001))
        self.outer = None
        for _ in range(4):
            jagged = _jag(shape, rng, n, amplitude)
            if jagged is not None:
                self.outer = jagged
                break
            amplitude *= 0.6
        if self.outer is None:
            raise ValueError("jagged shoreline not valid")
        self.jag_amplitude = amplitude
        # offsets are taken of the smooth outline (fast; the jagged edge is within the
        # amplitude of it): GEOS buffers of a spiky 3,000-gon take seconds
        self.smooth = shape

    def water(self) -> Polygon:
        return Polygon(self.outer.exterior.coords, [i.exterior.coords for i in self.islands])

    def free_spot(self, radius: float, inside=None) -> np.ndarray | None:
        """A random point at least ``radius`` inside the water (and ``inside``), away from
        islands, targets and dead zones placed so far."""
        region = self.smooth.buffer(-radius - self.jag_amplitude)
        if inside is not None:
            region = region.intersection(inside)
        taken = [i.buffer(radius) for i in self.islands] + [
            t.buffer(radius) for _, t in self.targets
        ]
        taken += [d.buffer(radius) for _, _, d in self.dead]
        if taken:
            region = region.difference(shapely.union_all(taken))
        if region.is_empty or region.area <= 0:
            return None
        minx, miny, maxx, maxy = region.bounds
        for _ in range(200):
            p = np.array([self.rng.uniform(minx, maxx), self.rng.uniform(miny, maxy)])
            if region.contains(Point(p)):
                return p
        return None

    # -- ingredients ----------------------------------------------------------------------
    def add_target(self, name: str, poly, standoff: float = 0.0) -> Polygon | None:
        """Clip to the water (islands with a standoff), minus other targets; the largest piece."""
        geom = poly.intersection(self.outer)
        if self.islands:
            geom = geom.difference(shapely.union_all([i.buffer(standoff) for i in self.islands]))
        for _, t in self.targets:
            geom = geom.difference(t.buffer(0.05))
        piece = _largest(geom)
        if piece is None or piece.area < 4 * self.spacing**2:
            return None
        piece = shapely.make_valid(piece.simplify(0.01))
        piece = _largest(piece)
        if piece is None or not piece.is_valid:
            return None
        self.targets.append((name, piece))
        return piece

    def shore_target(self) -> None:
        rng, e = self.rng, self.extent
        depth = rng.uniform(0.05, 0.18) * e + self.spacing
        p = np.array(self.outer.exterior.interpolate(rng.uniform(0, 1), normalized=True).coords[0])
        box = Point(p).buffer(rng.uniform(0.15, 0.35) * e, quad_segs=4)
        band = self.outer.intersection(box).difference(self.smooth.buffer(-depth))
        self.add_target(f"shore_{len(self.targets)}", band)

    def arm_target(self) -> None:
        if not self.arm_lines:
            return
        line, width = self.arm_lines[int(self.rng.integers(len(self.arm_lines)))]
        self.add_target(f"arm_{len(self.targets)}", line.buffer(width, cap_style="flat"))

    def open_target(self, radius: float | None = None) -> Polygon | None:
        rng, e = self.rng, self.extent
        radius = radius or rng.uniform(0.06, 0.16) * e + 2 * self.spacing
        c = self.free_spot(radius * 1.05)
        if c is None:
            return None
        blob = _blob(rng, c, radius, int(rng.integers(12, 80)), rough=0.6)
        return self.add_target(f"open_{len(self.targets)}", blob)

    def place_islands(self, count: int, inside: list[Polygon]) -> None:
        rng, e = self.rng, self.extent
        for k in range(count):
            radius = rng.uniform(0.01, 0.04) * e + 1.0
            zone = inside[k % len(inside)] if inside and k % 3 == 0 else None
            c = self.free_spot(radius * 1.6 + 2.0, zone)
            if c is None:
                continue
            isl = _blob(rng, c, radius, int(rng.integers(16, 90)), rough=0.5)
            isl = _jag(isl, rng, len(isl.exterior.coords) * 2, min(0.3 * radius, 1.5)) or isl
            self.islands.append(isl)

    def marina(self) -> None:
        rng = self.rng
        fingers = int(rng.integers(10, 31))
        pitch = self.spacing * rng.uniform(2.0, 5.0)
        finger_len = rng.uniform(6.0, 20.0)
        basin = rng.uniform(2.0, 6.0) * self.spacing
        width = fingers * pitch
        depth = 3.0 + finger_len + basin
        c = self.free_spot(0.6 * math.hypot(width, depth) + 3.0)
        if c is None:
            return
        a = rng.uniform(0, math.pi)

        def place(g):
            return shapely.affinity.translate(
                shapely.affinity.rotate(g, a, origin=(0, 0), use_radians=True), c[0], c[1]
            )

        x0, y0 = -width / 2, -depth / 2
        dock = place(shapely.box(x0, y0, x0 + width, y0 + 2.5))
        self.dead.append((f"main_dock_{self.index}", "dock", dock))
        fw = rng.uniform(0.8, 2.0)
        for k in range(fingers):
            x = x0 + (k + 0.5) * pitch
            self.dead.append(
                (
                    f"pier_{k}",
                    "dock",
                    place(shapely.box(x - fw / 2, y0 + 2.0, x + fw / 2, y0 + 2.5 + finger_len)),
                )
            )
        area = place(shapely.box(x0 - pitch / 2, y0 + 1.0, x0 + width + pitch / 2, y0 + depth))
        self.add_target(f"marina_{len(self.targets)}", area)
        self.kinds.append("marina")

    def net(self) -> None:
        if not self.targets:
            return
        rng = self.rng
        name, t = self.targets[int(rng.integers(len(self.targets)))]
        c = np.asarray(t.representative_point().coords[0])
        a = rng.uniform(0, math.pi)
        minx, miny, maxx, maxy = t.bounds
        half = 0.5 * math.hypot(maxx - minx, maxy - miny)
        d = np.array([math.cos(a), math.sin(a)])
        line = LineString([c - d * half, c + d * half])
        net = line.buffer(rng.uniform(0.15, 0.75), cap_style="flat")
        # a net across the target (ends just beyond its edge): it splits the target, not the lake
        net = net.intersection(t.buffer(2.0))
        if net.is_empty:
            return
        self.dead.append((f"net_{len(self.dead)}", "fishing_net", _largest(net)))
        self.kinds.append("net")

    def spiral(self) -> None:
        rng, w = self.rng, self.spacing
        channel = w * rng.uniform(2.0, 8.0)
        pitch = channel * rng.uniform(1.6, 3.0)
        turns = rng.uniform(1.5, 3.0)
        r_out = pitch * (turns + 1)
        c = self.free_spot(r_out + channel)
        if c is None:
            return
        t = np.linspace(0, turns * 2 * math.pi, int(200 * turns))
        r = pitch * (1 + t / (2 * math.pi))
        curve = LineString(np.column_stack([c[0] + r * np.cos(t), c[1] + r * np.sin(t)]))
        self.add_target(f"spiral_{len(self.targets)}", curve.buffer(channel / 2, quad_segs=4))
        self.kinds.append("spiral")

    def sliver(self) -> None:
        rng, w, e = self.rng, self.spacing, self.extent
        width = w * rng.uniform(0.6, 2.5)
        length = rng.uniform(0.1, 0.3) * e + 5 * w
        c = self.free_spot(0.5 * length + width)
        if c is None:
            return
        a = rng.uniform(0, math.pi)
        d = np.array([math.cos(a), math.sin(a)]) * length / 2
        strip = LineString(
            [
                c - d,
                c + rng.uniform(-0.2, 0.2) * length * np.array([-d[1], d[0]]) / length * 2,
                c + d,
            ]
        )
        self.add_target(
            f"sliver_{len(self.targets)}",
            strip.buffer(width / 2, cap_style="flat", join_style="mitre"),
        )
        self.kinds.append("sliver")

    def neck(self) -> None:
        rng, w, e = self.rng, self.spacing, self.extent
        radius = rng.uniform(0.04, 0.1) * e + 3 * w
        gap = radius * rng.uniform(2.2, 3.0)
        c = self.free_spot(radius + gap / 2 + 2)
        if c is None:
            return
        a = rng.uniform(0, math.pi)
        d = np.array([math.cos(a), math.sin(a)]) * gap / 2
        one = _blob(rng, c - d, radius, 24, 0.3)
        two = _blob(rng, c + d, radius * rng.uniform(0.6, 1.0), 24, 0.3)
        neck = LineString([c - d, c + d]).buffer(w * rng.uniform(0.8, 2.5) / 2, cap_style="flat")
        self.add_target(f"neck_{len(self.targets)}", shapely.union_all([one, two, neck]))
        self.kinds.append("neck")

    def zigzag(self) -> None:
        rng, w = self.rng, self.spacing
        teeth = 999  # 2 * 999 + 1 zigzag positions + 2 base corners: 2,001 vertices
        length = min(teeth * rng.uniform(0.4, 1.2), rng.uniform(0.25, 0.5) * self.extent)
        height = rng.uniform(0.08, 0.25) * length + 4 * w
        depth = rng.uniform(0.5, 3.0) * w
        c = self.free_spot(0.5 * math.hypot(length, height + depth) + 2)
        if c is None:
            return
        xs = np.linspace(-length / 2, length / 2, 2 * teeth + 1)
        ys = np.where(np.arange(len(xs)) % 2 == 0, height / 2, height / 2 + depth)
        ring = [
            (-length / 2, -height / 2),
            (length / 2, -height / 2),
            *zip(xs[::-1], ys[::-1], strict=True),
        ]
        poly = shapely.affinity.rotate(Polygon(ring), rng.uniform(0, 180), origin=(0, 0))
        self.add_target(f"zigzag_{len(self.targets)}", shapely.affinity.translate(poly, c[0], c[1]))
        self.kinds.append("zigzag")

    # -- budget and home ------------------------------------------------------------------
    def trim_to_budget(self) -> None:
        """Drop the largest targets while the lanes exceed MAX_LANE_KM."""

        def lanes_km():
            water = self.water()
            dead = shapely.union_all([d for _, _, d in self.dead]) if self.dead else Polygon()
            area = (
                shapely.union_all([t for _, t in self.targets])
                .intersection(water)
                .difference(dead)
                .area
            )
            return area / self.spacing / 1000.0

        while len(self.targets) > 1 and lanes_km() > MAX_LANE_KM:
            k = max(range(len(self.targets)), key=lambda i: self.targets[i][1].area)
            self.targets.pop(k)
        if self.targets and lanes_km() > MAX_LANE_KM:
            # one target left, still too big: shrink it about its centroid
            name, t = self.targets[0]
            f = math.sqrt(MAX_LANE_KM / lanes_km()) * 0.95
            self.targets[0] = (
                name,
                shapely.affinity.scale(t, f, f, origin="centroid").intersection(self.water()),
            )

    def home(self) -> np.ndarray:
        dead = shapely.union_all([d for _, _, d in self.dead]) if self.dead else Polygon()
        inner = self.smooth.buffer(-3.0 - self.jag_amplitude)
        islands = [i.buffer(3.0) for i in self.islands]
        free = inner.difference(shapely.union_all([dead.buffer(3.0), *islands]))
        # near the shore, like a slipway
        band = free.difference(self.smooth.buffer(-0.08 * self.extent - 6.0))
        zone = band if not band.is_empty else free
        p = shapely.ops.nearest_points(zone, Point(self.rng.uniform(-1, 1, 2) * self.extent))[0]
        return np.asarray(p.coords[0])


def draw_lake(seed: int, index: int, attempt: int) -> tuple[dict, list[str]]:
    """One lake as a mission document (GeoJSON dict) and the ingredients it holds."""
    rng = np.random.default_rng([seed, index, attempt])
    lake = Lake(rng, index)
    picks = set(rng.choice(INGREDIENTS, size=int(rng.integers(3, 6)), replace=False).tolist())
    if lake.extent < 150:
        picks -= {"marina", "zigzag"}
        picks |= {"shore"}
    lake.shoreline(arms=int(rng.integers(1, 4)) if "arm" in picks else int(rng.integers(0, 2)))
    kinds = ["shoreline"]
    if "arm" in picks:
        lake.arm_target()
        kinds.append("arm")
    if "shore" in picks or len(picks) < 3:
        for _ in range(int(rng.integers(1, 3))):
            lake.shore_target()
        kinds.append("shore")
    opens = []
    if "open" in picks or "islands" in picks:
        for _ in range(int(rng.integers(1, 3))):
            t = lake.open_target()
            if t is not None:
                opens.append(t)
        kinds.append("open")
    if "islands" in picks:
        # islands inside the open targets: the targets are redrawn around them
        count = int(rng.integers(5, 16))
        lake.targets = [(n, t) for n, t in lake.targets if not n.startswith("open")]
        lake.place_islands(count, opens)
        for t in opens:
            lake.add_target(f"open_{len(lake.targets)}", t, standoff=float(rng.uniform(0, 3)))
        kinds.append("islands")
    for kind in ("marina", "spiral", "sliver", "neck", "zigzag"):
        if kind in picks:
            getattr(lake, kind)()
    if "net" in picks:
        lake.net()
    kinds.extend(k for k in lake.kinds if k not in kinds)
    if not lake.targets:
        lake.open_target(radius=0.1 * lake.extent + 3 * lake.spacing) or lake.shore_target()
    lake.trim_to_budget()
    if not lake.targets:
        raise ValueError("no target")
    return _document(lake, seed, index), kinds


def _document(lake: Lake, seed: int, index: int) -> dict:
    rng = lake.rng
    lat0, lon0 = float(rng.uniform(-60, 60)), float(rng.uniform(-179, 179))
    frame = LocalFrame(lat0, lon0)

    def ring(coords) -> list:
        xy = np.asarray(coords, float)[:, :2]
        lat, lon = frame.to_geodetic(xy[:, 0], xy[:, 1])
        pts = [[round(float(b), 8), round(float(a), 8)] for a, b in zip(lat, lon, strict=True)]
        pts[-1] = pts[0]
        return pts

    def polygon(p: Polygon) -> dict:
        if p.geom_type != "Polygon":  # a feature the draw cut in two (make_lake redraws)
            raise ValueError(f"a feature is a {p.geom_type}, not one polygon")
        p = shapely.geometry.polygon.orient(p, 1.0)
        return {
            "type": "Polygon",
            "coordinates": [ring(p.exterior.coords)] + [ring(r.coords) for r in p.interiors],
        }

    name = f"lake_{seed}_{index:03d}"
    home = ring([lake.home()] * 2)[0]
    feats = [
        {
            "type": "Feature",
            "properties": {"role": "shoreline", "name": name},
            "geometry": polygon(lake.water()),
        }
    ]
    for tname, t in lake.targets:
        feats.append(
            {
                "type": "Feature",
                "properties": {"role": "target", "name": tname},
                "geometry": polygon(t),
            }
        )
    for dname, kind, d in lake.dead:
        feats.append(
            {
                "type": "Feature",
                "properties": {"role": "dead_zone", "name": dname, "kind": kind},
                "geometry": polygon(d),
            }
        )
    feats.append(
        {
            "type": "Feature",
            "properties": {"role": "home"},
            "geometry": {"type": "Point", "coordinates": home},
        }
    )
    return {
        "type": "FeatureCollection",
        "usv": {
            "name": name,
            "datum": {"lat": lat0, "lon": lon0},
            "lane_spacing_m": lake.spacing,
            "home": home,
        },
        "features": feats,
    }


def home_reach(mission) -> float:
    """Share of the cleanable area eroded by the safety distance that lies in the component
    of the free water (eroded by as much, plus 1 cm) holding home (1.0: nothing cut off)."""
    s = DEFAULT_SAFETY_DISTANCE
    eroded = mission.cleanable.buffer(-s, quad_segs=8)
    if eroded.area <= 0:
        return 1.0
    home = Point(mission.home)
    parts = _polys(mission.free_water.buffer(-(s + 0.01), quad_segs=8))
    if not parts:
        return 0.0
    comp = min(parts, key=lambda p: p.distance(home))
    return float(eroded.intersection(comp.buffer(0.02)).area / eroded.area)


def make_lake(seed: int, index: int) -> tuple[dict, list[str]]:
    """A valid lake (checked by the mission reader, home reaching the targets), redrawn until
    one is."""
    last = None
    for attempt in range(MAX_ATTEMPTS):
        try:
            doc, kinds = draw_lake(seed, index, attempt)
            mission = parse_mission(json.dumps(doc), doc["usv"]["name"])
            if home_reach(mission) < HOME_REACH:
                raise ValueError(f"home reaches only {home_reach(mission):.3f} of the targets")
            return doc, kinds
        except (MissionError, ValueError, shapely.errors.GEOSException) as exc:
            last = exc
    raise RuntimeError(f"lake {seed}/{index}: no valid draw in {MAX_ATTEMPTS} attempts ({last})")


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seed", type=int, required=True)
    ap.add_argument("--count", type=int, required=True)
    ap.add_argument("--out", required=True)
    ap.add_argument("--first", type=int, default=0, help="index of the first lake (default 0)")
    a = ap.parse_args(argv)
    if a.count < 0 or a.seed < 0:
        print("make_lakes: --seed and --count must be >= 0", file=sys.stderr)
        return 2
    out = pathlib.Path(a.out)
    out.mkdir(parents=True, exist_ok=True)
    for index in range(a.first, a.first + a.count):
        doc, kinds = make_lake(a.seed, index)
        path = out / f"{doc['usv']['name']}.geojson"
        path.write_text(json.dumps(doc))
        shore = next(f for f in doc["features"] if f["properties"]["role"] == "shoreline")
        print(
            json.dumps(
                {
                    "lake": path.name,
                    "ingredients": kinds,
                    "lane_spacing_m": doc["usv"]["lane_spacing_m"],
                    "shore_vertices": len(shore["geometry"]["coordinates"][0]),
                    "islands": len(shore["geometry"]["coordinates"]) - 1,
                    "targets": sum(f["properties"]["role"] == "target" for f in doc["features"]),
                    "dead_zones": sum(
                        f["properties"]["role"] == "dead_zone" for f in doc["features"]
                    ),
                }
            ),
            flush=True,
        )
    return 0


if __name__ == "__main__":
    sys.exit(main())
