"""The plan's energy estimate: plan.json energy_wh / duration_s, the wind as an input."""

from __future__ import annotations

import json
import math
import subprocess

import pytest

from support.nodes import MISSIONS, ROOT
from usv_common.energy import Weather
from usv_planner import cli
from usv_planner.api import plan_mission_file


def test_plan_json_reports_energy_and_duration(tmp_path, capsys):
    assert (
        cli.main([str(MISSIONS / "01_convex_rect.geojson"), "--out", str(tmp_path), "--no-png"])
        == 0
    )
    stats = json.loads((tmp_path / "plan.json").read_text())
    assert stats["energy_wh"] > 0 and stats["duration_s"] > 0
    # At least the path at cruise speed, at most twice that (turns, speeding up, slowing down).
    assert stats["length_m"] / 0.5 <= stats["duration_s"] < 2 * stats["length_m"] / 0.5
    parts = stats["energy_by_kind_wh"]
    assert set(parts) <= {"lane", "turn", "transit"}
    assert sum(parts.values()) == pytest.approx(stats["energy_wh"], rel=1e-3)
    assert stats["hotel_wh"] + stats["propulsion_wh"] == pytest.approx(stats["energy_wh"], rel=1e-3)
    assert "Wh" in capsys.readouterr().out


def test_wind_is_an_input_of_the_estimate(tmp_path):
    calm = plan_mission_file(MISSIONS / "01_convex_rect.geojson")
    windy = plan_mission_file(MISSIONS / "01_convex_rect.geojson", weather=Weather(5.0, 0.0))
    assert windy.stats["energy_wh"] > calm.stats["energy_wh"]
    assert windy.stats["energy_weather"]["wind_speed_m_s"] == 5.0
    out = tmp_path / "w"
    args = [str(MISSIONS / "01_convex_rect.geojson"), "--out", str(out), "--no-png"]
    assert cli.main([*args, "--wind-speed", "5"]) == 0
    assert json.loads((out / "plan.json").read_text())["energy_wh"] == pytest.approx(
        windy.stats["energy_wh"], rel=1e-6
    )


@pytest.mark.parametrize("bad", [["--wind-speed", "-1"], ["--wind-direction", "nan"]])
def test_bad_wind_is_refused(tmp_path, bad):
    with pytest.raises(SystemExit) as exc:
        cli.main([str(MISSIONS / "01_convex_rect.geojson"), "--out", str(tmp_path), *bad])
    assert exc.value.code == 2


@pytest.mark.parametrize(
    "bad, word",
    [
        (["--battery-wh", "0"], "capacity"),
        (["--battery-wh", "-3"], "capacity"),
        (["--battery-wh", "nan"], "capacity"),
        (["--battery-wh", "inf"], "capacity"),
        (["--battery-wh", "lots"], "--battery-wh"),
        (["--battery-wh", "100", "--reserve", "95"], "reserve"),
        (["--battery-wh", "100", "--reserve", "-1"], "reserve"),
        (["--battery-wh", "100", "--reserve", "nan"], "reserve"),
        (["--reserve", "half"], "--reserve"),
    ],
)
def test_bad_battery_or_reserve_is_refused_with_one_line_and_exit_2(tmp_path, capsys, bad, word):
    out = tmp_path / "plan"
    assert cli.main([str(MISSIONS / "01_convex_rect.geojson"), "--out", str(out), *bad]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "usage" not in err, err
    assert err.startswith("plan: error:") and word in err
    assert not out.exists()  # refused before anything is planned or written


def test_the_mission_files_bad_battery_is_refused_with_one_line(tmp_path, capsys):
    doc = json.loads((MISSIONS / "01_convex_rect.geojson").read_text())
    doc["usv"]["battery_wh"] = -1
    bad = tmp_path / "bad.geojson"
    bad.write_text(json.dumps(doc))
    assert cli.main([str(bad), "--out", str(tmp_path / "plan"), "--no-png"]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "battery_wh" in err, err


def test_plan_sh_refuses_a_bad_battery_with_one_line_and_exit_2(tmp_path):
    """The script as an operator runs it: after the set-up's own log lines, one error line."""
    proc = subprocess.run(
        [str(ROOT / "scripts" / "plan.sh"), str(MISSIONS / "01_convex_rect.geojson")]
        + ["--out", str(tmp_path), "--battery-wh", "0"],
        capture_output=True,
        text=True,
        timeout=120,
    )
    lines = [x for x in proc.stderr.splitlines() if not x.startswith("[setup]")]
    assert proc.returncode == 2 and proc.stdout == ""
    assert len(lines) == 1 and lines[0].startswith("plan: error: battery capacity"), proc.stderr


def test_help_is_printed(capsys):
    with pytest.raises(SystemExit) as exc:
        cli.main(["--help"])
    assert exc.value.code == 0 and "--reserve" in capsys.readouterr().out


def test_a_target_beyond_half_the_range_is_named_before_the_start(tmp_path, capsys):
    args = [str(MISSIONS / "01_convex_rect.geojson"), "--out", str(tmp_path), "--no-png"]
    assert cli.main([*args, "--battery-wh", "2"]) == 2
    err = capsys.readouterr().err.strip()
    assert "'rectangle'" in err and "sorties" in err and len(err.splitlines()) == 1
    assert not (tmp_path / "plan.json").exists()
    # A battery below the plan's need but with the range: the plan says how many sorties.
    assert cli.main([*args, "--battery-wh", "10"]) == 0
    stats = json.loads((tmp_path / "plan.json").read_text())
    assert stats["sorties_needed"] == len(stats["sorties"]) >= math.ceil(stats["energy_wh"] / 8.0)
    assert all(p["energy_wh"] <= 8.0 for p in stats["sorties"])  # each within the usable 8 Wh
    ends = [(p["clean_from_m"], p["clean_to_m"]) for p in stats["sorties"]]
    # each starts where the last ended
    assert all(a[1] == b[0] for a, b in zip(ends[:-1], ends[1:], strict=True))
    assert ends[-1][1] == pytest.approx(stats["length_m"], abs=0.1)
    assert stats["reserve"] == 0.2
