"""Operator commands on the follower core (usv_control.follower.command_follower): start after
wait_for_start, pause = station keeping, resume, return home, stop = zero wrench at once."""

from __future__ import annotations

import math
import pathlib
import sys

import numpy as np
import pytest
from control_plant import HullPlant

from support.params import thesis_gains
from usv_control.allocation import ThrustAllocator
from usv_control.follower import FollowerState, PathFollower, command_follower

THESIS_SIMULATION = thesis_gains("sim")  # Table 5.1a, config/gains_sim.yaml

LANE = np.array([[0.0, 0.0], [40.0, 0.0]])
SCRIPTS = pathlib.Path(__file__).resolve().parents[2] / "scripts"


def drive(follower, plant, allocator, seconds, rate_hz=25.0):
    outs = []
    steps = round(1.0 / (rate_hz * plant.dt))
    for _ in range(int(seconds * rate_hz)):
        v = plant.velocity_map
        out = follower.update(plant.time, *plant.pose, v[0], v[1], plant.nu[2])
        outs.append((out, plant.pose.copy()))
        forces = allocator.allocate(out.wrench).forces
        for _ in range(steps):
            plant.step(forces)
    return outs


def test_wait_for_start_keeps_the_boat_idle_until_start():
    f = PathFollower(LANE, THESIS_SIMULATION, wait_for_start=True)
    out = f.update(0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
    assert out.state == FollowerState.IDLE and not np.any(out.wrench)
    assert "waiting for the start" in out.message
    refused = command_follower(f, "resume", (0.0, 0.0, 0.0), LANE)
    assert not refused.accepted and "start" in refused.message
    assert not command_follower(f, "pause", (0.0, 0.0, 0.0), LANE).accepted
    result = command_follower(f, "start", (0.0, 0.0, 0.0), LANE)
    assert result.accepted and result.follower is f
    assert f.update(0.1, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0).state == FollowerState.FOLLOWING


def test_pause_holds_resume_continues_stop_is_neutral_at_once():
    plant = HullPlant(disturbance_map=(1.5, -1.0))  # a steady push, N, in map
    alloc = ThrustAllocator()
    f = PathFollower(LANE, THESIS_SIMULATION)
    drive(f, plant, alloc, 20.0)
    x_pause = plant.pose[:2].copy()
    assert x_pause[0] > 4.0
    r = command_follower(f, "pause", tuple(plant.pose), LANE)
    assert r.accepted and command_follower(f, "pause", tuple(plant.pose), LANE).accepted
    outs = drive(f, plant, alloc, 60.0)
    assert all(o.state == FollowerState.PAUSED for o, _ in outs)
    settled = [np.hypot(*(p[:2] - x_pause)) for _, p in outs[25 * 15 :]]
    assert max(settled) < 0.2
    progress = outs[-1][0].progress
    assert command_follower(f, "resume", None, LANE).accepted
    outs = drive(f, plant, alloc, 10.0)
    assert outs[-1][0].state == FollowerState.FOLLOWING and outs[-1][0].progress > progress
    r = command_follower(f, "stop", None, LANE)
    assert r.accepted
    v = plant.velocity_map
    out = f.update(plant.time, *plant.pose, v[0], v[1], plant.nu[2])
    assert out.state == FollowerState.STOPPED and not np.any(out.wrench)
    assert "operator" in out.message
    assert command_follower(f, "resume", None, LANE).accepted
    assert f.update(plant.time + 0.04, *plant.pose, v[0], v[1], 0.0).state == (
        FollowerState.FOLLOWING
    )


def test_return_home_follows_the_transit_then_holds_and_start_restarts_the_plan():
    plant = HullPlant()
    alloc = ThrustAllocator()
    plan = np.array([[0.0, 0.0], [30.0, 0.0], [30.0, 2.0], [0.0, 2.0], [0.0, 0.0]])
    f = PathFollower(plan, THESIS_SIMULATION)
    drive(f, plant, alloc, 30.0)
    home = [[plant.pose[0], plant.pose[1]], [plant.pose[0], -3.0], [0.0, -3.0], [0.0, 0.0]]
    r = command_follower(f, "return_home", tuple(plant.pose), plan, np.array(home))
    assert r.accepted and r.follower is not f and "returning home" in r.message
    f = r.follower
    outs = drive(f, plant, alloc, 120.0)
    states = [o.state for o, _ in outs]
    assert FollowerState.RETURNING in states
    assert states[-1] == FollowerState.HOLDING and outs[-1][0].done
    assert outs[-1][0].message.startswith("home reached")
    assert math.hypot(*plant.pose[:2]) < 0.3
    # the transit went round by y = -3 (never straight back along the lanes)
    assert min(p[1] for _, p in outs) < -2.5
    r = command_follower(f, "start", tuple(plant.pose), plan)
    assert r.accepted and r.follower is not f and not r.follower.returning


def test_commands_without_a_path_or_pose_are_refused_and_change_nothing():
    assert command_follower(None, "stop", None).accepted
    for name in ("start", "pause", "resume", "return_home"):
        r = command_follower(None, name, (0.0, 0.0, 0.0))
        assert not r.accepted and r.follower is None and "no path" in r.message
    f = PathFollower(LANE, THESIS_SIMULATION)
    assert not command_follower(f, "explode", None).accepted
    r = command_follower(f, "pause", None, LANE)
    assert not r.accepted and f.hold_pose is None
    r = command_follower(f, "return_home", (math.nan, 0.0, 0.0), LANE)
    assert not r.accepted and r.follower is f


@pytest.mark.parametrize("toward_deg", [0.0, 135.0, 270.0])
def test_pause_holds_within_half_a_metre_in_a_5_mps_wind_in_the_simulator(toward_deg):
    sys.path.insert(0, str(SCRIPTS))
    try:
        import bench_station_keeping as bench
    finally:
        sys.path.remove(str(SCRIPTS))
    row = bench.measure(math.radians(toward_deg), wind_speed=5.0)
    assert row["settled_max_m"] < 0.5, row
    assert row["resumed_done"], row
