"""The bag a recorder is writing is a readable rosbag2 bag at every moment (rosbags' Reader,
the mcap library), so a SIGKILL or a crash loses only the open chunk: what arrived in the last
``flush_interval``. Pure: BagWriter without DDS, its clock stepped by hand."""

from __future__ import annotations

import pytest
import yaml
from mcap.reader import make_reader
from rosbags.highlevel import AnyReader
from rosbags.rosbag2 import Reader

from usv_logging.mcap_bag import BagWriter, TopicInfo, WriterOptions
from usv_logging.mcap_schema import MessageDefinitionSource

INTERVAL = 0.4


@pytest.fixture
def clock(monkeypatch):
    """The writer's monotonic clock, advanced by the test."""
    now = {"t": 100.0}
    monkeypatch.setattr("usv_logging.mcap_bag.time.monotonic", lambda: now["t"])
    return now


def _topic(name: str, type_name: str) -> TopicInfo:
    return TopicInfo(name, type_name, MessageDefinitionSource().full_text(type_name))


def _command(i: int) -> bytes:
    from rclpy.serialization import serialize_message

    from usv_msgs.msg import ThrusterCommand

    return serialize_message(ThrusterCommand(force=[float(i), 0.0, 0.0, 0.0]))


def _read_rosbags(bag) -> dict[str, list[float]]:
    """What ``ros2 bag`` would see: topic -> first force of each message, via rosbags."""
    with Reader(bag) as plain:  # the rosbag2 directory reader itself
        assert plain.message_count >= 0
    got: dict[str, list[float]] = {}
    with AnyReader([bag]) as r:
        for c, _, raw in r.messages():
            got.setdefault(c.topic, []).append(float(r.deserialize(raw, c.msgtype).force[0]))
    return got


def test_unfinished_bag_reads_at_every_step_and_loses_only_the_open_chunk(tmp_path, clock):
    bag = tmp_path / "run"
    writer = BagWriter(bag, WriterOptions(flush_interval=INTERVAL, fsync=False))
    # Opened: metadata.yaml and a valid (empty) file exist before any message.
    assert _read_rosbags(bag) == {}
    writer.add_topic(_topic("/thrusters/command", "usv_msgs/msg/ThrusterCommand"))
    written, on_disk_before = [], []
    for i in range(60):  # 100 Hz for 0.6 s, then a second topic appears
        clock["t"] += 0.01
        writer.write("/thrusters/command", _command(i), i * 10_000_000, i * 10_000_000)
        written.append((clock["t"], float(i)))
        if i == 30:
            writer.add_topic(_topic("/other", "usv_msgs/msg/ThrusterCommand"))
        if i >= 30:
            writer.write("/other", _command(-i), i * 10_000_000, i * 10_000_000)
        if i % 7 == 0:
            got = _read_rosbags(bag)  # "killed" here: what would survive
            on_disk = got.get("/thrusters/command", [])
            # A prefix of what was written, missing at most the last INTERVAL s of it.
            assert on_disk == [v for _, v in written[: len(on_disk)]]
            assert all(clock["t"] - t < INTERVAL + 1e-9 for t, _ in written[len(on_disk) :])
            on_disk_before.append(len(on_disk))
    assert on_disk_before == sorted(on_disk_before) and on_disk_before[-1] > 0
    # Idle: the flush timer writes the open chunk once it is INTERVAL old.
    clock["t"] += INTERVAL
    writer.maybe_flush()
    got = _read_rosbags(bag)
    assert got["/thrusters/command"] == [float(i) for i in range(60)]
    assert got["/other"] == [float(-i) for i in range(30, 60)]
    # The mcap library reads the unfinished file too (no summary: it scans).
    with open(writer.paths[0], "rb") as f:
        assert sum(1 for _ in make_reader(f).iter_messages()) == 90
    meta = writer.close()
    assert meta["message_count"] == 90
    assert (
        yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"][
            "message_count"
        ]
        == 90
    )
    assert sum(len(v) for v in _read_rosbags(bag).values()) == 90
    assert not list(bag.glob(".*tmp"))  # the atomic rewrite left no temp file


def test_split_files_are_listed_only_once_they_exist_and_read(tmp_path, clock):
    bag = tmp_path / "split"
    writer = BagWriter(bag, WriterOptions(flush_interval=INTERVAL, fsync=False, chunk_size=1024))
    writer.add_topic(_topic("/thrusters/command", "usv_msgs/msg/ThrusterCommand"))
    opts = writer.options
    opts.max_bag_size = 4096
    for i in range(400):
        clock["t"] += 0.01
        writer.write("/thrusters/command", _command(i), i * 10_000_000, i * 10_000_000)
        if i % 50 == 0:
            values = _read_rosbags(bag).get("/thrusters/command", [])
            assert values == [float(k) for k in range(len(values))]
    assert len(writer.paths) > 2
    writer.close()
    assert _read_rosbags(bag)["/thrusters/command"] == [float(i) for i in range(400)]


def test_metadata_text_is_the_safe_dumpers_whatever_the_emitter(tmp_path, clock):
    """dump_yaml may use libyaml's emitter (speed): the text stays the pure-Python one's."""
    from usv_logging.mcap_bag import dump_yaml

    bag = BagWriter(tmp_path / "bag", WriterOptions(flush_interval=0.5))
    bag.add_topic(_topic("/thrusters/command", "usv_msgs/msg/ThrusterCommand"))
    bag.write("/thrusters/command", _command(1), 1_000_000_000, 1_000_000_000)
    data = {"rosbag2_bagfile_information": bag.close()}
    data["odd"] = {"quote": 'it\'s: a "test"', "unicode": "Ümlaut – ok", "empty": "", "n": None}
    pure = yaml.dump(data, Dumper=yaml.SafeDumper, sort_keys=False, width=10_000)
    assert dump_yaml(data) == pure
    assert yaml.safe_load(dump_yaml(data)) == data


def test_metadata_counts_refresh_at_the_metadata_interval_and_new_topics_at_once(tmp_path, clock):
    """metadata.yaml is not rewritten at every flush (it cost ~5 % of a simulated stack): its
    counts lag by at most ``metadata_interval``; a new topic is listed with its first chunk."""
    bag = tmp_path / "meta"
    writer = BagWriter(
        bag, WriterOptions(flush_interval=INTERVAL, fsync=False, metadata_interval=2.0)
    )

    def listed() -> dict[str, int]:
        info = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
        return {
            t["topic_metadata"]["name"]: t["message_count"]
            for t in info["topics_with_message_count"]
        }

    writer.add_topic(_topic("/thrusters/command", "usv_msgs/msg/ThrusterCommand"))
    seen = []
    for i in range(300):  # 100 Hz for 3 s
        clock["t"] += 0.01
        writer.write("/thrusters/command", _command(i), i * 10_000_000, i * 10_000_000)
        if i == 150:
            writer.add_topic(_topic("/other", "usv_msgs/msg/ThrusterCommand"))
        if i >= 150:
            writer.write("/other", _command(-i), i * 10_000_000, i * 10_000_000)
        seen.append(listed())
    counts = [s["/thrusters/command"] for s in seen if "/thrusters/command" in s]
    assert len(set(counts)) <= 4  # a few refreshes in 3 s, not one per 0.4 s flush
    assert all(i + 1 - c <= 2.0 / 0.01 + INTERVAL / 0.01 for i, c in enumerate(counts))
    first_listed = next(i for i, s in enumerate(seen) if "/other" in s)
    assert first_listed - 150 <= INTERVAL / 0.01 + 1  # with the chunk that brought it
    # What a reader gets is every flushed message, whatever the counts say.
    assert len(_read_rosbags(bag)["/thrusters/command"]) >= 300 - INTERVAL / 0.01 - 1
    writer.close()
    assert listed() == {"/thrusters/command": 300, "/other": 150}
