"""The simulator loop without ROS: output schedule, command gate, start pose from a mission."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from usv_common.geodesy import LocalFrame
from usv_sim.dynamics import HullSimulator
from usv_sim.sensors import GpsConfig, GpsModel, ImuConfig, ImuModel
from usv_sim.simulation import (
    CommandGate,
    CommandLimits,
    LoopSilence,
    Simulation,
    steps_per_period,
)

FRAME = LocalFrame(37.459, 126.952)


def make_sim(**kwargs) -> Simulation:
    return Simulation(HullSimulator(), ImuModel(), GpsModel(GpsConfig(), FRAME), **kwargs)


def test_outputs_come_at_their_rates_with_exact_stamps():
    sim = make_sim(clock_hz=100.0, ground_truth_hz=50.0)
    outs = sim.advance([1.0] * 4, 100) + sim.advance([1.0] * 4, 100)
    assert sum(o.imu is not None for o in outs) == 200
    assert sum(o.gps is not None for o in outs) == 20
    assert sum(o.clock for o in outs) == 200
    assert sum(o.ground_truth for o in outs) == 100
    stamps = [o.time_ns for o in outs]
    assert stamps == [10_000_000 * k for k in range(1, 201)]
    gps_ns = [o.time_ns for o in outs if o.gps is not None]
    assert gps_ns[:2] == [100_000_000, 200_000_000]
    assert all(o.imu.stamp == pytest.approx(o.time) for o in outs)
    assert sim.time_ns == 2_000_000_000


def test_an_oversampling_imu_outputs_at_its_output_rate():
    imu = ImuModel(ImuConfig(rate_hz=25.0, oversample=4))
    sim = Simulation(HullSimulator(), imu, None, clock_hz=20.0, ground_truth_hz=20.0)
    imu_ns = [o.time_ns for o in sim.advance([1.0] * 4, 100) if o.imu is not None]
    assert imu_ns == [40_000_000 * k for k in range(1, 26)]


def test_sensors_can_be_switched_off():
    sim = Simulation(HullSimulator(), None, None, clock_hz=50.0, ground_truth_hz=10.0)
    outs = sim.advance(np.zeros(4), 100)
    assert all(o.imu is None and o.gps is None for o in outs)
    assert len(outs) == 50  # clock steps (ground truth falls on them)


def test_rates_must_divide_the_step_rate():
    assert steps_per_period(0.01, 10.0, "GPS") == 10
    with pytest.raises(ValueError, match="must divide"):
        steps_per_period(0.01, 30.0, "GPS")
    with pytest.raises(ValueError, match="must divide"):
        steps_per_period(0.01, 250.0, "clock")
    with pytest.raises(ValueError, match="> 0"):
        steps_per_period(0.01, -1.0, "IMU")


def test_gate_rejects_each_kind_of_bad_command_and_keeps_the_last_valid():
    gate = CommandGate(CommandLimits(count=4, max_force=100.0, max_age=0.5, timeout=0.5))
    assert gate.command(0.0) == (0.0,) * 4 and gate.timed_out(0.0)
    assert gate.offer([1.0, 2.0, 3.0, 4.0], stamp=10.0, now=10.1) is None
    bad = {
        "length": ([1.0, 2.0, 3.0], 10.1),
        "nonfinite": ([1.0, math.nan, 0.0, 0.0], 10.1),
        "magnitude": ([1.0, 1e6, 0.0, 0.0], 10.1),
        "stamp": ([5.0, 5.0, 5.0, 5.0], 9.0),  # 1.1 s old
    }
    for kind, (forces, stamp) in bad.items():
        rejection = gate.offer(forces, stamp=stamp, now=10.1)
        assert rejection is not None and rejection.kind == kind, kind
        assert "\n" not in rejection.reason
    assert gate.offer([math.inf, 0, 0, 0], 10.1, 10.1).kind == "nonfinite"
    assert gate.offer([1, 1, 1, 1], 1.7e9, 10.1).kind == "stamp"  # wall time, not sim time
    assert gate.offer("abcd", 10.1, 10.1).kind == "length"
    assert gate.command(10.2) == (1.0, 2.0, 3.0, 4.0)  # last valid one
    assert gate.command(10.6) == (1.0, 2.0, 3.0, 4.0)
    assert gate.command(10.61) == (0.0,) * 4  # timed out 0.5 s after it arrived
    assert gate.offer([-7.0, 0.0, 0.0, 12.0], 10.6, 10.7) is None  # saturating is physics
    assert gate.command(10.7) == (-7.0, 0.0, 0.0, 12.0) and not gate.timed_out(10.7)


@settings(max_examples=300, deadline=None)
@given(
    st.lists(
        st.floats(allow_nan=True, allow_infinity=True) | st.floats(-150.0, 150.0),
        min_size=0,
        max_size=6,
    ),
    st.floats(-20.0, 20.0),
)
def test_gate_takes_a_tuple_of_floats_as_it_takes_the_same_forces_as_an_array(forces, stamp):
    """The plain-float path (a tuple, as usv_common.ros.cdr reads a command) accepts, rejects
    and keeps exactly what the numpy path (a list or an array) does."""
    limits = CommandLimits(count=4, max_force=100.0, max_age=5.0, timeout=0.5)
    by_tuple, by_array = CommandGate(limits), CommandGate(limits)
    a = by_tuple.offer(tuple(forces), stamp, 1.0)
    b = by_array.offer(np.array(forces, dtype=float), stamp, 1.0)
    assert a == b
    assert by_tuple.command(1.0) == by_array.command(1.0)
    assert all(type(f) is float for f in by_tuple.command(1.0))
    assert by_tuple.newest_stamp == by_array.newest_stamp


def test_loop_silence_counts_only_time_the_simulator_ran():
    """The lockstep's escape measures the control loop's silence; a stall of the simulator
    itself (its process or executor blocked) is nobody's silence."""
    silence = LoopSilence(period=0.005)
    assert silence.silence("command", 0.0) == math.inf  # never heard
    silence.heard("command", 10.0)
    for k in range(1, 101):  # ticking at its period for 0.5 s: silence accumulates
        silence.tick(10.0 + 0.005 * k)
    assert silence.silence("command", 10.5) == pytest.approx(0.5)
    silence.heard("command", 10.5)
    silence.tick(10.505)
    silence.tick(12.505)  # the process did not run for 2 s: not the loop's silence
    assert silence.silence("command", 12.505) == pytest.approx(0.01)  # two periods
    assert silence.stalled == pytest.approx(1.995)
    for k in range(1, 101):  # a dead loop is still found once the simulator runs again
        silence.tick(12.505 + 0.005 * k)
    assert silence.silence("command", 13.005) == pytest.approx(0.51)


def test_loop_silence_never_negative_and_rejects_bad_period():
    silence = LoopSilence(period=0.01)
    silence.tick(1.0)
    silence.heard("estimate", 1.5)  # heard after the last tick, then a long gap
    silence.tick(5.0)
    assert silence.silence("estimate", 5.0) == 0.0
    with pytest.raises(ValueError):
        LoopSilence(period=0.0)
