"""Fields read straight from a serialized (CDR) message, for a subscriber that needs one field
of a large message and takes it ``raw=True`` instead of building the whole Python object.

A ROS 2 message on the wire is a 4-byte encapsulation header (byte 1: 1 = little-endian CDR,
0 = big-endian) followed by the fields in order; a message that starts with a
``std_msgs/Header`` starts with its ``builtin_interfaces/Time`` stamp (int32 sec, uint32
nanosec). Each field is aligned to its size, counted from the end of the encapsulation header;
a string is a uint32 length (with its NUL), the bytes and the NUL. Pure Python: no rclpy.
"""

from __future__ import annotations

import struct
from typing import NamedTuple

_STAMP = {0: struct.Struct(">iI"), 1: struct.Struct("<iI")}


def header_stamp(data: bytes) -> float:
    """The header stamp (s) of a serialized message whose first field is a std_msgs/Header;
    ValueError for bytes too short or an unknown encapsulation."""
    if len(data) < 12:
        raise ValueError(f"{len(data)} bytes: too short for a header stamp")
    layout = _STAMP.get(data[1]) if data[0] == 0 else None
    if layout is None:
        raise ValueError(f"unknown CDR encapsulation {bytes(data[:2]).hex()}")
    sec, nanosec = layout.unpack_from(data, 4)
    return sec + 1e-9 * nanosec


_U32 = {0: struct.Struct(">I"), 1: struct.Struct("<I")}
#: nav_msgs/Odometry after its two strings: pose (position 3, orientation 4, covariance 36) and
#: twist (linear 3, angular 3, covariance 36), 85 float64 in a row.
_ODOMETRY_TAIL = {0: struct.Struct(">85d"), 1: struct.Struct("<85d")}


class OdometryFields(NamedTuple):
    """The fields of a serialized nav_msgs/Odometry (frames as in the message)."""

    stamp: float  # s
    frame_id: str
    child_frame_id: str
    position: tuple[float, float, float]  # m
    orientation: tuple[float, float, float, float]  # x, y, z, w
    pose_covariance: tuple[float, ...]  # 36, row-major
    linear: tuple[float, float, float]  # m/s, child frame
    angular: tuple[float, float, float]  # rad/s, child frame
    twist_covariance: tuple[float, ...]  # 36, row-major


def odometry(data: bytes) -> OdometryFields:
    """A serialized nav_msgs/Odometry read without building the Python message (its take and
    conversion cost ~70 us here: ten nested message objects, two covariance arrays; this ~5
    us). ValueError for bytes that are not one (too short, bad encapsulation or string)."""
    stamp = header_stamp(data)
    little = data[1]
    frame_id, offset = _string(data, 12, little)
    child_frame_id, offset = _string(data, offset, little)
    offset = _aligned(offset, 8)
    tail = _ODOMETRY_TAIL[little]
    if offset + tail.size > len(data):
        raise ValueError(f"{len(data)} bytes: too short for nav_msgs/Odometry")
    v = tail.unpack_from(data, offset)
    return OdometryFields(
        stamp, frame_id, child_frame_id, v[0:3], v[3:7], v[7:43], v[43:46], v[46:49], v[49:85]
    )


def _aligned(offset: int, size: int) -> int:
    """``offset`` (from the buffer's start) moved up to a multiple of ``size`` counted from the
    end of the 4-byte encapsulation header, where CDR alignment starts."""
    return 4 + -(-(offset - 4) // size) * size


def _string(data: bytes, offset: int, little: int) -> tuple[str, int]:
    """The CDR string at ``offset`` (4-aligned: uint32 length with the NUL, bytes, NUL) and the
    offset after it."""
    offset = _aligned(offset, 4)
    if offset + 4 > len(data):
        raise ValueError(f"{len(data)} bytes: too short for a string at {offset}")
    (n,) = _U32[little].unpack_from(data, offset)
    start, end = offset + 4, offset + 4 + n
    if n < 1 or end > len(data) or data[end - 1] != 0:
        raise ValueError(f"bad string (length {n}) at {offset} of {len(data)} bytes")
    try:
        return bytes(data[start : end - 1]).decode("utf-8"), end
    except UnicodeDecodeError as exc:
        raise ValueError(f"string at {offset} is not UTF-8: {exc}") from None


#: sensor_msgs/Imu after its frame_id: orientation 4, its covariance 9, angular velocity 3, its
#: covariance 9, linear acceleration 3, its covariance 9: 37 float64 in a row.
_IMU_TAIL = {0: struct.Struct(">37d"), 1: struct.Struct("<37d")}


class ImuFields(NamedTuple):
    """The fields of a serialized sensor_msgs/Imu (covariances row-major, 9 each)."""

    stamp: float  # s
    frame_id: str
    orientation: tuple[float, float, float, float]  # x, y, z, w
    orientation_covariance: tuple[float, ...]
    angular_velocity: tuple[float, float, float]  # rad/s
    angular_velocity_covariance: tuple[float, ...]
    linear_acceleration: tuple[float, float, float]  # m/s^2
    linear_acceleration_covariance: tuple[float, ...]


def imu(data: bytes) -> ImuFields:
    """A serialized sensor_msgs/Imu read without building the Python message (its take and
    conversion: three covariance arrays, five nested objects). ValueError as ``odometry``."""
    stamp = header_stamp(data)
    little = data[1]
    frame_id, offset = _string(data, 12, little)
    offset = _aligned(offset, 8)
    tail = _IMU_TAIL[little]
    if offset + tail.size > len(data):
        raise ValueError(f"{len(data)} bytes: too short for sensor_msgs/Imu")
    v = tail.unpack_from(data, offset)
    return ImuFields(stamp, frame_id, v[0:4], v[4:13], v[13:16], v[16:25], v[25:28], v[28:37])
