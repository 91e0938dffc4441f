"""The fleet in process (no DDS): the coordinator's share, schedule and give-way rule over N
simulated hulls, each with its own path follower and thrust allocator.

What it keeps of ``scripts/mission.sh --boats N``: one plan shared for the least makespan
(``usv_planner.fleet.share_plan``) from the same homes (``home_points``), each boat's share
held back by the schedule's start delays (``start_delays``, sim s), the follower and allocator
cores at the follower's ``rate_hz`` on ``usv_sim.dynamics.HullSimulator`` hulls (0.01 s RK4)
and the coordinator's run-time rule (``right_of_way.GiveWayRule``, pausing and resuming the
followers with ``command_follower``) at ``rule_hz``. What it leaves out: DDS and the nodes'
latencies, the EKF (the followers and the rule see the true state), the bridges' PWM.

Cheap enough for tests and for many seeds in a bench: it measures what the full stack's log
measures (least hull distance from the true tracks, separation violations, the fleet's swept
fraction, makespan) so a schedule or rule change can be judged on a corpus of lakes.
"""

from __future__ import annotations

import dataclasses
import math
import pathlib

import numpy as np
import yaml

from usv_bringup.fleet_evaluate import (
    SEPARATION_M,
    fleet_swept_fraction,
    min_separation,
    separation_violations,
)
from usv_bringup.right_of_way import BoatState, GiveWayRule
from usv_bringup.stack import config_dir
from usv_common.vehicle import DEFAULT_VEHICLE
from usv_control.allocation import ThrustAllocator
from usv_control.follower import PathFollower, command_follower
from usv_control.gains import FollowerGains
from usv_planner import fleet
from usv_planner.api import Plan
from usv_sim.dynamics import HullSimulator
from usv_sim.environment import EnvironmentConfig

DT = 0.01  # s, the simulator's RK4 step (config/sim.yaml)
HOLD_S = 5.0  # s each boat holds its home after its end of path before the run ends


def _follower_params(config: pathlib.Path) -> dict:
    doc = yaml.safe_load((config / "follower.yaml").read_text()) or {}
    for key, value in doc.items():
        if key.lstrip("/").split("/")[-1] == "path_follower":
            return value.get("ros__parameters", {})
    return {}


def shipped_gains(config: pathlib.Path | None = None) -> tuple[FollowerGains, float]:
    """The follower's gains and ``rate_hz`` as shipped (config/follower.yaml)."""
    params = _follower_params(config or config_dir())
    names = {f.name for f in dataclasses.fields(FollowerGains)}
    gains = FollowerGains(**{k: float(v) for k, v in params.items() if k in names})
    return gains, float(params.get("rate_hz", 20.0))


@dataclasses.dataclass
class _Boat:
    name: str
    share: fleet.BoatShare
    sim: HullSimulator
    start_s: float
    follower: PathFollower | None = None
    held: bool = True  # paused at home until start_s (the schedule)
    done_at: float | None = None
    track: list = dataclasses.field(default_factory=list)  # [t, x, y]

    def state(self) -> BoatState:
        s = self.sim.state
        v = s.velocity_map
        working = self.follower is not None and self.done_at is None and not self.held
        return BoatState(s.x, s.y, s.yaw, float(v[0]), float(v[1]), working)


def run_fleet_loop(
    plan: Plan,
    boats: int,
    seed: int = 0,
    environment: EnvironmentConfig | None = None,
    schedule: bool = True,
    rule_hz: float = 5.0,
    max_wait: float = 60.0,
    homes: np.ndarray | None = None,
    record_hz: float = 10.0,
) -> dict:
    """One fleet mission in process; returns the fleet's figures (see module doc) with the
    boats' true tracks (``tracks``: boat -> (n, 3) [t s, x m, y m] at ``record_hz``)."""
    gains, rate_hz = shipped_gains()
    homes = fleet.home_points(plan, boats) if homes is None else np.asarray(homes, float)
    share = fleet.share_plan(plan, homes)
    delays = fleet.start_delays(share)[0] if schedule else [0.0] * boats
    env = environment or EnvironmentConfig()
    fleet_boats = [
        _Boat(
            f"boat{b.index + 1}",
            b,
            HullSimulator(environment=env, dt=DT, seed=seed + 7919 * b.index, x=h[0], y=h[1]),
            d if b.lanes[1] > b.lanes[0] else math.inf,
        )
        for b, h, d in zip(share.boats, homes, delays, strict=True)
    ]
    allocator = ThrustAllocator(DEFAULT_VEHICLE)
    steps = int(round(1.0 / (rate_hz * DT)))
    rule = GiveWayRule(max_wait)
    rule_every = max(1, int(round(rate_hz / rule_hz))) if rule_hz > 0 else 0
    record_every = max(1, int(round(rate_hz / record_hz)))
    limit = share.makespan_s * 3.0 + max(delays) + 300.0
    pauses = 0
    cycle = 0
    t = 0.0
    while t < limit:
        for b in fleet_boats:  # as the coordinator: shares at once, late ones held at home
            s = b.sim.state
            if b.follower is None and math.isfinite(b.start_s):
                b.follower = PathFollower(b.share.path, gains, DEFAULT_VEHICLE)
                if b.start_s > 0.0:
                    command_follower(b.follower, "pause", (s.x, s.y, s.yaw))
            elif b.held and t >= b.start_s:
                b.held = False
                command_follower(b.follower, "resume", (s.x, s.y, s.yaw))
        if rule_every and cycle % rule_every == 0:
            states = {b.name: b.state() for b in fleet_boats}
            for name, command, _why in rule.update(t, states):
                b = next(x for x in fleet_boats if x.name == name)
                s = b.sim.state
                r = command_follower(b.follower, command, (s.x, s.y, s.yaw))
                b.follower = r.follower
                pauses += command == "pause" and r.accepted
        for b in fleet_boats:
            s = b.sim.state
            if cycle % record_every == 0:
                b.track.append((t, s.x, s.y))
            if b.follower is None:
                forces = np.zeros(DEFAULT_VEHICLE.thruster_count)
            else:
                v = s.velocity_map
                out = b.follower.update(t, s.x, s.y, s.yaw, v[0], v[1], s.r)
                if out.done and b.done_at is None:
                    b.done_at = t
                forces = allocator.allocate(out.wrench).forces
            for _ in range(steps):
                b.sim.step(forces)
        cycle += 1
        t = cycle * steps * DT
        working = [b for b in fleet_boats if math.isfinite(b.start_s)]
        if all(b.done_at is not None and t >= b.done_at + HOLD_S for b in working):
            break
    tracks = {b.name: np.asarray(b.track, float).reshape(-1, 3) for b in fleet_boats}
    sep, sep_t, pair = min_separation(tracks)
    done = [b.done_at for b in fleet_boats if math.isfinite(b.start_s)]
    return {
        "boats": boats,
        "completed": all(d is not None for d in done),
        "makespan_s": max(done) if done and all(d is not None for d in done) else None,
        "planned_makespan_s": share.makespan_s,
        "start_delays_s": list(delays),
        "min_separation_m": sep,
        "min_separation_at_s": sep_t,
        "min_separation_pair": pair,
        "separation_violations": separation_violations(tracks, SEPARATION_M),
        "swept_fraction": fleet_swept_fraction(plan.mission, [a[:, 1:3] for a in tracks.values()]),
        "pauses": pauses,
        "sim_time_s": t,
        "tracks": tracks,
    }
