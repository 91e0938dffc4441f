"""usv_common.ros.cdr: a header stamp, an Odometry, an Imu, a ThrusterCommand, a WrenchStamped
and a NavSatFix read from the serialized bytes equal the message's; the encoders' bytes
deserialize to the message."""

from __future__ import annotations

import array
import struct

import pytest
from geometry_msgs.msg import WrenchStamped
from hypothesis import given, settings
from hypothesis import strategies as st
from nav_msgs.msg import Odometry
from rclpy.serialization import deserialize_message, serialize_message
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import Imu, NavSatFix

from usv_common.ros import cdr
from usv_common.ros.cdr import (
    clock_bytes,
    header_stamp,
    header_time,
    imu,
    imu_encoder,
    nav_sat_fix,
    odometry,
    odometry_encoder,
    thruster_command,
    thruster_command_encoder,
    wrench_stamped,
    wrench_stamped_encoder,
)
from usv_msgs.msg import ThrusterCommand

FRAMES = st.text(st.characters(blacklist_characters="\x00"), max_size=9)  # C strings: no NUL


def test_the_stamp_of_a_serialized_message_is_its_header_stamp():
    msg = Odometry()
    msg.header.stamp.sec, msg.header.stamp.nanosec = 1234, 560_000_000
    msg.header.frame_id = "map"
    assert header_stamp(serialize_message(msg)) == pytest.approx(1234.56, abs=1e-9)


def test_big_endian_and_bad_bytes():
    assert header_stamp(bytes([0, 0, 0, 0]) + (7).to_bytes(4, "big") + (5).to_bytes(4, "big")) == (
        pytest.approx(7.000000005)
    )
    with pytest.raises(ValueError, match="too short"):
        header_stamp(b"\x00\x01\x00\x00")
    with pytest.raises(ValueError, match="encapsulation"):
        header_stamp(b"\x00\x07\x00\x00" + bytes(8))


@settings(max_examples=60, deadline=None)
@given(
    st.text(st.characters(blacklist_characters="\x00"), max_size=9),  # C strings: no NUL
    st.text(st.characters(blacklist_characters="\x00"), max_size=9),
    st.lists(st.floats(allow_nan=False), min_size=85, max_size=85),
    st.integers(0, 2**31 - 1),
    st.integers(0, 999_999_999),
)
def test_odometry_fields_equal_the_message(frame, child, values, sec, nanosec):
    msg = Odometry()
    msg.header.stamp.sec, msg.header.stamp.nanosec = sec, nanosec
    msg.header.frame_id, msg.child_frame_id = frame, child
    p, q = msg.pose.pose.position, msg.pose.pose.orientation
    p.x, p.y, p.z, q.x, q.y, q.z, q.w = values[0:7]
    msg.pose.covariance = values[7:43]
    t = msg.twist.twist
    t.linear.x, t.linear.y, t.linear.z, t.angular.x, t.angular.y, t.angular.z = values[43:49]
    msg.twist.covariance = values[49:85]
    od = odometry(serialize_message(msg))
    assert od.stamp == sec + 1e-9 * nanosec
    assert (od.frame_id, od.child_frame_id) == (frame, child)
    assert od.position + od.orientation == tuple(values[0:7])
    assert od.pose_covariance == tuple(values[7:43])
    assert od.linear + od.angular == tuple(values[43:49])
    assert od.twist_covariance == tuple(values[49:85])


def test_odometry_rejects_bytes_that_are_not_one():
    data = serialize_message(Odometry())
    for bad in (data[:40], data[:14], data[:12] + (999).to_bytes(4, "little") + data[16:]):
        with pytest.raises(ValueError):
            odometry(bad)
    with pytest.raises(ValueError, match="encapsulation"):
        odometry(b"\x00\x07" + data[2:])


@settings(max_examples=40, deadline=None)
@given(
    st.text(st.characters(blacklist_characters="\x00"), max_size=9),
    st.lists(st.floats(allow_nan=False), min_size=37, max_size=37),
    st.integers(0, 2**31 - 1),
    st.integers(0, 999_999_999),
)
def test_imu_fields_equal_the_message(frame, values, sec, nanosec):
    msg = Imu()
    msg.header.stamp.sec, msg.header.stamp.nanosec = sec, nanosec
    msg.header.frame_id = frame
    o, w, a = msg.orientation, msg.angular_velocity, msg.linear_acceleration
    o.x, o.y, o.z, o.w = values[0:4]
    msg.orientation_covariance = values[4:13]
    w.x, w.y, w.z = values[13:16]
    msg.angular_velocity_covariance = values[16:25]
    a.x, a.y, a.z = values[25:28]
    msg.linear_acceleration_covariance = values[28:37]
    f = imu(serialize_message(msg))
    assert (f.stamp, f.frame_id) == (sec + 1e-9 * nanosec, frame)
    assert f.orientation + f.orientation_covariance == tuple(values[0:13])
    assert f.angular_velocity + f.angular_velocity_covariance == tuple(values[13:25])
    assert f.linear_acceleration + f.linear_acceleration_covariance == tuple(values[25:37])
    with pytest.raises(ValueError):
        imu(serialize_message(msg)[:-8])


@settings(max_examples=60, deadline=None)
@given(
    FRAMES,
    st.lists(st.floats(allow_nan=False), max_size=7),
    st.integers(0, 2**31 - 1),
    st.integers(0, 999_999_999),
)
def test_thruster_command_fields_equal_the_message(frame, forces, sec, nanosec):
    msg = ThrusterCommand()
    msg.header.stamp.sec, msg.header.stamp.nanosec = sec, nanosec
    msg.header.frame_id = frame
    msg.force = array.array("d", forces)
    data = serialize_message(msg)
    f = thruster_command(data)
    assert (f.stamp, f.frame_id, f.force) == (sec + 1e-9 * nanosec, frame, tuple(forces))
    assert header_time(data) == (sec, nanosec)
    with pytest.raises(ValueError):
        thruster_command(data[:-1] if forces else data[:12])


@settings(max_examples=60, deadline=None)
@given(
    FRAMES,
    st.lists(st.floats(allow_nan=False), min_size=6, max_size=6),
    st.integers(0, 2**31 - 1),
    st.integers(0, 999_999_999),
)
def test_wrench_stamped_fields_equal_the_message(frame, values, sec, nanosec):
    msg = WrenchStamped()
    msg.header.stamp.sec, msg.header.stamp.nanosec = sec, nanosec
    msg.header.frame_id = frame
    f, t = msg.wrench.force, msg.wrench.torque
    f.x, f.y, f.z, t.x, t.y, t.z = values
    data = serialize_message(msg)
    w = wrench_stamped(data)
    assert (w.stamp, w.frame_id) == (sec + 1e-9 * nanosec, frame)
    assert w.force + w.torque == tuple(values)
    with pytest.raises(ValueError):
        wrench_stamped(data[:-1])


@settings(max_examples=60, deadline=None)
@given(
    FRAMES,
    st.integers(-128, 127),
    st.integers(0, 65535),
    st.lists(st.floats(allow_nan=False), min_size=12, max_size=12),
    st.integers(0, 255),
    st.integers(0, 2**31 - 1),
    st.integers(0, 999_999_999),
)
def test_nav_sat_fix_fields_equal_the_message(frame, status, service, values, kind, sec, nanosec):
    msg = NavSatFix()
    msg.header.stamp.sec, msg.header.stamp.nanosec = sec, nanosec
    msg.header.frame_id = frame
    msg.status.status, msg.status.service = status, service
    msg.latitude, msg.longitude, msg.altitude = values[0:3]
    msg.position_covariance = values[3:12]
    msg.position_covariance_type = kind
    data = serialize_message(msg)
    f = nav_sat_fix(data)
    assert (f.stamp, f.frame_id, f.status, f.service) == (
        sec + 1e-9 * nanosec,
        frame,
        status,
        service,
    )
    assert (f.latitude, f.longitude, f.altitude) + f.position_covariance == tuple(values)
    assert f.position_covariance_type == kind
    with pytest.raises(ValueError):
        nav_sat_fix(data[:-1])


@settings(max_examples=40, deadline=None)
@given(
    FRAMES,
    FRAMES,
    st.lists(st.floats(allow_nan=False), min_size=85, max_size=85),
    st.integers(0, 2**31 - 1),
    st.integers(0, 999_999_999),
)
def test_encoded_messages_deserialize_to_the_message(frame, child, values, sec, nanosec):
    """Each encoder's bytes are the message publish(msg) sends (padding aside)."""
    odom = Odometry()
    odom.header.stamp.sec, odom.header.stamp.nanosec = sec, nanosec
    odom.header.frame_id, odom.child_frame_id = frame, child
    p, q = odom.pose.pose.position, odom.pose.pose.orientation
    p.x, p.y, p.z, q.x, q.y, q.z, q.w = values[0:7]
    odom.pose.covariance = values[7:43]
    t = odom.twist.twist
    t.linear.x, t.linear.y, t.linear.z, t.angular.x, t.angular.y, t.angular.z = values[43:49]
    odom.twist.covariance = values[49:85]
    assert (
        deserialize_message(odometry_encoder(frame, child).encode(sec, nanosec, *values), Odometry)
        == odom
    )

    m = Imu()
    m.header.stamp, m.header.frame_id = odom.header.stamp, frame
    o, w, a = m.orientation, m.angular_velocity, m.linear_acceleration
    o.x, o.y, o.z, o.w = values[0:4]
    m.orientation_covariance = values[4:13]
    w.x, w.y, w.z = values[13:16]
    m.angular_velocity_covariance = values[16:25]
    a.x, a.y, a.z = values[25:28]
    m.linear_acceleration_covariance = values[28:37]
    assert deserialize_message(imu_encoder(frame).encode(sec, nanosec, *values[:37]), Imu) == m

    ws = WrenchStamped()
    ws.header.stamp, ws.header.frame_id = odom.header.stamp, frame
    f, tq = ws.wrench.force, ws.wrench.torque
    f.x, f.y, f.z, tq.x, tq.y, tq.z = values[0:6]
    data = wrench_stamped_encoder(frame).encode(sec, nanosec, *values[:6])
    assert deserialize_message(data, WrenchStamped) == ws

    for n in (0, 1, 4):
        tc = ThrusterCommand()
        tc.header.stamp, tc.header.frame_id = odom.header.stamp, frame
        tc.force = array.array("d", values[:n])
        data = thruster_command_encoder(frame, n).encode(sec, nanosec, *values[:n])
        assert deserialize_message(data, ThrusterCommand) == tc
        assert thruster_command(data).force == tuple(values[:n])

    assert deserialize_message(clock_bytes(sec, nanosec), Clock).clock == odom.header.stamp


@pytest.mark.parametrize("little", [0, 1])
@pytest.mark.parametrize("offset", [12, 13, 16, 19, 20])
def test_a_float64_tail_starts_at_the_next_8_byte_boundary_after_the_encapsulation(little, offset):
    """The one reader of the fixed float64 run after a header (odometry, imu, wrench_stamped):
    aligned from the end of the 4-byte encapsulation header, either byte order, and a clear
    ValueError (naming the message) for bytes that end inside it."""
    order = "<>"[little ^ 1]
    start = 4 + -(-(offset - 4) // 8) * 8
    values = (1.5, -2.25, 3e300)
    data = bytes(start) + struct.pack(f"{order}3d", *values)
    tail = struct.Struct(f"{order}3d")
    assert cdr._float64_tail(data, offset, tail, "three doubles") == values
    for cut in range(start, len(data)):
        with pytest.raises(ValueError, match="too short for three doubles"):
            cdr._float64_tail(data[:cut], offset, tail, "three doubles")


@pytest.mark.parametrize(
    ("message", "reader"),
    [(Odometry(), odometry), (Imu(), imu), (WrenchStamped(), wrench_stamped)],
)
def test_every_truncation_of_a_fixed_tail_message_is_a_value_error(message, reader):
    message.header.frame_id = "base_link"
    data = serialize_message(message)
    reader(data)
    for cut in range(len(data)):
        with pytest.raises(ValueError):
            reader(data[:cut])
