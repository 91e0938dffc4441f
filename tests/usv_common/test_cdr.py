"""usv_common.ros.cdr: a header stamp read from the serialized bytes equals the message's."""

from __future__ import annotations

import pytest
from nav_msgs.msg import Odometry
from rclpy.serialization import serialize_message

from usv_common.ros.cdr import header_stamp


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
