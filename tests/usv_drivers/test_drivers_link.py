"""Byte links: endpoint parsing, UDP on loopback both ways, reconnection, bad parameters."""

from __future__ import annotations

import socket
import threading
import time

import pytest
from drivers_support import CONFIG, PtyPeer

from usv_drivers.link import LinkRunner, SerialTransport, UdpTransport, make_transport


def test_endpoint_strings():
    assert isinstance(make_transport("/dev/ttyACM0", 115200), SerialTransport)
    udp = make_transport("udpin:127.0.0.1:14550")
    assert isinstance(udp, UdpTransport) and udp.mode == "udpin"
    for bad in ("", "udpin:127.0.0.1", "udpout:host:99999", "udpin::14550"):
        with pytest.raises(ValueError):
            make_transport(bad)
    with pytest.raises(ValueError, match="baud"):
        make_transport("/dev/ttyUSB0", 0)


def _free_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def test_udp_links_talk_both_ways_on_loopback():
    port = _free_port()
    got_server, got_client = [], []
    server = LinkRunner(
        make_transport(f"udpin:127.0.0.1:{port}"), lambda d, t: got_server.append(d)
    )
    client = LinkRunner(
        make_transport(f"udpout:127.0.0.1:{port}"), lambda d, t: got_client.append(d)
    )
    server.start()
    client.start()
    try:
        deadline = time.monotonic() + 5.0
        while not (server.status().connected and client.status().connected):
            assert time.monotonic() < deadline
            time.sleep(0.01)
        assert client.write(b"ping")
        while not got_server:
            assert time.monotonic() < deadline
            time.sleep(0.01)
        assert server.write(b"pong")  # replies to the last sender
        while not got_client:
            assert time.monotonic() < deadline
            time.sleep(0.01)
        assert (b"".join(got_server), b"".join(got_client)) == (b"ping", b"pong")
        assert client.status().bytes_tx == 4 and server.status().bytes_rx == 4
    finally:
        client.stop()
        server.stop()


def test_serial_link_waits_for_the_device_and_reconnects(tmp_path):
    link = tmp_path / "dev"
    got: list[bytes] = []
    runner = LinkRunner(
        make_transport(str(link), 115200), lambda d, t: got.append(d), reconnect_period=0.05
    )
    runner.start()
    try:
        time.sleep(0.2)
        status = runner.status()
        assert not status.connected and "no such device" in status.last_error
        for expected_connects in (1, 2):
            peer = PtyPeer(link)
            deadline = time.monotonic() + 5.0
            while runner.status().connects < expected_connects:
                assert time.monotonic() < deadline, runner.status()
                time.sleep(0.02)
            peer.write(b"hello")
            while b"hello" not in b"".join(got):
                assert time.monotonic() < deadline
                time.sleep(0.02)
            got.clear()
            peer.close()  # unplugged
            while runner.status().connected:
                assert time.monotonic() < deadline
                time.sleep(0.02)
        assert not runner.write(b"x")
    finally:
        runner.stop()


@pytest.mark.ros
@pytest.mark.parametrize(
    "exe, params, message",
    [
        ("teensy_bridge", {"thruster_2.forward_pulse": [1530.0, 1520.0]}, "thruster curve"),
        ("teensy_bridge", {"device": "udpout:nowhere"}, "device"),
        ("pixhawk_imu", {"imu_message": "RAW_IMU"}, "imu_message"),
        ("rtk_gps", {"replay_file": "/nonexistent/lake.nmea"}, "replay_file"),
    ],
)
def test_bad_parameters_exit_2_with_one_line(node_process, exe, params, message):
    config = CONFIG / f"{exe}.yaml"
    proc = node_process("usv_drivers", exe, params_files=[config], params=params)
    deadline = time.monotonic() + 15.0
    while proc.alive() and time.monotonic() < deadline:
        time.sleep(0.05)
    out = proc.output()
    assert proc.stop() == 2
    assert message in out and "Traceback" not in out, out


def test_standin_on_an_existing_serial_device(tmp_path, node_process):
    """--device mode: the stand-in opens a serial path; here the test is the bridge's side."""
    from drivers_support import read_records

    from usv_drivers import teensy_protocol as proto
    from usv_drivers.mavlink_codec import MavlinkCodec

    peer = PtyPeer(tmp_path / "ttyTeensy")
    record = tmp_path / "dev.jsonl"
    try:
        standin = node_process(
            "usv_drivers",
            "teensy_standin",
            args=["--device", str(peer.link), "--record", str(record)],
        )
        assert standin.wait_for_output("listening", 10.0), standin.output()
        bridge_side, rx = MavlinkCodec(1, 191), MavlinkCodec(1, 191)
        kinds: set[str] = set()
        deadline = time.monotonic() + 5.0
        while not {"HEARTBEAT", "SERVO_OUTPUT_RAW"} <= kinds:
            assert time.monotonic() < deadline, kinds
            peer.write(bridge_side.encode(proto.override_message([1600, 1500, 1400, 1500])))
            time.sleep(0.02)
            kinds |= {m.get_type() for m in rx.decode(peer.read())}
        frames = [r["pulse_us"] for r in read_records(record) if r["event"] == "frame"]
        assert [1600, 1500, 1400, 1500] in frames
    finally:
        peer.close()


class _SlowDevice:
    """A transport whose writes wait until ``gate`` is set (a device that does not drain)."""

    description = "slow device"

    def __init__(self) -> None:
        self.gate = threading.Event()
        self.written: list[bytes] = []

    def open(self) -> None:
        pass

    def close(self) -> None:
        pass

    def read(self, timeout: float) -> bytes:
        time.sleep(timeout)
        return b""

    def write(self, data: bytes) -> None:
        self.gate.wait(5.0)
        self.written.append(data)


def test_background_writes_never_wait_for_the_device_and_the_latest_frame_wins():
    device = _SlowDevice()
    runner = LinkRunner(device, lambda d, t: None, background_writes=True)
    runner.start()
    try:
        deadline = time.monotonic() + 5.0
        while not runner.status().connected:
            assert time.monotonic() < deadline
            time.sleep(0.01)
        start = time.monotonic()
        assert runner.write(b"frame 0", slot="override")  # the writer blocks on this one
        time.sleep(0.05)
        assert runner.write(b"heartbeat")
        for k in range(1, 4):
            assert runner.write(f"frame {k}".encode(), slot="override")
        assert time.monotonic() - start < 1.0  # none of them waited for the device
        assert device.written == []
        device.gate.set()
        while len(device.written) < 3:
            assert time.monotonic() < deadline
            time.sleep(0.01)
        # frames 1 and 2 were replaced while they waited: the newest went, after the heartbeat
        assert device.written == [b"frame 0", b"heartbeat", b"frame 3"]
        assert runner.status().replaced == 2
    finally:
        runner.stop()


def test_background_writes_are_all_sent_before_stop_closes():
    device = _SlowDevice()
    runner = LinkRunner(device, lambda d, t: None, background_writes=True)
    runner.start()
    deadline = time.monotonic() + 5.0
    while not runner.status().connected:
        assert time.monotonic() < deadline
        time.sleep(0.01)
    for k in range(3):
        assert runner.write(f"neutral {k}".encode())
    device.gate.set()
    runner.stop()
    assert device.written == [b"neutral 0", b"neutral 1", b"neutral 2"]
    assert not runner.write(b"late")  # closed: refused, not queued
