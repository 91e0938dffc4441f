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

Sorties (``--sorties``, default on; ``--no-lakes`` skips the per-lake lines): the bundled lake
(paper_lake) with a battery whose capacity is 40 % of the plan's estimated energy, reserve 20 %,
flown in the same in-process loop with usv_planner.sorties (the split, EnergyWatch's reserve
check every 2 s, the way home, a recharge at home, the next sortie from where cleaning stopped),
calm and in the 5 m/s wind with the sorties planned for calm (so the boat must turn home on its
measured state of charge). One JSON line per case: sorties, returned_for_energy, swept (the
whole track's swept fraction, usv_planner.api.swept_fraction), min_soc, reserve, soc_ok.
With ``--progress SIM_S``: every SIM_S sim s of a lake's run an ``energy_progress`` line, the
planned Wh to the point reached against the battery's Wh so far (for the long lakes).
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

from usv_common.energy import BatterySpec, Weather, estimate_path_energy  # noqa: E402
from usv_control.allocation import ThrustAllocator  # noqa: E402
from usv_control.follower import PathFollower  # noqa: E402
from usv_planner.api import plan_mission_file, swept_fraction  # noqa: E402
from usv_planner.sorties import (  # noqa: E402
    Budget,
    EnergyWatch,
    SortieMission,
    arc_length,
    planner_for_plan,
)
from usv_sim.battery import Battery  # noqa: E402
from usv_sim.dynamics import HullSimulator  # noqa: E402

DT = 0.01
MISSIONS = ROOT / "config" / "missions"


def simulate(
    path: np.ndarray, home, gains, env, seed: int = 0, progress_s: float = 0.0, on_progress=None
) -> dict:
    """Closed loop from home to done; energy (Wh) and time (s) the battery saw. With
    ``progress_s`` > 0, ``on_progress(sim s, polyline arc length m reached, Wh so far)`` every
    ``progress_s`` sim s (the follower's along-track scaled onto the polyline)."""
    sim = HullSimulator(environment=env, dt=DT, seed=seed, x=home[0], y=home[1], yaw=0.0)
    battery = Battery()
    follower = PathFollower(path, gains)
    allocator = ThrustAllocator()
    steps = int(round(1.0 / (float(node_params(SHIPPED, "path_follower")["rate_hz"]) * DT)))
    limit = 3.0 * follower.length / gains.eta + 300.0
    scale = float(arc_length(np.asarray(path, dtype=float))[-1]) / follower.length
    next_report = progress_s if progress_s > 0 and on_progress else np.inf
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
        if sim.time >= next_report:
            next_report += progress_s
            on_progress(sim.time, out.along_track * scale, battery.reading.energy_used_wh)
    r = battery.reading
    return {"done": bool(out.done), "sim_wh": r.energy_used_wh, "sim_s": sim.time}


def fly_sorties(plan, gains, env, capacity_wh: float, reserve: float, seed: int = 0) -> dict:
    """The plan flown in sorties planned for calm water (see the module doc)."""
    home = np.asarray(plan.mission.home, dtype=float)
    planner = planner_for_plan(plan, Budget(capacity_wh, reserve))
    planned = planner.split(plan.path)
    mission = SortieMission(planner, plan.path)
    battery = Battery(BatterySpec(capacity_wh))
    sim = HullSimulator(environment=env, dt=DT, seed=seed, x=home[0], y=home[1], yaw=0.0)
    allocator = ThrustAllocator()
    steps = int(round(1.0 / (float(node_params(SHIPPED, "path_follower")["rate_hz"]) * DT)))
    state = sim.state
    track, min_soc, done = [(state.x, state.y)], 1.0, True
    while (sortie := mission.next_sortie()) is not None and mission.flown < 4 * len(planned):
        follower = PathFollower(sortie.path, gains)
        watch = EnergyWatch(sortie, planner, battery.soc)
        ratio = sortie.length / follower.length
        limit = sim.time + 3.0 * sortie.length / gains.eta + 300.0
        turned, last_check = False, -np.inf
        while True:
            vel = state.velocity_map
            out = follower.update(sim.time, state.x, state.y, state.yaw, vel[0], vel[1], state.r)
            if out.done or sim.time > limit:
                done = done and out.done
                break
            if not turned and sim.time - last_check >= 2.0:
                last_check = sim.time
                s = out.along_track * ratio
                if watch.check(s, battery.soc).return_home:
                    follower = PathFollower(
                        planner.way_home(sortie.point(s)), gains, returning=True
                    )
                    mission.returned_early(sortie, s)
                    turned = True
                    continue
            forces = allocator.allocate(out.wrench).forces
            for _ in range(steps):
                state = sim.step(forces)
            battery.drain(state.thrust, steps * DT)
            min_soc = min(min_soc, battery.soc)
            track.append((state.x, state.y))
        if not turned:
            mission.completed(sortie)
        battery.recharge()
        if mission.stalled:  # turned home before it cleaned anything: no progress possible
            break
    swept = swept_fraction(plan.mission, np.asarray(track))
    return {
        "sorties_planned": len(planned),
        "sorties": mission.flown,
        "returned_for_energy": mission.returned_for_energy,
        "finished": mission.finished and done,
        "swept": round(float(swept), 4),
        "min_soc": round(min_soc, 4),
        "soc_ok": min_soc >= reserve,
        "sim_s": round(sim.time, 1),
    }


def bench_sorties(mission: pathlib.Path, gains, calm, windy, share: float = 0.4) -> list[dict]:
    plan = plan_mission_file(mission)
    capacity = share * plan.stats["energy_wh"]
    lines = []
    for tag, env in (("calm", calm), ("wind_5mps_planned_calm", windy)):
        r = fly_sorties(plan, gains, env, capacity, 0.2)
        lines.append(
            {
                "bench": "energy_sorties",
                "mission": mission.stem,
                "case": tag,
                "battery_wh": round(capacity, 2),
                "battery_share_of_plan": share,
                "plan_wh": round(plan.stats["energy_wh"], 2),
                "reserve": 0.2,
                **r,
                "swept_ok": r["swept"] >= 0.98,
            }
        )
    return lines


def progress_printer(mission: str, case: str, path: np.ndarray, weather: Weather, ref: float):
    """on_progress for simulate: a JSON line of the planned vs simulated Wh so far."""
    est = estimate_path_energy(path, weather=weather)
    s_vertex = arc_length(np.asarray(path, dtype=float))

    def report(sim_s: float, s: float, sim_wh: float) -> None:
        planned = float(np.interp(s, s_vertex, est.energy_at_waypoint))
        line = {
            "bench": "energy_progress",
            "mission": mission,
            "case": case,
            "sim_s": round(sim_s, 1),
            "reached_m": round(s, 1),
            "of_m": round(float(s_vertex[-1]), 1),
            "planned_wh_so_far": round(planned, 3),
            "sim_wh_so_far": round(sim_wh, 3),
            "ratio_so_far": round(planned / sim_wh, 4) if sim_wh > 0 else None,
            "ref_loop_s": ref,
        }
        print(json.dumps(line), flush=True)

    return report


def bench_lake(
    mission: pathlib.Path, gains, calm, windy, progress_s: float = 0.0, ref: float = 0.0
) -> dict:
    weather = Weather(windy.wind_speed, windy.wind_toward, tuple(windy.current_velocity))
    plan = plan_mission_file(mission)
    plan_w = plan_mission_file(mission, weather=weather)
    home = np.asarray(plan.mission.home, dtype=float)
    runs = []
    for case, p, env, w in (("calm", plan, calm, Weather()), ("wind", plan_w, windy, weather)):
        report = progress_printer(mission.stem, case, p.path, w, ref) if progress_s else None
        runs.append(simulate(p.path, home, gains, env, progress_s=progress_s, on_progress=report))
    a, b = runs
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
    ap.add_argument("--no-lakes", action="store_true", help="only the sortie case")
    ap.add_argument("--no-sorties", action="store_true", help="only the per-lake lines")
    ap.add_argument(
        "--progress",
        type=float,
        default=0.0,
        metavar="SIM_S",
        help="every SIM_S sim s of a lake's run, an energy_progress line (planned vs simulated "
        "Wh so far): the long lakes (06, 08: 24,000-28,000 sim s) say something before the end",
    )
    args = ap.parse_args()
    cfg = ROOT / "config"
    gains = load_gains(SHIPPED)
    calm = load_environment(cfg / "sim.yaml")
    windy = load_environment(cfg / "sim.yaml", cfg / "sim_wind.yaml")
    missions = [] if args.no_lakes else sorted(MISSIONS.glob("*.geojson"))
    if args.lakes:
        missions = [m for m in missions if m.stem in args.lakes]
    ref = ref_loop_s()
    if not args.no_sorties:
        for line in bench_sorties(MISSIONS / "paper_lake.geojson", gains, calm, windy):
            print(json.dumps(line | {"ref_loop_s": ref}), flush=True)
    if not missions:
        return
    lines = []
    for mission in missions:
        line = bench_lake(mission, gains, calm, windy, args.progress, ref) | {"ref_loop_s": ref}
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
