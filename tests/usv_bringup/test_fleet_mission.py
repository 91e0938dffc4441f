"""End to end: ``scripts/mission.sh --boats 2`` on a small generated lake: one world, each
boat's stack under its namespace, the plan shared, both boats home, the fleet's summary."""

from __future__ import annotations

import json
import os
import signal
import subprocess

import pytest
import yaml

from support.nodes import ROOT
from usv_common.geodesy import LocalFrame

pytestmark = [pytest.mark.ros, pytest.mark.slow, pytest.mark.timeout(1200)]
DATUM = (37.5, 127.0)


def _lake(path):
    """A 60 m x 40 m pond, a 14 m x 8 m target (four 2 m lanes), home south-west of it."""
    frame = LocalFrame(*DATUM)

    def ll(pts):
        out = []
        for x, y in pts:
            lat, lon = frame.to_geodetic(x, y)
            out.append([round(float(lon), 9), round(float(lat), 9)])
        return out

    def ring(x0, y0, x1, y1):
        return ll([(x0, y0), (x1, y0), (x1, y1), (x0, y1), (x0, y0)])

    home = ll([(-6.0, -8.0)])[0]
    doc = {
        "type": "FeatureCollection",
        "usv": {
            "name": "fleet_pond",
            "datum": {"lat": DATUM[0], "lon": DATUM[1]},
            "lane_spacing_m": 2.0,
            "home": home,
        },
        "features": [
            {"type": "Feature", "properties": {"role": "shoreline", "name": "shore"},
             "geometry": {"type": "Polygon", "coordinates": [ring(-30, -20, 30, 20)]}},
            {"type": "Feature", "properties": {"role": "target", "name": "t"},
             "geometry": {"type": "Polygon", "coordinates": [ring(-2, -2, 12, 6)]}},
        ],
    }  # fmt: skip
    path.write_text(json.dumps(doc))
    return path


def test_two_boats_share_a_lake_and_come_home(tmp_path):
    mission = _lake(tmp_path / "fleet_pond.geojson")
    out = tmp_path / "run"
    proc = subprocess.Popen(
        [str(ROOT / "scripts" / "mission.sh"), "--mission", str(mission), "--out", str(out)]
        + ["--boats", "2", "--quiet"],
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
        start_new_session=True,
    )
    try:
        stdout, _ = proc.communicate(timeout=1100)
    except subprocess.TimeoutExpired:
        os.killpg(proc.pid, signal.SIGINT)  # the runner stops every process it started
        stdout, _ = proc.communicate(timeout=60)
    summary = json.loads((out / "summary.json").read_text())
    assert proc.returncode == 0, (stdout[-3000:], summary.get("reason"))
    # Today's keys for the whole fleet, and the fleet's own.
    for key in ("completed", "returned_home", "rmse_m", "swept_fraction", "sim_time_s", "rtf"):
        assert key in summary
    assert summary["completed"] and summary["returned_home"]
    boats = summary["boats"]
    assert [b["boat"] for b in boats] == ["boat1", "boat2"]
    for b in boats:
        assert b["completed"] and b["returned_home"] and b["cells"] >= 1
        assert b["finish_time_s"] > 0 and b["distance_m"] > 0 and b["rmse_m"] < 0.2
    fleet = summary["fleet"]
    assert fleet["makespan_s"] == max(b["finish_time_s"] for b in boats)
    assert fleet["swept_fraction"] >= 0.95 and fleet["reassigned_cells"] == 0
    assert fleet["min_separation_m"] is not None
    assert (out / "plan_vs_track.png").stat().st_size > 0
    # Distinct homes 5 m apart, each boat's share from its own home.
    share = json.loads((out / "plan" / "fleet_share.json").read_text())
    (x1, y1), (x2, y2) = (b["home_m"] for b in share["boats"])
    assert abs(((x1 - x2) ** 2 + (y1 - y2) ** 2) ** 0.5 - 5.0) < 0.01
    # One process hosts every boat's stack, each node in its boat's namespace.
    spec = yaml.safe_load((out / "logs" / "stack.yaml").read_text())
    args = [" ".join(n["ros_args"]) for n in spec["nodes"]]
    for boat in ("boat1", "boat2"):
        for node in ("ekf", "thrust_allocator", "teensy_bridge", "path_follower"):
            assert any(f"__node:={node}" in a and f"__ns:=/{boat}" in a for a in args)
    assert sum("__node:=simulator" in a for a in args) == 1
    for boat in ("boat1", "boat2"):  # each bridge reached its own Teensy stand-in
        assert (out / f"teensy_received_{boat}.jsonl").stat().st_size > 0
