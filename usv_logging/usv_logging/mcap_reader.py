"""Reading recorded mcap files through the mcap library, forgiving what a crash left (pure).

:class:`McapFile` is the one reader of the project (replay, evaluation, benches, tests). It
takes the file index from the library's summary (``make_reader(...).get_summary()``) when the
file is finished, and reads records with the library's ``StreamReader`` and ``breakup_chunk``;
what the library does not do, reading on past a damaged chunk, a broken record or the truncated
tail of an unfinished file, is :mod:`usv_logging.mcap_recovery`. Schemas and channels are the
library's records (``SchemaInfo`` and ``ChannelInfo`` name them here).

Faults that leave nothing to read (no file, empty file, not an mcap file, not the ``ros2``
profile when required) raise :class:`McapFormatError` with a one-line message naming the file
and the fault. Everything else is collected in ``faults`` (one line each) while reading.
"""

from __future__ import annotations

import os
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

import yaml
from mcap.reader import make_reader
from mcap.records import Channel as ChannelInfo
from mcap.records import Chunk, Message
from mcap.records import Schema as SchemaInfo
from mcap.summary import Summary

from usv_logging.mcap_recovery import MAGIC, McapFormatError, Salvage, check_mcap_file

__all__ = [
    "ChannelInfo",
    "FileIndex",
    "McapFile",
    "McapFormatError",
    "RecordedMessage",
    "SchemaInfo",
    "bag_files",
]


@dataclass(frozen=True, slots=True)
class RecordedMessage:
    """One message as stored: raw serialized bytes and its times (ns)."""

    channel: ChannelInfo
    schema: SchemaInfo | None
    log_time: int
    publish_time: int
    sequence: int
    data: bytes


@dataclass
class FileIndex:
    """What a file says about itself without decompressing a chunk."""

    path: Path
    size: int
    profile: str = ""
    library: str = ""
    complete: bool = False  # footer and closing magic present
    chunks: int = 0
    start_time: int | None = None  # ns, min over chunks / loose messages
    end_time: int | None = None
    message_count: int | None = None  # from the Statistics record, when the file has one
    truncated_at: int | None = None  # offset of the record cut by the end (unfinished files)


class McapFile:
    """Read one mcap file, tolerating a truncated tail and damaged chunks.

    ``messages()`` streams :class:`RecordedMessage` in file order; meanwhile ``faults`` lists
    what was skipped, and afterwards ``complete`` says whether the footer was reached, and
    ``schemas``, ``channels`` and ``metadata`` (name -> key/value map) hold what was met.
    """

    def __init__(self, path: os.PathLike | str, require_ros2: bool = False) -> None:
        self.path = Path(path)
        self.size = check_mcap_file(self.path)
        self.schemas: dict[int, SchemaInfo] = {}
        self.channels: dict[int, ChannelInfo] = {}
        self.metadata: dict[str, dict[str, str]] = {}
        self.faults: list[str] = []
        self.complete = False
        self.chunks_read = 0
        self._summary: Summary | None = None  # the library's, of a finished file
        self.index = self.scan_index()
        if require_ros2 and self.index.profile != "ros2":
            raise McapFormatError(
                f"{self.path}: mcap profile is {self.index.profile!r}, not 'ros2' (not a ROS 2 bag)"
            )

    def scan_index(self) -> FileIndex:
        """Profile, chunk count, log-time range, completeness: from the summary of a finished
        file, else from one pass over the records that decompresses nothing."""
        return self._summary_index() or self._walk_index()

    def _summary_index(self) -> FileIndex | None:
        with open(self.path, "rb") as f:
            f.seek(-len(MAGIC), os.SEEK_END)
            if f.read(len(MAGIC)) != MAGIC:
                return None  # unfinished: no closing magic
            f.seek(0)
            try:
                reader = make_reader(f)
                header, summary = reader.get_header(), reader.get_summary()
            except Exception:  # noqa: BLE001 - a damaged summary: walk the records instead
                return None
        stats = summary.statistics if summary is not None else None
        if stats is None:
            return None
        self._summary = summary
        idx = FileIndex(
            path=self.path,
            size=self.size,
            profile=header.profile,
            library=header.library,
            complete=True,
            chunks=stats.chunk_count,
            message_count=stats.message_count,
        )
        if stats.message_count:
            idx.start_time, idx.end_time = stats.message_start_time, stats.message_end_time
        return idx

    def _walk_index(self) -> FileIndex:
        idx = FileIndex(path=self.path, size=self.size)
        salvage = Salvage(self.path, self.size)
        times: list[int] = []
        for record in salvage.records(open_chunks=False):
            if isinstance(record, Chunk):
                idx.chunks += 1
                times += (record.message_start_time, record.message_end_time)
            elif isinstance(record, Message):
                times.append(record.log_time)
        if salvage.header is not None:
            idx.profile, idx.library = salvage.header.profile, salvage.header.library
        if salvage.statistics is not None:
            idx.message_count = salvage.statistics.message_count
        if times:
            idx.start_time, idx.end_time = min(times), max(times)
        idx.complete = salvage.complete
        idx.truncated_at = salvage.truncated_at
        return idx

    def messages(self) -> Iterator[RecordedMessage]:
        """Every recoverable message, in file order (log-time order within a chunk)."""
        salvage = Salvage(self.path, self.size)
        self.faults, self.schemas, self.channels = salvage.faults, salvage.schemas, salvage.channels
        self.metadata = salvage.metadata
        for schema, channel, m in salvage.messages():
            yield RecordedMessage(channel, schema, m.log_time, m.publish_time, m.sequence, m.data)
        self.complete, self.chunks_read = salvage.complete, salvage.chunks

    def channel_table(self) -> tuple[dict[int, SchemaInfo], dict[int, ChannelInfo]]:
        """Every schema and channel of the file, before playing it.

        From the summary section of a finished file (cheap); otherwise by reading the whole
        file once (an unfinished file has no summary).
        """
        if self._summary is not None and self._summary.channels:
            return dict(self._summary.schemas), dict(self._summary.channels)
        for _ in self.messages():
            pass
        return dict(self.schemas), dict(self.channels)

    def rosbag2_metadata(self) -> dict | None:
        """The ``serialized_metadata`` of the ``rosbag2`` record, parsed (after ``messages()``)."""
        text = self.metadata.get("rosbag2", {}).get("serialized_metadata")
        if not text:
            return None
        try:
            data = yaml.safe_load(text)
        except yaml.YAMLError:
            return None
        return data if isinstance(data, dict) else None


def bag_files(path: os.PathLike | str) -> list[Path]:
    """The mcap files of a bag: the file itself, or a bag directory's files in order.

    A directory's order comes from ``metadata.yaml`` when present (rosbag2), else from the
    split index in the names (``NAME_0.mcap``, ``NAME_1.mcap``, ...). Raises McapFormatError
    when there is nothing to read.
    """
    p = Path(path)
    if p.is_file():
        return [p]
    if not p.exists():
        raise McapFormatError(f"{p}: no such file or bag directory")
    meta = p / "metadata.yaml"
    files: list[Path] = []
    if meta.is_file():
        try:
            info = (yaml.safe_load(meta.read_text()) or {}).get("rosbag2_bagfile_information", {})
            files = [p / name for name in info.get("relative_file_paths", [])]
            files = [f for f in files if f.suffix == ".mcap" and f.is_file()]
        except (yaml.YAMLError, AttributeError, TypeError):
            files = []
    if not files:

        def split_index(f: Path) -> tuple[int, str]:
            tail = f.stem.rsplit("_", 1)[-1]
            return (int(tail) if tail.isdigit() else 1 << 30, f.name)

        files = sorted(p.glob("*.mcap"), key=split_index)
    if not files:
        raise McapFormatError(f"{p}: bag directory holds no .mcap file")
    return files
