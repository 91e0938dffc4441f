"""Mission files: GeoJSON (WGS84) -> a validated :class:`Mission` in the ``map`` frame.

The format and its ten validity rules are those of ``config/missions/README.md``. Every fault
raises :class:`MissionError` with one line naming the file, the feature and the fault, e.g.::

    bad.geojson: feature 2 (target 'north bay'): ring 0 is not closed (first position != last)

Geometry is converted to the map frame (ENU at the mission datum) by
:class:`usv_common.geodesy.LocalFrame`, then checked with shapely (OGC validity).
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field

import numpy as np
import shapely
from shapely.geometry import MultiPolygon, Point, Polygon
from shapely.validation import explain_validity

from usv_common.geodesy import LocalFrame
from usv_common.mission_header import (
    MissionFileError,
    fail,
    header_of,
    parse_document,
    position,
    read_text,
    to_map,
)
from usv_common.vehicle import DEFAULT_VEHICLE, VehicleModel

#: Clearance (m) kept beyond the hull for path-following error: 2.5 sigma of the thesis' lake
#: cross-track RMSE (0.21 m in wind, SPEC section 1).
TRACKING_MARGIN = 2.5 * 0.21


def safety_distance(vehicle: VehicleModel) -> float:
    """Distance (m) the boat's centre keeps from land, islands and dead zones: the hull's far
    corner (``footprint_radius``) plus TRACKING_MARGIN, rounded to 0.1 m."""
    return round(vehicle.footprint_radius + TRACKING_MARGIN, 1)


#: The default: 0.51 m (0.80 m x 0.64 m hull) + 0.525 m -> 1.0 m.
DEFAULT_SAFETY_DISTANCE = safety_distance(DEFAULT_VEHICLE)

ROLES = ("shoreline", "target", "dead_zone", "home")
GEOMETRY_OF_ROLE = {
    "shoreline": "Polygon",
    "target": "Polygon",
    "dead_zone": "Polygon",
    "home": "Point",
}
MAX_POLYGON_POSITIONS = 20_000  # rule 7
TARGET_TOLERANCE = 0.01  # m: coordinates carry ~1 mm; a target may touch the shore within this
OVERLAP_TOLERANCE = 0.01  # m^2: two targets sharing an edge overlap by rounding only


MissionError = MissionFileError  # one error type for the header and the features


@dataclass(frozen=True, eq=False)
class Mission:
    """A validated mission in the ``map`` frame (metres, ENU at the datum).

    ``water`` is the shoreline polygon with its islands as holes; ``cleanable`` =
    union(targets) ∩ water − union(dead zones). ``safety_distance`` (m) is how far the boat's
    centre stays from land, islands and dead zones (a planning parameter, not in the file).
    """

    name: str
    frame: LocalFrame
    lane_spacing: float  # m
    home: np.ndarray  # (2,) m, map
    water: Polygon
    targets: tuple[Polygon, ...]
    dead_zones: tuple[Polygon, ...]
    cleanable: Polygon | MultiPolygon
    target_names: tuple[str, ...] = ()
    dead_zone_names: tuple[str, ...] = ()
    safety_distance: float = DEFAULT_SAFETY_DISTANCE
    source: str = ""
    extra: dict = field(default_factory=dict)
    homes: np.ndarray | None = None  # (K, 2) m, map: usv.home's list (a fleet's), boat 1 first

    @property
    def obstacles(self) -> Polygon | MultiPolygon:
        """Dead zones as one geometry (m, map); land is the complement of ``water``."""
        return shapely.union_all(self.dead_zones) if self.dead_zones else Polygon()

    @property
    def free_water(self) -> Polygon | MultiPolygon:
        """Water the boat may enter: water − dead zones (no safety distance applied)."""
        return self.water.difference(self.obstacles) if self.dead_zones else self.water


class _Reader:
    def __init__(self, label: str, frame: LocalFrame) -> None:
        self.label = label
        self.frame = frame

    def to_map(self, where: str, lonlat: np.ndarray) -> np.ndarray:
        return to_map(self.frame, where, lonlat)

    def polygon(self, where: str, coords) -> Polygon:
        """Rules 5-8 for one Polygon geometry; returns it in the map frame."""
        if not isinstance(coords, list) or not coords:
            raise fail(where, "polygon has no rings (empty coordinates)")
        total = sum(len(r) for r in coords if isinstance(r, list))
        if total > MAX_POLYGON_POSITIONS:
            raise fail(where, f"polygon has {total} positions (max {MAX_POLYGON_POSITIONS})")
        rings = []
        for k, ring in enumerate(coords):
            if not isinstance(ring, list):
                raise fail(where, f"ring {k} is not a list of positions")
            if len(ring) < 4:
                raise fail(where, f"ring {k} has {len(ring)} positions (at least 4)")
            pts = np.array(
                [position(where, p, f"ring {k} position {i}") for i, p in enumerate(ring)]
            )
            if not np.array_equal(pts[0], pts[-1]):
                raise fail(where, f"ring {k} is not closed (first position != last)")
            rings.append(self.to_map(where, pts))
        poly = Polygon(rings[0], rings[1:])
        if not poly.is_valid:
            reason = explain_validity(poly)
            raise fail(where, f"polygon is not valid in the map frame: {reason}")
        if poly.area <= 0.0:
            raise fail(where, "polygon has zero area")
        return shapely.geometry.polygon.orient(poly, 1.0)


def _feature_label(index: int, feature) -> str:
    props = feature.get("properties") if isinstance(feature, dict) else None
    role = props.get("role") if isinstance(props, dict) else None
    name = props.get("name") if isinstance(props, dict) else None
    text = f"feature {index}"
    if isinstance(role, str):
        text += f" ({role}" + (f" '{name}'" if isinstance(name, str) else "") + ")"
    return text


def parse_mission(text: str, label: str = "mission") -> Mission:
    """Parse and validate mission GeoJSON ``text``; ``label`` names it in errors."""
    doc = parse_document(text, label)
    header = header_of(doc, label)  # rule 2: the usv member
    frame, home = header.frame, header.home

    features = doc.get("features")
    if not isinstance(features, list):
        raise fail(label, "'features' is missing or not a list")
    reader = _Reader(label, frame)

    shorelines: list[Polygon] = []
    targets: list[tuple[str, Polygon, str]] = []
    dead: list[tuple[str, Polygon]] = []
    for i, feature in enumerate(features):
        where = f"{label}: {_feature_label(i, feature)}"
        if not isinstance(feature, dict) or feature.get("type") != "Feature":
            raise fail(where, "is not a GeoJSON Feature")
        props = feature.get("properties")
        if not isinstance(props, dict):
            raise fail(where, "has no properties object")
        role = props.get("role")
        if role not in ROLES:
            raise fail(where, f"unknown role {role!r} (expected one of {', '.join(ROLES)})")
        geom = feature.get("geometry")
        gtype = geom.get("type") if isinstance(geom, dict) else None
        if gtype != GEOMETRY_OF_ROLE[role]:
            raise fail(
                where, f"geometry {gtype!r} does not match role {role} ({GEOMETRY_OF_ROLE[role]})"
            )
        fname = props.get("name") if isinstance(props.get("name"), str) else f"{role} {i}"
        coords = geom.get("coordinates")
        if role == "home":
            lonlat = position(where, coords, "point")
            xy = reader.to_map(where, np.array([lonlat]))[0]
            if np.hypot(*(xy - home)) > 0.1:
                raise fail(where, "home point differs from usv.home by more than 0.1 m")
            continue
        poly = reader.polygon(where, coords)
        if role == "shoreline":
            shorelines.append(poly)
        elif role == "target":
            targets.append((fname, poly, where))
        else:
            dead.append((fname, poly))

    # Rule 4.
    if len(shorelines) != 1:
        raise fail(label, f"needs exactly one shoreline feature, found {len(shorelines)}")
    if not targets:
        raise fail(label, "has no target feature")
    water = shorelines[0]

    # Rule 9: targets inside the water (touching shore or islands allowed) and disjoint.
    water_tol = water.buffer(TARGET_TOLERANCE)
    shapely.prepare(water_tol)
    for _, poly, where in targets:
        if not water_tol.covers(poly):
            outside = poly.difference(water).area
            raise fail(where, f"target is not inside the water ({outside:.1f} m^2 outside)")
    for a in range(len(targets)):
        for b in range(a + 1, len(targets)):
            overlap = targets[a][1].intersection(targets[b][1]).area
            if overlap > OVERLAP_TOLERANCE:
                raise fail(targets[b][2], f"overlaps target '{targets[a][0]}' by {overlap:.2f} m^2")

    # Rule 10: every home in the water and outside every dead zone.
    for i, xy in enumerate(header.homes):
        home_pt, which = Point(xy), "usv.home" if len(header.homes) == 1 else f"usv.home[{i}]"
        if not water.covers(home_pt):
            raise fail(label, f"{which} is not in the water")
        for dname, poly in dead:
            if poly.covers(home_pt):
                raise fail(label, f"{which} lies in dead zone '{dname}'")

    target_union = shapely.union_all([t[1] for t in targets])
    cleanable = target_union.intersection(water)
    if dead:
        cleanable = cleanable.difference(shapely.union_all([d[1] for d in dead]))
    cleanable = _polygonal(cleanable)
    return Mission(
        name=header.name,
        frame=frame,
        lane_spacing=header.lane_spacing,
        home=np.asarray(home, dtype=float),
        water=water,
        targets=tuple(t[1] for t in targets),
        dead_zones=tuple(d[1] for d in dead),
        cleanable=cleanable,
        target_names=tuple(t[0] for t in targets),
        dead_zone_names=tuple(d[0] for d in dead),
        source=label,
        homes=np.asarray(header.homes, dtype=float),
    )


def _polygonal(geom) -> Polygon | MultiPolygon:
    """Only the areal parts of a boolean result (drops stray lines and points)."""
    if isinstance(geom, (Polygon, MultiPolygon)):
        return geom
    polys = [g for g in getattr(geom, "geoms", []) if isinstance(g, (Polygon, MultiPolygon))]
    flat: list[Polygon] = []
    for g in polys:
        flat.extend(g.geoms if isinstance(g, MultiPolygon) else [g])
    return MultiPolygon(flat) if flat else Polygon()


def load_mission(path: str | os.PathLike) -> Mission:
    """Read and validate a mission file; raises :class:`MissionError` (one line) on any fault."""
    text, label = read_text(path)
    return parse_mission(text, label)
