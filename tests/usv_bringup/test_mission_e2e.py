"""End to end: the main command (scripts/mission.sh) flies a short mission on a small pond,
the stack's nodes composed in one process over DDS (its default); and, every node its own
process as on the boat, a node killed mid-mission leaves the boat safe.
"""

import json
import os
import pathlib
import signal
import subprocess
import time

import pytest

from support.nodes import ROOT

pytestmark = [pytest.mark.ros, pytest.mark.slow]
SMALL_POND = ROOT / "tests" / "data" / "small_pond.geojson"
NEUTRAL = 1500


def start_mission(out: pathlib.Path, *extra: str) -> subprocess.Popen:
    return subprocess.Popen(
        [
            str(ROOT / "scripts" / "mission.sh"),
            "--mission",
            str(SMALL_POND),
            "--out",
            str(out),
            "--rtf",
            "20",
            *extra,
        ],
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
        start_new_session=True,
    )


def descendants(root: int) -> dict[int, str]:
    """pid -> command line of every process below ``root`` (the nodes run in own sessions)."""
    rows = subprocess.run(
        ["ps", "-ww", "-eo", "pid=,ppid=,args="], capture_output=True, text=True
    ).stdout
    children: dict[int, list[tuple[int, str]]] = {}
    for line in rows.splitlines():
        pid, ppid, args = line.strip().split(None, 2)
        children.setdefault(int(ppid), []).append((int(pid), args))
    found, todo = {}, [root]
    while todo:
        for pid, args in children.get(todo.pop(), []):
            found[pid] = args
            todo.append(pid)
    return found


def stack_processes(runner_pid: int) -> dict[str, int]:
    """Executable name -> pid of the stand-in and the nodes started by the mission runner."""
    procs = {}
    for pid, args in descendants(runner_pid).items():
        words = args.split()
        exe = next((w for w in words if "/lib/usv_" in w), None)
        if exe:
            procs[pathlib.Path(exe).name] = pid
    return procs


def stop_run(proc: subprocess.Popen) -> None:
    """Make sure nothing of a run survives a failing test: SIGTERM (clean stop), then SIGKILL."""
    if proc.poll() is None:
        below = descendants(proc.pid)
        for pid, args in below.items():
            if "mission_runner" in args:
                os.kill(pid, signal.SIGTERM)
        try:
            proc.wait(60)
        except subprocess.TimeoutExpired:
            pass
        for pid in descendants(proc.pid) | below:
            try:
                os.kill(pid, signal.SIGKILL)
            except ProcessLookupError:
                pass
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)


def no_leftovers(out: pathlib.Path) -> list[str]:
    """Processes still running that belong to this run (their command line names the run folder)."""
    ps = subprocess.run(["ps", "-ww", "-eo", "args="], capture_output=True, text=True).stdout
    return [line for line in ps.splitlines() if str(out) in line and "pytest" not in line]


def test_main_command_completes_a_short_mission(tmp_path):
    out = tmp_path / "run"
    proc = start_mission(out)
    try:
        output, _ = proc.communicate(timeout=420)
    finally:
        stop_run(proc)
    assert proc.returncode == 0, output[-4000:]
    summary = json.loads((out / "summary.json").read_text())
    assert summary["completed"] and summary["returned_home"], summary
    assert summary["rmse_m"] <= 0.05, summary
    assert summary["swept_fraction"] >= 0.98, summary
    assert summary["rtf"] > 0.0, summary  # the factor achieved is a figure of bench_mission
    assert all(code == 0 for code in summary["exit_codes"].values()), summary["exit_codes"]
    assert summary["processes_left"] == [] and no_leftovers(out) == []
    assert "% of" in output  # progress was shown
    for name in ("plan/plan.geojson", "plan/plan.png", "summary.json"):
        assert (out / name).exists(), name
    assert list((out / "bag").glob("*.mcap"))
    assert list(out.glob("*.png")), "evaluation plots"


def read_frames(path: pathlib.Path) -> list[dict]:
    return [e for e in map(json.loads, path.read_text().splitlines()) if e["event"] == "frame"]


@pytest.mark.parametrize("victim", ["path_follower", "thrust_allocator"])
def test_killing_a_node_mid_mission_brings_thrust_to_neutral(tmp_path, victim):
    out = tmp_path / "run"
    proc = start_mission(out, "--processes", "per-node")
    lines = []
    try:
        for line in proc.stdout:  # wait until the boat is under way
            lines.append(line)
            if "% of" in line and float(line.split("]")[1].split("%")[0]) >= 10.0:
                break
        procs = stack_processes(proc.pid)
        assert victim in procs, (procs, "".join(lines)[-3000:])
        frames_before = read_frames(out / "teensy_received.jsonl")
        assert any(any(p != NEUTRAL for p in f["pulse_us"]) for f in frames_before), (
            "boat was not driving"
        )
        killed_at = time.monotonic()
        os.kill(procs[victim], signal.SIGKILL)
        rest, _ = proc.communicate(timeout=120)
    finally:
        stop_run(proc)
    assert proc.returncode == 1, "a mission with a dead node must not report success"
    frames = [f for f in read_frames(out / "teensy_received.jsonl") if f["t"] > killed_at]
    neutral_at = next(f["t"] for f in frames if all(p == NEUTRAL for p in f["pulse_us"]))
    assert neutral_at - killed_at < 0.5, f"neutral {neutral_at - killed_at:.3f} s after the kill"
    # Neutral is held, not a single frame among driving ones, until the run is stopped.
    assert all(
        all(p == NEUTRAL for p in f["pulse_us"]) for f in frames if f["t"] >= neutral_at + 0.05
    )
    summary = json.loads((out / "summary.json").read_text())
    assert not summary["completed"] and victim in summary["reason"]
    assert "evaluation_error" not in summary, summary.get("evaluation_error")  # the log is intact
    assert no_leftovers(out) == []
