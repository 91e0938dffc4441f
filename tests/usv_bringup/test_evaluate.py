"""Offline evaluation of a run: figures against known values, plots, the CLI and its errors."""

from __future__ import annotations

import json
import subprocess
from pathlib import Path

import numpy as np
import pytest

from support.mcap_testdata import evaluation_run, sensor_run, write_bag
from usv_bringup.evaluate import EvaluationError, evaluate_run, thruster_effort

ROOT = Path(__file__).resolve().parents[2]
MISSIONS = ROOT / "config" / "missions"


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    events, plan_xy, track = evaluation_run(offset=0.1)
    bag = write_bag(tmp_path_factory.mktemp("eval") / "run", events)
    return bag, plan_xy, track


def test_summary_figures_match_the_constructed_run(run, tmp_path):
    from usv_planner.api import swept_fraction
    from usv_planner.mission import load_mission

    bag, plan_xy, track = run
    s = evaluate_run(bag, tmp_path / "out", missions_dir=MISSIONS)
    assert s["track_source"] == "sim/ground_truth" and s["plan_source"] == "coverage/plan"
    # Driven 0.1 m left of every lane: the error is 0.1 m except near the corners.
    assert s["cross_track_max_m"] == pytest.approx(0.1, abs=1e-9)
    assert 0.095 < s["cross_track_rmse_m"] <= 0.1
    assert s["follower_cross_track_rmse_m"] == pytest.approx(0.1)
    assert s["distance_m"] == pytest.approx(np.sum(np.linalg.norm(np.diff(track, axis=0), axis=1)))
    assert s["duration_s"] == pytest.approx((len(track) - 1) / 20.0)
    assert s["mission_done"] is True and s["time_to_done_s"] == pytest.approx(s["duration_s"])
    # 1 N on each of 4 thrusters, held between 10 Hz commands for the whole run.
    span = np.floor(s["duration_s"] * 10) / 10
    assert s["thruster_impulse_Ns"] == pytest.approx(4 * span, rel=1e-6)
    assert s["thruster_energy_proxy_N2s"] == pytest.approx(4 * span, rel=1e-6)
    assert s["thruster_mean_abs_force_N"] == pytest.approx(1.0)
    # Swept fraction through the planner API, with the mission named by the recorded plan.
    mission_file = MISSIONS / "01_convex_rect.geojson"
    assert s["mission_file"] == str(mission_file)
    expected = swept_fraction(load_mission(mission_file), track)
    assert s["swept_fraction"] == pytest.approx(expected)
    written = json.loads((tmp_path / "out" / "summary.json").read_text())
    assert written["cross_track_rmse_m"] == s["cross_track_rmse_m"]
    for name in ("plan_vs_track.png", "cross_track_error.png", "thruster_forces.png"):
        data = (tmp_path / "out" / name).read_bytes()
        assert data[:8] == b"\x89PNG\r\n\x1a\n" and len(data) > 5000


def test_odometry_is_the_fallback_track_and_missing_mission_is_reported(tmp_path):
    events, _, _ = evaluation_run(offset=0.2)
    events = [e for e in events if e[1] != "sim/ground_truth"]
    bag = write_bag(tmp_path / "odom_only", events)
    s = evaluate_run(bag, tmp_path / "out", missions_dir=tmp_path, plots=False)
    assert s["track_source"] == "odometry/filtered"
    assert s["cross_track_max_m"] == pytest.approx(0.2, abs=1e-9)
    assert s["swept_fraction"] is None and "not found" in s["swept_fraction_error"]


def test_no_track_is_an_error_naming_the_bag(tmp_path):
    bag = write_bag(tmp_path / "sensors", sensor_run(duration=0.5))
    with pytest.raises(EvaluationError, match="no sim/ground_truth or odometry/filtered") as e:
        evaluate_run(bag, tmp_path / "out")
    assert str(bag) in str(e.value)


def test_thruster_effort_holds_commands_at_most_max_hold():
    t = np.array([0.0, 0.5, 10.0])
    f = np.array([[2.0, -2.0], [1.0, 1.0], [0.0, 0.0]])
    e = thruster_effort(t, f, max_hold=1.0)
    assert e["thruster_impulse_Ns"] == pytest.approx(4 * 0.5 + 2 * 1.0)
    assert e["thruster_energy_proxy_N2s"] == pytest.approx(8 * 0.5 + 2 * 1.0)


def test_cli_writes_summary_and_reports_bad_files(run, tmp_path):
    bag, _, _ = run
    ok = subprocess.run(
        [str(ROOT / "scripts" / "evaluate.sh"), str(bag), "--out", str(tmp_path / "cli")],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert ok.returncode == 0, ok.stderr
    assert json.loads(ok.stdout.strip().splitlines()[-1])["track_source"] == "sim/ground_truth"
    assert (tmp_path / "cli" / "summary.json").is_file()
    empty = tmp_path / "empty.mcap"
    empty.write_bytes(b"")
    bad = subprocess.run(
        [str(ROOT / "scripts" / "evaluate.sh"), str(empty), "--out", str(tmp_path / "x")],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert bad.returncode == 1
    assert f"evaluate: error: {empty}: empty file" in bad.stderr
    assert "Traceback" not in bad.stderr


def test_force_bands_give_mean_and_envelope_per_window():
    from usv_bringup.evaluate import force_bands

    t = np.arange(0.0, 10.0, 0.1)
    f = np.column_stack([np.sin(t), np.full_like(t, 2.0)])
    tc, mean, lo, hi = force_bands(t, f, 2.0)
    assert len(tc) == 5 and tc[0] == pytest.approx(1.0)
    np.testing.assert_allclose(mean[:, 1], 2.0)
    assert np.all(lo[:, 0] <= mean[:, 0]) and np.all(mean[:, 0] <= hi[:, 0])
    assert hi[:, 0].max() == pytest.approx(np.sin(t).max())
    empty = force_bands(np.empty(0), np.empty((0, 4)), 1.0)
    assert len(empty[0]) == 0


def test_plots_draw_the_lake_under_the_plan(run, tmp_path):
    bag = run[0]
    s = evaluate_run(bag, tmp_path / "out", missions_dir=MISSIONS)
    assert {"plan_vs_track.png", "thruster_forces.png"} <= set(s["plots"])
    assert (tmp_path / "out" / "plan_vs_track.png").stat().st_size > 10_000
