"""The operator station's state, without ROS: mission editing, the plan, the live picture, modes.

``Station`` is what the HTTP server (usv_bringup.operator_http) serves and what the ROS node
(usv_bringup.operator_station) feeds. Everything is in the ``map`` frame (ENU at the mission
datum, metres; yaw rad from +x counter-clockwise); the page draws the lake from the mission file
in that frame, so no map tiles are needed at the lake.

The node supplies a ``Backend``: ``plan(mission_path)`` asks the coverage planner for a plan
(a ``PlanView``), ``command(name, home_path)`` sends an operator command to the path follower.
Both may raise ``BackendError`` (one line); the station then reports it and changes nothing.

Thread safety: the HTTP server's threads and the ROS executor call in at once; one lock guards
the state, and the backend is called outside it.
"""

from __future__ import annotations

import collections
import json
import math
import os
import re
import threading
import time
from dataclasses import dataclass, field
from typing import Protocol

import numpy as np
import shapely
import shapely.ops
from shapely.geometry import LineString, Point

from usv_planner.api import free_space, reachable_area
from usv_planner.mission import Mission, MissionError, parse_mission

#: The station's modes, as /api/state reports them.
MODES = ("idle", "planned", "running", "paused", "returning", "stopped", "done")
COMMANDS = ("start", "pause", "resume", "return_home", "stop")
#: usv_msgs/FollowerStatus STATE_* -> mode (IDLE is idle or planned, see Station.mode).
FOLLOWER_MODES = {1: "running", 2: "done", 3: "stopped", 4: "stopped", 5: "paused", 6: "returning"}
DIAGNOSTIC_LEVELS = {0: "OK", 1: "WARN", 2: "ERROR", 3: "STALE"}
#: A /diagnostics entry not refreshed for this long (s, station clock) is reported STALE.
DIAGNOSTIC_STALE_S = 5.0
TRACK_STEP_M = 0.25  # the track keeps a point each time the boat moved this far
SWEPT_UPDATE_S = 1.0  # the swept area is recomputed at most this often (station clock)
MAX_EVENTS = 500
EDITABLE_ROLES = ("target", "dead_zone")
_FEATURE = re.compile(r": feature (\d+)")


class BackendError(RuntimeError):
    """The planner or the follower refused or did not answer (one-line message)."""


class RequestError(ValueError):
    """A request the station refuses (HTTP 4xx): ``status`` and a one-line ``reason``."""

    def __init__(self, status: int, reason: str, feature: int | None = None) -> None:
        super().__init__(reason)
        self.status = status
        self.reason = reason
        self.feature = feature


@dataclass
class PlanView:
    """A plan as the page draws it (map frame, m).

    cells: [{"id", "polygon": [[x, y], ...], "sweep_angle", "lane_count", "visit_order"}];
    path: [[x, y], ...]; segments: [{"kind": lane|turn|transit, "cell", "start", "end"}]
    (indices into path, inclusive); stats: the plan.json figures (plan.sh's).
    """

    cells: list[dict]
    path: list[list[float]]
    segments: list[dict]
    stats: dict

    def as_dict(self) -> dict:
        return {
            "cells": self.cells,
            "path": self.path,
            "segments": self.segments,
            "stats": self.stats,
        }


def plan_view_of(plan) -> PlanView:
    """PlanView of a usv_planner.api.Plan (the stats are plan.sh's plan.json figures)."""
    cells = [
        {
            "id": c.id,
            "polygon": _ring(np.asarray(c.polygon.exterior.coords)),
            "sweep_angle": c.sweep_angle,
            "lane_count": c.lane_count,
            "visit_order": c.visit_order,
        }
        for c in plan.cells
    ]
    segments = [
        {"kind": s.kind, "cell": s.cell_id, "start": s.start, "end": s.end} for s in plan.segments
    ]
    stats = {"mission": plan.mission.name, **plan.stats}
    return PlanView(cells, _ring(plan.path), segments, stats)


def _ring(xy: np.ndarray) -> list[list[float]]:
    return [[round(float(x), 3), round(float(y), 3)] for x, y in np.asarray(xy).reshape(-1, 2)]


class Backend(Protocol):
    def plan(self, mission_path: str) -> PlanView: ...

    def command(self, command: str, home_path: np.ndarray | None) -> str: ...


# --------------------------------------------------------------------------- mission documents


def mission_view(doc: dict, mission: Mission) -> dict:
    """The mission as the page edits it: every feature in the map frame, in file order.

    features: [{"index", "role", "name", "rings": [[[x, y], ...], ...], "editable"}]; shoreline
    rings are the shore and its islands; home is a point (``rings`` = [[[x, y]]]).
    """
    frame = mission.frame
    features = []
    for i, feat in enumerate(doc.get("features", [])):
        props = feat.get("properties", {})
        geom = feat.get("geometry", {})
        role = props.get("role")
        if geom.get("type") == "Point":
            rings = [[geom["coordinates"]]]
        else:
            rings = geom.get("coordinates", [])
        map_rings = []
        for ring in rings:
            lonlat = np.asarray(ring, dtype=float)[:, :2]
            x, y = frame.to_map(lonlat[:, 1], lonlat[:, 0])
            map_rings.append(_ring(np.column_stack([x, y])))
        features.append(
            {
                "index": i,
                "role": role,
                "name": props.get("name") if isinstance(props.get("name"), str) else "",
                "rings": map_rings,
                "editable": role in EDITABLE_ROLES,
            }
        )
    return {
        "name": mission.name,
        "datum": {"lat": frame.datum_lat, "lon": frame.datum_lon},
        "lane_spacing_m": mission.lane_spacing,
        "home": _ring(mission.home)[0],
        "features": features,
    }


def _finite_ring(where: str, ring) -> np.ndarray:
    if not isinstance(ring, list) or not all(
        isinstance(p, list) and len(p) == 2 and all(_is_number(v) for v in p) for p in ring
    ):
        raise RequestError(400, f"{where}: a ring is not a list of [x, y] numbers")
    xy = np.asarray(ring, dtype=float).reshape(-1, 2)
    if not np.all(np.isfinite(xy)):
        raise RequestError(400, f"{where}: a coordinate is not finite")
    return xy


def _is_number(value) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool)


def edited_document(doc: dict, mission: Mission, features: object) -> dict:
    """The mission document with the page's features (map frame) in place of its own.

    ``features``: the page's list in its order, each {"role", "name", "rings", "index"}. The
    shoreline and home are always taken from ``doc`` (the page cannot move the lake): a page
    entry of those roles stands for ``doc``'s feature ``index``, and any the page left out are
    appended, so a fault's feature number is the page's index. Target and dead-zone rings are
    closed here and converted to [lon, lat]. Raises RequestError (400) on a malformed list;
    validity is parse_mission's job.
    """
    if not isinstance(features, list) or len(features) > 10_000:
        raise RequestError(400, "'features' must be a list of at most 10000 features")
    source = doc.get("features", [])
    fixed = {
        i for i, f in enumerate(source) if f.get("properties", {}).get("role") not in EDITABLE_ROLES
    }
    out, used = [], set()
    for k, feat in enumerate(features):
        where = f"feature {k}"
        if not isinstance(feat, dict):
            raise RequestError(400, f"{where}: not an object")
        role, index = feat.get("role"), feat.get("index")
        if role not in EDITABLE_ROLES:
            if isinstance(index, int) and index in fixed and index not in used:
                out.append(source[index])
                used.add(index)
            continue
        out.append(_edited_feature(where, feat, mission, source))
    out += [source[i] for i in sorted(fixed - used)]
    return {**doc, "features": out}


def _edited_feature(where: str, feat: dict, mission: Mission, source: list) -> dict:
    name = feat.get("name", "")
    if not isinstance(name, str) or len(name) > 200:
        raise RequestError(400, f"{where}: name must be a string of at most 200 characters")
    rings = feat.get("rings")
    if not isinstance(rings, list) or not rings or len(rings) > 1000:
        raise RequestError(400, f"{where}: rings must be a non-empty list")
    coords = []
    for ring in rings:
        xy = _finite_ring(where, ring)
        if len(xy) and not np.array_equal(xy[0], xy[-1]):
            xy = np.vstack([xy, xy[:1]])
        lat, lon = mission.frame.to_geodetic(xy[:, 0], xy[:, 1])
        coords.append(
            [[round(float(a), 9), round(float(b), 9)] for a, b in zip(lon, lat, strict=True)]
        )
    props = {"role": feat["role"], **({"name": name} if name else {})}
    index = feat.get("index")
    if isinstance(index, int) and 0 <= index < len(source):
        # Keep the other properties (e.g. a dead zone's kind) of an edited feature.
        old = source[index].get("properties", {})
        if old.get("role") == feat["role"]:
            props = {**old, **props}
    return {
        "type": "Feature",
        "properties": props,
        "geometry": {"type": "Polygon", "coordinates": coords},
    }


def fault_feature(message: str) -> int | None:
    """The feature index a parse_mission error line names, if any."""
    m = _FEATURE.search(message)
    return int(m.group(1)) if m else None


# --------------------------------------------------------------------------- the station


@dataclass
class Telemetry:
    """The live picture (map frame; times on the station's monotonic clock, s)."""

    pose: tuple[float, float, float] | None = None  # x m, y m, yaw rad
    speed: float = 0.0  # m/s over ground
    follower_state: int | None = None  # usv_msgs/FollowerStatus STATE_*
    follower_message: str = ""
    progress: float = 0.0
    cross_track_m: float = 0.0
    path_length_m: float = 0.0
    battery: dict | None = None
    health: dict = field(default_factory=dict)  # name -> {"level", "message", "t"}
    pose_time: float = -math.inf


class Station:
    """The operator station (see the module docstring).

    mission_path: the mission file loaded at start ("" for none). save_dir: where saved
    missions go (``<save_dir>/<name>.geojson``). clock: monotonic seconds (tests inject one).
    """

    def __init__(
        self,
        backend: Backend,
        mission_path: str = "",
        save_dir: str = "",
        clock=time.monotonic,
    ) -> None:
        self.backend = backend
        self.save_dir = save_dir
        self.clock = clock
        self.lock = threading.RLock()
        self.doc: dict | None = None
        self.mission: Mission | None = None
        self.mission_path = ""
        self.saved = False  # the mission on disk is the one shown
        self.plan: PlanView | None = None
        self.live = Telemetry()
        self.track: list[list[float]] = []
        self.events: collections.deque = collections.deque(maxlen=MAX_EVENTS)
        self.event_seq = 0
        self._sweeping = False
        self._swept = shapely.Polygon()
        self._swept_pending: list[list[float]] = []
        self._swept_time = -math.inf
        self._swept_version = 0
        self._reachable = None
        self._free_space = None
        self.commanded = ""  # the last accepted command
        if mission_path:
            try:
                with open(mission_path, encoding="utf-8") as fh:
                    text = fh.read()
                self.load_text(text, os.path.basename(mission_path), path=mission_path)
            except (OSError, RequestError) as exc:
                self.event("ERROR", f"mission {mission_path}: {getattr(exc, 'reason', exc)}")

    # ----------------------------------------------------------------- events
    def event(self, level: str, text: str) -> None:
        """One line in the event log (level: INFO, WARN, ERROR)."""
        with self.lock:
            self.event_seq += 1
            self.events.append(
                {"seq": self.event_seq, "t": time.time(), "level": level, "text": text}
            )

    def events_since(self, seq: int) -> list[dict]:
        with self.lock:
            return [e for e in self.events if e["seq"] > seq]

    # ----------------------------------------------------------------- mission
    def load_text(self, text: str, label: str, path: str = "") -> dict:
        """Load a mission from GeoJSON text (validated by parse_mission); returns its view."""
        try:
            mission = parse_mission(text, label)
        except MissionError as exc:
            raise RequestError(422, str(exc), fault_feature(str(exc))) from None
        doc = json.loads(text)
        with self.lock:
            self.doc, self.mission = doc, mission
            self.mission_path, self.saved = path, bool(path)
            self.plan = None
            self._reachable = self._free_space = None
            self._reset_sweep()
        self.event("INFO", f"mission '{mission.name}' loaded ({label})")
        return self.mission_view()

    def mission_view(self) -> dict | None:
        with self.lock:
            if self.doc is None or self.mission is None:
                return None
            view = mission_view(self.doc, self.mission)
            view["path"] = self.mission_path
            view["saved"] = self.saved
            return view

    def save_features(self, features: object) -> dict:
        """Validate the page's edited features with the mission rules and write the file."""
        with self.lock:
            if self.doc is None or self.mission is None:
                raise RequestError(409, "no mission loaded")
            doc = edited_document(self.doc, self.mission, features)
            name = self.mission.name
        text = json.dumps(doc, indent=1)
        label = f"{name}.geojson"
        try:
            mission = parse_mission(text, label)
        except MissionError as exc:
            raise RequestError(422, str(exc), fault_feature(str(exc))) from None
        path = os.path.join(self.save_dir or ".", label)
        try:
            os.makedirs(os.path.dirname(path) or ".", exist_ok=True)
            tmp = path + ".tmp"
            with open(tmp, "w", encoding="utf-8") as fh:
                fh.write(text)
            os.replace(tmp, path)
        except OSError as exc:
            raise RequestError(500, f"cannot write {path}: {exc.strerror or exc}") from None
        with self.lock:
            self.doc, self.mission, self.mission_path, self.saved = doc, mission, path, True
            self.plan = None
            self._reachable = self._free_space = None
        self.event("INFO", f"mission saved: {path}")
        return self.mission_view()

    # ----------------------------------------------------------------- plan and commands
    def request_plan(self) -> dict:
        with self.lock:
            if self.mission is None or not self.saved:
                raise RequestError(409, "save the mission before planning it")
            path = self.mission_path
        if self.mode() in ("running", "paused", "returning"):
            raise RequestError(409, "the boat is under way: stop it before planning again")
        try:
            plan = self.backend.plan(path)
        except BackendError as exc:
            self.event("ERROR", f"plan: {exc}")
            raise RequestError(422, str(exc), fault_feature(str(exc))) from None
        self.set_plan(plan)
        return plan.as_dict()

    def set_plan(self, plan: PlanView, announced: bool = False) -> None:
        """The plan the follower has (from the station's request, or published by the planner
        at start: ``announced``); the swept area restarts."""
        with self.lock:
            mission = self.mission
            if announced and self.plan is not None and self.plan.path == plan.path:
                return  # the latched copy of the plan the station asked for
        reach = reachable_area(mission, mission.lane_spacing) if mission is not None else None
        with self.lock:
            self.plan = plan
            self._reachable = reach
            self._reset_sweep()
        s = plan.stats
        self.event(
            "INFO",
            f"planned: {s.get('cells')} cells, {s.get('turns')} turns, "
            f"{s.get('length_m', 0.0):.0f} m" + (" (from coverage/plan)" if announced else ""),
        )

    def command(self, name: object) -> str:
        """Send an operator command; returns the follower's answer. RequestError if refused."""
        if name not in COMMANDS:
            raise RequestError(400, f"unknown command {name!r} (one of {', '.join(COMMANDS)})")
        with self.lock:
            has_plan = self.plan is not None
        if name == "start" and not has_plan:
            raise RequestError(409, "no plan: ask for a plan before starting")
        home = self.home_transit() if name == "return_home" else None
        try:
            answer = self.backend.command(name, home)
        except BackendError as exc:
            self.event("WARN", f"{name}: {exc}")
            raise RequestError(409, f"{name}: {exc}") from None
        with self.lock:
            self.commanded = name
            if name == "start":
                self._sweeping = True
        self.event("INFO", f"operator: {name}: {answer}")
        return answer

    def home_transit(self) -> np.ndarray | None:
        """Shortest collision-free path (M, 2) m from the boat to home, or None (the follower
        then goes straight home)."""
        with self.lock:
            mission, pose = self.mission, self.live.pose
        if mission is None or pose is None:
            return None
        if self._free_space is None:
            self._free_space = free_space(mission, mission.safety_distance)
        space = self._free_space
        start = np.asarray(pose[:2], dtype=float)
        lead = [start]
        if space.component(start) < 0 and not space.geometry.is_empty:
            # Too close to land or a dead zone: first to the nearest point of the free space.
            inner = space.geometry.buffer(-0.05)
            target = inner if not inner.is_empty else space.geometry
            start = np.asarray(shapely.ops.nearest_points(target, Point(start))[0].coords[0])
        try:
            path = space.shortest_paths(np.array([start, mission.home])).path(0, 1)
        except ValueError:
            self.event("WARN", "no collision-free transit home found: going straight home")
            return None
        return np.vstack([lead, path]) if lead[0] is not start else path

    # ----------------------------------------------------------------- telemetry (ROS side)
    def on_pose(self, x: float, y: float, yaw: float, speed: float) -> None:
        if not all(math.isfinite(v) for v in (x, y, yaw, speed)):
            return
        with self.lock:
            self.live.pose, self.live.speed = (x, y, yaw), speed
            self.live.pose_time = self.clock()
            last = self.track[-1] if self.track else None
            if last is None or math.hypot(x - last[0], y - last[1]) >= TRACK_STEP_M:
                point = [round(x, 3), round(y, 3)]
                self.track.append(point)
                if self._sweeping and self.live.follower_state == 1:
                    self._swept_pending.append(point)
                elif self._swept_pending and self._swept_pending[-1] is not None:
                    self._swept_pending.append(None)  # a gap: not swept in between

    def on_follower_status(
        self, state: int, progress: float, cross_track: float, path_length: float, message: str
    ) -> None:
        with self.lock:
            previous = (self.live.follower_state, self.live.follower_message)
            self.live.follower_state = int(state)
            self.live.progress = (
                min(max(float(progress), 0.0), 1.0) if math.isfinite(progress) else 0.0
            )
            self.live.cross_track_m = float(cross_track) if math.isfinite(cross_track) else 0.0
            self.live.path_length_m = float(path_length)
            self.live.follower_message = message
        if previous != (int(state), message):
            self.event("INFO", f"path_follower: {message}")

    def on_diagnostic(self, name: str, level: int, message: str) -> None:
        with self.lock:
            old = self.live.health.get(name)
            text = DIAGNOSTIC_LEVELS.get(int(level), "ERROR")
            self.live.health[name] = {"level": text, "message": message, "t": self.clock()}
        if old is None or old["level"] != text:
            if old is not None or text != "OK":
                self.event("INFO" if text == "OK" else "WARN", f"{name}: {text}: {message}")

    def on_battery(self, voltage: float, percentage: float, present: bool = True) -> None:
        with self.lock:
            self.live.battery = {
                "voltage": voltage if math.isfinite(voltage) else None,
                "percentage": percentage if math.isfinite(percentage) else None,
                "present": bool(present),
            }

    # ----------------------------------------------------------------- what the page sees
    def mode(self) -> str:
        with self.lock:
            state = self.live.follower_state
            planned = self.plan is not None
        if state is None or state == 0:
            return "planned" if planned else "idle"
        return FOLLOWER_MODES.get(state, "stopped")

    def _reset_sweep(self) -> None:
        self._swept = shapely.Polygon()
        self._swept_pending = []
        self._swept_version += 1
        self._sweeping = False

    def _update_swept(self) -> None:
        """Union the track's new stretches (buffered by w/2) into the swept area, now and then."""
        now = self.clock()
        if (
            not self._swept_pending
            or now - self._swept_time < SWEPT_UPDATE_S
            or self.mission is None
        ):
            return
        self._swept_time = now
        half = 0.5 * self.mission.lane_spacing
        pieces, run = [], []
        for p in self._swept_pending + [None]:
            if p is None:
                if run:
                    geom = Point(run[0]) if len(run) == 1 else LineString(run)
                    pieces.append(geom.buffer(half, quad_segs=8))
                run = []
            else:
                run.append(p)
        # Keep the last point so that the next stretch joins this one.
        last = self._swept_pending[-1]
        self._swept_pending = [last] if last is not None else []
        if pieces:
            self._swept = shapely.union_all([self._swept, *pieces]).simplify(0.02)
            self._swept_version += 1

    def swept_fraction(self) -> float:
        with self.lock:
            self._update_swept()
            region = self._reachable
            if region is None or region.is_empty or self._swept.is_empty:
                return 0.0
            return float(min(1.0, self._swept.intersection(region).area / region.area))

    def swept_geometry(self) -> tuple[int, list]:
        """(version, polygons [[ring, ...], ...]) of the swept area inside the cleanable area."""
        with self.lock:
            self._update_swept()
            version = self._swept_version
            if self._swept.is_empty or self.mission is None:
                return version, []
            geom = self._swept.intersection(self.mission.cleanable)
        polys = getattr(geom, "geoms", [geom])
        return version, [
            [_ring(np.asarray(p.exterior.coords))]
            + [_ring(np.asarray(r.coords)) for r in p.interiors]
            for p in polys
            if p.geom_type == "Polygon" and not p.is_empty
        ]

    def health(self) -> dict:
        now = self.clock()
        with self.lock:
            return {
                name: {
                    "level": "STALE" if now - h["t"] > DIAGNOSTIC_STALE_S else h["level"],
                    "message": h["message"],
                }
                for name, h in sorted(self.live.health.items())
            }

    def state(self) -> dict:
        """GET /api/state: one JSON object (see the README's HTTP interface)."""
        swept = self.swept_fraction()
        with self.lock:
            live = self.live
            mission = self.mission
            pose = live.pose
            if pose is not None and mission is not None:
                lat, lon = mission.frame.to_geodetic(pose[0], pose[1])
                lat, lon = round(float(lat), 9), round(float(lon), 9)
            else:
                lat = lon = None
            return {
                "mode": self.mode(),
                "pose": None
                if pose is None
                else {"x": round(pose[0], 3), "y": round(pose[1], 3), "yaw": round(pose[2], 4)},
                "lat": lat,
                "lon": lon,
                "speed": round(live.speed, 3),
                "progress": round(live.progress, 4),
                "swept_fraction": round(swept, 4),
                "cross_track_m": round(live.cross_track_m, 3),
                "path_length_m": round(live.path_length_m, 1),
                "follower": live.follower_message,
                "health": self.health(),
                "battery": live.battery,
                "mission": mission.name if mission is not None else None,
                "planned": self.plan is not None,
                "track_points": len(self.track),
                "last_event": self.event_seq,
            }

    def track_since(self, index: int) -> list[list[float]]:
        with self.lock:
            return self.track[max(index, 0) :]
