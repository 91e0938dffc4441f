"""A mission among obstacles through scripts/mission.sh (the whole stack over DDS): a buoy on a
lane of a small pond is avoided, and the stretch the detour missed is re-planned and cleaned
at the end (usv_bringup.reclean_runner), before the boat comes home."""

from __future__ import annotations

import json
import re
import subprocess

import pytest

from support.nodes import ROOT
from usv_common.mission_header import read_header

SMALL_POND = ROOT / "tests" / "data" / "small_pond.geojson"


@pytest.mark.ros
@pytest.mark.slow
@pytest.mark.timeout(900)
def test_a_buoy_on_a_lane_is_avoided_and_its_stretch_recleaned(tmp_path):
    out = tmp_path / "run"
    doc = json.loads(SMALL_POND.read_text())
    # The target strip's southern 5 m (three lanes, ~120 sim s), as the sortie test's.
    (target,) = [f for f in doc["features"] if f["properties"]["role"] == "target"]
    for point in target["geometry"]["coordinates"][0]:
        point[1] = min(point[1], 37.45899099)
    mission = tmp_path / "pond.geojson"
    mission.write_text(json.dumps(doc))
    # On the second lane, in open water (clear of the dead zone): lanes 1 and 3 pass within
    # its keep-out too.
    lat, lon = read_header(mission).frame.to_geodetic(11.0, -3.35)
    buoy = {"type": "Feature", "geometry": {"type": "Point", "coordinates": [lon, lat]},
            "properties": {"name": "buoy", "kind": "buoy", "radius_m": 0.5}}  # fmt: skip
    obstacles = tmp_path / "buoy.geojson"
    obstacles.write_text(json.dumps({"type": "FeatureCollection", "features": [buoy]}))
    proc = subprocess.run(
        [str(ROOT / "scripts" / "mission.sh"), "--mission", str(mission), "--out", str(out)]
        + ["--obstacles", str(obstacles), "--rtf", "20", "--quiet"],
        capture_output=True,
        text=True,
        timeout=900,
    )
    assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-3000:]
    summary = json.loads((out / "summary.json").read_text())
    assert summary["completed"] and summary["returned_home"], summary["reason"]
    assert summary["collisions"] == 0 and summary["min_obstacle_clearance_m"] >= 2.0
    assert summary["avoidance_events"] >= 1
    assert summary["recleaned_m"] > 0.0  # the detour's stretch, re-planned and followed
    # The rounds of usv_bringup.reclean_runner: the first is planned and followed to its end.
    assert "re-clean round 1:" in proc.stdout, proc.stdout[-3000:]
    assert "re-clean round 1 done" in proc.stdout, proc.stdout[-3000:]
    # The follower's layer reported the buoy (avoidance/still_objects): the re-plan keeps
    # clear of it rather than meeting it again.
    assert re.search(r"clear of [1-9]\d* still object", proc.stdout), proc.stdout[-3000:]
    print("swept", summary["swept_fraction"], "events", summary["avoidance_events"])
