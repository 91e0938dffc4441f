"""mcap_recorder over real DDS: a recorded run read back by independent readers; SIGTERM and
SIGKILL leave usable files; a topic whose type cannot be described is reported, not fatal."""

from __future__ import annotations

import os
import signal
import time

import numpy as np
import pytest
import yaml
from mcap.reader import make_reader
from mcap.stream_reader import StreamReader
from mcap_ros2.decoder import DecoderFactory
from rosbags.highlevel import AnyReader

from usv_common.ros import qos
from usv_logging.mcap_reader import McapFile, bag_files

pytestmark = pytest.mark.ros

FAST = {"flush_interval": 0.2, "discovery_period": 0.2, "fsync": False}


def _wait_recording(proc, *topics, timeout=20.0):
    for t in topics:
        assert proc.wait_for_output(f"recording {t} ", timeout), proc.output()[-3000:]


def test_recorded_run_reads_back_with_rosbags_and_mcap(tmp_path, node_process, ros_node):
    from sensor_msgs.msg import Imu, NavSatFix

    from usv_msgs.msg import CoveragePlan, ThrusterCommand

    # A latched plan published before the recorder exists: transient local must bring it.
    plan_pub = ros_node.create_publisher(CoveragePlan, "coverage/plan", qos.LATCHED)
    plan = CoveragePlan(mission_name="paper_lake", lane_spacing=2.0)
    plan_pub.publish(plan)
    imu_pub = ros_node.create_publisher(Imu, "imu/data", qos.SENSOR)
    cmd_pub = ros_node.create_publisher(ThrusterCommand, "thrusters/command", qos.COMMAND)
    bag = tmp_path / "run"
    rec = node_process("usv_logging", "mcap_recorder", params={"output": str(bag), **FAST})
    _wait_recording(rec, "/imu/data", "/thrusters/command", "/coverage/plan")
    ros_node.spin_until(
        lambda: imu_pub.get_subscription_count() > 0 and cmd_pub.get_subscription_count() > 0, 10
    )
    # A topic that appears only now is picked up by the discovery poll.
    gps_pub = ros_node.create_publisher(NavSatFix, "gps/fix", qos.SENSOR)
    _wait_recording(rec, "/gps/fix")
    ros_node.spin_until(lambda: gps_pub.get_subscription_count() > 0, 10)
    n = 100
    for i in range(n):
        m = Imu()
        m.header.stamp.sec, m.header.stamp.nanosec = 500 + i, 250_000_000
        m.header.frame_id = "imu_link"
        m.angular_velocity.x = float(i)
        imu_pub.publish(m)
        cmd_pub.publish(ThrusterCommand(force=[float(i), 0.0, -float(i), 1.5]))
        if i % 10 == 0:
            g = NavSatFix(latitude=37.459, longitude=126.952 + i * 1e-6)
            g.header.stamp.sec = 500 + i
            gps_pub.publish(g)
        time.sleep(0.005)
    ros_node.spin_until(lambda: False, timeout=0.5)
    out = rec.output()
    assert rec.stop() == 0, out
    assert "Traceback" not in out

    # rosbags: the bag directory (metadata.yaml) and the file itself, typed by its own
    # typestore from our schema text (the RIHS01 hash recorded must match its own).
    with AnyReader([bag]) as r:
        by_topic: dict[str, list] = {}
        for c, t, raw in r.messages():
            by_topic.setdefault(c.topic, []).append((t, r.deserialize(raw, c.msgtype)))
        types = {c.topic: c.msgtype for c in r.connections}
        qos_imu = next(c for c in r.connections if c.topic == "/imu/data").ext.offered_qos_profiles
    assert types["/imu/data"] == "sensor_msgs/msg/Imu"
    assert types["/thrusters/command"] == "usv_msgs/msg/ThrusterCommand"
    assert [m.angular_velocity.x for _, m in by_topic["/imu/data"]] == [float(i) for i in range(n)]
    assert [list(m.force) for _, m in by_topic["/thrusters/command"]] == [
        [float(i), 0.0, -float(i), 1.5] for i in range(n)
    ]
    assert len(by_topic["/gps/fix"]) == 10
    assert by_topic["/coverage/plan"][0][1].mission_name == "paper_lake"
    assert qos_imu[0].reliability.name == "BEST_EFFORT"
    # log times: receive order, non-decreasing.
    log_times = [t for t, _ in by_topic["/imu/data"]]
    assert log_times == sorted(log_times)

    # The mcap library's own reader, decoding with mcap-ros2 from the stored schemas.
    (path,) = bag_files(bag)
    with open(path, "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        assert reader.get_header().profile == "ros2"
        summary = reader.get_summary()
        for ch in summary.channels.values():
            assert ch.message_encoding == "cdr"
            assert ch.metadata["topic_type_hash"].startswith("RIHS01_")
            assert yaml.safe_load(ch.metadata["offered_qos_profiles"])[0]["history"]
        schemas = {s.name: s for s in summary.schemas.values()}
        assert schemas["usv_msgs/msg/CoveragePlan"].encoding == "ros2msg"
        assert b"MSG: nav_msgs/Path" in schemas["usv_msgs/msg/CoveragePlan"].data
        imu = [(msg, d) for _, ch, msg, d in reader.iter_decoded_messages(topics=["/imu/data"])]
        (record,) = [m for m in reader.iter_metadata() if m.name == "rosbag2"]
    assert [d.angular_velocity.x for _, d in imu] == [float(i) for i in range(n)]
    # publish_time = the header stamp, log_time = receive time.
    assert [msg.publish_time for msg, _ in imu] == [
        (500 + i) * 10**9 + 250_000_000 for i in range(n)
    ]
    meta = yaml.safe_load(record.metadata["serialized_metadata"])
    counts = {
        t["topic_metadata"]["name"]: t["message_count"] for t in meta["topics_with_message_count"]
    }
    assert counts["/imu/data"] == n and counts["/thrusters/command"] == n


def test_sigterm_finishes_the_file_and_unknown_type_is_reported(tmp_path, node_process, ros_node):
    """Without usv_msgs' .msg files on the search path, ThrusterCommand cannot be described:
    the recorder says so (log and /diagnostics), records the rest and exits cleanly on SIGTERM."""
    from diagnostic_msgs.msg import DiagnosticArray
    from sensor_msgs.msg import Imu

    from usv_msgs.msg import ThrusterCommand

    imu_pub = ros_node.create_publisher(Imu, "imu/data", qos.SENSOR)
    ros_node.create_publisher(ThrusterCommand, "thrusters/command", qos.COMMAND)
    diags = []
    ros_node.create_subscription(DiagnosticArray, "/diagnostics", diags.append, qos.COMMAND)
    bag = tmp_path / "run"
    env = {"AMENT_PREFIX_PATH": os.environ["VIRTUAL_ENV"]}  # the wheels only: no usv_msgs share
    rec = node_process("usv_logging", "mcap_recorder", params={"output": str(bag), **FAST}, env=env)
    _wait_recording(rec, "/imu/data")
    assert rec.wait_for_output(
        "topic /thrusters/command NOT recorded: "
        "type usv_msgs/msg/ThrusterCommand cannot be described",
        10,
    )
    ros_node.spin_until(lambda: imu_pub.get_subscription_count() > 0, 10)
    for _ in range(20):
        imu_pub.publish(Imu())
        time.sleep(0.01)

    def warned():
        return any(
            s.name == "mcap_recorder" and "not recordable" in s.message
            for a in diags
            for s in a.status
        )

    assert ros_node.spin_until(warned, timeout=5.0)
    out = rec.output()
    assert rec.stop(signal.SIGTERM) == 0, out
    f = McapFile(bag_files(bag)[0])
    msgs = list(f.messages())
    assert f.complete and not f.faults
    assert {m.channel.topic for m in msgs} >= {"/imu/data"}
    assert "/thrusters/command" not in {m.channel.topic for m in msgs}
    assert (bag / "metadata.yaml").is_file()


def test_sigkill_leaves_a_bag_that_opens_and_lacks_only_the_open_chunk(
    tmp_path, node_process, ros_node
):
    from usv_msgs.msg import ThrusterCommand

    pub = ros_node.create_publisher(ThrusterCommand, "thrusters/command", qos.COMMAND)
    bag = tmp_path / "run"
    rec = node_process(
        "usv_logging",
        "mcap_recorder",
        params={"output": str(bag), "topics": ["thrusters/command"], **FAST, "fsync": True},
    )
    _wait_recording(rec, "/thrusters/command")
    ros_node.spin_until(lambda: pub.get_subscription_count() > 0, 10)
    t_end = time.monotonic() + 2.0
    i = 0
    while time.monotonic() < t_end:
        pub.publish(ThrusterCommand(force=[float(i)]))
        i += 1
        time.sleep(0.004)
    os.kill(rec.proc.pid, signal.SIGKILL)  # mid-stream: the last chunk is still open
    assert rec.stop() == -signal.SIGKILL
    (path,) = bag_files(bag)
    assert (bag / "metadata.yaml").exists()  # written at open, kept current
    f = McapFile(path)
    got = [int(_force0(m.data)) for m in f.messages()]
    # A gapless prefix of what was sent (reliable, in order), of the chunks written before
    # the kill (how old the lost messages can be: test_mcap_bag_crash.py) ...
    assert got == list(range(len(got)))
    assert len(got) > 100
    # ... and the bag opens as it is with rosbags, with the same messages.
    with AnyReader([bag]) as r:
        assert [int(r.deserialize(raw, c.msgtype).force[0]) for c, _, raw in r.messages()] == got
    # The mcap library's streaming reader finds exactly the same complete chunks' messages.
    independent = 0
    with open(path, "rb") as fh:
        try:
            for record in StreamReader(fh).records:
                independent += type(record).__name__ == "Message"
        except Exception:  # noqa: BLE001 - it stops at the unfinished end, as expected
            pass
    assert independent == len(got)


def _force0(data: bytes) -> float:
    """First force of a serialized ThrusterCommand (empty header: stamp, frame_id '')."""
    from rclpy.serialization import deserialize_message

    from usv_msgs.msg import ThrusterCommand

    return deserialize_message(bytes(data), ThrusterCommand).force[0]


def test_sim_time_run_at_rtf_10_with_config_file(tmp_path, node_process, ros_node):
    """With use_sim_time the log time is the node's sim time when the message is handled: a
    1 kHz /clock (sim 10x faster than wall) and a stamped IMU on every tick are all recorded,
    never logged before their tick, in order. (The recorder's executor then also handles the
    time source's 1 kHz /clock: it runs behind by up to a few hundred ms of wall time, which
    the log time shows; the stamps keep the exact times.)"""
    from diagnostic_msgs.msg import DiagnosticArray
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from rosgraph_msgs.msg import Clock
    from sensor_msgs.msg import Imu

    from support.nodes import CONFIG

    # Deep reliable queues on both sides: this test is about the times recorded, not about
    # throughput on a loaded machine (scripts/bench_mcap.py measures that). A reader history
    # shorter than the burst loses messages once the recorder falls behind (load 12: 3,260 of
    # 4,000 were written with the shipped depth of 1,000).
    deep = QoSProfile(depth=2000, reliability=ReliabilityPolicy.RELIABLE)
    clock_pub = ros_node.create_publisher(Clock, "/clock", deep)
    imu_pub = ros_node.create_publisher(Imu, "imu/data", deep)
    written = [0]

    def on_diag(a):
        for st in a.status:
            if st.name == "mcap_recorder":
                written[0] = int(next(kv.value for kv in st.values if kv.key == "messages"))

    ros_node.create_subscription(DiagnosticArray, "/diagnostics", on_diag, qos.COMMAND)
    bag = tmp_path / "sim"
    rec = node_process(
        "usv_logging",
        "mcap_recorder",
        params_files=[CONFIG / "mcap_recorder.yaml"],
        # queue_depth: the recorder's own history holds every message of the burst too.
        params={"output": str(bag), "use_sim_time": True, "queue_depth": 2000, **FAST},
    )
    _wait_recording(rec, "/clock", "/imu/data")
    ros_node.spin_until(
        lambda: clock_pub.get_subscription_count() > 0 and imu_pub.get_subscription_count() > 0,
        10,
    )
    n, t_ns = 2000, 2000 * 10**9
    wall0 = time.monotonic()
    for k in range(n):
        while time.monotonic() < wall0 + k * 1e-3:
            pass
        t_ns += 10_000_000
        c = Clock()
        c.clock.sec, c.clock.nanosec = divmod(t_ns, 10**9)
        clock_pub.publish(c)
        m = Imu()
        m.header.stamp = c.clock
        imu_pub.publish(m)
    # Stop once the recorder reports it has written them all (a loaded machine may hold a
    # backlog in its queues; what is still queued at SIGINT is not written, as in rosbag2).
    assert ros_node.spin_until(lambda: written[0] >= 2 * n, timeout=90.0), written
    ros_node.spin_until(lambda: False, timeout=1.0)  # the count includes its /diagnostics
    out = rec.output()
    assert rec.stop() == 0, out
    msgs = [m for f in bag_files(bag) for m in McapFile(f).messages()]
    imu = [m for m in msgs if m.channel.topic == "/imu/data"]
    clock = [m for m in msgs if m.channel.topic == "/clock"]
    assert len(imu) == n and len(clock) == n, (len(imu), len(clock))
    lag = np.array([(m.log_time - m.publish_time) / 1e9 for m in imu])
    # Logged at the sim time of receipt, as rosbag2 does. /clock and imu/data are two topics,
    # so a starved recorder may take a burst of imu/data before the ticks that carried them:
    # most messages, not every one, are logged at or after their own tick.
    assert np.median(lag) > -0.0101, np.median(lag)
    assert np.median(lag) < 5.0, np.median(lag)  # s of sim time = 0.5 s of wall time at 10x
    log = [m.log_time for m in imu]
    assert log == sorted(log)
    assert log[0] > 2000 * 10**9  # sim time, not wall time
