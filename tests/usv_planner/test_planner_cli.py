"""scripts/plan.py (what scripts/plan.sh runs): outputs, exit codes, one-line errors."""

from __future__ import annotations

import json
import subprocess
import sys

from planner_helpers import mission_doc, rect, write

from support.nodes import MISSIONS, ROOT
from usv_common.geodesy import LocalFrame

PLAN = ROOT / "scripts" / "plan.py"


def run(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, str(PLAN), *args], capture_output=True, text=True, timeout=60
    )


def test_plan_writes_geojson_json_and_png(tmp_path):
    out = tmp_path / "out"
    res = run(str(MISSIONS / "paper_lake.geojson"), "--out", str(out))
    assert res.returncode == 0, res.stderr
    assert "paper_lake" in res.stdout and "turns" in res.stdout
    stats = json.loads((out / "plan.json").read_text())
    for key in ("turns", "length_m", "lane_length_m", "transit_length_m", "cells"):
        assert stats[key] > 0
    # The paper lake's own swept fraction (0.98999) is a known shortfall, held strictly in
    # test_planner_api; here the CLI's output is the subject.
    assert stats["swept_fraction"] >= 0.98 and stats["cpu_s"] > 0
    geo = json.loads((out / "plan.geojson").read_text())
    paths = [f for f in geo["features"] if f["properties"]["role"] == "path"]
    cells = [f for f in geo["features"] if f["properties"]["role"] == "cell"]
    assert len(paths) == 1 and paths[0]["geometry"]["type"] == "LineString"
    assert len(cells) == stats["cells"]
    assert all(0 <= c["properties"]["sweep_angle_rad"] < 3.1416 for c in cells)
    # WGS84 [lon, lat] near the mission datum, starting at home
    mission = json.loads((MISSIONS / "paper_lake.geojson").read_text())
    lon, lat = paths[0]["geometry"]["coordinates"][0]
    assert (
        abs(lon - mission["usv"]["home"][0]) < 1e-7 and abs(lat - mission["usv"]["home"][1]) < 1e-7
    )
    frame = LocalFrame(mission["usv"]["datum"]["lat"], mission["usv"]["datum"]["lon"])
    xs, ys = frame.to_map(
        [p[1] for p in paths[0]["geometry"]["coordinates"]],
        [p[0] for p in paths[0]["geometry"]["coordinates"]],
    )
    assert abs(xs).max() < 110 and abs(ys).max() < 60
    assert (out / "plan.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_lane_spacing_option_changes_the_plan(tmp_path):
    path = write(tmp_path, mission_doc(targets=[rect(-60, -20, -20, 20)]))
    a = run(str(path), "--out", str(tmp_path / "a"), "--no-png")
    b = run(str(path), "--out", str(tmp_path / "b"), "--no-png", "--lane-spacing", "4")
    assert a.returncode == 0 and b.returncode == 0
    ta = json.loads((tmp_path / "a" / "plan.json").read_text())
    tb = json.loads((tmp_path / "b" / "plan.json").read_text())
    assert tb["lane_spacing_m"] == 4.0 and tb["turns"] < ta["turns"]


def test_bad_missions_exit_2_with_one_line(tmp_path):
    doc = mission_doc()
    doc["features"][1]["geometry"]["coordinates"][0].pop()  # unclosed target ring
    bad = [
        write(tmp_path, doc, "unclosed.geojson"),
        write(tmp_path, '{"type": "FeatureCollection"', "truncated.geojson"),
        tmp_path / "missing.geojson",
    ]
    for path in bad:
        res = run(str(path), "--out", str(tmp_path / "o"))
        assert res.returncode == 2, res.stderr
        lines = res.stderr.strip().splitlines()
        assert len(lines) == 1 and lines[0].startswith("plan: error: " + path.name), res.stderr
        assert "Traceback" not in res.stderr
    assert "not closed" in run(str(bad[0]), "--out", str(tmp_path / "o")).stderr
    res = run(str(bad[0]), "--out", str(tmp_path / "o"), "--lane-spacing", "-1")
    assert res.returncode == 2 and "Traceback" not in res.stderr
