"""The mcap cores without DDS: schema text, bag layout, the forgiving reader, replay timing."""

from __future__ import annotations

import threading
from pathlib import Path

import pytest
import yaml
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory
from rosbags.highlevel import AnyReader

from support.mcap_testdata import T0, evaluation_run, sensor_run, write_bag, write_bag_rosbags
from usv_logging.mcap_bag import (
    BagWriter,
    TopicInfo,
    WriterOptions,
    parse_qos_profiles,
    qos_dict,
    replay_offer,
    request_for_offers,
)
from usv_logging.mcap_player import Player, PlayOptions, parse_remaps
from usv_logging.mcap_reader import McapFile, McapFormatError, bag_files
from usv_logging.mcap_recovery import main as recover_main
from usv_logging.mcap_recovery import recover
from usv_logging.mcap_schema import (
    DELIMITER,
    DefinitionNotFoundError,
    MessageDefinitionSource,
    cdr_header_stamp_ns,
    first_field_is_header,
    msg_dependencies,
    normalize_type_name,
)

STACK_TYPES = [
    "sensor_msgs/msg/Imu",
    "sensor_msgs/msg/NavSatFix",
    "nav_msgs/msg/Odometry",
    "nav_msgs/msg/Path",
    "geometry_msgs/msg/WrenchStamped",
    "usv_msgs/msg/CoveragePlan",
    "usv_msgs/msg/ThrusterCommand",
    "usv_msgs/msg/ThrusterPwm",
    "usv_msgs/msg/FollowerStatus",
    "rosgraph_msgs/msg/Clock",
    "diagnostic_msgs/msg/DiagnosticArray",
]


@pytest.fixture(scope="module")
def defs() -> MessageDefinitionSource:
    return MessageDefinitionSource()


# ---------------------------------------------------------------------------- schema text
def test_full_text_is_rosbag2_layout(defs):
    text = defs.full_text("sensor_msgs/msg/Imu")
    parts = text.split("\n" + DELIMITER)
    assert parts[0] == defs.msg_text("sensor_msgs/msg/Imu")  # the .msg file verbatim first
    names = [p.split("\n", 1)[0] for p in parts[1:]]
    # Depth-first over sorted dependencies, each type once: Header pulls in Time after itself.
    assert names == [
        "MSG: geometry_msgs/Quaternion",
        "MSG: geometry_msgs/Vector3",
        "MSG: std_msgs/Header",
        "MSG: builtin_interfaces/Time",
    ]
    for p in parts[1:]:
        head, body = p.split("\n", 1)
        assert body == defs.msg_text(head.removeprefix("MSG: "))


@pytest.mark.parametrize("type_name", STACK_TYPES)
def test_full_text_decodes_real_cdr(defs, type_name):
    """Every stack type's text is complete: mcap-ros2 builds a decoder and reads real bytes."""
    from mcap.records import Schema
    from rclpy.serialization import serialize_message

    from usv_logging.mcap_schema import import_message_class

    msg = import_message_class(type_name)()
    text = defs.full_text(type_name)
    decode = DecoderFactory().decoder_for(
        "cdr", Schema(id=1, name=type_name, encoding="ros2msg", data=text.encode())
    )
    decoded = decode(serialize_message(msg))
    assert type(decoded).__name__.endswith(type_name.split("/")[-1])


def test_dependencies_and_names():
    assert msg_dependencies(
        "# c\nHeader header\nfloat64[] x\nPoint[<=3] p\nuint8 A = 1\n", "pkg"
    ) == [
        "pkg/Header",
        "pkg/Point",
    ]
    assert normalize_type_name("sensor_msgs/Imu") == "sensor_msgs/msg/Imu"
    with pytest.raises(ValueError, match="not a ROS message type"):
        normalize_type_name("Imu")


def test_unknown_type_is_named(defs):
    with pytest.raises(DefinitionNotFoundError, match="nonexistent_msgs/msg/Foo"):
        defs.full_text("nonexistent_msgs/msg/Foo")


def test_header_stamp_from_cdr(defs):
    from rclpy.serialization import serialize_message
    from sensor_msgs.msg import Imu

    assert first_field_is_header(defs.full_text("sensor_msgs/msg/Imu"))
    assert first_field_is_header(defs.full_text("usv_msgs/msg/FollowerStatus"))  # after constants
    assert not first_field_is_header(defs.full_text("rosgraph_msgs/msg/Clock"))
    m = Imu()
    m.header.stamp.sec, m.header.stamp.nanosec = 1234, 567_000_000
    assert cdr_header_stamp_ns(serialize_message(m)) == 1_234_567_000_000
    assert cdr_header_stamp_ns(b"\x00\x01") is None


# ---------------------------------------------------------------------------- QoS rules
def test_qos_rules():
    rel = qos_dict(reliability="reliable")
    be = qos_dict(reliability="best_effort")
    latched = qos_dict(durability="transient_local")
    assert request_for_offers([rel, rel]) == ("reliable", "volatile")
    assert request_for_offers([rel, be]) == ("best_effort", "volatile")
    assert request_for_offers([latched]) == ("reliable", "transient_local")
    assert request_for_offers([latched, rel]) == ("reliable", "volatile")
    assert replay_offer([latched]) == ("reliable", "transient_local")
    assert replay_offer([be, latched]) == ("reliable", "volatile")
    v8 = "- history: 3\n  depth: 0\n  reliability: 2\n  durability: 1\n  liveliness: 1\n"
    (p,) = parse_qos_profiles(v8)
    assert (p["reliability"], p["durability"], p["history"]) == (
        "best_effort",
        "transient_local",
        "unknown",
    )
    assert parse_qos_profiles("{not: [yaml") == []


# ---------------------------------------------------------------------------- bag layout
def test_bag_is_rosbag2_layout_and_read_by_independent_readers(tmp_path):
    events, _, _ = evaluation_run()
    bag = write_bag(tmp_path / "run", events)
    (mcap_path,) = bag_files(bag)
    meta = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert meta["version"] == 9 and meta["storage_identifier"] == "mcap"
    assert meta["relative_file_paths"] == ["run_0.mcap"]
    assert meta["message_count"] == len(events)
    with open(mcap_path, "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        assert reader.get_header().profile == "ros2"
        summary = reader.get_summary()
        assert summary.statistics.message_count == len(events)
        assert {s.encoding for s in summary.schemas.values()} == {"ros2msg"}
        for ch in summary.channels.values():
            assert ch.message_encoding == "cdr"
            assert set(ch.metadata) == {"offered_qos_profiles", "topic_type_hash"}
            assert parse_qos_profiles(ch.metadata["offered_qos_profiles"])
        assert all(ci.compression == "zstd" for ci in summary.chunk_indexes)
        (record,) = [m for m in reader.iter_metadata() if m.name == "rosbag2"]
        embedded = yaml.safe_load(record.metadata["serialized_metadata"])
        assert embedded["message_count"] == len(events) and embedded["version"] == 9
        decoded = [(c.topic, d) for _, c, _, d in reader.iter_decoded_messages()]
    assert len(decoded) == len(events)
    with AnyReader([bag]) as r:
        got = [(c.topic, r.deserialize(raw, c.msgtype)) for c, _, raw in r.messages()]
    assert len(got) == len(events)
    forces = [m.force.tolist() for t, m in got if t == "/thrusters/command"]
    assert forces and all(f == [1.0, -1.0, 1.0, -1.0] for f in forces)


def test_bag_splits_by_size_and_duration(tmp_path):
    events = sensor_run(duration=4.0)
    by_size = write_bag(tmp_path / "s", events, chunk_size=4096, max_bag_size=8_000)
    by_time = write_bag(tmp_path / "d", events, max_bag_duration=1.0)
    for bag, at_least in ((by_size, 3), (by_time, 4)):
        files = bag_files(bag)
        assert len(files) >= at_least
        meta = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
        assert meta["relative_file_paths"] == [f.name for f in files]
        assert sum(f["message_count"] for f in meta["files"]) == len(events)
        with AnyReader([bag]) as r:
            assert sum(1 for _ in r.messages()) == len(events)
    for f in bag_files(by_time):
        idx = McapFile(f).index
        assert idx.complete and idx.end_time - idx.start_time < 1e9


def test_bag_refuses_existing_directory(tmp_path):
    with pytest.raises(FileExistsError):
        BagWriter(tmp_path)


def test_open_chunk_is_flushed_after_interval(tmp_path):
    """Crash safety: after flush_interval an idle open chunk is on disk (readable unfinished)."""
    import time

    from rclpy.serialization import serialize_message
    from sensor_msgs.msg import Imu

    defs = MessageDefinitionSource()
    bag = BagWriter(tmp_path / "b", WriterOptions(flush_interval=0.05, fsync=False))
    bag.add_topic(
        TopicInfo("/imu/data", "sensor_msgs/msg/Imu", defs.full_text("sensor_msgs/msg/Imu"))
    )
    for i in range(5):
        bag.write("/imu/data", serialize_message(Imu()), i, i)
    assert list(McapFile(bag.paths[0]).messages()) == []  # still in the open chunk
    time.sleep(0.06)
    bag.maybe_flush()
    f = McapFile(bag.paths[0])
    assert len(list(f.messages())) == 5
    with open(bag.paths[0], "rb") as stream:  # a valid file already, without a summary yet
        assert make_reader(stream).get_summary() is None
    bag.close()


# ---------------------------------------------------------------------------- forgiving reader
def _written(tmp_path: Path) -> tuple[Path, int]:
    events = sensor_run(duration=2.0)
    bag = write_bag(tmp_path / "run", events, chunk_size=4096)
    return bag_files(bag)[0], len(events)


def test_truncated_file_gives_prefix_of_complete_chunks(tmp_path):
    path, total = _written(tmp_path)
    data = path.read_bytes()
    chunk_ends = []
    full = McapFile(path)
    assert len(list(full.messages())) == total and full.complete and not full.faults
    # Every cut: never raises, yields whole chunks only, in order, and names the fault.
    counts = []
    for cut in range(9, len(data), 97):
        p = tmp_path / f"cut{cut}.mcap"
        p.write_bytes(data[:cut])
        f = McapFile(p)
        msgs = list(f.messages())
        counts.append(len(msgs))
        stamps = [m.log_time for m in msgs]
        assert stamps == sorted(stamps)
        assert not f.complete
        assert any(str(p) in fault for fault in f.faults)
        chunk_ends.append((cut, len(msgs)))
    assert counts == sorted(counts)  # more bytes never give fewer messages
    assert counts[-1] >= total - 200  # all but at most the last chunk's messages
    assert counts[0] == 0


def test_corrupt_chunk_is_skipped_rest_kept(tmp_path):
    path, total = _written(tmp_path)
    data = bytearray(path.read_bytes())
    # Flip bytes in the middle of the compressed data of the second chunk.
    offsets = []
    pos = 8
    while pos < len(data):
        op, length = data[pos], int.from_bytes(data[pos + 1 : pos + 9], "little")
        if op == 0x06:
            offsets.append((pos, length))
        if op == 0x0F:
            break
        pos += 9 + length
    chunk_pos, length = offsets[1]
    for k in range(chunk_pos + 60, chunk_pos + 70):
        data[k] ^= 0xFF
    bad = tmp_path / "bad.mcap"
    bad.write_bytes(bytes(data))
    f = McapFile(bad)
    msgs = list(f.messages())
    assert 0 < len(msgs) < total
    assert any("chunk at byte" in x and str(bad) in x for x in f.faults)
    assert f.complete  # the rest of the file, including the footer, was still read


@pytest.mark.parametrize(
    ("content", "fault"),
    [(b"", "empty file"), (b"PK\x03\x04 not mcap", "bad magic"), (None, "no such file")],
)
def test_unreadable_files_name_file_and_fault(tmp_path, content, fault):
    p = tmp_path / "x.mcap"
    if content is not None:
        p.write_bytes(content)
    with pytest.raises(McapFormatError, match=fault) as err:
        McapFile(p)
    assert str(p) in str(err.value)


def test_empty_bag_directory_is_an_error(tmp_path):
    with pytest.raises(McapFormatError, match="no .mcap file"):
        bag_files(tmp_path)


def test_recover_makes_a_complete_bag(tmp_path):
    path, total = _written(tmp_path)
    data = path.read_bytes()
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(data[: len(data) * 2 // 3])
    expected = len(list(McapFile(cut).messages()))
    report = recover(cut, tmp_path / "fixed")
    assert report.messages == expected > 0 and not report.complete_input
    with AnyReader([tmp_path / "fixed"]) as r:
        assert sum(1 for _ in r.messages()) == expected


def _top_level_records(data: bytes) -> list[tuple[int, int, int]]:
    """(offset, opcode, content length) of each record up to the footer."""
    out, pos = [], 8
    while pos < len(data):
        op, length = data[pos], int.from_bytes(data[pos + 1 : pos + 9], "little")
        out.append((pos, op, length))
        if op == 0x02:
            break
        pos += 9 + length
    return out


def test_broken_record_is_lost_alone(tmp_path):
    """A record that does not parse (here a channel whose topic is not UTF-8) costs only itself
    and what needs it; the library's StreamReader stops there, this reader goes on."""
    from mcap.stream_reader import StreamReader
    from mcap.writer import Writer

    path = tmp_path / "flat.mcap"
    with open(path, "wb") as f:
        w = Writer(f, use_chunking=False)
        w.start(profile="ros2", library="test")
        sid = w.register_schema("std_msgs/msg/Empty", "ros2msg", b"")
        first = w.register_channel("/first", "cdr", sid)
        second = w.register_channel("/second", "cdr", sid)
        for i in range(20):
            w.add_message(first if i % 2 else second, 1000 + i, b"\x00\x01\x00\x00", 1000 + i)
        w.finish()
    data = bytearray(path.read_bytes())
    pos = next(p for p, op, _ in _top_level_records(bytes(data)) if op == 0x04)  # 1st channel
    data[pos + 9 + 2 + 2 + 4] = 0xFF  # first byte of the topic string
    bad = tmp_path / "bad.mcap"
    bad.write_bytes(bytes(data))
    with open(bad, "rb") as fh, pytest.raises(UnicodeDecodeError):
        list(StreamReader(fh).records)
    f = McapFile(bad)
    msgs = list(f.messages())
    assert [m.channel.topic for m in msgs] == ["/second"] * 10 and f.complete
    assert any(f"malformed record (opcode 0x04) at byte {pos}" in x for x in f.faults)
    assert sum("unknown channel" in x for x in f.faults) == 10


def test_mcap_recover_command(tmp_path, capsys):
    path, _ = _written(tmp_path)
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(path.read_bytes()[:5000])
    assert recover_main([str(cut), str(tmp_path / "fixed")]) == 0
    out = capsys.readouterr()
    assert "recovered" in out.out and "truncated at byte" in out.err
    assert recover_main([str(cut), str(tmp_path / "fixed")]) == 1  # exists: refused, not replaced
    assert recover_main([str(tmp_path / "missing.mcap"), str(tmp_path / "x")]) == 1
    assert "no such file" in capsys.readouterr().err
    assert recover_main([]) == 2


def test_rosbags_written_bag_is_read(tmp_path):
    events = sensor_run(duration=1.0)
    bag = write_bag_rosbags(tmp_path / "rb", events)
    f = McapFile(bag_files(bag)[0])
    msgs = list(f.messages())
    assert len(msgs) == len(events) and f.complete and not f.faults
    assert {m.schema.name for m in msgs} == {"sensor_msgs/msg/Imu", "sensor_msgs/msg/NavSatFix"}


# ---------------------------------------------------------------------------- replay timing
class FakeTime:
    """A monotonic clock that jumps to each deadline: timing logic without sleeping."""

    def __init__(self) -> None:
        self.now = 5_000_000_000

    def now_ns(self) -> int:
        return self.now

    def sleep_until(self, deadline: int, stop: threading.Event) -> bool:
        self.now = max(self.now, deadline)
        return not stop.is_set()


class RecordingSink:
    def __init__(self, clock: FakeTime) -> None:
        self.clock_ = clock
        self.published: list[tuple[int, str, int]] = []
        self.ticks: list[tuple[int, int]] = []
        self.lines: list[str] = []

    def publish(self, topic, message) -> bool:
        self.published.append((self.clock_.now, topic, message.log_time))
        return True

    def clock(self, log_time_ns: int) -> None:
        self.ticks.append((self.clock_.now, log_time_ns))

    def report(self, line: str) -> None:
        self.lines.append(line)


def _play(bag: Path, **opts) -> tuple[RecordingSink, Player]:
    clock = FakeTime()
    sink = RecordingSink(clock)
    files = [McapFile(p) for p in bag_files(bag)]
    player = Player(files, PlayOptions(**opts), sink, clock.now_ns, clock.sleep_until)
    player.run()
    return sink, player


@pytest.fixture(scope="module")
def run_bag(tmp_path_factory) -> Path:
    events, _, _ = evaluation_run()
    return write_bag(tmp_path_factory.mktemp("play") / "run", events)


@pytest.mark.parametrize("rate", [1.0, 4.0, 0.5])
def test_schedule_keeps_log_spacing_scaled_by_rate(run_bag, rate):
    sink, player = _play(run_bag, rate=rate, clock_rate_hz=10.0, progress_period=5.0)
    wall0, _, log0 = sink.published[0]
    for wall, _, log in sink.published:
        assert wall - wall0 == pytest.approx((log - log0) / rate, abs=2)
    # /clock: ticks every 0.1 s of wall time carrying the matching log time.
    for wall, log in sink.ticks[1:]:
        assert log - player.play_start == pytest.approx((wall - sink.ticks[0][0]) * rate, abs=2)
    duration = (player.bag_end - player.bag_start) / 1e9 / rate
    assert len(sink.ticks) == pytest.approx(duration * 10, abs=2)
    assert any("%" in line for line in sink.lines)
    assert player.stats.timing_err_ms_median == 0.0


def test_offset_selection_remap_and_latched(run_bag):
    sink, player = _play(
        run_bag,
        start_offset=10.0,
        topics=["sim/ground_truth", "/coverage/plan"],
        remap=parse_remaps(["sim/ground_truth:=/truth"]),
        clock_rate_hz=0.0,
        progress_period=0.0,
    )
    topics_seen = {t for _, t, _ in sink.published}
    assert topics_seen == {"/truth", "/coverage/plan"}
    # The latched plan (recorded at the start, before the offset) still comes first.
    assert sink.published[0][1] == "/coverage/plan"
    start = int((T0 + 10.0) * 1e9)
    assert all(log >= start for _, t, log in sink.published if t == "/truth")
    assert sink.ticks == []


def test_loop_plays_again_until_stopped(run_bag):
    clock = FakeTime()
    stop = threading.Event()

    class StopAfterTwo(RecordingSink):
        def report(self, line):
            super().report(line)
            if line.startswith("loop: pass 2"):
                stop.set()

    sink = StopAfterTwo(clock)
    player = Player(
        [McapFile(p) for p in bag_files(run_bag)],
        PlayOptions(loop=True, clock_rate_hz=0.0, progress_period=0.0),
        sink,
        clock.now_ns,
        clock.sleep_until,
    )
    stats = player.run(stop)
    n = sum(1 for _ in McapFile(bag_files(run_bag)[0]).messages())
    assert stats.passes == 2 and stats.published == 2 * n


def test_offset_past_end_reports(run_bag):
    sink, player = _play(run_bag, start_offset=1e6)
    assert player.stats.published == 0 and "past the end" in sink.lines[0]


def test_bad_options_and_remaps():
    with pytest.raises(ValueError, match="rate"):
        PlayOptions(rate=0.0)
    with pytest.raises(ValueError, match="start_offset"):
        PlayOptions(start_offset=-1.0)
    with pytest.raises(ValueError, match="from:=to"):
        parse_remaps(["nonsense"])


def test_unchunked_and_lz4_files_are_read(tmp_path):
    """rosbag2's 'fastwrite' preset writes no chunks; others use lz4: both read the same."""
    from mcap.writer import CompressionType, Writer
    from rclpy.serialization import serialize_message
    from sensor_msgs.msg import Imu

    defs = MessageDefinitionSource()
    text = defs.full_text("sensor_msgs/msg/Imu").encode()
    for name, kwargs in (
        ("flat", {"use_chunking": False}),
        ("lz4", {"compression": CompressionType.LZ4, "chunk_size": 2048}),
    ):
        path = tmp_path / f"{name}.mcap"
        with open(path, "wb") as f:
            w = Writer(f, **kwargs)
            w.start(profile="ros2", library="test")
            sid = w.register_schema("sensor_msgs/msg/Imu", "ros2msg", text)
            cid = w.register_channel("/imu/data", "cdr", sid, {"offered_qos_profiles": ""})
            for i in range(50):
                m = Imu()
                m.angular_velocity.z = float(i)
                w.add_message(cid, 1000 + i, serialize_message(m), 1000 + i)
            w.finish()
        f = McapFile(path)
        msgs = list(f.messages())
        assert len(msgs) == 50 and f.complete and not f.faults, (name, f.faults)
        assert [m.log_time for m in msgs] == list(range(1000, 1050))
        assert msgs[0].schema.name == "sensor_msgs/msg/Imu"


def test_schedule_starts_after_the_skipped_part(run_bag):
    """Reading up to a start offset takes time: the schedule starts at the first message played,
    so nothing is late for it (here the fake clock runs 1 ms per message read)."""
    clock = FakeTime()
    sink = RecordingSink(clock)

    class SlowFile:
        def __init__(self, f):
            self._f = f
            self.index, self.faults = f.index, f.faults

        def messages(self):
            for m in self._f.messages():
                clock.now += 1_000_000
                yield m

    files = [SlowFile(McapFile(p)) for p in bag_files(run_bag)]
    player = Player(
        files,
        PlayOptions(start_offset=60.0, clock_rate_hz=0.0, progress_period=0.0),
        sink,
        clock.now_ns,
        clock.sleep_until,
    )
    stats = player.run()
    assert stats.published > 100
    # A few ms (1 per message read, messages sharing a stamp add up) is all the lateness left,
    # not the seconds spent reading the skipped minute.
    assert max(stats.lateness_ns) <= 5_000_000, max(stats.lateness_ns)
