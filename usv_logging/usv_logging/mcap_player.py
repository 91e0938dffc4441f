"""Replay timing and selection of recorded messages (pure: no rclpy; the node is the sink).

A :class:`Player` streams the messages of one or more mcap files (:mod:`usv_logging.mcap_reader`)
and hands each one to a sink at the wall-clock instant that keeps the recorded log-time spacing,
scaled by a rate factor:

    wall_deadline(m) = wall_start + (m.log_time - play_start) / rate

with ``play_start = bag start + start_offset``. Between messages it ticks a simulated clock (the
log time that corresponds to "now", for ``/clock``) at ``clock_rate_hz`` of wall time. Messages
recorded before ``play_start`` are skipped, except the last one of each latched
(transient-local) topic, which is delivered at the start so late joiners still get e.g. the
coverage plan. Topic selection and remapping happen here; the sink only publishes.

Timing error is measured per message as the publish instant minus its deadline.
"""

from __future__ import annotations

import statistics
import threading
import time
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass, field
from typing import Protocol

from usv_logging.mcap_bag import parse_qos_profiles
from usv_logging.mcap_reader import ChannelInfo, McapFile, RecordedMessage

NS = 1_000_000_000


class Sink(Protocol):
    """Where the player delivers: a ROS node, or a test double."""

    def publish(self, topic: str, message: RecordedMessage) -> bool:
        """Publish ``message`` on ``topic``; False when it was skipped (the sink says why)."""

    def clock(self, log_time_ns: int) -> None:
        """Publish the simulated time."""

    def report(self, line: str) -> None:
        """A progress or fault line for the log."""


@dataclass
class PlayOptions:
    """What to play and how fast (see module docstring)."""

    rate: float = 1.0  # playback speed factor (2 = twice as fast)
    start_offset: float = 0.0  # s of log time skipped from the bag start
    clock_rate_hz: float = 100.0  # /clock ticks per wall second; 0 = no clock
    loop: bool = False
    progress_period: float = 1.0  # s of wall time between progress lines; 0 = none
    topics: Sequence[str] = ()  # absolute topic names to play; empty = all
    remap: dict[str, str] = field(default_factory=dict)  # recorded name -> published name
    exclude: Sequence[str] = ()  # topics never played (e.g. recorded /clock when ticking)

    def __post_init__(self) -> None:
        if not self.rate > 0:
            raise ValueError(f"rate must be > 0, got {self.rate}")
        if self.start_offset < 0:
            raise ValueError(f"start_offset must be >= 0 s, got {self.start_offset}")
        if self.clock_rate_hz < 0 or self.progress_period < 0:
            raise ValueError("clock_rate_hz and progress_period must be >= 0")


@dataclass
class PlayStats:
    """Outcome of one pass (or of all loops)."""

    published: int = 0
    skipped: int = 0
    clock_ticks: int = 0
    passes: int = 0
    lateness_ns: list[int] = field(default_factory=list)  # publish instant - deadline
    faults: list[str] = field(default_factory=list)

    @property
    def timing_err_ms_median(self) -> float:
        return (
            statistics.median(abs(x) for x in self.lateness_ns) / 1e6 if self.lateness_ns else 0.0
        )


def normalize_topic(name: str) -> str:
    return name if name.startswith("/") else "/" + name


def parse_remaps(rules: Iterable[str]) -> dict[str, str]:
    """``["from:=to", ...]`` -> {"/from": "/to"}; raises ValueError naming a bad rule."""
    out: dict[str, str] = {}
    for rule in rules:
        src, sep, dst = rule.partition(":=")
        if not sep or not src.strip() or not dst.strip():
            raise ValueError(f"remap rule {rule!r} is not 'from:=to'")
        out[normalize_topic(src.strip())] = normalize_topic(dst.strip())
    return out


def is_latched(channel: ChannelInfo) -> bool:
    offers = parse_qos_profiles(channel.metadata.get("offered_qos_profiles", ""))
    return bool(offers) and all(o.get("durability") == "transient_local" for o in offers)


class Player:
    """Plays files through a sink on a wall-clock schedule; ``run`` blocks until done/stopped."""

    def __init__(
        self,
        files: Sequence[McapFile],
        options: PlayOptions,
        sink: Sink,
        now_ns: Callable[[], int] = time.monotonic_ns,
        sleep_until: Callable[[int, threading.Event], bool] | None = None,
    ) -> None:
        self.files = list(files)
        self.options = options
        self.sink = sink
        self._now = now_ns
        self._sleep = sleep_until or self._sleep_until
        starts = [f.index.start_time for f in self.files if f.index.start_time is not None]
        ends = [f.index.end_time for f in self.files if f.index.end_time is not None]
        self.bag_start = min(starts) if starts else 0
        self.bag_end = max(ends) if ends else 0
        self.play_start = self.bag_start + int(options.start_offset * NS)
        self._topics = {normalize_topic(t) for t in options.topics}
        self._exclude = {normalize_topic(t) for t in options.exclude}
        self.stats = PlayStats()
        self._latched: dict[int, bool] = {}  # channel id -> transient local (parsed once)

    # ------------------------------------------------------------------ scheduling
    def _sleep_until(self, deadline_ns: int, stop: threading.Event) -> bool:
        """Sleep until the monotonic deadline; False when ``stop`` was set meanwhile."""
        while True:
            remaining = deadline_ns - self._now()
            if remaining <= 0:
                return not stop.is_set()
            if stop.wait(remaining / NS):
                return False

    def wall_deadline(self, wall_start: int, log_ns: int) -> int:
        return wall_start + int((log_ns - self.play_start) / self.options.rate)

    def log_time_at(self, wall_start: int, wall_ns: int) -> int:
        return self.play_start + int((wall_ns - wall_start) * self.options.rate)

    def selected(self, topic: str) -> bool:
        if topic in self._exclude:
            return False
        return not self._topics or topic in self._topics

    # ------------------------------------------------------------------ playing
    def run(self, stop: threading.Event | None = None) -> PlayStats:
        stop = stop or threading.Event()
        if self.play_start > self.bag_end:
            self.sink.report(
                f"start offset {self.options.start_offset:.3f} s is past the end of the bag "
                f"({(self.bag_end - self.bag_start) / NS:.3f} s long): nothing to play"
            )
            return self.stats
        while not stop.is_set():
            self._one_pass(stop)
            self.stats.passes += 1
            if not self.options.loop:
                break
            self.sink.report(f"loop: pass {self.stats.passes} done, starting again")
        return self.stats

    def _one_pass(self, stop: threading.Event) -> None:
        opt = self.options
        tick_period = int(NS / opt.clock_rate_hz) if opt.clock_rate_hz > 0 else 0
        progress_period = int(opt.progress_period * NS)
        wall_start = self._now()
        next_tick = wall_start
        next_progress = wall_start + progress_period
        started = False  # the schedule starts at the first message after the offset
        latched: dict[str, RecordedMessage] = {}
        span = max(1, self.bag_end - self.play_start)
        count = 0

        def tick_until(deadline: int) -> bool:
            nonlocal next_tick, next_progress
            while True:
                upcoming = min(
                    next_tick if tick_period else deadline,
                    next_progress if progress_period else deadline,
                    deadline,
                )
                if upcoming >= deadline:
                    return True
                if not self._sleep(upcoming, stop):
                    return False
                if tick_period and upcoming == next_tick:
                    self.sink.clock(self.log_time_at(wall_start, next_tick))
                    self.stats.clock_ticks += 1
                    next_tick += tick_period
                if progress_period and upcoming == next_progress:
                    log_now = self.log_time_at(wall_start, next_progress)
                    frac = min(1.0, max(0.0, (log_now - self.play_start) / span))
                    self.sink.report(
                        f"replay {100 * frac:5.1f} % ({(log_now - self.play_start) / NS:.1f} of "
                        f"{span / NS:.1f} s log time, {count} messages)"
                    )
                    next_progress += progress_period

        for f in self.files:
            reported = 0
            for m in f.messages():
                if stop.is_set():
                    return
                topic = m.channel.topic
                if not self.selected(topic):
                    continue
                if m.log_time < self.play_start:
                    latch = self._latched.get(id(m.channel))
                    if latch is None:
                        latch = self._latched[id(m.channel)] = is_latched(m.channel)
                    if latch:
                        latched[topic] = m
                    continue
                if not started:
                    # Reading up to the offset took time: start the clock now, not before.
                    started = True
                    wall_start = self._now()
                    next_tick = wall_start
                    next_progress = wall_start + progress_period
                if latched:
                    for t, lm in latched.items():
                        self._deliver(t, lm, None)
                    latched.clear()
                deadline = self.wall_deadline(wall_start, m.log_time)
                if tick_period and next_tick <= deadline and self.stats.clock_ticks == 0:
                    # The first tick carries the start time before anything is published.
                    self.sink.clock(self.play_start)
                    self.stats.clock_ticks += 1
                    next_tick += tick_period
                if not tick_until(deadline) or not self._sleep(deadline, stop):
                    return
                self._deliver(topic, m, deadline)
                count += 1
                while reported < len(f.faults):
                    self.sink.report(f.faults[reported])
                    reported += 1
            for fault in f.faults[reported:]:
                self.sink.report(fault)
            self.stats.faults.extend(f.faults)
        for t, lm in latched.items():
            self._deliver(t, lm, None)

    def _deliver(self, topic: str, m: RecordedMessage, deadline: int | None) -> None:
        out = self.options.remap.get(topic, topic)
        if self.sink.publish(out, m):
            self.stats.published += 1
            if deadline is not None:
                self.stats.lateness_ns.append(self._now() - deadline)
        else:
            self.stats.skipped += 1
