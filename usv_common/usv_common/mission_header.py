"""The one reader of a mission file's header: its name, datum (the ``map`` origin), home and
lane spacing.

A mission file is GeoJSON in WGS84 (format and rules in ``config/missions/README.md``). The
planner validates the whole file (``usv_planner.mission``) and builds on :func:`parse_document`
and :func:`header_of`; the nodes that need only where ``map`` is and where the boat starts (the
EKF, the simulator, the mission runner) call :func:`read_header`, or :func:`map_origin` for a
node's ``mission_file`` / ``datum`` parameters (the one rule of where ``map`` is). Every fault
raises :class:`MissionFileError` with one line naming the file and the fault::

    lake.geojson: usv.lane_spacing_m must be a finite number > 0, got -1
"""

from __future__ import annotations

import json
import math
import os
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from usv_common.geodesy import LocalFrame

MAX_FILE_BYTES = 50_000_000  # a larger file cannot be a sane mission (and would be slow to read)
MAX_DATUM_DISTANCE = 10_000.0  # m: every position within 10 km of the datum (rule 7)


class MissionFileError(ValueError):
    """A mission file is unreadable or breaks a validity rule; the message is one line."""


@dataclass(frozen=True, eq=False)
class MissionHeader:
    """The ``usv`` member of a mission file.

    ``frame`` converts WGS84 <-> ``map`` (ENU at the datum, metres); ``home`` is in ``map`` (m),
    ``home_lonlat`` in degrees; ``lane_spacing`` (m) is the cleaning width w; ``battery_wh``
    the boat's battery capacity (Wh) if the file gives ``usv.battery_wh``, else None.
    ``homes`` (K, 2) m in ``map``: every home ``usv.home`` lists (a fleet's, boat 1 first;
    one position: K = 1); ``home`` is the first.
    """

    name: str
    frame: LocalFrame
    lane_spacing: float
    home: np.ndarray
    home_lonlat: tuple[float, float]
    battery_wh: float | None = None
    homes: np.ndarray | None = None

    def __post_init__(self) -> None:
        if self.homes is None:
            object.__setattr__(self, "homes", np.asarray(self.home, float).reshape(1, 2))


MAX_HOMES = 4  # a fleet's boats


def home_positions(label: str, value) -> list[tuple[float, float]]:
    """``usv.home``: one position [lon, lat] or a list of 1..MAX_HOMES of them (a fleet's
    homes, boat 1 first). Returns (lon, lat) degrees per home."""
    if isinstance(value, list) and value and all(isinstance(v, list) for v in value):
        if len(value) > MAX_HOMES:
            raise fail(label, f"usv.home lists {len(value)} homes (max {MAX_HOMES})")
        return [position(label, v, f"usv.home[{i}]") for i, v in enumerate(value)]
    return [position(label, value, "usv.home")]


def fail(where: str, fault: str) -> MissionFileError:
    """The error for ``fault`` at ``where`` (file label, optionally ': feature ...')."""
    return MissionFileError(f"{where}: {fault}")


def is_number(value) -> bool:
    """A JSON number (bool is not one)."""
    return isinstance(value, (int, float)) and not isinstance(value, bool)


def position(where: str, pos, label: str) -> tuple[float, float]:
    """Rule 5: [lon, lat] or [lon, lat, alt], finite, in range. Returns (lon, lat) degrees."""
    if not isinstance(pos, list) or len(pos) not in (2, 3) or not all(is_number(v) for v in pos):
        raise fail(where, f"{label} is not 2 or 3 numbers: {json.dumps(pos)[:60]}")
    if not all(math.isfinite(v) for v in pos):
        raise fail(where, f"{label} has a non-finite coordinate")
    lon, lat = float(pos[0]), float(pos[1])
    if not (-180.0 <= lon <= 180.0 and -90.0 <= lat <= 90.0):
        raise fail(where, f"{label} out of range: lon {lon}, lat {lat}")
    return lon, lat


def to_map(frame: LocalFrame, where: str, lonlat: np.ndarray) -> np.ndarray:
    """(N, 2) lon/lat degrees -> (N, 2) map metres; rule 7: within 10 km of the datum."""
    x, y = frame.to_map(lonlat[:, 1], lonlat[:, 0])
    xy = np.column_stack([np.atleast_1d(x), np.atleast_1d(y)])
    far = np.hypot(xy[:, 0], xy[:, 1])
    if far.max(initial=0.0) > MAX_DATUM_DISTANCE:
        raise fail(where, f"a vertex is {far.max() / 1000.0:.1f} km from the datum (max 10 km)")
    return xy


def _reject_constant(name: str):
    raise ValueError(f"{name} is not valid JSON")


def parse_document(text: str, label: str) -> dict:
    """Mission GeoJSON ``text`` -> its FeatureCollection object (NaN/Infinity are refused)."""
    try:
        doc = json.loads(text, parse_constant=_reject_constant)
    except ValueError as exc:
        first = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        raise fail(label, f"not valid JSON: {first}") from None
    except RecursionError:
        raise fail(label, "not valid JSON: nested too deeply") from None
    if not isinstance(doc, dict) or doc.get("type") != "FeatureCollection":
        raise fail(label, "top level is not a GeoJSON FeatureCollection")
    return doc


def read_text(path: str | os.PathLike) -> tuple[str, str]:
    """(text, label) of the mission file at ``path``; ``label`` is its base name."""
    label = os.path.basename(os.fspath(path)) or os.fspath(path)
    try:
        size = os.path.getsize(path)
        if size > MAX_FILE_BYTES:
            raise fail(label, f"file is {size / 1e6:.0f} MB (max {MAX_FILE_BYTES / 1e6:.0f} MB)")
        with open(path, "rb") as fh:
            raw = fh.read()
    except MissionFileError:
        raise
    except OSError as exc:
        raise fail(label, f"cannot read: {exc.strerror or exc}") from None
    try:
        return raw.decode("utf-8"), label
    except UnicodeDecodeError:
        raise fail(label, "not valid JSON: not UTF-8 text") from None


def header_of(doc: dict, label: str) -> MissionHeader:
    """Rule 2: the ``usv`` member of a parsed mission document."""
    usv = doc.get("usv")
    if not isinstance(usv, dict):
        raise fail(label, "'usv' member is missing or not an object")
    name = usv.get("name")
    if not isinstance(name, str) or not name.strip():
        raise fail(label, "usv.name must be a non-empty string")
    datum = usv.get("datum")
    if (
        not isinstance(datum, dict)
        or not is_number(datum.get("lat"))
        or not is_number(datum.get("lon"))
    ):
        raise fail(label, 'usv.datum must be {"lat": number, "lon": number}')
    try:
        frame = LocalFrame(float(datum["lat"]), float(datum["lon"]))
    except ValueError as exc:
        raise fail(label, f"usv.datum: {exc}") from None
    spacing = usv.get("lane_spacing_m")
    if not is_number(spacing) or not math.isfinite(spacing) or spacing <= 0.0:
        raise fail(label, f"usv.lane_spacing_m must be a finite number > 0, got {spacing!r}")
    homes_lonlat = home_positions(label, usv.get("home"))
    homes = to_map(frame, label + ": usv.home", np.array(homes_lonlat))
    home_lonlat, home = homes_lonlat[0], homes[0]
    battery = usv.get("battery_wh")
    if battery is not None and (
        not is_number(battery) or not math.isfinite(battery) or battery <= 0
    ):
        raise fail(label, f"usv.battery_wh must be a finite number > 0 (Wh), got {battery!r}")
    return MissionHeader(
        name.strip(),
        frame,
        float(spacing),
        np.asarray(home, float),
        home_lonlat,
        float(battery) if battery is not None else None,
        np.asarray(homes, float),
    )


def read_header(path: str | os.PathLike) -> MissionHeader:
    """The header of the mission file at ``path``; MissionFileError (one line) on any fault."""
    text, label = read_text(path)
    return header_of(parse_document(text, label), label)


#: How a node is told where ``map`` is (the error when it is told nothing).
DATUM_PARAMETERS = (
    "set parameter 'mission_file' (a mission GeoJSON: its usv.datum) "
    "or 'datum' ([lat, lon], deg WGS84)"
)


def map_origin(
    mission_file: str, datum: Sequence[float]
) -> tuple[LocalFrame, MissionHeader | None]:
    """The ``map`` frame of a node from its ``mission_file`` and ``datum`` parameters.

    The mission file's datum wins (and its header is returned, e.g. for the home); without a
    file, ``datum`` = [lat, lon] (deg). There is no built-in datum: neither given is an error.
    Raises ValueError (a MissionFileError for the file), one line naming the parameter.
    """
    if mission_file:
        try:
            header = read_header(mission_file)
        except MissionFileError as exc:
            raise MissionFileError(f"parameter 'mission_file': {exc}") from None
        return header.frame, header
    if len(datum) == 0:
        raise ValueError(f"no map datum: {DATUM_PARAMETERS}")
    if len(datum) != 2:
        raise ValueError(f"parameter 'datum' must be [lat, lon] (deg), got {list(datum)}")
    try:
        return LocalFrame(float(datum[0]), float(datum[1])), None
    except ValueError as exc:
        raise ValueError(f"parameter 'datum': {exc}") from None
