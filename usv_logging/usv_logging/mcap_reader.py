"""A forgiving mcap reader: scans records in file order and recovers what a crash left (pure).

The mcap library's reader needs a file's summary or at least a sound data section; a recorder
killed mid-run leaves neither a footer nor, possibly, a complete last record. This reader walks
the records from the start (``opcode u8, length u64, content``), decompresses each chunk
(zstd, lz4 or none; the CRC is checked when one is written), and yields every message of every
complete, valid chunk. It stops at the first record that runs past the end of the file and says
so; a chunk that does not decompress, fails its CRC or holds a broken record is skipped and
reported, and reading goes on with the next record. Messages of one chunk come in log-time
order; chunks come in file order (the order recorders write them).

Faults that leave nothing to read (no file, empty file, not an mcap file, not the ``ros2``
profile when required) raise :class:`McapFormatError` with a one-line message naming the file
and the fault. Everything else is collected in ``faults`` (one line each) while reading.
"""

from __future__ import annotations

import os
import struct
import zlib
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path

import yaml

MAGIC = b"\x89MCAP0\r\n"

OP_HEADER, OP_FOOTER, OP_SCHEMA, OP_CHANNEL, OP_MESSAGE, OP_CHUNK = (
    0x01,
    0x02,
    0x03,
    0x04,
    0x05,
    0x06,
)
OP_STATISTICS, OP_METADATA, OP_DATA_END = 0x0B, 0x0C, 0x0F

_U16 = struct.Struct("<H")
_U32 = struct.Struct("<I")
_U64 = struct.Struct("<Q")
_REC = struct.Struct("<BQ")
_MSG = struct.Struct("<HIQQ")
_CHUNK = struct.Struct("<QQQI")
_STATS = struct.Struct("<QHIIIIQQ")


class McapFormatError(ValueError):
    """The file cannot be read at all; the message names the file and the fault."""


@dataclass(frozen=True)
class SchemaInfo:
    id: int
    name: str
    encoding: str
    data: bytes


@dataclass(frozen=True)
class ChannelInfo:
    id: int
    schema_id: int
    topic: str
    message_encoding: str
    metadata: dict[str, str]


@dataclass(frozen=True)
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
    """What a quick pass over a file's record headers tells (chunks are not decompressed)."""

    path: Path
    size: int
    profile: str = ""
    library: str = ""
    complete: bool = False  # footer and closing magic present
    chunks: int = 0
    start_time: int | None = None  # ns, min over chunks / loose messages
    end_time: int | None = None
    message_count: int | None = None  # from the Statistics record, when the file is complete
    truncated_at: int | None = None  # byte offset of the record that runs past the end


class _Buf:
    """Cursor over bytes with mcap's primitive readers; raises _Short past the end."""

    __slots__ = ("data", "pos")

    def __init__(self, data: bytes | memoryview) -> None:
        self.data = data
        self.pos = 0

    def take(self, n: int) -> bytes | memoryview:
        if n < 0 or self.pos + n > len(self.data):
            raise _Short
        out = self.data[self.pos : self.pos + n]
        self.pos += n
        return out

    def u16(self) -> int:
        return _U16.unpack(self.take(2))[0]

    def u32(self) -> int:
        return _U32.unpack(self.take(4))[0]

    def u64(self) -> int:
        return _U64.unpack(self.take(8))[0]

    def string(self) -> str:
        return bytes(self.take(self.u32())).decode("utf-8")

    def str_map(self) -> dict[str, str]:
        inner = _Buf(self.take(self.u32()))
        out: dict[str, str] = {}
        while inner.pos < len(inner.data):
            key = inner.string()
            out[key] = inner.string()
        return out


class _Short(Exception):
    pass


def _decompress(compression: str, data: bytes | memoryview, size: int) -> bytes:
    if compression == "":
        return bytes(data)
    if compression == "zstd":
        import zstandard

        return zstandard.ZstdDecompressor().decompress(bytes(data), max_output_size=size)
    if compression == "lz4":
        import lz4.frame

        return lz4.frame.decompress(bytes(data))
    raise ValueError(f"unsupported chunk compression {compression!r}")


class McapFile:
    """Read one mcap file, tolerating a truncated tail and damaged chunks.

    ``messages()`` streams :class:`RecordedMessage` in file order; afterwards ``faults`` lists
    what was skipped, ``complete`` says whether the footer was reached, and ``schemas``,
    ``channels`` and ``metadata`` (name -> key/value map) hold what was met.
    """

    def __init__(self, path: os.PathLike | str, require_ros2: bool = False) -> None:
        self.path = Path(path)
        try:
            size = self.path.stat().st_size
        except FileNotFoundError:
            raise McapFormatError(f"{self.path}: no such file") from None
        except OSError as exc:
            raise McapFormatError(f"{self.path}: cannot read: {exc.strerror}") from None
        if self.path.is_dir():
            raise McapFormatError(f"{self.path}: is a directory, not an mcap file")
        if size == 0:
            raise McapFormatError(f"{self.path}: empty file (0 bytes), not an mcap file")
        with open(self.path, "rb") as f:
            head = f.read(8)
        if head != MAGIC:
            raise McapFormatError(f"{self.path}: not an mcap file (bad magic bytes)")
        self.size = size
        self.schemas: dict[int, SchemaInfo] = {}
        self.channels: dict[int, ChannelInfo] = {}
        self.metadata: dict[str, dict[str, str]] = {}
        self.faults: list[str] = []
        self.complete = False
        self.chunks_read = 0
        self.index = self.scan_index()
        if require_ros2 and self.index.profile != "ros2":
            raise McapFormatError(
                f"{self.path}: mcap profile is {self.index.profile!r}, not 'ros2' (not a ROS 2 bag)"
            )

    # ------------------------------------------------------------------ record walking
    def _records(self, f, limit: int) -> Iterator[tuple[int, int, int]]:
        """(offset, opcode, content length) of each record; stops at the end or a short one."""
        pos = 8
        f.seek(pos)
        while pos < limit:
            head = f.read(9)
            if len(head) == 8 and head == MAGIC:
                return
            if len(head) < 9:
                self._truncated(pos, "record header")
                return
            op, length = _REC.unpack(head)
            if pos + 9 + length > limit:
                self._truncated(pos, f"record (opcode 0x{op:02x}, {length} bytes)")
                return
            yield pos, op, length
            pos += 9 + length
            f.seek(pos)

    def _truncated(self, pos: int, what: str) -> None:
        self._trunc_at = pos
        self._trunc_what = what

    def scan_index(self) -> FileIndex:
        """Walk record headers only: profile, chunk count, log-time range, completeness."""
        idx = FileIndex(path=self.path, size=self.size)
        self._trunc_at: int | None = None
        self._trunc_what = ""
        with open(self.path, "rb") as f:
            for pos, op, length in self._records(f, self.size):
                if op == OP_HEADER:
                    b = _Buf(f.read(length))
                    try:
                        idx.profile, idx.library = b.string(), b.string()
                    except (_Short, UnicodeDecodeError):
                        pass
                elif op == OP_CHUNK:
                    if length >= _CHUNK.size:
                        start, end, _, _ = _CHUNK.unpack(f.read(_CHUNK.size))
                        idx.chunks += 1
                        idx.start_time = (
                            start if idx.start_time is None else min(idx.start_time, start)
                        )
                        idx.end_time = end if idx.end_time is None else max(idx.end_time, end)
                elif op == OP_MESSAGE:
                    if length >= _MSG.size:
                        _, _, log_time, _ = _MSG.unpack(f.read(_MSG.size))
                        idx.start_time = (
                            log_time if idx.start_time is None else min(idx.start_time, log_time)
                        )
                        idx.end_time = (
                            log_time if idx.end_time is None else max(idx.end_time, log_time)
                        )
                elif op == OP_STATISTICS and length >= _STATS.size:
                    idx.message_count = _STATS.unpack(f.read(_STATS.size))[0]
                elif op == OP_FOOTER:
                    f.seek(pos + 9 + length)
                    idx.complete = f.read(8) == MAGIC
        idx.truncated_at = self._trunc_at
        return idx

    # ------------------------------------------------------------------ reading
    def messages(self) -> Iterator[RecordedMessage]:
        """Every recoverable message, in file order (log-time order within a chunk)."""
        self.faults = []
        self.chunks_read = 0
        self._trunc_at = None
        with open(self.path, "rb") as f:
            for pos, op, length in self._records(f, self.size):
                if op in (OP_SCHEMA, OP_CHANNEL, OP_MESSAGE, OP_METADATA):
                    yield from self._top_record(op, f.read(length), pos)
                elif op == OP_CHUNK:
                    yield from self._chunk(f.read(length), pos)
                elif op == OP_DATA_END:
                    pass  # the summary section that follows repeats schemas and channels
                elif op == OP_FOOTER:
                    f.seek(pos + 9 + length)
                    self.complete = f.read(8) == MAGIC
                    if not self.complete:
                        self.faults.append(f"{self.path}: footer not followed by the closing magic")
        if self._trunc_at is not None:
            self.faults.append(
                f"{self.path}: truncated at byte {self._trunc_at} of {self.size} "
                f"(incomplete {self._trunc_what}); everything before it was read"
            )
        elif not self.complete:
            self.faults.append(f"{self.path}: no footer (the writer did not finish the file)")

    def _top_record(self, op: int, content: bytes, pos: int) -> Iterator[RecordedMessage]:
        try:
            msg = self._parse(op, _Buf(content))
        except (_Short, UnicodeDecodeError, struct.error):
            self.faults.append(
                f"{self.path}: malformed record (opcode 0x{op:02x}) at byte {pos}; skipped"
            )
            return
        if msg is not None:
            yield msg

    def _chunk(self, content: bytes, pos: int) -> Iterator[RecordedMessage]:
        b = _Buf(content)
        try:
            _, _, size, crc = _CHUNK.unpack(b.take(_CHUNK.size))
            compression = b.string()
            data = b.take(b.u64())
            records = _decompress(compression, data, size)
        except Exception as exc:  # noqa: BLE001 - any decompressor error means a bad chunk
            self.faults.append(f"{self.path}: chunk at byte {pos} unreadable ({exc}); skipped")
            return
        if len(records) != size or (crc and zlib.crc32(records) != crc):
            self.faults.append(
                f"{self.path}: chunk at byte {pos} fails its size/CRC check; skipped"
            )
            return
        out: list[RecordedMessage] = []
        inner = _Buf(memoryview(records))
        try:
            while inner.pos < len(records):
                op, length = _REC.unpack(inner.take(9))
                msg = self._parse(op, _Buf(inner.take(length)))
                if msg is not None:
                    out.append(msg)
        except (_Short, UnicodeDecodeError, struct.error):
            self.faults.append(
                f"{self.path}: chunk at byte {pos} holds a broken record; "
                f"{len(out)} messages before it kept"
            )
        self.chunks_read += 1
        out.sort(key=lambda m: m.log_time)
        yield from out

    def _parse(self, op: int, b: _Buf) -> RecordedMessage | None:
        if op == OP_MESSAGE:
            channel_id, sequence, log_time, publish_time = _MSG.unpack(b.take(_MSG.size))
            channel = self.channels.get(channel_id)
            if channel is None:
                self.faults.append(f"{self.path}: message on unknown channel {channel_id}; skipped")
                return None
            data = bytes(b.data[b.pos :])
            return RecordedMessage(
                channel, self.schemas.get(channel.schema_id), log_time, publish_time, sequence, data
            )
        if op == OP_SCHEMA:
            sid = b.u16()
            name, encoding = b.string(), b.string()
            data = bytes(b.take(b.u32()))
            if sid:
                self.schemas[sid] = SchemaInfo(sid, name, encoding, data)
        elif op == OP_CHANNEL:
            cid, sid = b.u16(), b.u16()
            topic, encoding = b.string(), b.string()
            self.channels[cid] = ChannelInfo(cid, sid, topic, encoding, b.str_map())
        elif op == OP_METADATA:
            name = b.string()
            self.metadata[name] = b.str_map()
        return None

    def channel_table(self) -> tuple[dict[int, SchemaInfo], dict[int, ChannelInfo]]:
        """Every schema and channel of the file, before playing it.

        From the summary section when the file is complete (cheap); otherwise by reading the
        whole file once (a recovered file has no summary).
        """
        if self.index.complete:
            try:
                from mcap.reader import make_reader

                with open(self.path, "rb") as f:
                    summary = make_reader(f).get_summary()
                if summary is not None and summary.channels:
                    schemas = {
                        k: SchemaInfo(v.id, v.name, v.encoding, bytes(v.data))
                        for k, v in summary.schemas.items()
                    }
                    channels = {
                        k: ChannelInfo(
                            v.id, v.schema_id, v.topic, v.message_encoding, dict(v.metadata)
                        )
                        for k, v in summary.channels.items()
                    }
                    return schemas, channels
            except Exception:  # noqa: BLE001 - a bad summary: fall back to reading records
                pass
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


@dataclass
class RecoveryReport:
    """What ``recover`` kept; ``faults`` are the reader's one-line findings."""

    messages: int = 0
    chunks: int = 0
    complete_input: bool = False
    faults: list[str] = field(default_factory=list)


def recover(src: os.PathLike | str, dst_bag: os.PathLike | str) -> RecoveryReport:
    """Copy every recoverable message of a (possibly unfinished) mcap file into a new bag.

    The output is a complete rosbag2 mcap bag (summary, ``rosbag2`` record, ``metadata.yaml``)
    with the input's schemas, channel metadata and message bytes unchanged.
    """
    from usv_logging.mcap_bag import BagWriter, TopicInfo, WriterOptions, parse_qos_profiles

    reader = McapFile(src)
    writer = BagWriter(dst_bag, WriterOptions(fsync=False))
    report = RecoveryReport()
    try:
        for m in reader.messages():
            if not writer.has_topic(m.channel.topic):
                schema = m.schema
                writer.add_topic(
                    TopicInfo(
                        name=m.channel.topic,
                        type=schema.name if schema else "",
                        definition=schema.data.decode("utf-8", "replace") if schema else "",
                        offered_qos_profiles=tuple(
                            parse_qos_profiles(m.channel.metadata.get("offered_qos_profiles", ""))
                        ),
                        type_hash=m.channel.metadata.get("topic_type_hash", ""),
                    )
                )
            writer.write(m.channel.topic, m.data, m.log_time, m.publish_time, m.sequence)
            report.messages += 1
    finally:
        writer.close()
    report.chunks = reader.chunks_read
    report.complete_input = reader.complete
    report.faults = list(reader.faults)
    return report


def main(argv: list[str] | None = None) -> int:
    """``python -m usv_logging.mcap_reader IN.mcap OUT_BAG_DIR``: recover an unfinished file."""
    import sys

    args = sys.argv[1:] if argv is None else argv
    if len(args) != 2:
        print("usage: python -m usv_logging.mcap_reader IN.mcap OUT_BAG_DIR", file=sys.stderr)
        return 2
    try:
        report = recover(args[0], args[1])
    except (McapFormatError, FileExistsError, OSError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 1
    for fault in report.faults:
        print(f"note: {fault}", file=sys.stderr)
    print(f"recovered {report.messages} messages from {report.chunks} chunks into {args[1]}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
