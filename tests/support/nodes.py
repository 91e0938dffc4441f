"""Paths of the workspace and the node-process launcher used by the tests.

The launcher itself is ``usv_bringup.launcher`` (shared with scripts/mission.py): it runs
``<prefix>/lib/PKG/EXE`` found on AMENT_PREFIX_PATH, exactly what ``ros2 run PKG EXE`` runs.
"""

from __future__ import annotations

import pathlib

from usv_bringup.launcher import NodeProcess, executable_path  # noqa: F401  (re-exported)

ROOT = pathlib.Path(__file__).resolve().parents[2]
INSTALL = ROOT / "install"
CONFIG = ROOT / "config"
MISSIONS = ROOT / "config" / "missions"
PAPER_LAKE = MISSIONS / "paper_lake.geojson"


def _paper_lake_datum() -> list[float]:
    from usv_common.mission_header import read_header

    frame = read_header(PAPER_LAKE).frame
    return [frame.datum_lat, frame.datum_lon]


#: ``datum`` parameter of a node (simulator, ekf) run without a mission file: the thesis lake's,
#: read from its mission file (the one place the datum is written).
DATUM_PARAMS = {"datum": _paper_lake_datum()}
