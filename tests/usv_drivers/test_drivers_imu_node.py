"""pixhawk_imu as its own process, fed MAVLink by a Pixhawk peer over a pseudo-terminal."""

from __future__ import annotations

import math
import random

import pytest
from drivers_support import CONFIG, PtyPeer
from sensor_msgs.msg import Imu
from test_drivers_imu import ned_quaternion

from usv_common import frames, topics
from usv_common.frames import quaternion_to_yaw
from usv_common.ros.qos import SENSOR
from usv_drivers.mavlink_codec import MavlinkCodec, mavlink

pytestmark = pytest.mark.ros


def highres(codec: MavlinkCodec, acc, gyro) -> bytes:
    return codec.encode(
        mavlink.MAVLink_highres_imu_message(0, *acc, *gyro, 0, 0, 0, 1013.0, 0, 0, 25.0, 0b111111)
    )


def attitude(codec: MavlinkCodec, roll, pitch, yaw) -> bytes:
    return codec.encode(
        mavlink.MAVLink_attitude_quaternion_message(
            0, *ned_quaternion(roll, pitch, yaw), 0, 0, 0, [0, 0, 0, 0]
        )
    )


def test_imu_node_converts_pixhawk_stream(tmp_path, node_process, ros_node):
    peer = PtyPeer(tmp_path / "pixhawk")
    pixhawk = MavlinkCodec(1, 1)
    try:
        node_process(
            "usv_drivers",
            "pixhawk_imu",
            params_files=[CONFIG / "pixhawk_imu.yaml"],
            params={"device": str(peer.link)},
        )
        samples: list[Imu] = []
        ros_node.create_subscription(Imu, topics.IMU, samples.append, SENSOR)
        assert ros_node.spin_until(lambda: ros_node.count_publishers(topics.IMU) > 0, 15.0)

        # On connect it asks for IMU and attitude streams (MAV_CMD_SET_MESSAGE_INTERVAL).
        requests: list = []
        rx = MavlinkCodec(1, 1)

        def got_requests() -> bool:
            requests.extend(m for m in rx.decode(peer.read()) if m.get_type() == "COMMAND_LONG")
            return len(requests) >= 2

        assert ros_node.spin_until(got_requests, 5.0)
        assert {int(r.param1) for r in requests} == {
            mavlink.MAVLINK_MSG_ID_HIGHRES_IMU,
            mavlink.MAVLINK_MSG_ID_ATTITUDE_QUATERNION,
        }
        assert all(r.command == mavlink.MAV_CMD_SET_MESSAGE_INTERVAL for r in requests)

        # IMU without attitude: published with "no orientation" (covariance[0] = -1).
        def stream(writes, predicate, timeout=5.0):
            def step():
                for w in writes:
                    peer.write(w())
                return predicate()

            return ros_node.spin_until(step, timeout)

        assert stream(
            [lambda: highres(pixhawk, (0, 0, -9.81), (0, 0, 0))], lambda: len(samples) > 0
        )
        assert samples[-1].orientation_covariance[0] == -1.0
        assert samples[-1].header.frame_id == frames.IMU_LINK

        # Level, pointing north, turning to starboard, accelerating forward.
        samples.clear()
        assert stream(
            [
                lambda: attitude(pixhawk, 0, 0, 0),
                lambda: highres(pixhawk, (0.5, 0.0, -9.81), (0.0, 0.0, 0.2)),
            ],
            lambda: any(s.orientation_covariance[0] > 0 for s in samples),
        )
        s = [s for s in samples if s.orientation_covariance[0] > 0][-1]
        q = (s.orientation.x, s.orientation.y, s.orientation.z, s.orientation.w)
        assert quaternion_to_yaw(*q) == pytest.approx(math.pi / 2, abs=1e-6)
        assert (s.linear_acceleration.x, s.linear_acceleration.y, s.linear_acceleration.z) == (
            pytest.approx(0.5),
            pytest.approx(0.0),
            pytest.approx(9.81),
        )
        assert s.angular_velocity.z == pytest.approx(-0.2)
        assert s.orientation_covariance[0] == pytest.approx(0.01**2)
        assert s.orientation_covariance[8] == pytest.approx(0.03**2)
        assert s.angular_velocity_covariance[4] == pytest.approx(0.003**2)
        assert s.linear_acceleration_covariance[8] == pytest.approx(0.05**2)

        # Pointing east, rolled 20 deg to starboard: ENU yaw 0, FLU roll +20 deg.
        samples.clear()
        roll = math.radians(20)

        def east(sample: Imu) -> bool:  # the new attitude has reached the node
            o = sample.orientation
            return (
                sample.orientation_covariance[0] > 0
                and abs(quaternion_to_yaw(o.x, o.y, o.z, o.w)) < 0.1
            )

        assert stream(
            [
                lambda: attitude(pixhawk, roll, 0, math.pi / 2),
                lambda: highres(
                    pixhawk, (0, -9.81 * math.sin(roll), -9.81 * math.cos(roll)), (0, 0, 0)
                ),
            ],
            lambda: any(east(s) for s in samples),
        )
        s = [s for s in samples if east(s)][-1]
        x, y, z, w = s.orientation.x, s.orientation.y, s.orientation.z, s.orientation.w
        assert quaternion_to_yaw(x, y, z, w) == pytest.approx(0.0, abs=1e-6)
        assert math.atan2(2 * (w * x + y * z), 1 - 2 * (x * x + y * y)) == pytest.approx(roll)
        # Gravity's reaction seen in FLU: up and towards port (+y) when starboard is down.
        assert s.linear_acceleration.y == pytest.approx(9.81 * math.sin(roll))
        assert s.linear_acceleration.z == pytest.approx(9.81 * math.cos(roll))

        # Garbage and other senders on the line are dropped; the node keeps converting.
        rng = random.Random(5)
        peer.write(bytes(rng.getrandbits(8) for _ in range(4000)))
        peer.write(highres(MavlinkCodec(2, 1), (0, 0, 99.0), (0, 0, 0)))  # another system
        samples.clear()
        assert stream(
            [lambda: highres(pixhawk, (0, 0, -9.81), (0, 0, 0))],
            lambda: sum(s.linear_acceleration.z == pytest.approx(9.81) for s in samples) > 3,
        )
        assert not any(s.linear_acceleration.z == pytest.approx(-99.0) for s in samples)
    finally:
        peer.close()
