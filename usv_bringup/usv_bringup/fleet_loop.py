"""The fleet in process (no DDS): the coordinator's share, schedule and give-way rule over N
simulated hulls, each with its own path follower and thrust allocator.

What it keeps of ``scripts/mission.sh --boats N``: one plan shared for the least makespan
(``usv_planner.fleet.share_plan``) from the same homes (``home_points``), each boat's share
held back by the schedule's start delays (``start_delays``, sim s), the follower and allocator
cores at the follower's ``rate_hz`` on ``usv_sim.dynamics.HullSimulator`` hulls (0.01 s RK4)
and the coordinator's run-time rule (``right_of_way.GiveWayRule``, pausing and resuming the
followers with ``command_follower``) at ``rule_hz``. What it leaves out: DDS and the nodes'
latencies, the EKF (the followers and the rule see the true state), the bridges' PWM.
A boat with no lanes holds station at its home (``fleet.holds``: its follower done at once on
a one-leg path ending there), as a boat home or held by the schedule does: with no thrust an
idle hull drifts downwind onto the others' homes. A boat may be made to fail (``fail``): the
coordinator's watch (``fleet_health``) notices it and its unswept lanes go to the others
(``usv_planner.fleet.reshare_failed``); from then on every way that passes where its hull
drifts is routed round it (``fleet.KeepClear``).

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
from shapely.geometry import Point

from usv_bringup.fleet_evaluate import (
    SEPARATION_M,
    fleet_swept_fraction,
    min_separation,
    separation_violations,
    unreachable_round,
)
from usv_bringup.fleet_health import FAILURES, FailureWatch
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
REROUTE_SETTLE_S = 3.0  # s a boat given a new way is left on it before it is judged again (the
# coordinator's REROUTE_SETTLE_S: each new way restarts its follower, and a way re-made at
# every tick round a hull whose drift swings with the gusts leaves it no time to sail it)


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
    fails: str = ""  # "follower" (its follower killed) or "thrusters" once it has failed
    failed_at: float | None = None  # sim s it was noticed failed by the watch
    routed_at: float = -math.inf  # sim s it was last given a new way round a failed hull

    def state(self) -> BoatState:
        s = self.sim.state
        v = s.velocity_map
        working = (
            self.follower is not None and self.done_at is None and not self.held and not self.fails
        )
        return BoatState(s.x, s.y, s.yaw, float(v[0]), float(v[1]), working)

    def waypoint(self) -> int:
        """The follower's waypoint on its share's path (past every vertex once done/idle)."""
        f = self.follower
        if f is None or f.path is None or self.done_at is not None:
            return len(self.share.path)
        return f.path.waypoint_index(f.s)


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
    fail: dict[int, tuple[float, str]] | None = None,
) -> dict:
    """One fleet mission in process; returns the fleet's figures (see module doc) with the
    boats' true tracks (``tracks``: boat -> (n, 3) [t s, x m, y m] at ``record_hz``).

    ``fail``: boat number (1-based) -> (sim s, "follower" | "thrusters"): at that time the boat's
    follower dies (no more status, zero thrust: the bridge's failsafe) or its thrusters give
    nothing while the follower runs on. The coordinator's watch (``fleet_health``) notices it,
    stops a follower still running (``failures[boat]["stopped"]``: its wrench, so its PWM, to
    zero should the thrusters come back) and gives its unswept lanes to the others
    (``usv_planner.fleet.reshare_failed``)."""
    fail = dict(fail or {})
    for number, (_, kind) in fail.items():
        if not 1 <= number <= boats or kind not in FAILURES:
            raise ValueError(f"fail: boat 1..{boats} and one of {FAILURES}, got {number}, {kind}")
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
    for b in fleet_boats:  # no lanes: its follower holds station at its home (fleet.holds)
        if not math.isfinite(b.start_s):
            b.follower = PathFollower(fleet.holds(b.share).path, gains, DEFAULT_VEHICLE)
    allocator = ThrustAllocator(DEFAULT_VEHICLE)
    thrust = DEFAULT_VEHICLE.thruster_matrix  # forces (N) -> [Fx N, Fy N, Mz N m]
    steps = int(round(1.0 / (rate_hz * DT)))
    water = plan.mission.free_water.buffer(-plan.mission.safety_distance)
    rule = GiveWayRule(max_wait, water=lambda x, y: water.covers(Point(x, y)))
    rule_every = max(1, int(round(rate_hz / rule_hz))) if rule_hz > 0 else 0
    record_every = max(1, int(round(rate_hz / record_hz)))
    limit = share.makespan_s * 3.0 + max(delays) + 300.0
    pauses = 0
    cycle = 0
    t = 0.0
    watch = FailureWatch()
    reshares: list[fleet.Reshare] = []
    failures: dict[str, dict] = {}
    adrift: dict[str, float] = {}  # failed boats whose hull still coasts: sim s noticed
    keep_clear = fleet.KeepClear(plan, homes=homes)
    reroutes = passes = 0
    while t < limit:
        for number, (at, kind) in fail.items():
            b = fleet_boats[number - 1]
            if t >= at and not b.fails:
                b.fails = kind
                failures[b.name] = {"kind": kind, "at_s": t}
        for b in fleet_boats:  # as the coordinator: shares at once, late ones held at home
            s = b.sim.state
            if b.follower is None and math.isfinite(b.start_s):
                b.follower = PathFollower(b.share.path, gains, DEFAULT_VEHICLE)
                if b.start_s > 0.0:
                    command_follower(b.follower, "pause", (s.x, s.y, s.yaw))
            elif b.held and t >= b.start_s:
                b.held = False
                command_follower(b.follower, "resume", (s.x, s.y, s.yaw))
                watch.due(b.name)
        if rule_every and cycle % rule_every == 0:
            for b in fleet_boats:  # what the coordinator hears: status, odometry
                if b.follower is not None and b.fails != "follower":
                    following = b.follower.state.name == "FOLLOWING"
                    watch.heard(b.name, t, following and not b.held and b.done_at is None)
                    s = b.sim.state
                    watch.pose(b.name, t, s.x, s.y, s.yaw)
            for name, why in watch.update(t):
                b = next(x for x in fleet_boats if x.name == name)
                failures.setdefault(name, {"kind": "", "at_s": None})
                failures[name].update(noticed_s=t, why=why)
                if b.fails != "follower":  # as the coordinator: stop it, its PWM to neutral
                    s = b.sim.state
                    stop = command_follower(b.follower, "stop", (s.x, s.y, s.yaw))
                    b.follower = stop.follower
                    failures[name]["stopped"] = stop.accepted
                b.fails = b.fails or "unknown"
                adrift[name] = t
            for name, noticed in list(adrift.items()):
                b = next(x for x in fleet_boats if x.name == name)
                v = b.sim.state.velocity_map
                if math.hypot(v[0], v[1]) > fleet.AT_REST_M_S and t - noticed < fleet.DRIFT_WAIT_S:
                    continue  # the others sweep their own lanes while its hull coasts to rest
                del adrift[name]
                failures[name]["reshared_s"] = t
                reshare = _reshare(plan, share, fleet_boats, b)
                reshares.append(reshare)
                for k, new in reshare.boats.items():
                    other = fleet_boats[k]
                    s = other.sim.state
                    other.share, other.done_at = new, None  # one home already sails again
                    other.follower = PathFollower(new.path, gains, DEFAULT_VEHICLE)
                    other.done_at = None
                    if not math.isfinite(other.start_s):
                        other.start_s = t
                # The re-share's schedule from now: each boat held where it is for its delay.
                for k, delay in reshare.delays.items():
                    other = fleet_boats[k]
                    if other.follower is None or not math.isfinite(other.start_s):
                        continue
                    s = other.sim.state
                    if delay > 0.0:
                        if command_follower(other.follower, "pause", (s.x, s.y, s.yaw)).accepted:
                            other.held, other.start_s = True, t + delay
                    elif other.held:
                        other.held, other.start_s = False, t
                        command_follower(other.follower, "resume", (s.x, s.y, s.yaw))
                        watch.due(other.name)
                limit = max(limit, t + 3.0 * reshare.makespan_s + 300.0)
            reroutes += _keep_clear(keep_clear, fleet_boats, watch, rule, gains, t)
            states = {
                b.name: dataclasses.replace(b.state(), failed=b.name in watch.failed)
                for b in fleet_boats
            }
            for name, command, why in rule.update(t, states):
                b = next(x for x in fleet_boats if x.name == name)
                s = b.sim.state
                pose = rule.aside.get(name, (s.x, s.y, s.yaw)) if command == "pause" else None
                r = command_follower(b.follower, command, pose or (s.x, s.y, s.yaw))
                b.follower = r.follower
                pauses += command == "pause" and r.accepted
                if why.startswith("waited"):
                    passes += _pass_round(keep_clear, b, fleet_boats, rule, gains)
        for b in fleet_boats:
            s = b.sim.state
            if cycle % record_every == 0:
                b.track.append((t, s.x, s.y))
            if b.follower is None or b.fails == "follower":
                forces = np.zeros(DEFAULT_VEHICLE.thruster_count)
            else:
                v = s.velocity_map
                out = b.follower.update(t, s.x, s.y, s.yaw, v[0], v[1], s.r)
                if out.done and b.done_at is None:
                    b.done_at = t
                forces = allocator.allocate(out.wrench).forces
                # What the coordinator hears: the thrusters' commands, the hull's odometry.
                fx, _, mz = thrust @ forces
                watch.effort(b.name, t, float(fx), float(mz), s.u, s.r)
                if b.fails:  # thrusters dead: the follower commands, nothing pushes
                    forces = np.zeros(DEFAULT_VEHICLE.thruster_count)
            for _ in range(steps):
                b.sim.step(forces)
        cycle += 1
        t = cycle * steps * DT
        # Until every boat not taken for failed is home: a boat whose thrusters die after the
        # others are home is noticed, and its lanes re-shared, before the run ends.
        working = [
            b for b in fleet_boats if math.isfinite(b.start_s) and b.name not in watch.failed
        ]
        if not adrift and all(b.done_at is not None and t >= b.done_at + HOLD_S for b in working):
            break
    tracks = {b.name: np.asarray(b.track, float).reshape(-1, 3) for b in fleet_boats}
    swept = [a[:, 1:3] for a in tracks.values()]
    dead = [tracks[b.name][-1, 1:3] for b in fleet_boats if b.fails and len(tracks[b.name])]
    sep, sep_t, pair = min_separation(tracks)
    done = [b.done_at for b in fleet_boats if math.isfinite(b.start_s) and not b.fails]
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
        "swept_fraction": fleet_swept_fraction(plan.mission, swept),
        # without the water round the failed hulls no other boat may sweep (within 3 m)
        "swept_fraction_clear": fleet_swept_fraction(
            plan.mission, swept, _blocked(plan, dead, homes)
        ),
        "pauses": pauses,
        "failures": failures,
        "reassigned_cells": sum(len(r.cells) for r in reshares),
        "reassigned_lanes": sum(len(r.lanes) for r in reshares),
        "reroutes": reroutes,
        "revisits": keep_clear.revisits,  # ways back for lanes skipped round a drifting hull
        "passes": passes,  # boats let go (max_wait, deadlock) routed round those they waited for
        "sim_time_s": t,
        "tracks": tracks,
    }


def _reshare(plan: Plan, share: fleet.FleetShare, boats: list[_Boat], lost: _Boat) -> fleet.Reshare:
    """The lost boat's unswept lanes to the boats still sailing, from where they are."""
    progress = {}
    for k, b in enumerate(boats):
        if b.fails and b is not lost:
            continue
        s = b.sim.state
        progress[k] = (np.array([s.x, s.y]), b.waypoint())
    ls = lost.sim.state
    at, v = np.array([ls.x, ls.y]), np.asarray(ls.velocity_map[:2], float)
    return fleet.reshare_failed(
        plan, _current(share, boats), boats.index(lost), at, progress, v * fleet.DRIFT_AHEAD_S
    )


def _keep_clear(keep_clear, boats: list[_Boat], watch, rule, gains, t: float) -> int:
    """As the coordinator: every boat still sailing whose way passes a failed hull (where it
    is now) gets a new way round it from where it is; how many did."""
    hulls = [
        (np.array([b.sim.state.x, b.sim.state.y]), np.asarray(b.sim.state.velocity_map[:2]))
        for b in boats
        if b.name in watch.failed
    ]
    if not hulls:
        return 0
    sailing = {
        b.name: (b.share, b.waypoint(), np.array([b.sim.state.x, b.sim.state.y]))
        for b in boats
        if not b.fails
        and b.follower is not None
        and b.done_at is None
        and t - b.routed_at >= REROUTE_SETTLE_S
    }
    routed = keep_clear.reroutes(sailing, hulls)
    for b in boats:
        if b.name in routed:
            b.share, b.routed_at = routed[b.name], t
            b.follower = PathFollower(b.share.path, gains, DEFAULT_VEHICLE)
            rule.forget(b.name)
            if b.held:  # the schedule holds it: paused on its new way too
                s = b.sim.state
                command_follower(b.follower, "pause", (s.x, s.y, s.yaw))
    return len(routed)


def _pass_round(keep_clear, boat: _Boat, boats: list[_Boat], rule, gains) -> int:
    """As the coordinator: ``boat``, let go (max_wait, deadlock), is routed round the boats it
    waited for (they wait on where they are); 1 if it was."""
    waiting = [b for b in boats if b.name in rule.let_go.get(boat.name, ())]
    s = boat.sim.state
    if not waiting or boat.follower is None:
        return 0
    still = [(np.array([b.sim.state.x, b.sim.state.y]), np.zeros(2)) for b in waiting]
    sailing = {boat.name: (boat.share, boat.waypoint(), np.array([s.x, s.y]))}
    routed = keep_clear.reroutes(sailing, still, fleet.PASS_AHEAD_M, revisit=False)
    if boat.name in routed:
        boat.share = routed[boat.name]
        boat.follower = PathFollower(boat.share.path, gains, DEFAULT_VEHICLE)
    return len(routed)


def _blocked(plan: Plan, hulls: list[np.ndarray], homes: np.ndarray):
    """The water the 3 m rule keeps every boat from sweeping round failed hulls where they lie
    at the end (``fleet_evaluate.unreachable_round``), or None."""
    return unreachable_round(plan.mission, hulls, homes) if hulls else None


def _current(share: fleet.FleetShare, boats: list[_Boat]) -> fleet.FleetShare:
    """The share as the boats sail it now (a boat that took lanes over has a new path)."""
    return dataclasses.replace(share, boats=[b.share for b in boats])
