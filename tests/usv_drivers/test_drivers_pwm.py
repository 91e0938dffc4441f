"""Force -> PWM curves, clamping, and the bridge's arming / fail-safe / link-grading cores."""

from __future__ import annotations

import numpy as np
import pytest
from drivers_support import bridge_mapper
from hypothesis import given
from hypothesis import strategies as st

from usv_common.vehicle import DEFAULT_VEHICLE
from usv_drivers.bridge import BridgeCore, FeedbackCheck, LinkMonitor
from usv_drivers.health import Level
from usv_drivers.pwm import (
    PULSE_NEUTRAL_US,
    CommandError,
    CurveTable,
    PwmMapper,
    ThrusterCurve,
    sqrt_law_table,
)

FWD = CurveTable((0.0, 5.0, 10.0), (1530.0, 1700.0, 1900.0))
REV = CurveTable((0.0, 7.5), (1470.0, 1100.0))


def test_table_points_and_interpolation():
    curve = ThrusterCurve(FWD, REV)
    assert curve.pulse(0.0) == PULSE_NEUTRAL_US
    assert curve.pulse(5.0) == 1700
    assert curve.pulse(10.0) == 1900
    assert curve.pulse(2.5) == 1615  # halfway between 1530 and 1700
    assert curve.pulse(-7.5) == 1100
    assert curve.pulse(-3.75) == 1285


def test_smallest_force_lands_just_outside_the_deadband():
    curve = ThrusterCurve(FWD, REV)
    assert curve.pulse(0.002) == 1530
    assert curve.pulse(-0.002) == 1470
    assert curve.pulse(1e-4) == PULSE_NEUTRAL_US  # below zero_force: stopped


def test_forward_and_reverse_differ():
    curve = ThrusterCurve(FWD, REV)
    assert curve.pulse(5.0) - 1500 != 1500 - curve.pulse(-5.0)


def test_inverted_thruster_mirrors_about_neutral():
    curve = ThrusterCurve(FWD, REV, inverted=True)
    assert curve.pulse(5.0) == 1300
    assert curve.pulse(-7.5) == 1900
    assert curve.force(1300) == pytest.approx(5.0)


@given(st.floats(-7.5, 10.0))
def test_inverse_curve_recovers_the_force(force):
    curve = ThrusterCurve(FWD, REV)
    pulse = curve.pulse(force)
    # 1 us of rounding is at most the steepest table slope (0.0294 N/us) in force.
    assert curve.force(pulse) == pytest.approx(force if abs(force) > 1e-3 else 0.0, abs=0.03)


@given(st.lists(st.floats(-7.5, 10.0), min_size=2, max_size=2))
def test_pulse_is_monotonic_in_force(pair):
    lo, hi = sorted(pair)
    curve = ThrusterCurve(FWD, REV)
    assert curve.pulse(lo) <= curve.pulse(hi)


@pytest.mark.parametrize(
    "force, pulse, message",
    [
        ((0.0, 1.0), (1530.0,), "equal count"),
        ((0.5, 1.0), (1530.0, 1600.0), "start at 0"),
        ((0.0, 1.0, 0.5), (1530.0, 1600.0, 1700.0), "strictly increase"),
        ((0.0, 1.0), (1490.0, 1600.0), "one side"),
        ((0.0, 1.0), (1600.0, 1550.0), "away from neutral"),
        ((0.0, 1.0), (1530.0, 1950.0), "1100, 1900"),
    ],
)
def test_bad_tables_are_rejected_with_the_reason(force, pulse, message):
    with pytest.raises(ValueError, match=message):
        CurveTable(force, pulse)


def test_forward_table_must_be_above_neutral():
    with pytest.raises(ValueError, match="forward"):
        ThrusterCurve(REV, FWD)


def test_mapper_clamps_to_vehicle_limits_and_reports():
    mapper = PwmMapper([ThrusterCurve(FWD, REV)] * 4)
    frame = mapper.map([25.0, -20.0, 3.0, 10.0])
    assert frame.pulse_us[:2] == (1900, 1100)
    assert frame.clamped == (True, True, False, False)
    assert DEFAULT_VEHICLE.max_forward_thrust == 10.0  # the limit the clamp uses


@pytest.mark.parametrize("force", [[1.0, 2.0, 3.0], [1.0, float("nan"), 0.0, 0.0], []])
def test_mapper_rejects_malformed_commands(force):
    with pytest.raises(CommandError):
        PwmMapper([ThrusterCurve(FWD, REV)] * 4).map(force)


def test_configured_curves_cover_the_vehicle_limits():
    mapper = bridge_mapper()
    np.testing.assert_allclose(mapper.upper, DEFAULT_VEHICLE.thrust_upper)
    np.testing.assert_allclose(mapper.lower, DEFAULT_VEHICLE.thrust_lower)
    frame = mapper.map([10.0, -7.5, 0.0, 0.01])
    # 0.01 N on the first segment (46.25 us per 0.15625 N) lies 3 us beyond the 1530 us edge.
    assert frame.pulse_us == (1900, 1100, 1500, 1533)


def test_sqrt_law_table_shape():
    table = sqrt_law_table(10.0, 30.0, 1900.0, points=5)
    assert table.pulse[0] == 1530.0 and table.pulse[-1] == 1900.0
    assert table.force[2] == pytest.approx(2.5)  # half the pulse span: a quarter of the force


def _core(require_arm=False):
    return BridgeCore(PwmMapper([ThrusterCurve(FWD, REV)] * 4), 0.15, require_arm)


def test_core_neutral_until_a_command_then_times_out():
    core = _core()
    assert core.frame(0.0) == (core.mapper.neutral, False)
    core.command([5.0, 5.0, 5.0, 5.0], 1.0)
    frame, armed = core.frame(1.1)
    assert armed and frame.pulse_us == (1700,) * 4
    assert core.frame(1.16) == (core.mapper.neutral, False)
    assert core.state_text(1.16) == "command timeout: neutral"


def test_core_stop_holds_neutral_and_needs_a_new_command():
    core = _core()
    core.command([5.0] * 4, 0.0)
    core.set_stop(True)
    assert not core.frame(0.01)[1]
    core.command([5.0] * 4, 0.02)  # ignored while stopped
    core.set_stop(False)
    assert not core.frame(0.03)[1]  # the pre-stop command does not resume
    core.command([5.0] * 4, 0.04)
    assert core.frame(0.05)[1]


def test_core_require_arm():
    core = _core(require_arm=True)
    core.command([5.0] * 4, 0.0)
    assert not core.frame(0.01)[1]
    core.set_enabled(True)
    core.command([5.0] * 4, 0.02)
    assert core.frame(0.03)[1]
    core.set_enabled(False)
    assert not core.frame(0.04)[1]


def test_core_counts_rejected_and_clamped():
    core = _core()
    with pytest.raises(CommandError):
        core.command([1.0], 0.0)
    core.command([50.0, 0.0, 0.0, 0.0], 0.0)
    assert (core.counters.rejected, core.counters.clamped, core.counters.commands) == (1, 1, 1)


def test_link_monitor_grades():
    monitor = LinkMonitor(timeout=2.0, warn_after=1.2)
    assert monitor.grade(0.0, connected=True, new_bad_frames=0)[0] == Level.ERROR
    monitor.heartbeat(10.0)
    assert monitor.grade(10.5, True, 0)[0] == Level.OK
    assert monitor.grade(10.5, True, 3)[0] == Level.WARN
    assert monitor.grade(11.5, True, 0)[0] == Level.WARN
    assert monitor.grade(12.1, True, 0)[0] == Level.ERROR
    assert monitor.grade(10.5, False, 0)[0] == Level.ERROR


def test_feedback_check_flags_a_stuck_output():
    check = FeedbackCheck(window=0.25, consecutive=3)
    t = 0.0
    for k in range(40):  # continuously changing commands at 50 Hz, reports at 10 Hz
        t = k * 0.02
        check.sent((1600 + k, 1600 + k, 1600 + k, 1600 + k), t)
        if k % 5 == 4:
            check.report((1600 + k - 2,) * 4, t)  # two frames behind: still a match
    assert check.mismatch() is None
    for _ in range(3):
        t += 0.1
        check.sent((1700, 1700, 1700, 1700), t - 0.05)
        check.report((1700, 1500, 1700, 1700), t)  # thruster 2 stuck at neutral
    assert "1500" in check.mismatch()
    check.sent((1700, 1700, 1700, 1700), t + 0.05)
    check.report((1700, 1701, 1700, 1700), t + 0.1)  # within 1 us: matches again
    assert check.mismatch() is None
    check.report((1500,) * 4, t + 5.0)  # nothing sent for seconds: not judged
    assert check.mismatch() is None
    monitor = LinkMonitor(2.0, 1.2)
    monitor.heartbeat(0.0)
    assert monitor.grade(0.5, True, 0, "Teensy outputs differ")[0] == Level.WARN
