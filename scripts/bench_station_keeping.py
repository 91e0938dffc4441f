#!/usr/bin/env python3
"""Station keeping under the operator's pause: how far the boat drifts from where it paused.

In-process, no DDS: the simulator core (usv_sim.dynamics.HullSimulator, 0.01 s RK4 steps) in
the windy lake of config/sim.yaml + config/sim_wind.yaml (5 m/s wind, gusts, a 0.05 m/s
surface drift), the wind turned to blow from each of 8 compass directions; the shipped control cores
(config/follower.yaml: PathFollower + ThrustAllocator at its rate_hz) follow a 60 m lane east
at cruise speed, the operator pauses after PAUSE_AT s (usv_control.follower.command_follower,
as the follower node's follower/command service does), the boat holds for HOLD_S s, then
resumes and must finish the lane. Feedback from the TRUE state (the EKF is not in this loop).

One JSON line per wind direction and a summary:
  settled_max_m     largest distance from the pause point after SETTLE_S s of the pause (m)
  braking_max_m     largest distance in the first SETTLE_S s (the stop from cruise speed)
  settled_rms_m     RMS distance after SETTLE_S s
  resumed_done      the lane was finished after the resume
and ref_loop_s (machine reference). Usage: scripts/run.sh python scripts/bench_station_keeping.py
"""

from __future__ import annotations

import json
import pathlib
import sys

import numpy as np

ROOT = pathlib.Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "scripts"))
for pkg in ("usv_common", "usv_control", "usv_sim", "usv_planner"):
    sys.path.insert(0, str(ROOT / pkg))

from bench_control import SHIPPED, load_environment, load_gains, node_params  # noqa: E402
from benchref import ref_loop_s  # noqa: E402

from usv_control.allocation import ThrustAllocator  # noqa: E402
from usv_control.follower import PathFollower, command_follower  # noqa: E402
from usv_sim.dynamics import HullSimulator  # noqa: E402

DT = 0.01
PAUSE_AT = 20.0  # s after the start (at cruise speed by then)
HOLD_S = 120.0  # s of station keeping
SETTLE_S = 10.0  # s the boat has to stop from cruise speed and settle on the pause point
LIMIT_M = 0.5  # the bound for the settled hold


def measure(wind_from_deg: float, wind_speed: float = 5.0, seed: int = 0) -> dict:
    """One pause in the windy lake with the wind from ``wind_from_deg`` (compass deg)."""
    import dataclasses

    cfg = ROOT / "config"
    env = load_environment(cfg / "sim.yaml", cfg / "sim_wind.yaml")
    env = dataclasses.replace(env, wind_speed=wind_speed, wind_from_deg=wind_from_deg)
    gains = load_gains(SHIPPED)
    steps = int(round(1.0 / (float(node_params(SHIPPED, "path_follower")["rate_hz"]) * DT)))
    lane = np.array([[0.0, 0.0], [60.0, 0.0]])
    sim = HullSimulator(environment=env, dt=DT, seed=seed)
    follower = PathFollower(lane, gains)
    allocator = ThrustAllocator()
    state = sim.state
    paused_at = resumed_at = None
    hold = None
    settled, braking = [], []
    done = False
    while sim.time < PAUSE_AT + HOLD_S + 200.0:
        t = sim.time
        if paused_at is None and t >= PAUSE_AT:
            result = command_follower(follower, "pause", (state.x, state.y, state.yaw), lane)
            assert result.accepted, result.message
            paused_at, hold = t, np.array([state.x, state.y])
        if paused_at is not None and resumed_at is None and t >= paused_at + HOLD_S:
            assert command_follower(follower, "resume", None, lane).accepted
            resumed_at = t
        vel = state.velocity_map
        out = follower.update(t, state.x, state.y, state.yaw, vel[0], vel[1], state.r)
        if paused_at is not None and resumed_at is None:
            d = float(np.hypot(state.x - hold[0], state.y - hold[1]))
            (settled if t >= paused_at + SETTLE_S else braking).append(d)
        if resumed_at is not None and out.done:
            done = True
            break
        forces = allocator.allocate(out.wrench).forces
        for _ in range(steps):
            state = sim.step(forces)
    settled_a = np.array(settled)
    return {
        "wind_from_deg": round(wind_from_deg, 1),
        "wind_speed_mps": wind_speed,
        "settled_max_m": round(float(settled_a.max()), 4),
        "settled_rms_m": round(float(np.sqrt(np.mean(settled_a**2))), 4),
        "braking_max_m": round(float(max(braking)), 4),
        "resumed_done": done,
    }


def main() -> None:
    ref = ref_loop_s()
    rows = []
    for k in range(8):
        row = measure(45.0 * k)
        rows.append(row)
        print(json.dumps({**row, "ref_loop_s": round(ref, 3)}), flush=True)
    worst = max(r["settled_max_m"] for r in rows)
    print(
        json.dumps(
            {
                "summary": "station keeping, 5 m/s wind, 8 directions",
                "worst_settled_max_m": worst,
                "worst_braking_max_m": max(r["braking_max_m"] for r in rows),
                "within_limit": worst <= LIMIT_M and all(r["resumed_done"] for r in rows),
                "limit_m": LIMIT_M,
                "ref_loop_s": round(ref, 3),
            }
        )
    )


if __name__ == "__main__":
    main()
