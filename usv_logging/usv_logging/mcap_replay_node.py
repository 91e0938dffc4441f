"""mcap_replay: plays an mcap bag (ours or ``ros2 bag record -s mcap``) into the stack.

Publishes each recorded message's serialized bytes unchanged (``Publisher.publish(bytes)``),
on a publisher of the recorded type resolved by name (``pkg/msg/Type`` -> the generated Python
class), with the recorded QoS (reliability, durability), at the recorded log-time spacing
scaled by ``rate`` (:mod:`usv_logging.mcap_player`). ``/clock`` carries the log time so nodes
with ``use_sim_time`` run on the bag's time; a recorded ``/clock`` topic is then not replayed.

Faults: a missing, empty, non-mcap or unreadable file ends the node at start with one line
naming the file and the fault (exit code 2). Inside a file, a damaged chunk or a truncated tail
is skipped and reported; a topic whose type is unknown here, that has no schema, or is not CDR
is reported once and its messages skipped. Progress is logged every ``progress_period`` s.
"""

from __future__ import annotations

# First, before rclpy: from here a Ctrl-C during start-up is a clean stop (usv_common.ros).
import usv_common.ros  # noqa: F401

# isort: split
import threading
import time
from dataclasses import dataclass, field

from rclpy.clock import Clock, ClockType
from rclpy.duration import Duration
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy
from rosgraph_msgs.msg import Clock as ClockMsg

from usv_common import topics
from usv_common.ros.node import main_for
from usv_common.ros.params import ConfigError, declare_config
from usv_logging.mcap_bag import parse_qos_profiles, replay_offer
from usv_logging.mcap_player import NS, Player, PlayOptions, normalize_topic, parse_remaps
from usv_logging.mcap_rclpy import keep_last
from usv_logging.mcap_reader import McapFile, McapFormatError, RecordedMessage, bag_files
from usv_logging.mcap_schema import import_message_class


@dataclass
class ReplayConfig:
    bag: str = field(default="", metadata={"doc": "an .mcap file or a rosbag2 bag directory"})
    rate: float = field(default=1.0, metadata={"doc": "playback speed factor (2 = twice as fast)"})
    start_offset: float = field(default=0.0, metadata={"doc": "log time skipped at the start, s"})
    topics: list[str] = field(default_factory=list, metadata={"doc": "topics to play; [] = all"})
    remap: list[str] = field(
        default_factory=list, metadata={"doc": "'from:=to' topic renames (recorded names)"}
    )
    loop: bool = field(default=False, metadata={"doc": "play again from the start when done"})
    clock: bool = field(default=True, metadata={"doc": "publish /clock from the log time"})
    clock_rate_hz: float = field(default=100.0, metadata={"doc": "/clock ticks per wall second"})
    delay: float = field(
        default=0.5, metadata={"doc": "wall time before playing, s (lets subscribers connect)"}
    )
    wait_for_subscribers: int = field(
        default=0,
        metadata={"doc": "before the delay, wait until this many played topics have a subscriber"},
    )
    wait_timeout: float = field(
        default=30.0, metadata={"doc": "longest wait for those subscribers, s (then play anyway)"}
    )
    progress_period: float = field(default=1.0, metadata={"doc": "progress log period, wall s"})
    queue_depth: int = field(default=100, metadata={"doc": "publisher history depth"})
    exit_when_done: bool = field(default=True, metadata={"doc": "end the node after playing"})

    def __post_init__(self) -> None:
        if not self.bag:
            raise ValueError("parameter 'bag' is required: an .mcap file or a bag directory")
        if self.delay < 0 or self.queue_depth < 1 or self.wait_for_subscribers < 0:
            raise ValueError("delay must be >= 0 s, queue_depth >= 1, wait_for_subscribers >= 0")
        if self.clock and not self.clock_rate_hz > 0:
            raise ValueError("clock_rate_hz must be > 0 when clock is true")


class McapReplay(Node):
    def __init__(self, **node_options) -> None:
        # node_options: rclpy Node keywords (cli_args, context, ...) when composed in one process
        super().__init__("mcap_replay", **node_options)
        cfg = declare_config(self, ReplayConfig)
        self.cfg = cfg
        try:
            self._files = [McapFile(p) for p in bag_files(cfg.bag)]
            options = PlayOptions(
                rate=cfg.rate,
                start_offset=cfg.start_offset,
                clock_rate_hz=cfg.clock_rate_hz if cfg.clock else 0.0,
                loop=cfg.loop,
                progress_period=cfg.progress_period,
                topics=cfg.topics,
                remap=parse_remaps(cfg.remap),
                exclude=[topics.CLOCK] if cfg.clock else [],
            )
        except (McapFormatError, ValueError) as exc:
            raise ConfigError(f"mcap_replay: {exc}") from None
        for f in self._files:
            if f.index.start_time is None:
                raise ConfigError(f"mcap_replay: {f.path}: holds no messages")
            if f.index.truncated_at is not None or not f.index.complete:
                self.get_logger().warn(
                    f"{f.path}: not a finished file (no footer"
                    + (
                        f", truncated at byte {f.index.truncated_at}"
                        if f.index.truncated_at
                        else ""
                    )
                    + "); playing what can be recovered"
                )
        self._player = Player(self._files, options, self)
        self._pubs: dict[str, object] = {}
        self._skip: dict[str, str] = {}  # recorded topic -> why it is not played
        self._clock_pub = (
            self.create_publisher(
                ClockMsg, topics.CLOCK, QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
            )
            if cfg.clock
            else None
        )
        for f in self._files:
            schemas, channels = f.channel_table()
            for ch in channels.values():
                if self._player.selected(ch.topic):
                    self._publisher_for(
                        options.remap.get(ch.topic, ch.topic), ch, schemas.get(ch.schema_id)
                    )
        span = (self._player.bag_end - self._player.play_start) / NS
        self.get_logger().info(
            f"playing {cfg.bag} ({len(self._files)} file(s), {span:.1f} s from offset "
            f"{cfg.start_offset:.1f} s) at rate {cfg.rate:g}, {len(self._pubs)} topic(s)"
            + (", publishing /clock" if cfg.clock else "")
        )
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._play, name="mcap_replay", daemon=True)
        # Started from the executor (first timer tick), never before it spins: a short bag
        # must not end the context before the node's main loop exists.
        self._start_timer = self.create_timer(
            0.01, self._start_playing, clock=Clock(clock_type=ClockType.STEADY_TIME)
        )

    def _start_playing(self) -> None:
        self._start_timer.cancel()
        if self._thread.ident is None and not self._stop.is_set():  # never started yet
            self._thread.start()

    # ------------------------------------------------------------------ sink
    def _publisher_for(self, out_topic: str, channel, schema):
        key = normalize_topic(out_topic)
        if key in self._pubs:
            return self._pubs[key]
        if channel.topic in self._skip:
            return None
        why = None
        if schema is None:
            why = "has no schema in the file"
        elif channel.message_encoding != "cdr":
            why = f"message encoding is {channel.message_encoding!r}, not 'cdr'"
        else:
            try:
                msg_class = import_message_class(schema.name)
            except (ImportError, AttributeError, ValueError) as exc:
                why = f"type {schema.name} is unknown here ({exc})"
        if why is not None:
            self._skip[channel.topic] = why
            self.get_logger().error(f"topic {channel.topic}: {why}; its messages are skipped")
            return None
        rel, dur = replay_offer(
            parse_qos_profiles(channel.metadata.get("offered_qos_profiles", ""))
        )
        profile = keep_last(rel, dur, self.cfg.queue_depth)
        pub = self.create_publisher(msg_class, key, profile)
        self._pubs[key] = pub
        return pub

    def publish(self, topic: str, message: RecordedMessage) -> bool:
        pub = self._pubs.get(normalize_topic(topic)) or self._publisher_for(
            topic, message.channel, message.schema
        )
        if pub is None:
            return False
        try:
            pub.publish(message.data)
        except Exception as exc:  # noqa: BLE001 - rclpy raises several types; skip that one
            self.get_logger().error(
                f"topic {topic}: publish failed ({exc}); message skipped", throttle_duration_sec=5.0
            )
            return False
        return True

    def clock(self, log_time_ns: int) -> None:
        if self._clock_pub is not None:
            msg = ClockMsg()
            msg.clock.sec, msg.clock.nanosec = divmod(int(log_time_ns), NS)
            self._clock_pub.publish(msg)

    def report(self, line: str) -> None:
        self.get_logger().info(line)

    # ------------------------------------------------------------------ thread
    def _matched_topics(self) -> int:
        return sum(1 for p in self._pubs.values() if p.get_subscription_count() > 0)

    def _play(self) -> None:
        want = self.cfg.wait_for_subscribers
        if want:
            deadline = time.monotonic() + self.cfg.wait_timeout
            while self._matched_topics() < want and time.monotonic() < deadline:
                if self._stop.wait(0.02):
                    return
            if self._matched_topics() < want:
                self.get_logger().warn(
                    f"only {self._matched_topics()} of {want} topics have a subscriber after "
                    f"{self.cfg.wait_timeout:g} s; playing anyway"
                )
        if self._stop.wait(self.cfg.delay):
            return
        t0 = time.monotonic()
        try:
            stats = self._player.run(self._stop)
        except Exception as exc:  # noqa: BLE001 - report, never a traceback
            self.get_logger().error(f"replay of {self.cfg.bag} stopped: {exc}")
            stats = self._player.stats
        skipped = f", {stats.skipped} skipped" if stats.skipped else ""
        self.get_logger().info(
            f"replay done: {stats.published} messages{skipped}, {stats.clock_ticks} clock ticks "
            f"in {time.monotonic() - t0:.1f} s; timing error median "
            f"{stats.timing_err_ms_median:.3f} ms"
            + (f"; {len(stats.faults)} fault(s) reported" if stats.faults else "")
        )
        if self.cfg.exit_when_done and not self._stop.is_set():
            # Reliable subscribers get the last messages before the process goes away.
            for pub in [*self._pubs.values(), self._clock_pub]:
                if pub is not None and not self._stop.is_set():
                    pub.wait_for_all_acked(Duration(seconds=1.0))
            self.context.try_shutdown()

    def on_shutdown(self) -> None:
        self._stop.set()
        self._start_timer.cancel()
        if self._thread.is_alive() and threading.current_thread() is not self._thread:
            self._thread.join(timeout=2.0)


main = main_for(McapReplay)
