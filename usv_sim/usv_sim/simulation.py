"""The simulator's loop without ROS: hull + sensors on one integer step schedule, and the gate
that decides which thruster command drives the hull.

Every output is due on a whole number of steps (IMU 100 Hz = every step at dt 0.01 s, GPS 10 Hz
= every 10th), counted in integers so that stamps never drift. Sim time in nanoseconds is
``steps * dt_ns`` exactly.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from usv_sim.battery import Battery, BatteryReading
from usv_sim.dynamics import HullSimulator, HullState
from usv_sim.sensors import GpsModel, GpsSample, ImuModel, ImuSample

#: /clock rate, sim time (Hz): the stack's loop runs on data, the clock only times out and stamps.
CLOCK_HZ = 20.0
#: sim/ground_truth rate, sim time (Hz): what the evaluation reads.
GROUND_TRUTH_HZ = 20.0
#: battery rate, sim time (Hz): a power module's usual 1-10 Hz.
BATTERY_HZ = 2.0


def steps_per_period(dt: float, rate_hz: float, what: str) -> int:
    """Steps of ``dt`` (s) between outputs at ``rate_hz``; ValueError unless a whole number."""
    if not (math.isfinite(rate_hz) and rate_hz > 0.0):
        raise ValueError(f"{what} rate must be > 0 Hz, got {rate_hz}")
    ratio = 1.0 / (rate_hz * dt)
    n = round(ratio)
    if n < 1 or abs(ratio - n) > 1e-6 * max(1.0, ratio):
        raise ValueError(
            f"{what} rate {rate_hz} Hz must divide the sim rate {1.0 / dt:g} Hz (dt {dt} s)"
        )
    return int(n)


@dataclass(frozen=True)
class StepOutput:
    """What one step produced: sim time (ns and s), the hull state, and which outputs are due."""

    time_ns: int
    time: float
    state: HullState
    imu: ImuSample | None
    gps: GpsSample | None
    clock: bool
    ground_truth: bool
    battery: BatteryReading | None = None


class Simulation:
    """A HullSimulator with its IMU and GPS models and the clock / ground-truth schedule."""

    def __init__(
        self,
        hull: HullSimulator,
        imu: ImuModel | None,
        gps: GpsModel | None,
        clock_hz: float = CLOCK_HZ,
        ground_truth_hz: float = GROUND_TRUTH_HZ,
        battery: Battery | None = None,
        battery_hz: float = BATTERY_HZ,
    ) -> None:
        self.hull = hull
        #: Drained every step by the actual thrust (None: no battery simulated).
        self.battery = battery
        self._battery_every = steps_per_period(hull.dt, battery_hz, "battery") if battery else 0
        self.imu = imu
        self.gps = gps
        self.dt_ns = int(round(hull.dt * 1e9))
        self._clock_every = steps_per_period(hull.dt, clock_hz, "clock")
        self._truth_every = steps_per_period(hull.dt, ground_truth_hz, "ground truth")
        self._imu_every = (
            steps_per_period(hull.dt, imu.config.internal_rate_hz, "IMU") if imu else 0
        )
        self._gps_every = steps_per_period(hull.dt, gps.config.rate_hz, "GPS") if gps else 0

    @property
    def time_ns(self) -> int:
        return self.hull.steps * self.dt_ns

    @property
    def time(self) -> float:
        return self.hull.time

    def advance(self, thruster_command: Sequence[float], steps: int) -> list[StepOutput]:
        """Take ``steps`` steps with ``thruster_command`` (4,) N; return the steps that have an
        output due (in order)."""
        out: list[StepOutput] = []
        hull = self.hull
        for _ in range(steps):
            state = hull.step(thruster_command)
            k = hull.steps
            imu = gps = reading = None
            if self.battery is not None:
                self.battery.draw(state.thrust, hull.dt)
                if k % self._battery_every == 0:
                    reading = self.battery.reading
            if self._imu_every and k % self._imu_every == 0:
                imu = self.imu.sample(hull.time, state, hull.body_acceleration())
            if self._gps_every and k % self._gps_every == 0:
                gps = self.gps.measure(hull.time, state)
            clock = k % self._clock_every == 0
            truth = k % self._truth_every == 0
            if imu or gps or clock or truth or reading:
                out.append(
                    StepOutput(k * self.dt_ns, hull.time, state, imu, gps, clock, truth, reading)
                )
        return out


@dataclass(frozen=True)
class CommandLimits:
    """What the simulator accepts as a thruster command.

    count: forces per command; max_force: |force| (N) above which a command is absurd (not
    merely saturating: saturation at the vehicle's limits is physics, done by the hull);
    max_age: a stamp older than this, or newer by more than this, than sim time is rejected (s);
    timeout: without a valid command for this long (sim s), the thrusters go to zero.
    """

    count: int = 4
    max_force: float = 100.0
    max_age: float = 0.5
    timeout: float = 0.5

    def __post_init__(self) -> None:
        if self.count < 1:
            raise ValueError(f"count must be >= 1, got {self.count}")
        for name in ("max_force", "max_age", "timeout"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0.0):
                raise ValueError(f"{name} must be > 0, got {value}")


@dataclass(frozen=True)
class Rejection:
    """Why a command was ignored: ``kind`` (length, nonfinite, magnitude, stamp) and a one-line
    ``reason``."""

    kind: str
    reason: str


class CommandGate:
    """Keeps the last valid thruster command; rejects bad ones with a reason; zero after timeout."""

    def __init__(self, limits: CommandLimits = CommandLimits()) -> None:
        self.limits = limits
        self._zero = (0.0,) * limits.count
        self._last = self._zero
        self._received_at: float | None = None
        #: Stamp (sim s) of the newest accepted command, None before the first.
        self.newest_stamp: float | None = None

    def offer(self, forces: Sequence[float], stamp: float, now: float) -> Rejection | None:
        """Offer a command (forces N, header stamp s) at sim time ``now`` (s).

        Returns None if accepted, else the Rejection (the command is then ignored).
        """
        lim = self.limits
        try:
            # A tuple of floats (what usv_common.ros.cdr reads) as it is, ~10x cheaper than
            # numpy on four forces; anything else converted and flattened by numpy.
            values = (
                forces
                if type(forces) is tuple and all(type(f) is float for f in forces)
                else tuple(np.asarray(forces, dtype=float).reshape(-1).tolist())
            )
        except (TypeError, ValueError):
            return Rejection("length", "forces are not numbers")
        if len(values) != lim.count:
            return Rejection("length", f"{len(values)} forces, expected {lim.count}")
        if not all(map(math.isfinite, values)):
            return Rejection("nonfinite", f"non-finite force in {list(values)}")
        peak = max(map(abs, values))
        if peak > lim.max_force:
            return Rejection(
                "magnitude", f"force {peak:.3g} N exceeds the plausible {lim.max_force:g} N"
            )
        if not math.isfinite(stamp):
            return Rejection("stamp", "non-finite stamp")
        age = now - stamp
        if age > lim.max_age:
            return Rejection(
                "stamp", f"stale stamp {stamp:.3f} s, {age:.3f} s older than sim time {now:.3f} s"
            )
        if age < -lim.max_age:
            return Rejection(
                "stamp", f"stamp {stamp:.3f} s is ahead of sim time {now:.3f} s (not sim time?)"
            )
        self._last = values
        self._received_at = now
        self.newest_stamp = stamp if self.newest_stamp is None else max(self.newest_stamp, stamp)
        return None

    def timed_out(self, now: float) -> bool:
        """True when no valid command arrived within the timeout (or none ever)."""
        return self._received_at is None or now - self._received_at > self.limits.timeout

    def command(self, now: float) -> tuple[float, ...]:
        """The command to apply at sim time ``now``: the last valid one, or zero after timeout."""
        return self._zero if self.timed_out(now) else self._last


class LoopSilence:
    """How long (wall s) each input stream has been silent while the simulator was running.

    The lockstep (``max_command_lead``) runs on regardless once the control loop has not
    answered for ``lead_wait_timeout``: a dead controller must not freeze the world. Wall time
    since the last message overstates that silence when the simulator itself did not run: its
    process descheduled on a loaded machine, or its executor busy with another node's long
    callback (the planner's seconds of CPU in one ``stack_host``). Nobody could have answered
    then; counting it ran the world on unsupervised for a whole tick (up to
    ``max_steps_per_tick``, 1 s of sim), and the commands computed before the stall arrived
    1 s stale, were refused, and the hull drifted without thrust. So the part of each gap
    between two ticks beyond the tick ``period`` is not counted as anyone's silence.
    """

    def __init__(self, period: float) -> None:
        if not (math.isfinite(period) and period > 0.0):
            raise ValueError(f"period must be > 0 s, got {period}")
        self.period = period
        self._seen: dict[str, float] = {}
        self._last_tick: float | None = None
        #: Wall s left out so far (the simulator's own stalls), for the logs.
        self.stalled = 0.0

    def heard(self, stream: str, now: float) -> None:
        """A message of ``stream`` arrived at wall time ``now`` (s, monotonic)."""
        self._seen[stream] = now

    def tick(self, now: float) -> float:
        """The simulator runs at wall time ``now``; returns the stall left out (s)."""
        stall = 0.0
        if self._last_tick is not None:
            stall = max(0.0, now - self._last_tick - self.period)
            if stall > 0.0:
                self.stalled += stall
                for stream, seen in self._seen.items():
                    self._seen[stream] = min(seen + stall, now)
        self._last_tick = now if self._last_tick is None else max(self._last_tick, now)
        return stall

    def silence(self, stream: str, now: float) -> float:
        """Wall s the simulator has been running since ``stream`` was last heard (inf: never)."""
        seen = self._seen.get(stream)
        return math.inf if seen is None else max(0.0, now - seen)
