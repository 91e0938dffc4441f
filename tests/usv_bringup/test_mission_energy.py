"""Energy-aware missions through scripts/mission.sh: bad battery values and a lake no sortie
can clean are refused before the start (one line, exit 2); a small pond with a small battery
is cleaned in sorties, recharged at home in between, and finishes with the reserve kept."""

from __future__ import annotations

import json
import subprocess

import pytest

from support.nodes import ROOT
from usv_bringup import mission_runner

SMALL_POND = ROOT / "tests" / "data" / "small_pond.geojson"


def _refused(tmp_path, capsys, *argv: str) -> str:
    out = tmp_path / "run"
    code = mission_runner.main(["--mission", str(SMALL_POND), "--out", str(out), *argv])
    err = capsys.readouterr().err.strip()
    assert code == 2
    assert len(err.splitlines()) == 1 and "usage" not in err, err
    return err


@pytest.mark.parametrize(
    "argv, match",
    [
        (("--battery-wh", "0"), "capacity"),
        (("--battery-wh", "-3"), "capacity"),
        (("--battery-wh", "nan"), "capacity"),
        (("--battery-wh", "lots"), "--battery-wh"),
        (("--battery-wh", "50", "--reserve", "95"), "reserve"),
        (("--battery-wh", "50", "--reserve", "-5"), "reserve"),
        (("--battery-wh", "50", "--reserve", "nan"), "reserve"),
    ],
)
def test_bad_battery_values_are_refused_with_one_line(tmp_path, capsys, argv, match):
    assert match in _refused(tmp_path, capsys, *argv)
    assert not (tmp_path / "run").exists()  # refused before anything is written


def test_mission_sh_refuses_a_bad_reserve_with_one_line_and_exit_2(tmp_path):
    """The script as an operator runs it: after the set-up's own log lines, one error line."""
    proc = subprocess.run(
        [str(ROOT / "scripts" / "mission.sh"), "--mission", str(SMALL_POND)]
        + ["--out", str(tmp_path / "run"), "--battery-wh", "50", "--reserve", "95"],
        capture_output=True,
        text=True,
        timeout=120,
    )
    lines = [x for x in proc.stderr.splitlines() if not x.startswith("[setup]")]
    assert proc.returncode == 2 and len(lines) == 1 and "reserve" in lines[0], proc.stderr
    assert not (tmp_path / "run").exists()


def test_help_is_printed(capsys):
    with pytest.raises(SystemExit) as exc:
        mission_runner.main(["--help"])
    assert exc.value.code == 0 and "--reserve" in capsys.readouterr().out


def test_a_lake_beyond_half_the_batterys_range_is_named_before_the_start(tmp_path, capsys):
    err = _refused(tmp_path, capsys, "--battery-wh", "0.3")
    assert "target" in err and "cannot be cleaned even in sorties" in err
    assert not (tmp_path / "run" / "bag").exists()  # no stack was started


def test_the_mission_files_battery_is_read_and_bad_values_refused(tmp_path, capsys):
    doc = json.loads(SMALL_POND.read_text())
    doc["usv"]["battery_wh"] = -1
    bad = tmp_path / "bad.geojson"
    bad.write_text(json.dumps(doc))
    code = mission_runner.main(["--mission", str(bad), "--out", str(tmp_path / "run")])
    err = capsys.readouterr().err.strip()
    assert code == 2 and "battery_wh" in err and len(err.splitlines()) == 1


@pytest.mark.ros
@pytest.mark.slow
@pytest.mark.timeout(1500)  # ~270 sim s; ~150 s wall on the loaded 2-core machine
def test_a_small_pond_with_a_small_battery_is_cleaned_in_sorties(tmp_path):
    out = tmp_path / "run"
    doc = json.loads(SMALL_POND.read_text())
    # The target strip's southern 5 m (three lanes; half the pond's sim time): its plan needs
    # ~1.8 Wh, the battery's sorties ~1.2 Wh each at most: two sorties with a recharge between.
    (target,) = [f for f in doc["features"] if f["properties"]["role"] == "target"]
    for point in target["geometry"]["coordinates"][0]:
        point[1] = min(point[1], 37.45899099)  # 1 m south of the datum's latitude
    doc["usv"]["battery_wh"] = 2.0
    mission = tmp_path / "pond.geojson"
    mission.write_text(json.dumps(doc))
    proc = subprocess.run(
        [str(ROOT / "scripts" / "mission.sh"), "--mission", str(mission), "--out", str(out)]
        + ["--rtf", "20", "--quiet"],
        capture_output=True,
        text=True,
        timeout=1500,
    )
    summary = json.loads((out / "summary.json").read_text())
    assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-3000:]
    assert summary["completed"] and summary["returned_home"]
    assert summary["sorties"] >= 2 and summary["sorties_planned"] >= 2
    assert summary["battery_wh"] == 2.0 and summary["reserve"] == 0.2
    assert summary["energy_used_wh"] > 2.0  # more than one charge: recharged at home
    assert 0.2 <= summary["min_soc"] < 1.0  # the reserve was kept, by every sortie
    assert summary["min_soc_run"] <= summary["min_soc"]  # the whole bag's, holds at home too
    assert summary["swept_fraction"] >= 0.98
    assert "returned_for_energy" in summary


class _Answer:
    def __init__(self, success=True, message="ok"):
        self.success, self.message = success, message


class _Done:
    """A service future that has its answer already."""

    def __init__(self, answer):
        self.answer = answer

    def done(self):
        return True

    def result(self):
        return self.answer


class FakeLink:
    """SortieLink without ROS: records what the driver sends and asks."""

    def __init__(self):
        self.soc = 1.0
        self.sent, self.homes, self.recharges = [], [], 0

    def send(self, sortie, name, sim_time):
        self.sent.append(sortie)

    def return_home(self, path_xy):
        self.homes.append(path_xy)
        return _Done(_Answer(True, "returning home"))

    def ask_recharge(self):
        self.recharges += 1
        return _Done(_Answer(True, "recharged"))


class Status:
    STATE_FOLLOWING, STATE_RETURNING, STATE_HOLDING = 1, 6, 2

    def __init__(self, state, done, along=0.0, length=100.0):
        self.state, self.done, self.along_track, self.path_length = state, done, along, length


def test_the_driver_turns_home_on_the_measured_soc_recharges_and_resumes():
    """SortieDriver's phases with a fake follower and battery: a sortie drawing twice the
    planned energy is cut short (return_home with the way home), the battery is recharged at
    home, the next sortie starts where cleaning stopped, and the mission finishes."""
    import numpy as np

    from usv_bringup.sortie_runner import SortieDriver
    from usv_planner.sorties import Budget, SortieMission, SortiePlanner

    work = np.array([[0.0, 0.0]] + [[5.0 + 40.0 * (k % 2 == 0), 2.0 * k] for k in range(8)])
    work = np.vstack([work, [[0.0, 0.0]]])
    straight = lambda a, b: np.array([a, b], dtype=float)  # noqa: E731
    whole = SortiePlanner(straight, work[0], Budget(1000.0)).energy(work).energy_wh
    capacity = whole / 0.8 * 1.2  # one sortie would do, as planned
    mission = SortieMission(SortiePlanner(straight, work[0], Budget(capacity, 0.2)), work)
    link = FakeLink()
    driver = SortieDriver(mission, link, "pond", log=lambda text: None)
    t = 0.0
    driver.step(Status(0, False), t)  # start: sortie 1 sent
    assert driver.phase == "sent" and len(link.sent) == 1
    sortie = link.sent[0]
    flying = lambda s: Status(1, False, s, sortie.length)  # noqa: E731
    driver.step(flying(0.0), t)
    assert driver.phase == "flying"
    s = 0.0
    while driver.phase == "flying" and s < sortie.length:
        t += 2.5
        s += 1.25
        link.soc = 1.0 - 2.0 * sortie.planned_wh_at(s) / capacity  # twice the plan
        driver.step(flying(s), t)
    assert driver.phase == "turning" and len(link.homes) == 1
    np.testing.assert_allclose(link.homes[0][-1], work[0])  # the way home ends at home
    driver.step(flying(s), t)
    assert driver.phase == "returning" and mission.returned_for_energy == 1
    driver.step(Status(6, False), t + 1)
    driver.step(Status(2, True), t + 30)
    driver.step(Status(2, True), t + 33)  # hold confirmed -> recharge
    driver.step(Status(2, True), t + 33)
    assert link.recharges == 1 and driver.phase == "start" and link.soc is None
    link.soc = 1.0
    driver.step(Status(2, True), t + 35)
    second = link.sent[-1]
    assert len(link.sent) == 2 and second.clean_from == pytest.approx(mission.next_s)
    assert 0.0 < second.clean_from < sortie.clean_to
    # The rest as planned, each sortie to its end, until the work is done.
    for _ in range(10):
        if driver.phase == "done":
            break
        current = link.sent[-1]
        driver.step(Status(1, False, 0.0, current.length), t)
        link.soc = 1.0 - current.energy_wh / capacity
        driver.step(Status(2, True, current.length, current.length), t + 1)
        driver.step(Status(2, True), t + 4)
        driver.step(Status(2, True), t + 4)
        link.soc = 1.0
        driver.step(Status(2, True), t + 5)
        t += 10
    assert driver.phase == "done" and mission.finished
    assert driver.record.sorties >= 2 and driver.record.returned_for_energy == 1
