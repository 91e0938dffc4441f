"""Writing rosbag2 bags in mcap storage, laid out exactly as rosbag2's mcap plugin does (pure).

A bag is a directory ``NAME/`` holding ``NAME_0.mcap``, ``NAME_1.mcap``, ... (split by size or
by duration) and ``metadata.yaml``. Each file has:

* the ``ros2`` profile; one Schema per type: name ``pkg/msg/Type``, encoding ``ros2msg``, data
  the full definition text (:mod:`usv_logging.mcap_schema`);
* one Channel per topic: message encoding ``cdr``, metadata ``offered_qos_profiles`` (the
  publishers' QoS as rosbag2's YAML list) and ``topic_type_hash`` (``RIHS01_...``);
* Messages: log_time = receive time, publish_time = header stamp or receive time, in chunks
  compressed with zstd or lz4;
* before the summary, the Metadata record ``rosbag2`` whose ``serialized_metadata`` is the
  bag's metadata (version 9, as Jazzy writes it) without the ``rosbag2_bagfile_information``
  wrapper that ``metadata.yaml`` has.

Crash safety: the bag is readable by rosbags (and ``ros2 bag``) at every moment, not only
once closed. The open chunk is closed when it is ``chunk_size`` bytes large or
``flush_interval`` seconds old; the chunk, its message indexes and a Footer without a summary
are written in one ``pwrite`` over the previous Footer (`_CommitStream`), so the file always
ends in a valid Footer and readers scan it. ``metadata.yaml`` is written when the bag opens and
rewritten (temp file + ``os.replace``, so never half-written) after a chunk that brings a new
topic or file, and otherwise at most every ``metadata_interval`` (its message counts lag by that
much; rosbag2 itself writes it only at the end). A recorder killed by SIGKILL
therefore loses only the messages of its open chunk (at most ``flush_interval`` old); a clean
``close()`` adds the summary and the ``rosbag2`` Metadata record; the ``mcap_recover``
executable (:mod:`usv_logging.mcap_recovery`) rebuilds a finished copy of an unfinished file.
"""

from __future__ import annotations

import os
import struct
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import yaml
from mcap.writer import CompressionType, IndexType, Writer

METADATA_VERSION = 9  # rosbag2 Jazzy
ROS_DISTRO = "jazzy"
SERIALIZATION_FORMAT = "cdr"
SCHEMA_ENCODING = "ros2msg"
PROFILE = "ros2"
LIBRARY = "usv_logging.mcap_bag (mcap python)"

_INFINITE_NS = 9_223_372_036_854_775_807  # RMW_DURATION_INFINITE
_MCAP_MAGIC = b"\x89MCAP0\r\n"
#: Footer (opcode 0x02, 20 bytes: no summary, no summary offsets, no CRC) and the closing
#: magic: what ends a file that is still being written, so that readers scan it.
OPEN_FILE_TRAILER = b"\x02" + struct.pack("<QQQI", 20, 0, 0, 0) + _MCAP_MAGIC
METADATA_FILE = "metadata.yaml"
_COMPRESSION = {
    "zstd": CompressionType.ZSTD,
    "lz4": CompressionType.LZ4,
    "none": CompressionType.NONE,
}


def duration_dict(ns: int) -> dict[str, int]:
    """rosbag2's ``{sec, nsec}`` form of a QoS duration (RMW_DURATION_INFINITE stays so)."""
    ns = _INFINITE_NS if ns < 0 or ns >= _INFINITE_NS else int(ns)
    return {"sec": ns // 1_000_000_000, "nsec": ns % 1_000_000_000}


def qos_dict(
    history: str = "keep_last",
    depth: int = 10,
    reliability: str = "reliable",
    durability: str = "volatile",
    deadline_ns: int = _INFINITE_NS,
    lifespan_ns: int = _INFINITE_NS,
    liveliness: str = "automatic",
    liveliness_lease_duration_ns: int = _INFINITE_NS,
    avoid_ros_namespace_conventions: bool = False,
) -> dict[str, Any]:
    """One offered QoS profile, keys and value names as rosbag2 metadata version 9 has them.

    Policy names are rmw's short names (``keep_last``, ``best_effort``, ``transient_local``,
    ``automatic``, ``system_default``, ``unknown``); durations in ns.
    """
    return {
        "history": history,
        "depth": int(depth),
        "reliability": reliability,
        "durability": durability,
        "deadline": duration_dict(deadline_ns),
        "lifespan": duration_dict(lifespan_ns),
        "liveliness": liveliness,
        "liveliness_lease_duration": duration_dict(liveliness_lease_duration_ns),
        "avoid_ros_namespace_conventions": bool(avoid_ros_namespace_conventions),
    }


#: libyaml's emitter where PyYAML has it: the same text as the pure-Python SafeDumper, about
#: 7x faster (metadata.yaml is rewritten every flush interval while recording).
_DUMPER = getattr(yaml, "CSafeDumper", yaml.SafeDumper)


def dump_yaml(data: Any) -> str:
    """Block-style YAML in the key order given (as yaml-cpp emits rosbag2's nodes)."""
    return yaml.dump(data, Dumper=_DUMPER, sort_keys=False, default_flow_style=False, width=10_000)


def request_for_offers(offers: list[dict[str, Any]]) -> tuple[str, str]:
    """(reliability, durability) a recorder requests so it matches every offered profile.

    rosbag2's rule: reliable only if every publisher offers reliable; transient local only if
    every publisher offers it (then latched messages arrive too); otherwise the weaker policy,
    which still connects to all. No offers: reliable, volatile.
    """
    if not offers:
        return "reliable", "volatile"
    reliable = all(o.get("reliability") == "reliable" for o in offers)
    latched = all(o.get("durability") == "transient_local" for o in offers)
    return ("reliable" if reliable else "best_effort"), (
        "transient_local" if latched else "volatile"
    )


def replay_offer(recorded: list[dict[str, Any]]) -> tuple[str, str]:
    """(reliability, durability) a player offers for a topic recorded with these offers.

    The recorded profile when all publishers agreed; reliable and volatile (rosbag2's default
    offer) when they differed or nothing was recorded.
    """
    pairs = {(o.get("reliability"), o.get("durability")) for o in recorded}
    if len(pairs) == 1:
        rel, dur = pairs.pop()
        if rel in ("reliable", "best_effort") and dur in ("volatile", "transient_local"):
            return rel, dur
    return "reliable", "volatile"


def parse_qos_profiles(text: str) -> list[dict[str, Any]]:
    """Offered QoS profiles from a channel's ``offered_qos_profiles`` metadata.

    Accepts version 9 names and the integer enums of versions <= 8; returns version 9 dicts.
    Unparseable text gives an empty list (the caller falls back to defaults).
    """
    int_names = {
        "history": {0: "system_default", 1: "keep_last", 2: "keep_all"},
        "reliability": {0: "system_default", 1: "reliable", 2: "best_effort"},
        "durability": {0: "system_default", 1: "transient_local", 2: "volatile"},
        "liveliness": {0: "system_default", 1: "automatic", 3: "manual_by_topic"},
    }
    try:
        data = yaml.safe_load(text) if text else []
    except yaml.YAMLError:
        return []
    out: list[dict[str, Any]] = []
    for item in data if isinstance(data, list) else []:
        if not isinstance(item, dict):
            continue
        prof = dict(item)
        for key, names in int_names.items():
            value = prof.get(key)
            if isinstance(value, int) and not isinstance(value, bool):
                prof[key] = names.get(value, "unknown")
            elif not isinstance(value, str):
                prof[key] = "unknown"
        out.append(prof)
    return out


@dataclass(frozen=True)
class TopicInfo:
    """A topic to record: absolute name, ``pkg/msg/Type``, schema text, offered QoS, hash."""

    name: str
    type: str
    definition: str
    offered_qos_profiles: tuple[dict[str, Any], ...] = ()
    type_hash: str = ""


@dataclass
class _FileStats:
    path: str
    start_ns: int | None = None
    end_ns: int | None = None
    count: int = 0

    def add(self, log_ns: int) -> None:
        self.start_ns = log_ns if self.start_ns is None else min(self.start_ns, log_ns)
        self.end_ns = log_ns if self.end_ns is None else max(self.end_ns, log_ns)
        self.count += 1


@dataclass
class WriterOptions:
    """Chunking, compression, splitting and flushing of a bag (see module docstring)."""

    chunk_size: int = 1024 * 1024  # bytes, uncompressed
    compression: str = "zstd"  # zstd | lz4 | none
    # s (monotonic): oldest message of an open chunk. With the recorder's flush timer (period
    # <= 0.1 s) a message is on disk, readable, at most 0.5 s after it arrived.
    flush_interval: float = 0.4
    fsync: bool = True  # fsync after each chunk, so a power cut keeps it too
    # s (monotonic): metadata.yaml's counts are refreshed at most this often (a new topic or
    # file at once). Rewriting it at every flush cost ~5 % of a simulated stack's CPU.
    metadata_interval: float = 2.0
    max_bag_size: int = 0  # bytes per file, 0 = no size split
    max_bag_duration: float = 0.0  # s of log time per file, 0 = no duration split

    def __post_init__(self) -> None:
        if self.compression not in _COMPRESSION:
            raise ValueError(f"compression must be one of {sorted(_COMPRESSION)}")
        if self.chunk_size < 1024:
            raise ValueError("chunk_size must be >= 1024 bytes")
        if not self.flush_interval > 0:
            raise ValueError("flush_interval must be > 0 s")
        if not self.metadata_interval >= 0:
            raise ValueError("metadata_interval must be >= 0 s")
        if self.max_bag_size < 0 or self.max_bag_duration < 0:
            raise ValueError("max_bag_size and max_bag_duration must be >= 0")


class _CommitStream:
    """The mcap writer's output file: bytes wait in memory until ``commit`` writes them.

    ``commit(trailer)`` writes the pending bytes followed by ``trailer`` with one ``pwrite``
    at the end of what was committed before, i.e. over the previous trailer; so the file on
    disk is at every moment a committed prefix plus a trailer (see the module docstring).
    """

    def __init__(self, path: Path) -> None:
        self._fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o644)
        self._committed = 0
        self._pending = bytearray()

    def write(self, data: bytes) -> int:
        self._pending += data
        return len(data)

    def tell(self) -> int:
        return self._committed + len(self._pending)

    def flush(self) -> None:
        """Nothing: the writer's flushes are not commits (``commit`` is)."""

    def commit(self, trailer: bytes, fsync: bool) -> None:
        blob = memoryview(bytes(self._pending) + trailer)
        offset = self._committed
        while blob:
            n = os.pwrite(self._fd, blob, offset)
            blob, offset = blob[n:], offset + n
        self._committed += len(self._pending)
        self._pending.clear()
        if not trailer:  # the finished file: nothing of an older trailer may follow it
            os.ftruncate(self._fd, self._committed)
        if fsync:
            os.fsync(self._fd)

    def close(self) -> None:
        os.close(self._fd)


class BagWriter:
    """Writes a rosbag2 mcap bag directory; see the module docstring for the layout.

    ``write`` takes serialized (CDR) bytes untouched. Call ``maybe_flush()`` periodically when
    messages may stop arriving (an idle open chunk is then closed too), and ``close()`` at the
    end (writes the summary, the ``rosbag2`` record and the final ``metadata.yaml``).
    """

    def __init__(self, bag_dir: os.PathLike | str, options: WriterOptions | None = None) -> None:
        self.bag_dir = Path(bag_dir)
        self.options = options or WriterOptions()
        if self.bag_dir.exists():
            raise FileExistsError(f"bag directory {self.bag_dir} already exists")
        self.bag_dir.mkdir(parents=True)
        self._topics: dict[str, TopicInfo] = {}
        self._counts: dict[str, int] = {}
        self._files: list[_FileStats] = []
        self._writer: Writer | None = None
        self._stream: _CommitStream | None = None
        self._schema_ids: dict[str, int] = {}
        self._channel_ids: dict[str, int] = {}
        self._chunk_opened: float | None = None  # monotonic time of the open chunk's 1st msg
        self._chunk_bytes = 0
        self._closed = False
        self._metadata_written_for: tuple[int, int] | None = None  # (topics, files)
        self._metadata_written_at = 0.0  # monotonic
        self._open_next_file()

    # ------------------------------------------------------------------ public API
    @property
    def paths(self) -> list[Path]:
        """The mcap files written so far (the last one may be open)."""
        return [self.bag_dir / f.path for f in self._files]

    @property
    def message_count(self) -> int:
        return sum(self._counts.values())

    def add_topic(self, topic: TopicInfo) -> None:
        """Declare a topic before its first message (a second call for a name is ignored)."""
        if topic.name in self._topics:
            return
        self._topics[topic.name] = topic
        self._counts[topic.name] = 0

    def has_topic(self, name: str) -> bool:
        return name in self._topics

    def write(
        self, topic: str, data: bytes, log_time_ns: int, publish_time_ns: int, sequence: int = 0
    ) -> None:
        """Append one serialized message; splits the file first when a limit is reached."""
        if self._closed:
            raise RuntimeError("bag is closed")
        if topic not in self._topics:
            raise KeyError(f"topic {topic} was not added")
        cur = self._files[-1]
        if self._should_split(cur, log_time_ns):
            self._close_file()
            self._open_next_file()
            cur = self._files[-1]
        channel_id = self._channel_ids.get(topic) or self._register(self._topics[topic])
        assert self._writer is not None
        self._writer.add_message(
            channel_id, log_time_ns, data, publish_time_ns, sequence & 0xFFFFFFFF
        )
        cur.add(log_time_ns)
        self._counts[topic] += 1
        now = time.monotonic()
        if self._chunk_opened is None:
            self._chunk_opened = now
        self._chunk_bytes += len(data) + 31
        if self._chunk_bytes >= self.options.chunk_size:
            self._flush()
        elif now - self._chunk_opened >= self.options.flush_interval:
            self._flush()

    def maybe_flush(self) -> None:
        """Close the open chunk if it is older than ``flush_interval`` (call from a timer)."""
        if (
            self._chunk_opened is not None
            and time.monotonic() - self._chunk_opened >= self.options.flush_interval
        ):
            self._flush()

    def close(self) -> dict[str, Any]:
        """Finish the bag; returns the metadata written to ``metadata.yaml``. Idempotent."""
        if not self._closed:
            self._close_file()
            self._closed = True
            self._write_metadata()
        return self.metadata()

    def metadata(self) -> dict[str, Any]:
        """The bag's rosbag2 metadata (version 9) as a dict, for what was written so far."""
        files = [f for f in self._files if f.count or f is self._files[0]]
        starts = [f.start_ns for f in self._files if f.start_ns is not None]
        ends = [f.end_ns for f in self._files if f.end_ns is not None]
        start = min(starts) if starts else 0
        duration = (max(ends) - start) if ends else 0
        return {
            "version": METADATA_VERSION,
            "storage_identifier": "mcap",
            "duration": {"nanoseconds": duration},
            "starting_time": {"nanoseconds_since_epoch": start},
            "message_count": self.message_count,
            "topics_with_message_count": [
                {
                    "topic_metadata": {
                        "name": t.name,
                        "type": t.type,
                        "serialization_format": SERIALIZATION_FORMAT,
                        "offered_qos_profiles": [dict(q) for q in t.offered_qos_profiles],
                        "type_description_hash": t.type_hash,
                    },
                    "message_count": self._counts[t.name],
                }
                # Only topics with messages: their schema and channel are in a file (written
                # with the first message); rosbags cannot type a listed topic that has none.
                for t in self._topics.values()
                if self._counts[t.name]
            ],
            "compression_format": "",
            "compression_mode": "",
            "relative_file_paths": [f.path for f in files],
            "files": [
                {
                    "path": f.path,
                    "starting_time": {"nanoseconds_since_epoch": f.start_ns or 0},
                    "duration": {"nanoseconds": (f.end_ns or 0) - (f.start_ns or 0)},
                    "message_count": f.count,
                }
                for f in files
            ],
            "custom_data": None,
            "ros_distro": ROS_DISTRO,
        }

    # ------------------------------------------------------------------ internals
    def _should_split(self, cur: _FileStats, log_time_ns: int) -> bool:
        if cur.count == 0:
            return False
        opt = self.options
        if opt.max_bag_size and self._stream is not None:
            if self._stream.tell() + self._chunk_bytes >= opt.max_bag_size:
                return True
        if opt.max_bag_duration and cur.start_ns is not None:
            if log_time_ns - cur.start_ns >= opt.max_bag_duration * 1e9:
                return True
        return False

    def _open_next_file(self) -> None:
        name = f"{self.bag_dir.name}_{len(self._files)}.mcap"
        self._stream = _CommitStream(self.bag_dir / name)
        self._writer = Writer(
            self._stream,
            # Chunks are closed here (size or age), never by the mcap writer itself.
            chunk_size=1 << 62,
            compression=_COMPRESSION[self.options.compression],
            index_types=IndexType.ALL,
            repeat_channels=True,
            repeat_schemas=True,
            use_chunking=True,
            use_statistics=True,
            use_summary_offsets=True,
            enable_crcs=True,
        )
        self._writer.start(profile=PROFILE, library=LIBRARY)
        self._files.append(_FileStats(path=name))
        self._schema_ids = {}
        self._channel_ids = {}
        self._chunk_opened = None
        self._chunk_bytes = 0
        self._stream.commit(OPEN_FILE_TRAILER, self.options.fsync)
        self._update_metadata()

    def _register(self, topic: TopicInfo) -> int:
        assert self._writer is not None
        schema_id = self._schema_ids.get(topic.type)
        if schema_id is None:
            schema_id = self._writer.register_schema(
                topic.type, SCHEMA_ENCODING, topic.definition.encode("utf-8")
            )
            self._schema_ids[topic.type] = schema_id
        metadata = {
            "offered_qos_profiles": dump_yaml([dict(q) for q in topic.offered_qos_profiles])
        }
        if not topic.offered_qos_profiles:
            metadata["offered_qos_profiles"] = ""
        metadata["topic_type_hash"] = topic.type_hash
        channel_id = self._writer.register_channel(
            topic.name, SERIALIZATION_FORMAT, schema_id, metadata
        )
        self._channel_ids[topic.name] = channel_id
        return channel_id

    def _flush(self) -> None:
        assert self._writer is not None and self._stream is not None
        self._writer.flush()  # closes the open chunk into the stream's pending bytes
        self._stream.commit(OPEN_FILE_TRAILER, self.options.fsync)
        self._chunk_opened = None
        self._chunk_bytes = 0
        self._update_metadata()

    def _update_metadata(self) -> None:
        """Rewrite ``metadata.yaml`` if a topic or file is new, else at most every
        ``metadata_interval``.

        Readers take the topics and files from it (a topic missing there is not read); the
        message counts may lag by one interval.
        """
        shape = (
            len([c for c in self._counts.values() if c]),
            len([f for f in self._files if f.count]),
        )
        now = time.monotonic()
        if (
            shape != self._metadata_written_for
            or now - self._metadata_written_at >= self.options.metadata_interval
        ):
            self._write_metadata()
            self._metadata_written_for, self._metadata_written_at = shape, now

    def _write_metadata(self) -> None:
        path = self.bag_dir / METADATA_FILE
        tmp = path.with_name(f".{METADATA_FILE}.tmp")
        with open(tmp, "w", encoding="utf-8") as f:
            f.write(dump_yaml({"rosbag2_bagfile_information": self.metadata()}))
            if self.options.fsync:
                f.flush()
                os.fsync(f.fileno())
        os.replace(tmp, path)

    def _close_file(self) -> None:
        if self._writer is None or self._stream is None:
            return
        self._writer.flush()
        meta = dump_yaml(self.metadata())
        self._writer.add_metadata(
            "rosbag2", {"serialized_metadata": meta, "ROS_DISTRO": ROS_DISTRO}
        )
        self._writer.finish()
        self._stream.commit(b"", self.options.fsync)
        self._stream.close()
        self._writer = None
        self._stream = None
