"""Where the simulated hull starts when given a mission file: the mission's datum and home.

The planner's ``usv_planner.api.load_mission`` is the reader of the scenario format
(config/missions/README.md) and is used whenever it is installed. Without the planner (a
sim-only install) the two fields the simulator needs, ``usv.datum`` and ``usv.home``, are read
directly and converted with usv_common.geodesy.
"""

from __future__ import annotations

import json
import math
import pathlib

import numpy as np
from usv_common.geodesy import LocalFrame


class MissionHomeError(ValueError):
    """The mission file cannot give a datum and home; the message is one line."""


def _number(value, what: str) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise MissionHomeError(f"{what} must be a finite number, got {value!r}")
    return float(value)


def _read_minimal(path: pathlib.Path) -> tuple[LocalFrame, np.ndarray]:
    try:
        doc = json.loads(path.read_text(encoding="utf-8"), parse_constant=_reject_constant)
    except (OSError, UnicodeDecodeError, json.JSONDecodeError, ValueError) as exc:
        raise MissionHomeError(f"{path}: cannot read JSON: {exc}") from None
    usv = doc.get("usv") if isinstance(doc, dict) else None
    if not isinstance(usv, dict):
        raise MissionHomeError(f"{path}: missing 'usv' member")
    datum, home = usv.get("datum"), usv.get("home")
    if not isinstance(datum, dict):
        raise MissionHomeError(f"{path}: 'usv.datum' must be {{lat, lon}}")
    if not isinstance(home, list) or len(home) not in (2, 3):
        raise MissionHomeError(f"{path}: 'usv.home' must be [lon, lat]")
    try:
        lat0 = _number(datum.get("lat"), "datum lat")
        frame = LocalFrame(lat0, _number(datum.get("lon"), "datum lon"))
    except ValueError as exc:
        raise MissionHomeError(f"{path}: {exc}") from None
    lon, lat = _number(home[0], "home lon"), _number(home[1], "home lat")
    if not (-90.0 <= lat <= 90.0 and -180.0 <= lon <= 180.0):
        raise MissionHomeError(f"{path}: home out of range: lon {lon}, lat {lat}")
    x, y = frame.to_map(lat, lon)
    return frame, np.array([float(x), float(y)])


def _reject_constant(name: str):
    raise ValueError(f"{name} is not JSON")


def mission_start(path: str | pathlib.Path) -> tuple[LocalFrame, np.ndarray]:
    """(map frame, home (2,) in map m) of the mission file at ``path``.

    Raises MissionHomeError (one line) for a missing, unreadable or invalid file.
    """
    path = pathlib.Path(path)
    if not path.is_file():
        raise MissionHomeError(f"mission file not found: {path}")
    try:
        from usv_planner.api import load_mission  # the planner validates the whole scenario
    except ImportError:
        return _read_minimal(path)
    try:
        mission = load_mission(path)
    except Exception as exc:  # MissionError, or any reader fault: report it on one line
        raise MissionHomeError(f"{path}: {exc}".splitlines()[0]) from None
    return mission.frame, np.asarray(mission.home, dtype=float).reshape(2)
