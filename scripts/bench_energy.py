#!/usr/bin/env python3
"""Planned vs simulated mission energy on the public lakes, calm and in 5 m/s wind.

Per lake, the planner's estimate (plan.stats energy_wh / duration_s: usv_common.energy, wind
given to it in the windy case) against the closed loop in one process, as in bench_control.py:
path_follower + thrust_allocator cores at the follower's rate on the TRUE state, the simulator's
hull (usv_sim.dynamics.HullSimulator, 0.01 s RK4) and its battery (usv_sim.battery.Battery
drained every control cycle by the actual thrust; the node drains it every step), from the
start at home to the follower's done.
Environments from the simulator's parameter files: calm = config/sim.yaml, wind = sim.yaml +
config/sim_wind.yaml (5 m/s toward +x, 0.05 m/s current).

One JSON line per lake:
  planned_wh, sim_wh, ratio (planned / simulated), planned_s, sim_s, ..._wind the same in wind,
  within_10pct  both ratios within 0.9-1.1
then a summary line (worst ratios, all within 10 %), each with ref_loop_s.
Usage: scripts/run.sh nice python scripts/bench_energy.py [--lakes 01_convex_rect ...]
"""

from __future__ import annotations

import argparse
import json
import pathlib
import sys

import numpy as np

ROOT = pathlib.Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "scripts"))
from bench_control import SHIPPED, load_environment, load_gains, node_params  # noqa: E402
from benchref import ref_loop_s  # noqa: E402

from usv_common.energy import Weather  # noqa: E402
from usv_control.allocation import ThrustAllocator  # noqa: E402
from usv_control.follower import PathFollower  # noqa: E402
from usv_planner.api import plan_mission_file  # noqa: E402
from usv_sim.battery import Battery  # noqa: E402
from usv_sim.dynamics import HullSimulator  # noqa: E402

DT = 0.01
MISSIONS = ROOT / "config" / "missions"


def simulate(path: np.ndarray, home, gains, env, seed: int = 0) -> dict:
    """Closed loop from home to done; energy (Wh) and time (s) the battery saw."""
    sim = HullSimulator(environment=env, dt=DT, seed=seed, x=home[0], y=home[1], yaw=0.0)
    battery = Battery()
    follower = PathFollower(path, gains)
    allocator = ThrustAllocator()
    steps = int(round(1.0 / (float(node_params(SHIPPED, "path_follower")["rate_hz"]) * DT)))
    limit = 3.0 * follower.length / gains.eta + 300.0
    state = sim.state
    while sim.time < limit:
        vel = state.velocity_map
        out = follower.update(sim.time, state.x, state.y, state.yaw, vel[0], vel[1], state.r)
        if out.done:
            break
        forces = allocator.allocate(out.wrench).forces
        for _ in range(steps):
            state = sim.step(forces)
        battery.drain(state.thrust, steps * DT)  # per control cycle: the thrust lag is 0.1 s
    r = battery.reading
    return {"done": bool(out.done), "sim_wh": r.energy_used_wh, "sim_s": sim.time}


def bench_lake(mission: pathlib.Path, gains, calm, windy) -> dict:
    weather = Weather(windy.wind_speed, windy.wind_direction, tuple(windy.current_velocity))
    plan = plan_mission_file(mission)
    plan_w = plan_mission_file(mission, weather=weather)
    home = np.asarray(plan.mission.home, dtype=float)
    a = simulate(plan.path, home, gains, calm)
    b = simulate(plan_w.path, home, gains, windy)
    line = {
        "bench": "energy",
        "mission": mission.stem,
        "length_m": round(plan.stats["length_m"], 1),
    }
    for tag, st, r in (("", plan.stats, a), ("_wind", plan_w.stats, b)):
        line |= {
            f"planned_wh{tag}": round(st["energy_wh"], 3),
            f"sim_wh{tag}": round(r["sim_wh"], 3),
            f"ratio{tag}": round(st["energy_wh"] / r["sim_wh"], 4),
            f"planned_s{tag}": round(st["duration_s"], 1),
            f"sim_s{tag}": round(r["sim_s"], 1),
            f"done{tag}": r["done"],
        }
    line["within_10pct"] = all(abs(line[k] - 1.0) <= 0.10 for k in ("ratio", "ratio_wind"))
    return line


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--lakes", nargs="*", help="mission stems (default: every public lake)")
    args = ap.parse_args()
    cfg = ROOT / "config"
    gains = load_gains(SHIPPED)
    calm = load_environment(cfg / "sim.yaml")
    windy = load_environment(cfg / "sim.yaml", cfg / "sim_wind.yaml")
    missions = sorted(MISSIONS.glob("*.geojson"))
    if args.lakes:
        missions = [m for m in missions if m.stem in args.lakes]
    ref = ref_loop_s()
    lines = []
    for mission in missions:
        line = bench_lake(mission, gains, calm, windy) | {"ref_loop_s": ref}
        lines.append(line)
        print(json.dumps(line), flush=True)
    ratios = [x for line in lines for x in (line["ratio"], line["ratio_wind"])]
    print(
        json.dumps(
            {
                "bench": "energy_summary",
                "lakes": len(lines),
                "worst_ratio_low": min(ratios, default=None),
                "worst_ratio_high": max(ratios, default=None),
                "all_within_10pct": all(line["within_10pct"] for line in lines),
                "ref_loop_s": ref_loop_s(),
            }
        ),
        flush=True,
    )


if __name__ == "__main__":
    main()
