"""mcap_recorder: records topics, serialized as received, into a rosbag2 mcap bag.

Subscribes every configured topic as soon as a publisher of it appears (discovery is polled on
a steady-clock timer, so topics that come up late are recorded too), with ``raw=True`` so the
CDR bytes go to the file without a decode and re-encode, and with a QoS matching the offered
ones (rosbag2's rule, :func:`usv_logging.mcap_bag.request_for_offers`). A topic whose type has
no ``.msg`` definition to write as its schema is reported (log and /diagnostics) and skipped.

Times: log_time = receive time on the node's clock (sim time under ``use_sim_time``, then never
earlier than the last recorded /clock or the message's stamp; until the first /clock arrives,
the header stamp or the previous log time stands in); publish_time = header stamp for types
that start with a std_msgs/Header, else the receive time. Each callback drains what else is
queued on its topic (``drain_batch``), which saves the executor's per-message cost.

The bag opens with rosbags (and ``ros2 bag``) after any stop. SIGINT (once, twice, during
start-up) and SIGTERM finish it (``on_shutdown``: summary, final ``metadata.yaml``); after
SIGKILL or a crash it is still a readable bag that lacks only the open chunk: messages of at
most ``flush_interval`` plus one flush-timer period (0.5 s as shipped), see
:mod:`usv_logging.mcap_bag`. ``python -m usv_logging.mcap_recovery`` rebuilds a finished copy.
"""

from __future__ import annotations

# First, before rclpy: from here a Ctrl-C during start-up is a clean stop (usv_common.ros).
import usv_common.ros  # noqa: F401

# isort: split
import time
from dataclasses import dataclass, field
from datetime import UTC, datetime
from pathlib import Path

import rclpy.logging
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from rclpy.clock import Clock, ClockType
from rclpy.node import Node

from usv_common import topics
from usv_common.ros import diagnostics, qos
from usv_common.ros.clock import now_ns
from usv_common.ros.node import main_for
from usv_common.ros.params import ConfigError, declare_config
from usv_logging.mcap_bag import BagWriter, TopicInfo, WriterOptions, request_for_offers
from usv_logging.mcap_rclpy import keep_last, offered_qos
from usv_logging.mcap_schema import (
    DefinitionNotFoundError,
    MessageDefinitionSource,
    cdr_header_stamp_ns,
    first_field_is_header,
    import_message_class,
    normalize_type_name,
)


@dataclass
class RecorderConfig:
    output: str = field(
        default="",
        metadata={"doc": "bag directory to create (must not exist); '' = rosbag2_<UTC time>"},
    )
    topics: list[str] = field(
        default_factory=lambda: list(topics.ALL),
        metadata={"doc": "topics to record (relative names resolve in the node's namespace)"},
    )
    all_topics: bool = field(default=False, metadata={"doc": "record every topic discovered"})
    compression: str = field(default="zstd", metadata={"doc": "chunk compression: zstd, lz4, none"})
    chunk_size: int = field(default=1024 * 1024, metadata={"doc": "chunk size, bytes"})
    flush_interval: float = field(
        default=WriterOptions.flush_interval,
        metadata={"doc": "max age of an open chunk before it is written, s"},
    )
    fsync: bool = field(default=True, metadata={"doc": "fsync each written chunk"})
    metadata_interval: float = field(
        default=WriterOptions.metadata_interval,
        metadata={
            "doc": "refresh metadata.yaml's counts at most this often (new topics at once), s"
        },
    )
    max_bag_size: int = field(
        default=0, metadata={"doc": "split files at this size, bytes; 0 = off"}
    )
    max_bag_duration: float = field(
        default=0.0, metadata={"doc": "split files after this much log time, s; 0 = off"}
    )
    discovery_period: float = field(
        default=0.5, metadata={"doc": "period of the topic discovery poll, s (steady clock)"}
    )
    queue_depth: int = field(
        default=1000, metadata={"doc": "subscription history depth (absorbs bursts), messages"}
    )
    drain_batch: int = field(
        default=100,
        metadata={"doc": "messages taken from a topic's queue per callback (1 = executor only)"},
    )

    def __post_init__(self) -> None:
        if not self.all_topics and not self.topics:
            raise ValueError("topics is empty and all_topics is false: nothing to record")
        if self.discovery_period <= 0 or self.queue_depth < 1 or self.drain_batch < 1:
            raise ValueError("discovery_period must be > 0, queue_depth and drain_batch >= 1")
        WriterOptions(  # validates the writer's fields with one message each
            chunk_size=self.chunk_size,
            compression=self.compression,
            flush_interval=self.flush_interval,
            metadata_interval=self.metadata_interval,
            max_bag_size=self.max_bag_size,
            max_bag_duration=self.max_bag_duration,
        )


class McapRecorder(Node):
    def __init__(self, **node_options) -> None:
        # node_options: rclpy Node keywords (cli_args, context, ...) when composed in one process
        super().__init__("mcap_recorder", **node_options)
        self.cfg = declare_config(self, RecorderConfig)
        out = self.cfg.output or datetime.now(UTC).strftime("rosbag2_%Y_%m_%d-%H_%M_%S")
        options = WriterOptions(
            chunk_size=self.cfg.chunk_size,
            compression=self.cfg.compression,
            flush_interval=self.cfg.flush_interval,
            fsync=self.cfg.fsync,
            metadata_interval=self.cfg.metadata_interval,
            max_bag_size=self.cfg.max_bag_size,
            max_bag_duration=self.cfg.max_bag_duration,
        )
        try:
            self._bag = BagWriter(Path(out).expanduser(), options)
        except (FileExistsError, OSError) as exc:
            raise ConfigError(f"mcap_recorder: cannot create bag '{out}': {exc}") from None
        self._wanted = {self.resolve_topic_name(t) for t in self.cfg.topics}
        self._defs = MessageDefinitionSource()
        self._subs: dict[str, object] = {}
        self._header_typed: dict[str, bool] = {}
        self._seq: dict[str, int] = {}
        self._rejected: dict[str, str] = {}  # topic -> why it is not recorded
        self._write_errors = 0
        self._last_log_ns = 0
        self._sim_time = bool(self.get_parameter("use_sim_time").value)
        self._clock_topic = topics.CLOCK
        self._clock_seen = 0  # ns, latest recorded /clock (sim time)
        self._last_error_log = 0.0
        steady = Clock(clock_type=ClockType.STEADY_TIME)
        self._discover_timer = self.create_timer(
            self.cfg.discovery_period, self._discover, clock=steady
        )
        self._flush_timer = self.create_timer(
            min(0.1, self.cfg.flush_interval / 2), self._bag.maybe_flush, clock=steady
        )
        self._diag_pub = self.create_publisher(DiagnosticArray, topics.DIAGNOSTICS, qos.COMMAND)
        self._diag_timer = self.create_timer(1.0, self._publish_diagnostics, clock=steady)
        self.get_logger().info(
            f"recording into {self._bag.bag_dir} "
            f"({'all topics' if self.cfg.all_topics else ', '.join(sorted(self._wanted))}); "
            f"{self.cfg.compression} chunks of {self.cfg.chunk_size} B, flushed every "
            f"{self.cfg.flush_interval} s"
        )
        self._discover()

    # ------------------------------------------------------------------ discovery
    def _discover(self) -> None:
        for name, types in self.get_topic_names_and_types():
            if name in self._subs or name in self._rejected:
                continue
            if not self.cfg.all_topics and name not in self._wanted:
                continue
            if self.cfg.all_topics and name in ("/rosout", "/parameter_events"):
                continue
            offers = self.get_publishers_info_by_topic(name)
            if not offers:
                continue  # only subscribers so far: wait for a publisher to learn its QoS
            self._subscribe(name, types, offers)

    def _subscribe(self, name: str, types: list[str], offers: list) -> None:
        if len(types) > 1:
            self.get_logger().warn(f"topic {name} has several types {types}; recording {types[0]}")
        type_name = types[0]
        try:
            type_name = normalize_type_name(type_name)
            definition = self._defs.full_text(type_name)
            msg_class = import_message_class(type_name)
        except (DefinitionNotFoundError, ValueError, ImportError, AttributeError) as exc:
            why = f"type {type_name} cannot be described ({exc})"
            self._rejected[name] = why
            self.get_logger().error(f"topic {name} NOT recorded: {why}")
            return
        offered = [offered_qos(o.qos_profile) for o in offers if o.topic_type == types[0]]
        hashes = {str(o.topic_type_hash) for o in offers if o.topic_type == types[0]}
        type_hash = hashes.pop() if len(hashes) == 1 else ""
        if not type_hash.startswith("RIHS"):
            type_hash = ""
        reliability, durability = request_for_offers(offered)
        profile = keep_last(reliability, durability, self.cfg.queue_depth)
        self._bag.add_topic(TopicInfo(name, type_name, definition, tuple(offered), type_hash))
        self._header_typed[name] = first_field_is_header(definition)
        self._seq[name] = 0
        self._subs[name] = self.create_subscription(
            msg_class,
            name,
            lambda data, topic=name: self._on_message(topic, data),
            profile,
            raw=True,
        )
        self.get_logger().info(
            f"recording {name} [{type_name}] ({reliability}, {durability}, "
            f"{len(offered)} publisher(s))"
        )

    # ------------------------------------------------------------------ messages
    def _on_message(self, topic: str, data: bytes) -> None:
        """Record ``data``, then take what else is queued on the topic (up to drain_batch).

        Taking queued messages here, instead of one per executor cycle, saves the executor's
        per-message overhead (wait set, task): the recorder keeps up at several times the rate.
        """
        self._record(topic, data)
        sub = self._subs.get(topic)
        for _ in range(self.cfg.drain_batch - 1):
            if sub is None:
                return
            with sub.handle:
                taken = sub.handle.take_message(sub.msg_type, True)
            if taken is None:
                return
            self._record(topic, taken[0])

    def _record(self, topic: str, data: bytes) -> None:
        now = now_ns(self.get_clock())
        stamp = cdr_header_stamp_ns(data) if self._header_typed[topic] else None
        if self._sim_time:
            # The time source's /clock callback waits in the executor while a queue is
            # drained, so the node clock may lag the data: a message is never received before
            # the /clock we recorded or its own stamp (sim time), within 1 s ahead.
            if topic == self._clock_topic:
                self._clock_seen = max(self._clock_seen, cdr_header_stamp_ns(data) or 0)
            now = max(now, self._clock_seen)
            if stamp and 0 < stamp - now < 1_000_000_000:
                now = stamp
        if now <= 0:  # sim time before the first /clock
            now = stamp if stamp else self._last_log_ns
        self._last_log_ns = now
        self._seq[topic] += 1
        try:
            self._bag.write(topic, data, now, stamp if stamp else now, self._seq[topic])
        except (OSError, ValueError) as exc:
            self._write_errors += 1
            t = time.monotonic()
            if t - self._last_error_log > 5.0:
                self._last_error_log = t
                self.get_logger().error(
                    f"cannot write {topic} to {self._bag.bag_dir}: {exc} "
                    f"({self._write_errors} messages lost so far)"
                )

    def _publish_diagnostics(self) -> None:
        if self._write_errors:
            level, text = DiagnosticStatus.ERROR, f"{self._write_errors} messages failed to write"
        elif self._rejected:
            level, text = DiagnosticStatus.WARN, f"{len(self._rejected)} topic(s) not recordable"
        else:
            level, text = DiagnosticStatus.OK, "recording"
        values: dict[str, object] = {
            "bag": str(self._bag.bag_dir),
            "file": str(self._bag.paths[-1].name) if self._bag.paths else "",
            "messages": self._bag.message_count,
            "topics": len(self._subs),
            "write_errors": self._write_errors,
        }
        for name, why in sorted(self._rejected.items()):
            values[f"not recorded {name}"] = why
        status = diagnostics.status(
            "mcap_recorder",
            "mcap_recorder",
            level[0] if isinstance(level, bytes) else level,
            text,
            values,
        )
        self._diag_pub.publish(diagnostics.array(self.get_clock().now().to_msg(), [status]))

    def on_shutdown(self) -> None:
        # Log without the node's /rosout publisher: nothing more goes out on DDS.
        log = rclpy.logging.get_logger(f"{self.get_name()}.bag")
        try:
            meta = self._bag.close()
        except OSError as exc:
            log.error(f"could not finish {self._bag.bag_dir}: {exc}")
            return
        per_topic = ", ".join(
            f"{t['topic_metadata']['name']}={t['message_count']}"
            for t in meta["topics_with_message_count"]
        )
        log.info(
            f"closed {self._bag.bag_dir}: {meta['message_count']} messages in "
            f"{len(meta['relative_file_paths'])} file(s) ({per_topic})"
        )


main = main_for(McapRecorder)
