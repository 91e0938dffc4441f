"""The fleet's run-time rule: who gives way when two boats would come too close (pure).

The share and the schedule (``usv_planner.fleet``) keep the planned tracks apart; this rule
resolves what they could not (tracking error, a boat that paused or failed). For every pair
whose closest approach within ``horizon`` s, at their present velocities, is under
``separation + margin`` (or that is already that close), one boat gives way: it pauses
(station keeping) until the pair is clear again. As on the water (COLREG rule 15), the boat
that has the other on its starboard side gives way; when each has the other on its starboard
side, or neither has, the higher-numbered boat does. A boat that is not moving never gives
way (it cannot clear the other's path by waiting), so the moving one waits for it. A failed
hull (``BoatState.failed``) stops a boat only while it closes on it and would breach within
``DEAD_HORIZON_S`` (the coordinator routes every way round it), and such a wait is never cut
short by ``max_wait``.
Head on (each dead ahead of the other, within ``HEAD_ON_DEG``: two boats meeting in one
corridor) waiting alone cannot clear the way: the boat giving way steps ``ASIDE_M`` to its
starboard (``GiveWayRule.aside``: where to hold, if that water is free), the other waits
until it is off its way, passes, and the first goes on once they have passed and are
``SEPARATION_M + ASIDE_M`` apart (COLREG rule 14).

Frames: map (ENU), m, m/s, yaw rad CCW from +x; starboard = the right side of the heading.
"""

from __future__ import annotations

import dataclasses
import itertools
import math
from dataclasses import dataclass

SEPARATION_M = 3.0
MARGIN_M = 0.5  # run time: only a real threat (the schedule keeps 1.5 m more)
HORIZON_S = 6.0
STILL_M_S = 0.05  # slower than this: not moving
PARKED_HORIZON_S = 3.0  # ahead of a parked boat only an imminent breach counts (paths curve)
HEAD_ON_DEG = 30.0
DEAD_HORIZON_S = 1.0  # ahead of a failed hull only a breach this imminent stops a boat
ASIDE_M = SEPARATION_M + 3.0 * MARGIN_M  # off the other's way, clear of its hysteresis
DEADLOCK_S = 5.0  # two boats each waiting for the other: no wait clears it; one goes after this


@dataclass(frozen=True)
class BoatState:
    x: float
    y: float
    yaw: float
    vx: float  # map frame
    vy: float
    active: bool = True  # False: done, failed or idle (never gives way, keeps its place)
    failed: bool = False  # a dead hull: it will not move out of anyone's way


def closest_approach(a: BoatState, b: BoatState, horizon: float) -> tuple[float, float]:
    """(least distance m, when s in [0, horizon]) at constant velocities."""
    px, py = b.x - a.x, b.y - a.y
    vx, vy = b.vx - a.vx, b.vy - a.vy
    vv = vx * vx + vy * vy
    t = 0.0 if vv < 1e-12 else min(max(-(px * vx + py * vy) / vv, 0.0), horizon)
    return math.hypot(px + vx * t, py + vy * t), t


def on_starboard(a: BoatState, b: BoatState) -> bool:
    """True if ``b`` lies on ``a``'s starboard (right) side, ahead of its beam or abeam."""
    bearing = math.atan2(b.y - a.y, b.x - a.x) - a.yaw
    bearing = math.atan2(math.sin(bearing), math.cos(bearing))  # relative, CCW +
    return -math.radians(112.5) <= bearing < 0.0


def head_on(a: BoatState, b: BoatState) -> bool:
    """Each is within ``HEAD_ON_DEG`` of dead ahead of the other."""

    def ahead(p: BoatState, q: BoatState) -> bool:
        bearing = math.atan2(q.y - p.y, q.x - p.x) - p.yaw
        return abs(math.atan2(math.sin(bearing), math.cos(bearing))) <= math.radians(HEAD_ON_DEG)

    return ahead(a, b) and ahead(b, a)


def moving(s: BoatState) -> bool:
    return s.active and math.hypot(s.vx, s.vy) >= STILL_M_S


def give_way(
    states: dict[str, BoatState], decided: dict | None = None, **rule
) -> tuple[dict[str, str], dict]:
    """Boats that must wait now -> why, and the pairs' decisions (pair -> the boat giving way):
    ``_give_way``'s first two (``rule``: its separation, margin, horizon)."""
    waits, decided, _ = _give_way(states, decided, **rule)
    return waits, decided


def _give_way(
    states: dict[str, BoatState],
    decided: dict | None = None,
    separation: float = SEPARATION_M,
    margin: float = MARGIN_M,
    horizon: float = HORIZON_S,
) -> tuple[dict[str, str], dict, dict[str, set[str]]]:
    """Boats that must wait now -> why, the pairs' decisions (pair -> the boat giving way), and
    each waiting boat's others (boat -> the boats it waits for).

    ``states`` in boat order (boat1 first); ``decided``: the decisions of the last call. A
    decision stands until the pair is clear (now and ahead farther than ``separation + 2
    margin``: a hysteresis of one margin), so the waiting boat does not swap roles with
    the other once it has slowed down. If the boat that gives way stands on the other's way
    (closest approach under ``separation``), the other waits too, until the first goes on
    (``GiveWayRule`` lets the one that waited longer go after ``deadlock_wait``)."""
    names = list(states)
    decided = dict(decided or {})
    waits: dict[str, str] = {}
    against: dict[str, set[str]] = {}
    for i, j in itertools.combinations(range(len(names)), 2):
        a, b = names[i], names[j]
        sa, sb = states[a], states[b]
        if sa.failed or sb.failed:
            for key in ((a, b), (a, b, "both"), (a, b, "v"), (a, b, "head-on")):
                decided.pop(key, None)
            why = _breach_ahead(sa, sb, separation) if not sa.failed else ""
            why = why or (_breach_ahead(sb, sa, separation) if not sb.failed else "")
            boat, dead = (a, b) if sb.failed else (b, a)
            if why:
                waits.setdefault(boat, f"keeps off failed {dead}: {why}")
                against.setdefault(boat, set()).add(dead)
            continue
        # A parked boat (done, idle, held, failed) will not move: the other's straight-line
        # prediction over the full horizon would stop it where its path curves round it.
        both = sa.active and sb.active
        ahead = horizon if both else min(horizon, PARKED_HORIZON_S)
        gap, when = closest_approach(sa, sb, ahead)
        now = math.hypot(sb.x - sa.x, sb.y - sa.y)
        loser = decided.get((a, b))
        if loser is not None:
            # Cleared on the velocities the boats had when the decision was taken: the one
            # giving way has slowed down since, which alone must not clear the pair.
            va = decided.get((a, b, "v"), {}).get(a, (sa.vx, sa.vy))
            vb = decided.get((a, b, "v"), {}).get(b, (sb.vx, sb.vy))
            ga, ta = closest_approach(
                dataclasses.replace(sa, vx=va[0], vy=va[1]),
                dataclasses.replace(sb, vx=vb[0], vy=vb[1]),
                ahead,
            )
            # Head on: once past, and far enough that the one aside can rejoin its way.
            passed = (a, b, "head-on") not in decided or (ta == 0.0 and now >= separation + ASIDE_M)
            if min(now, ga) >= separation + 2.0 * margin and passed:
                for key in ((a, b), (a, b, "both"), (a, b, "v"), (a, b, "head-on")):
                    decided.pop(key, None)
                continue
        else:
            need = separation + margin if both else separation  # parked: a real breach only
            if min(gap, now) >= need or not (sa.active or sb.active):
                continue
            ma, mb = moving(sa), moving(sb)
            if not (ma or mb):
                continue
            if ma and not mb:
                loser = a
            elif mb and not ma:
                loser = b
            else:
                a_gives, b_gives = on_starboard(sa, sb), on_starboard(sb, sa)
                loser = a if a_gives and not b_gives else b
                if head_on(sa, sb):
                    decided[(a, b, "head-on")] = loser
            decided[(a, b)] = loser
            decided[(a, b, "v")] = {a: (sa.vx, sa.vy), b: (sb.vx, sb.vy)}
        other = b if loser == a else a
        if not states[loser].active:  # done or failed: it cannot give way; the other waits
            loser, other = other, loser
        waits.setdefault(
            loser, f"gives way to {other}: closest {gap:.1f} m in {when:.1f} s (now {now:.1f} m)"
        )
        against.setdefault(loser, set()).add(other)
        # The one giving way stands (or will be) on the other's way: both wait, until the
        # rule lets the longer waiter go on (a hysteresis of one margin).
        blocked = (a, b, "both")
        still = dataclasses.replace(states[loser], vx=0.0, vy=0.0)
        going = states[other]
        if blocked in decided:  # judged on its velocity before it stopped (no pause chatter)
            v = decided.get((a, b, "v"), {}).get(other, (going.vx, going.vy))
            going = dataclasses.replace(going, vx=v[0], vy=v[1])
        block, _ = closest_approach(still, going, horizon)
        if block < separation or (blocked in decided and block < separation + margin):
            decided[blocked] = loser
            if states[other].active:
                waits.setdefault(other, f"{loser} is on its way ({block:.1f} m)")
                against.setdefault(other, set()).add(loser)
        else:
            decided.pop(blocked, None)
    return waits, decided, against


def _opening(a: BoatState, b: BoatState, clear: float) -> bool:
    """``a`` and ``b`` at least ``clear`` m apart and not closing."""
    px, py = b.x - a.x, b.y - a.y
    return math.hypot(px, py) >= clear and px * (b.vx - a.vx) + py * (b.vy - a.vy) >= 0.0


def _breach_ahead(boat: BoatState, dead: BoatState, separation: float) -> str:
    """Why ``boat`` must stop for the failed hull ``dead`` (or a boat it is let go past; ''
    if not): it closes on it and would be nearer than ``separation`` within
    ``DEAD_HORIZON_S``. Its way is routed round the hull (``usv_planner.fleet.KeepClear``):
    a longer straight-line look would stop it where its way turns round it, and no decision
    stands (stopped, it may go on the way that leads off)."""
    if not boat.active:
        return ""
    now = math.hypot(dead.x - boat.x, dead.y - boat.y)
    gap, when = closest_approach(boat, dead, DEAD_HORIZON_S)
    if gap < separation and gap < now - 1e-3:
        return f"closest {gap:.1f} m in {when:.1f} s (now {now:.1f} m)"
    return ""


class GiveWayRule:
    """``give_way`` over time, as the coordinator applies it at ``rule_hz``: which boats to
    pause or resume now. A boat pauses when it must give way, resumes once its pair is clear,
    or after ``max_wait`` s (sim) of waiting (a boat stopped on another's way must not freeze
    it for ever); two boats each waiting for the other (the one giving way stopped on the
    other's way: no wait clears that) after ``deadlock_wait`` s. The one let go is the one
    that waited longer; the boats it waited for (``let_go``) wait on while it passes, routed
    round them (one of a pair goes at a time: both let go at once crossed at 2.78 m on the
    paper lake). Its pass ends once it is clear of them and opening (the pair is judged
    afresh); until then it is paused again only for a breach within ``DEAD_HORIZON_S``. A
    boat's wait is timed from its first pause: a new way (``forget``) pauses it again but
    does not restart the clock (a way re-made round a drifting hull every few seconds held
    two boats 200 s in pond 11). Never let go while it waits for a failed hull
    (``BoatState.failed``: it will not move away): it waits until its way is routed round it
    (``usv_planner.fleet.KeepClear``; ``forget`` the boat then)."""

    def __init__(
        self, max_wait: float = 60.0, water=None, deadlock_wait: float = DEADLOCK_S, **rule
    ) -> None:
        if not max_wait > 0.0:
            raise ValueError(f"max_wait must be > 0 s, got {max_wait}")
        if not deadlock_wait > 0.0:
            raise ValueError(f"deadlock_wait must be > 0 s, got {deadlock_wait}")
        self.max_wait = max_wait
        self.deadlock_wait = min(deadlock_wait, max_wait)
        self.water = water  # (x, y) -> True where a boat may hold (None: step aside anywhere)
        self.rule = rule  # separation, margin, horizon of give_way
        self.decided: dict = {}
        self.waiting: dict[str, float] = {}  # boat -> s it started giving way (inf: let go)
        self.aside: dict[str, tuple[float, float, float]] = {}  # boat -> pose to hold (pause)
        self.let_go: dict[str, set[str]] = {}  # boat let go -> the ones it waited
        # for (they wait on while it passes: the coordinator routes it round them, KeepClear)
        self._repause: set[str] = set()  # waiting boats given a new way (``forget``)

    def update(self, now: float, states: dict[str, BoatState]) -> list[tuple[str, str, str]]:
        """Commands to send now: (boat, "pause" | "resume", why)."""
        if len(states) < 2:
            return []
        for boat in [b for b in self.waiting if b in states and states[b].failed]:
            del self.waiting[boat]  # stopped as failed: never resumed by the rule
            self.let_go.pop(boat, None)
            self.aside.pop(boat, None)
            self._repause.discard(boat)
        commands = self._end_passes(states)
        waits, self.decided, against = _give_way(states, self.decided, **self.rule)
        separation = self.rule.get("separation", SEPARATION_M)
        for boat, why in waits.items():
            since = self.waiting.get(boat)
            others = against.get(boat, set())
            dead = any(states[o].failed for o in others)
            if since == math.inf and not dead:  # let go: stopped only for an imminent breach
                close = [o for o in others if _breach_ahead(states[boat], states[o], separation)]
                if not close:
                    continue
                self.let_go.pop(boat, None)
                since, why = None, f"about to pass under {separation:g} m of {close[0]}"
            if since is None or (dead and since == math.inf):  # a dead hull: wait again
                self.waiting[boat] = now
                self._repause.discard(boat)
                self._step_aside(boat, states[boat])
                commands.append((boat, "pause", why))
            elif boat in self._repause:  # a new way: paused again, its wait's clock runs on
                self._repause.discard(boat)
                commands.append((boat, "pause", why))
            elif not dead and self._goes_on(now, boat, since, others, against):
                self.waiting[boat] = math.inf
                self.let_go[boat] = set(others)
                commands.append((boat, "resume", f"waited {now - since:.0f} s, goes on ({why})"))
        for boat in [b for b in self.waiting if b not in waits]:
            del self.waiting[boat]
            self.aside.pop(boat, None)
            self.let_go.pop(boat, None)
            if boat in self._repause:  # its new way is not paused: nothing to resume
                self._repause.discard(boat)
                continue
            commands.append((boat, "resume", "clear"))
        return commands

    def _goes_on(self, now: float, boat: str, since: float, others: set, against: dict) -> bool:
        """Whether ``boat``, waiting since ``since`` for ``others``, is let go now: after
        ``max_wait``, or after ``deadlock_wait`` if one of them waits for it too and it has
        waited at least as long (one at a time: not while one of them is let go)."""
        if any(self.waiting.get(o) == math.inf for o in others):
            return False  # one of them already goes on: one at a time (it passes round it)
        if now - since > self.max_wait:
            return True
        mutual = [o for o in others if boat in against.get(o, ())]
        return (
            bool(mutual)
            and now - since > self.deadlock_wait
            and all(since <= self.waiting.get(o, math.inf) for o in mutual)
        )

    def _end_passes(self, states: dict[str, BoatState]) -> list[tuple[str, str, str]]:
        """A boat let go is judged afresh (the pairs' decisions dropped) once it is clear of
        every boat it waited for: ``separation + 2 margin`` apart and opening."""
        commands = []
        clear_at = self.rule.get("separation", SEPARATION_M) + 2.0 * self.rule.get(
            "margin", MARGIN_M
        )
        for boat in [b for b, since in self.waiting.items() if since == math.inf]:
            s = states.get(boat)
            others = [states[o] for o in self.let_go.get(boat, ()) if o in states]
            if s is None or not all(_opening(s, o, clear_at) for o in others):
                continue
            del self.waiting[boat]
            self.aside.pop(boat, None)
            for o in self.let_go.pop(boat, ()):
                for key in [k for k in self.decided if {boat, o} <= set(k[:2])]:
                    del self.decided[key]
            commands.append((boat, "resume", "clear (past the boats it was let go by)"))
        return commands

    def forget(self, boat: str) -> None:
        """``boat`` has a new way (its follower restarted on it, not paused): if it must still
        give way, the next ``update`` pauses it again (the pairs' decisions stand, and so does
        the time its wait began)."""
        if boat in self.waiting and self.waiting[boat] != math.inf:  # let go: goes on
            self._repause.add(boat)
        self.aside.pop(boat, None)

    def _step_aside(self, boat: str, s: BoatState) -> None:
        """Head on and giving way: hold ``ASIDE_M`` to starboard (if that water is free)."""
        if not any(k[2] == "head-on" and v == boat for k, v in self.decided.items() if len(k) == 3):
            return
        x = s.x + ASIDE_M * math.sin(s.yaw)  # starboard of the heading: (sin, -cos)
        y = s.y - ASIDE_M * math.cos(s.yaw)
        if self.water is None or self.water(x, y):
            self.aside[boat] = (x, y, s.yaw)
