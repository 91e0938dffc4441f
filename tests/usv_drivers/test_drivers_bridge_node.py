"""teensy_bridge against the Teensy stand-in over a pseudo-terminal, both as their own processes."""

from __future__ import annotations

import signal
import time

import pytest
from diagnostic_msgs.msg import DiagnosticArray
from drivers_support import CONFIG, bridge_mapper, read_records
from rclpy.duration import Duration
from std_msgs.msg import Bool
from std_srvs.srv import SetBool

from usv_common import topics
from usv_common.ros.qos import COMMAND
from usv_msgs.msg import ThrusterCommand, ThrusterPwm

pytestmark = pytest.mark.ros

NEUTRAL = [1500, 1500, 1500, 1500]


class Harness:
    """The test's ROS side: command publisher, pwm and diagnostics subscribers."""

    def __init__(self, ros_node) -> None:
        self.node = ros_node
        self.cmd = ros_node.create_publisher(ThrusterCommand, topics.THRUSTER_COMMAND, COMMAND)
        self.stop = ros_node.create_publisher(Bool, topics.STOP, COMMAND)
        self.pwm: list[ThrusterPwm] = []
        self.diag: list[tuple[float, dict]] = []
        ros_node.create_subscription(ThrusterPwm, topics.THRUSTER_PWM, self.pwm.append, COMMAND)
        ros_node.create_subscription(DiagnosticArray, topics.DIAGNOSTICS, self._on_diag, COMMAND)

    def _on_diag(self, msg: DiagnosticArray) -> None:
        for s in msg.status:
            if s.name.startswith("teensy_bridge"):
                self.diag.append(
                    (
                        time.monotonic(),
                        {
                            "name": s.name,
                            "level": s.level[0],
                            "message": s.message,
                            **{kv.key: kv.value for kv in s.values},
                        },
                    )
                )

    def send(self, force, duration: float, rate: float = 50.0) -> float:
        """Publish ``force`` at ``rate`` for ``duration`` s; returns the last publish time."""
        end = time.monotonic() + duration
        last = time.monotonic()
        while time.monotonic() < end:
            msg = ThrusterCommand(force=[float(f) for f in force])
            msg.header.stamp = self.node.get_clock().now().to_msg()
            self.cmd.publish(msg)
            last = time.monotonic()
            self.node.spin_until(lambda: False, 1.0 / rate)
        return last

    def link_level(self):
        links = [d for d in self.diag if d[1]["name"] == "teensy_bridge: link"]
        return links[-1][1]["level"] if links else None


@pytest.fixture
def rig(tmp_path, node_process, ros_node):
    link, record = tmp_path / "teensy", tmp_path / "teensy.jsonl"
    standin = node_process(
        "usv_drivers", "teensy_standin", args=["--pty-link", str(link), "--record", str(record)]
    )
    assert standin.wait_for_output("listening", 10.0), standin.output()
    bridge = node_process(
        "usv_drivers",
        "teensy_bridge",
        params_files=[CONFIG / "teensy_bridge.yaml"],
        params={"device": str(link)},
    )
    h = Harness(ros_node)
    assert ros_node.spin_until(lambda: h.cmd.get_subscription_count() > 0, 15.0)
    assert ros_node.spin_until(lambda: h.link_level() == 0, 10.0), h.diag[-3:]
    return h, standin, bridge, record


def frames(record, since: float = float("-inf")):
    return [
        (r["rx"], r["pulse_us"])
        for r in read_records(record)
        if r["event"] == "frame" and r["rx"] >= since
    ]


def test_bridge_end_to_end(rig):
    h, standin, bridge, record = rig
    mapper = bridge_mapper()

    # Neutral on start, until commands arrive.
    assert frames(record) and all(p == NEUTRAL for _, p in frames(record))
    assert h.pwm and not h.pwm[-1].armed

    # A known thrust sequence arrives as the configured curves' pulses, in order.
    sequence = [[2.5, -1.875, 0.0, 10.0], [-7.5, 5.625, 0.01, -0.5], [1.0, 1.0, -1.0, -1.0]]
    start = time.monotonic()
    for force in sequence:
        h.send(force, 0.3)
    time.sleep(0.1)
    expected = [list(mapper.map(f).pulse_us) for f in sequence]
    assert expected[0] == [1715, 1285, 1500, 1900]  # table points of config/teensy_bridge.yaml
    seen = []
    for _, pulses in frames(record, start):
        if pulses != NEUTRAL and (not seen or seen[-1] != pulses):
            seen.append(pulses)
    assert seen == expected

    # Neutral within 0.2 s of command silence (stand-in receive times, same monotonic clock).
    last = h.send([5.0, 5.0, 5.0, 5.0], 0.3)
    h.node.spin_until(lambda: False, 0.4)
    after = frames(record, last)
    first_neutral = next(t for t, p in after if p == NEUTRAL)
    assert first_neutral - last < 0.2, str([(round(t - last, 3), p[0]) for t, p in after])
    assert all(p == NEUTRAL for t, p in after if t > first_neutral)
    assert h.pwm[-1].armed is False

    # Out-of-limit thrust is clamped on the wire, flagged in thrusters/pwm and counted.
    h.pwm.clear()
    t_clamp = time.monotonic()
    h.send([25.0, -30.0, 0.0, 5.0], 0.2)
    time.sleep(0.1)  # let the stand-in write its record
    assert [1900, 1100, 1500] in [p[:3] for _, p in frames(record, t_clamp)]
    armed = [m for m in h.pwm if m.armed]
    assert armed and list(armed[-1].clamped) == [True, True, False, False]
    assert h.node.spin_until(
        lambda: any(
            d["name"] == "teensy_bridge: thrusters"
            and d["level"] == 1
            and int(d["clamped_commands"]) >= 1
            for _, d in h.diag
            if _ > t_clamp
        ),
        3.0,
    )

    # A command stamped long ago (delayed in transport) is stale: rejected, counted, neutral.
    h.node.spin_until(lambda: False, 0.3)  # the clamp commands time out first
    t_stale = time.monotonic()
    old = ThrusterCommand(force=[5.0] * 4)
    old.header.stamp = (h.node.get_clock().now() - Duration(seconds=1.0)).to_msg()
    for _ in range(5):
        h.cmd.publish(old)
        h.node.spin_until(lambda: False, 0.02)
    h.node.spin_until(lambda: False, 0.1)
    assert all(p == NEUTRAL for _, p in frames(record, t_stale))
    assert h.node.spin_until(
        lambda: any(int(d.get("stale_commands", 0)) >= 5 for _, d in h.diag), 3.0
    )

    # Stop topic: neutral at once although commands keep coming; released: thrust again.
    t_stop = time.monotonic()
    h.send([5.0] * 4, 0.1)
    h.stop.publish(Bool(data=True))
    h.send([5.0] * 4, 0.5)
    # Within 0.25 s of the stop (one executor backlog of queued commands on a busy host).
    stopped = [p for t, p in frames(record, t_stop + 0.35)]
    assert stopped and all(p == NEUTRAL for p in stopped)
    h.stop.publish(Bool(data=False))
    h.node.spin_until(lambda: False, 0.2)
    t_release = time.monotonic()
    h.send([5.0] * 4, 0.3)
    time.sleep(0.1)
    assert any(p != NEUTRAL for _, p in frames(record, t_release))

    # The stand-in goes silent: link ERROR within 3 s; back to OK when it speaks again.
    h.node.spin_until(lambda: False, 0.2)
    standin.send_signal(signal.SIGUSR1)
    t_silent = time.monotonic()
    assert h.node.spin_until(lambda: h.link_level() == 2, 3.0), bridge.output()[-3000:]
    assert time.monotonic() - t_silent < 3.0
    standin.send_signal(signal.SIGUSR1)
    assert h.node.spin_until(lambda: h.link_level() == 0, 3.0), h.diag[-2:]

    # Garbage from the Teensy is counted, never fatal.
    standin.send_signal(signal.SIGUSR2)
    assert h.node.spin_until(lambda: any(int(d.get("bad_frames", 0)) > 0 for _, d in h.diag), 3.0)
    standin.send_signal(signal.SIGUSR2)
    assert bridge.alive()

    # Shutdown: neutral frames and a disarmed heartbeat go out before the device closes.
    t_end = h.send([5.0] * 4, 0.1)
    assert bridge.stop() == 0
    time.sleep(0.1)
    tail = [r for r in read_records(record) if r["t"] > t_end]
    assert [r["pulse_us"] for r in tail if r["event"] == "frame"][-1] == NEUTRAL
    assert any(r["event"] == "heartbeat" and not r["armed"] for r in tail)


def _warnings(proc, text: str) -> int:
    return sum(1 for line in proc.output().splitlines() if "[WARN]" in line and text in line)


def test_missing_device_is_a_warning_once_then_connects(tmp_path, node_process, ros_node):
    link = tmp_path / "teensy"
    bridge = node_process(
        "usv_drivers",
        "teensy_bridge",
        params_files=[CONFIG / "teensy_bridge.yaml"],
        params={"device": str(link), "reconnect_period_s": 0.2},
    )
    assert bridge.wait_for_output("Teensy device down", 15.0), bridge.output()
    ros_node.spin_until(lambda: False, 1.5)  # several retries fail the same way
    assert _warnings(bridge, f"Teensy device down: {link}") == 1, bridge.output()
    standin = node_process("usv_drivers", "teensy_standin", args=["--pty-link", str(link)])
    assert standin.wait_for_output("listening", 10.0)
    assert bridge.wait_for_output(f"connected to {link}", 10.0), bridge.output()


def test_bridge_reconnects_and_honours_the_arm_service(tmp_path, node_process, ros_node):
    link, record = tmp_path / "teensy", tmp_path / "a.jsonl"
    first = node_process(
        "usv_drivers", "teensy_standin", args=["--pty-link", str(link)], name="standin_a"
    )
    assert first.wait_for_output("listening", 10.0)
    bridge = node_process(
        "usv_drivers",
        "teensy_bridge",
        params_files=[CONFIG / "teensy_bridge.yaml"],
        params={"device": str(link), "require_arm": True, "use_sim_time": True},
    )
    # On sim time with no /clock at all, frames, timeouts and the link check still run.
    h = Harness(ros_node)
    assert ros_node.spin_until(lambda: h.link_level() == 0, 15.0)
    first.stop()  # the device disappears (USB unplugged)
    assert ros_node.spin_until(lambda: h.link_level() == 2, 3.0)
    # Said on the console at WARN, once, while it stays away.
    assert ros_node.spin_until(lambda: "Teensy device down" in bridge.output(), 5.0)
    ros_node.spin_until(lambda: False, 1.5)
    assert _warnings(bridge, "Teensy device down") == 1
    second = node_process(
        "usv_drivers",
        "teensy_standin",
        args=["--pty-link", str(link), "--record", str(record)],
        name="standin_b",
    )
    assert second.wait_for_output("listening", 10.0)
    assert ros_node.spin_until(lambda: h.link_level() == 0, 5.0), h.diag[-2:]
    assert int([d for _, d in h.diag if d["name"] == "teensy_bridge: link"][-1]["connects"]) >= 2

    # require_arm: commands alone leave it neutral; the arm service enables thrust.
    h.send([5.0] * 4, 0.3)
    assert frames(record) and all(p == NEUTRAL for _, p in frames(record))
    client = ros_node.create_client(SetBool, topics.THRUSTER_ARM)
    assert client.wait_for_service(timeout_sec=5.0)
    future = client.call_async(SetBool.Request(data=True))
    assert ros_node.spin_until(future.done, 5.0) and future.result().success
    t_armed = time.monotonic()
    h.send([5.0] * 4, 0.3)
    time.sleep(0.1)
    assert [1791] * 4 in [p for _, p in frames(record, t_armed)]

    # Disarm (SetBool false) while commands keep coming: neutral until armed again.
    future = client.call_async(SetBool.Request(data=False))
    deadline = time.monotonic() + 5.0
    while not future.done() and time.monotonic() < deadline:
        h.send([5.0] * 4, 0.02)
    assert future.done() and future.result().success
    t_disarmed = time.monotonic()
    h.send([5.0] * 4, 0.3)
    time.sleep(0.1)
    after = frames(record, t_disarmed + 0.03)
    assert after and all(p == NEUTRAL for _, p in after)


def test_bridge_over_udp_loopback_flags_a_stuck_output(tmp_path, node_process, ros_node):
    import socket

    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    record = tmp_path / "udp.jsonl"
    standin = node_process(
        "usv_drivers",
        "teensy_standin",
        args=["--udp", f"127.0.0.1:{port}", "--record", str(record), "--stuck-thruster", "3"],
    )
    assert standin.wait_for_output("listening", 10.0)
    node_process(
        "usv_drivers",
        "teensy_bridge",
        params_files=[CONFIG / "teensy_bridge.yaml"],
        params={"device": f"udpout:127.0.0.1:{port}"},
    )
    h = Harness(ros_node)
    assert ros_node.spin_until(lambda: h.link_level() == 0, 15.0), h.diag[-2:]
    assert ros_node.spin_until(lambda: h.cmd.get_subscription_count() > 0, 5.0)
    t0 = h.send([2.5, 2.5, 2.5, 2.5], 0.3)
    time.sleep(0.1)
    assert [1715] * 4 in [p for t, p in frames(record, t0 - 0.3)]

    # Commands at 400 Hz (a 10x simulation): the wire carries at most 100 + 50 frames a second,
    # and the latest command still reaches it within a frame period.
    t_burst = time.monotonic()
    for i in range(200):
        force = 1.0 + 0.01 * i
        msg = ThrusterCommand(force=[force] * 4)
        msg.header.stamp = ros_node.get_clock().now().to_msg()
        h.cmd.publish(msg)
        time.sleep(0.0025)
    t_last = time.monotonic()
    time.sleep(0.1)
    burst = [(t, p) for t, p in frames(record, t_burst) if t <= t_last + 0.03]
    assert len(burst) <= 150 * (t_last - t_burst) + 5, (len(burst), t_last - t_burst)
    last_pulses = list(bridge_mapper().map([2.99] * 4).pulse_us)
    assert last_pulses in [p for _, p in frames(record, t_burst)]

    # Its thruster 3 output is dead (reported 1500 us while 1715 is sent): link WARN says so.
    h.send([2.5, 2.5, 2.5, 2.5], 0.6)
    assert any(
        d["name"] == "teensy_bridge: link" and d["level"] == 1 and "outputs" in d["message"]
        for _, d in h.diag
    ), h.diag[-2:]
