"""How a mission run ends: completion, the sim-time limit, or sim time that stops advancing;
never the machine being slower than the requested factor (no wall limit unless asked for)."""

from __future__ import annotations

import types

from usv_bringup.mission_runner import MissionRun, parse_args


class FakeMonitor:
    """Sim time advancing by ``sim_step`` s per spin (0 after ``stall_after`` spins)."""

    def __init__(self, sim_step: float, done_at: float = float("inf"), stall_after=None):
        self.sim_time, self.sim_step, self.done_at = 0.0, sim_step, done_at
        self.stall_after, self.spins = stall_after, 0
        self.pose = (0.0, 0.0)
        self.cte_rms = 0.0
        self.status = None

    def watch_pose(self) -> None:
        pass

    def spin_for(self, seconds: float) -> None:
        self.spins += 1
        if self.stall_after is None or self.spins <= self.stall_after:
            self.sim_time += self.sim_step
        self.status = types.SimpleNamespace(
            done=self.sim_time >= self.done_at,
            progress=min(1.0, self.sim_time / self.done_at),
            path_length=100.0,
            cross_track_error=0.0,
            message="",
        )


def _run(tmp_path, *argv: str) -> MissionRun:
    run = MissionRun(parse_args(["--out", str(tmp_path / "run"), "--quiet", *argv]))
    run.dead = lambda: []  # no processes: only the watch loop's decisions
    return run


def _no_sleep(monkeypatch) -> None:
    # The loop's wall clock: 0.25 s per spin (one reading each), whatever the machine does.
    clock = {"t": 1000.0}

    def monotonic() -> float:
        clock["t"] += 0.25
        return clock["t"]

    monkeypatch.setattr("usv_bringup.mission_runner.time.monotonic", monotonic)


def test_a_machine_far_slower_than_the_factor_still_completes(tmp_path, monkeypatch):
    _no_sleep(monkeypatch)
    # Factor 20 requested, 0.2 achieved (sim 0.05 s per 0.25 s wall): the plan of 100 m at
    # 0.5 m/s takes 200 s of sim time, i.e. 1000 s of wall time, longer than any old limit.
    monitor = FakeMonitor(sim_step=0.05, done_at=200.0)
    result = _run(tmp_path, "--rtf", "20").watch(monitor, plan_length=100.0)
    assert result.completed, result.reason
    assert result.reason == "end of path reached"


def test_sim_time_that_stops_advancing_ends_the_run_after_the_stated_wall_time(
    tmp_path, monkeypatch
):
    _no_sleep(monkeypatch)
    monitor = FakeMonitor(sim_step=1.0, stall_after=40)
    result = _run(tmp_path, "--stall-timeout", "30").watch(monitor, plan_length=100.0)
    assert not result.completed
    assert "stopped advancing at 40.0 s" in result.reason and "30 s" in result.reason
    # It waited the stated time without progress, and not much longer (0.25 s per spin).
    assert 30.0 / 0.25 <= monitor.spins - 40 <= 30.0 / 0.25 + 2


def test_sim_time_limit_from_the_plan_length(tmp_path, monkeypatch):
    _no_sleep(monkeypatch)
    monitor = FakeMonitor(sim_step=50.0)  # never done
    result = _run(tmp_path).watch(monitor, plan_length=100.0)
    assert not result.completed
    assert result.reason.startswith("sim-time limit 700 s reached")


def test_a_wall_limit_only_when_asked_for(tmp_path, monkeypatch):
    _no_sleep(monkeypatch)
    monitor = FakeMonitor(sim_step=0.01)
    result = _run(tmp_path, "--timeout", "100").watch(monitor, plan_length=100.0)
    assert result.reason == "wall-clock limit --timeout 100 s reached"
