"""Reading on past what a crash or a damaged disk left in an mcap file, and rebuilding a bag (pure).

The mcap library parses records, decompresses chunks and checks their CRCs; its ``StreamReader``
reads a file in order, the unfinished file of a killed recorder included, and stops at the first
fault. This module adds only the going on. It frames the top-level records itself (opcode and
length, the format's framing) and hands each one to the library, a ``StreamReader`` over that
record's bytes alone, so that:

* a record cut by the end of the file (the tail a SIGKILL or a power cut leaves) ends the walk
  with a fault naming the byte; everything before it is kept;
* a record that does not parse (a short field, a string that is not UTF-8) is lost alone: the
  walk goes on with the next record;
* a chunk that does not decompress, fails its CRC or holds a broken record (the library's
  ``breakup_chunk`` raises) is skipped and reported, and the walk goes on.

Messages of one chunk come in log-time order; chunks come in file order (the order recorders
write them). Faults are collected as one line each, naming the file. Only a file that leaves
nothing to read (no file, empty, not an mcap file) raises :class:`McapFormatError`.

``recover`` copies every message so read into a new, finished rosbag2 bag:
``mcap_recover IN.mcap OUT_BAG_DIR`` (or ``python -m usv_logging.mcap_recovery ...``).
"""

from __future__ import annotations

import io
import os
import struct
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path

from mcap.opcode import Opcode
from mcap.records import (
    Channel,
    Chunk,
    Footer,
    Header,
    McapRecord,
    Message,
    Metadata,
    Schema,
    Statistics,
)
from mcap.stream_reader import StreamReader, breakup_chunk

from usv_logging.mcap_bag import BagWriter, TopicInfo, WriterOptions, parse_qos_profiles

_RECORD_HEAD = struct.Struct("<BQ")  # opcode, content length
MAGIC = b"\x89MCAP0\r\n"
# What reading needs; the indexes (message, chunk, metadata, attachment) and attachments are
# stepped over unparsed: they repeat what the walk meets anyway.
_READ = frozenset(
    {
        Opcode.HEADER,
        Opcode.FOOTER,
        Opcode.SCHEMA,
        Opcode.CHANNEL,
        Opcode.MESSAGE,
        Opcode.CHUNK,
        Opcode.METADATA,
        Opcode.STATISTICS,
    }
)


class McapFormatError(ValueError):
    """The file cannot be read at all; the message names the file and the fault."""


def check_mcap_file(path: Path) -> int:
    """The size of an mcap file; McapFormatError when there is nothing to read at all (no file,
    a directory, an empty file, not an mcap file)."""
    try:
        size = path.stat().st_size
    except FileNotFoundError:
        raise McapFormatError(f"{path}: no such file") from None
    except OSError as exc:
        raise McapFormatError(f"{path}: cannot read: {exc.strerror}") from None
    if path.is_dir():
        raise McapFormatError(f"{path}: is a directory, not an mcap file")
    if size == 0:
        raise McapFormatError(f"{path}: empty file (0 bytes), not an mcap file")
    with open(path, "rb") as f:
        if f.read(len(MAGIC)) != MAGIC:
            raise McapFormatError(f"{path}: not an mcap file (bad magic bytes)")
    return size


class Salvage:
    """One forgiving pass over an mcap file; what it met fills in while it is iterated.

    ``faults`` (one line each), ``complete`` (footer and closing magic reached), ``truncated_at``
    (offset of the record cut by the end of the file), ``chunks`` (chunks read whole), and the
    ``header``, ``statistics``, ``schemas``, ``channels`` and ``metadata`` records met.
    """

    def __init__(self, path: os.PathLike | str, size: int | None = None) -> None:
        self.path = Path(path)
        self.size = check_mcap_file(self.path) if size is None else size
        self.faults: list[str] = []
        self.complete = False
        self.truncated_at: int | None = None
        self.chunks = 0
        self.header: Header | None = None
        self.statistics: Statistics | None = None
        self.schemas: dict[int, Schema] = {}
        self.channels: dict[int, Channel] = {}
        self.metadata: dict[str, dict[str, str]] = {}

    def messages(self) -> Iterator[tuple[Schema | None, Channel, Message]]:
        """Every readable message with its channel and schema (the library's tuple order)."""
        for record in self.records():
            if isinstance(record, Message):
                channel = self.channels.get(record.channel_id)
                if channel is None:
                    self.faults.append(
                        f"{self.path}: message on unknown channel {record.channel_id}; skipped"
                    )
                    continue
                yield self.schemas.get(channel.schema_id), channel, record

    def records(self, open_chunks: bool = True) -> Iterator[McapRecord]:
        """The file's records in order, each chunk replaced by its records when ``open_chunks``
        (else the Chunk itself, not decompressed: for a quick index)."""
        with open(self.path, "rb") as f:
            pos = f.seek(len(MAGIC))
            while pos < self.size:
                head = f.read(_RECORD_HEAD.size)
                if len(head) < _RECORD_HEAD.size:
                    self._truncated(pos, "record header")
                    return
                op, length = _RECORD_HEAD.unpack(head)
                end = pos + len(head) + length
                if end > self.size:
                    self._truncated(pos, f"record (opcode 0x{op:02x}, {length} bytes)")
                    return
                if op not in _READ:
                    pos = f.seek(end)
                    continue
                record = self._parse(op, head + f.read(length), pos)
                if isinstance(record, Chunk) and open_chunks:
                    yield from self._open(record, pos)
                elif record is not None:
                    self._note(record)
                    yield record
                if isinstance(record, Footer):
                    self.complete = f.read(len(MAGIC)) == MAGIC
                    if not self.complete:
                        self.faults.append(f"{self.path}: footer not followed by the closing magic")
                    return
                pos = end
        self.faults.append(f"{self.path}: no footer (the writer did not finish the file)")

    def _parse(self, op: int, raw: bytes, pos: int) -> McapRecord | None:
        """One record by the library, from its own bytes only (a broken one cannot spill over
        into the next); None (and a fault) when it does not parse."""
        try:
            return next(StreamReader(io.BytesIO(raw), skip_magic=True, emit_chunks=True).records)
        except Exception:  # noqa: BLE001 - any parse fault: this record is lost, not the file
            self.faults.append(
                f"{self.path}: malformed record (opcode 0x{op:02x}) at byte {pos}; skipped"
            )
            return None

    def _truncated(self, pos: int, what: str) -> None:
        self.truncated_at = pos
        self.faults.append(
            f"{self.path}: truncated at byte {pos} of {self.size} "
            f"(incomplete {what}); everything before it was read"
        )

    def _open(self, chunk: Chunk, pos: int) -> Iterator[McapRecord]:
        try:
            inner = breakup_chunk(chunk, validate_crc=True)
        except Exception as exc:  # noqa: BLE001 - any decompressor/CRC/record fault: bad chunk
            self.faults.append(f"{self.path}: chunk at byte {pos} unreadable ({exc}); skipped")
            return
        self.chunks += 1
        messages = []
        for record in inner:
            if isinstance(record, Message):
                messages.append(record)
            else:
                self._note(record)
                yield record
        messages.sort(key=lambda m: m.log_time)
        yield from messages

    def _note(self, record: McapRecord) -> None:
        if isinstance(record, Schema):
            if record.id:  # id 0: no schema
                self.schemas[record.id] = record
        elif isinstance(record, Channel):
            self.channels[record.id] = record
        elif isinstance(record, Metadata):
            self.metadata[record.name] = dict(record.metadata)
        elif isinstance(record, Header):
            self.header = record
        elif isinstance(record, Statistics):
            self.statistics = record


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
    salvage = Salvage(src)
    writer = BagWriter(dst_bag, WriterOptions(fsync=False))
    report = RecoveryReport()
    try:
        for schema, channel, m in salvage.messages():
            if not writer.has_topic(channel.topic):
                writer.add_topic(
                    TopicInfo(
                        name=channel.topic,
                        type=schema.name if schema else "",
                        definition=schema.data.decode("utf-8", "replace") if schema else "",
                        offered_qos_profiles=tuple(
                            parse_qos_profiles(channel.metadata.get("offered_qos_profiles", ""))
                        ),
                        type_hash=channel.metadata.get("topic_type_hash", ""),
                    )
                )
            writer.write(channel.topic, m.data, m.log_time, m.publish_time, m.sequence)
            report.messages += 1
    finally:
        writer.close()
    report.chunks = salvage.chunks
    report.complete_input = salvage.complete
    report.faults = list(salvage.faults)
    return report


def main(argv: list[str] | None = None) -> int:
    """``mcap_recover IN.mcap OUT_BAG_DIR``: rebuild a finished bag from an unfinished file."""
    import sys

    args = sys.argv[1:] if argv is None else argv
    if len(args) != 2:
        print("usage: mcap_recover IN.mcap OUT_BAG_DIR", file=sys.stderr)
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
