"""mcap_replay over real DDS: timing, selection, remapping, /clock, latched topics, bad files."""

from __future__ import annotations

import time

import pytest
from mcap.writer import Writer

from support.mcap_testdata import T0, evaluation_run, write_bag
from usv_common.ros import qos
from usv_logging.mcap_bag import BagWriter, TopicInfo, WriterOptions

pytestmark = pytest.mark.ros


def _no_traceback(out: str) -> None:
    assert "Traceback" not in out, out[-3000:]


def test_replay_offset_rate_remap_clock_and_latched(tmp_path, node_process, ros_node):
    from nav_msgs.msg import Odometry
    from rosgraph_msgs.msg import Clock

    from usv_msgs.msg import CoveragePlan

    events, _, _ = evaluation_run()
    bag = write_bag(tmp_path / "run", events)
    got, ticks, plans = [], [], []
    ros_node.create_subscription(
        Odometry, "/truth", lambda m: got.append((time.monotonic(), m)), qos.COMMAND
    )
    ros_node.create_subscription(Clock, "/clock", lambda m: ticks.append(m.clock), 10)
    ros_node.create_subscription(CoveragePlan, "coverage/plan", plans.append, qos.LATCHED)
    proc = node_process(
        "usv_logging",
        "mcap_replay",
        params={
            "bag": str(bag),
            "rate": 2.0,
            "start_offset": 88.0,
            "topics": ["sim/ground_truth", "coverage/plan"],
            "remap": ["sim/ground_truth:=/truth"],
            "wait_for_subscribers": 2,
        },
    )
    assert ros_node.spin_until(lambda: not proc.alive(), timeout=15.0), proc.output()
    ros_node.spin_until(lambda: False, timeout=0.3)
    out = proc.output()
    assert proc.stop() == 0, out
    _no_traceback(out)
    assert "replay done" in out and "%" in out
    # Selection and remapping: ground truth arrives on /truth, odometry was not played.
    assert ros_node.count_publishers("odometry/filtered") == 0
    stamps = [m.header.stamp.sec + m.header.stamp.nanosec * 1e-9 for _, m in got]
    assert len(got) == 81, (out, stamps)  # 4 s of 20 Hz ground truth after the offset (88 .. 92 s)
    assert min(stamps) >= T0 + 88.0 - 1e-6
    # Rate 2 keeps the log order (its wall-clock timing is a figure of scripts/bench_mcap.py).
    walls = [w for w, _ in got]
    assert walls == sorted(walls) and stamps == sorted(stamps)
    # /clock runs on the log time, from the offset on.
    clock_s = [c.sec + c.nanosec * 1e-9 for c in ticks]
    assert clock_s[0] == pytest.approx(T0 + 88.0, abs=0.05)
    assert clock_s == sorted(clock_s) and clock_s[-1] >= T0 + 91.9
    # The latched plan, recorded before the offset, is still delivered.
    assert plans and plans[0].mission_name == "01_convex_rect"


def _bag_with_unplayable_topics(path):
    """A bag with a good topic, one of an unknown type and one channel without a schema."""
    from rclpy.serialization import serialize_message

    from usv_logging.mcap_schema import MessageDefinitionSource
    from usv_msgs.msg import ThrusterCommand

    defs = MessageDefinitionSource()
    bag = BagWriter(path, WriterOptions(fsync=False))
    bag.add_topic(
        TopicInfo(
            "/thrusters/command",
            "usv_msgs/msg/ThrusterCommand",
            defs.full_text("usv_msgs/msg/ThrusterCommand"),
        )
    )
    bag.add_topic(TopicInfo("/alien", "nonexistent_msgs/msg/Foo", "int32 x\n"))
    cmd = ThrusterCommand(force=[1.0, 2.0, 3.0, 4.0])
    for i in range(20):
        t = int((T0 + 0.05 * i) * 1e9)
        bag.write("/thrusters/command", serialize_message(cmd), t, t)
        bag.write("/alien", b"\x00\x01\x00\x00\x07\x00\x00\x00", t, t)
    bag.close()
    return path


def test_replay_skips_unknown_types_and_plays_the_rest(tmp_path, node_process, ros_node):
    from usv_msgs.msg import ThrusterCommand

    bag = _bag_with_unplayable_topics(tmp_path / "mixed")
    # A second file: a channel with no schema at all, written with the bare mcap writer.
    with open(tmp_path / "noschema.mcap", "wb") as f:
        w = Writer(f)
        w.start(profile="ros2", library="test")
        ch = w.register_channel("/thrusters/command", "cdr", 0)
        w.add_message(ch, int(T0 * 1e9), b"\x00\x01\x00\x00", int(T0 * 1e9))
        w.finish()
    got = []
    ros_node.create_subscription(ThrusterCommand, "thrusters/command", got.append, qos.COMMAND)
    proc = node_process(
        "usv_logging",
        "mcap_replay",
        params={"bag": str(bag), "wait_for_subscribers": 1, "rate": 4.0},
    )
    assert ros_node.spin_until(lambda: not proc.alive(), timeout=15.0), proc.output()
    ros_node.spin_until(lambda: len(got) >= 20, timeout=1.0)
    out = proc.output()
    assert proc.stop() == 0, out
    _no_traceback(out)
    assert "topic /alien: type nonexistent_msgs/msg/Foo is unknown here" in out
    assert "20 skipped" in out
    assert len(got) == 20 and list(got[0].force) == [1.0, 2.0, 3.0, 4.0]
    proc2 = node_process(
        "usv_logging", "mcap_replay", params={"bag": str(tmp_path / "noschema.mcap"), "delay": 0.0}
    )
    proc2.proc.wait(15)
    out2 = proc2.output()
    assert proc2.stop() == 0, out2
    assert "topic /thrusters/command: has no schema in the file" in out2
    _no_traceback(out2)


BAD_FILES = [
    (b"", "empty file (0 bytes)"),
    (b"\x89MCAP0\r\n", "holds no messages"),
    (b"not an mcap file at all", "not an mcap file (bad magic bytes)"),
    (None, "no such file or bag directory"),
]


def test_replay_unreadable_files_are_one_line_exit_2(tmp_path, node_process):
    procs = []
    for k, (content, fault) in enumerate(BAD_FILES):  # all at once: startup dominates
        p = tmp_path / f"bad{k}.mcap"
        if content is not None:
            p.write_bytes(content)
        procs.append((p, fault, node_process("usv_logging", "mcap_replay", params={"bag": str(p)})))
    for p, fault, proc in procs:
        proc.proc.wait(30)
        out = proc.output()
        assert proc.stop() == 2, out
        assert fault in out and str(p) in out
        lines = [line for line in out.splitlines() if line.strip()]
        assert len(lines) == 1, out  # one line, no traceback
        _no_traceback(out)


def test_replay_truncated_file_plays_what_is_recoverable(tmp_path, node_process, ros_node):
    from nav_msgs.msg import Odometry

    events, _, _ = evaluation_run()
    events = [e for e in events if e[0] < T0 + 3.0]
    bag = write_bag(tmp_path / "run", events, chunk_size=4096)
    path = next(bag.glob("*.mcap"))
    data = path.read_bytes()
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(data[: len(data) // 4])  # inside the data section (the summary is big)
    got = []
    ros_node.create_subscription(Odometry, "sim/ground_truth", got.append, qos.COMMAND)
    proc = node_process(
        "usv_logging",
        "mcap_replay",
        params={"bag": str(cut), "wait_for_subscribers": 1, "rate": 4.0},
    )
    assert ros_node.spin_until(lambda: not proc.alive(), timeout=15.0), proc.output()
    ros_node.spin_until(lambda: False, timeout=0.3)  # callbacks of the last messages
    out = proc.output()
    assert proc.stop() == 0, out
    _no_traceback(out)
    assert "not a finished file" in out and "truncated at byte" in out
    assert 0 < len(got) < sum(1 for e in events if e[1] == "sim/ground_truth"), out
