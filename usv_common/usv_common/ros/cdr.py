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
    sec, nanosec = header_time(data)
    return sec + 1e-9 * nanosec


def header_time(data: bytes) -> tuple[int, int]:
    """The header stamp as its two fields (sec, nanosec), exact; ValueError as
    ``header_stamp``."""
    if len(data) < 12:
        raise ValueError(f"{len(data)} bytes: too short for a header stamp")
    layout = _STAMP.get(data[1]) if data[0] == 0 else None
    if layout is None:
        raise ValueError(f"unknown CDR encapsulation {bytes(data[:2]).hex()}")
    return layout.unpack_from(data, 4)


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
    stamp, frame_id, offset, little = _header(data)
    child_frame_id, offset = _string(data, offset, little)
    v = _float64_tail(data, offset, _ODOMETRY_TAIL[little], "nav_msgs/Odometry")
    return OdometryFields(
        stamp, frame_id, child_frame_id, v[0:3], v[3:7], v[7:43], v[43:46], v[46:49], v[49:85]
    )


def _header(data: bytes) -> tuple[float, str, int, int]:
    """(stamp s, frame_id, offset after the header, 1 if little-endian) of a serialized
    message that starts with a std_msgs/Header; ValueError as ``header_stamp``."""
    stamp = header_stamp(data)
    frame_id, offset = _string(data, 12, data[1])
    return stamp, frame_id, offset, data[1]


def _float64_tail(data: bytes, offset: int, tail: struct.Struct, what: str) -> tuple:
    """The fixed run of float64 fields ``tail`` (one byte order's struct) that starts at the
    first 8-byte boundary from ``offset``: what a message of fixed numeric fields ends with
    after its header's strings. ValueError naming ``what`` if the bytes end before it does."""
    offset = _aligned(offset, 8)
    if offset + tail.size > len(data):
        raise ValueError(f"{len(data)} bytes: too short for {what}")
    return tail.unpack_from(data, offset)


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
    stamp, frame_id, offset, little = _header(data)
    v = _float64_tail(data, offset, _IMU_TAIL[little], "sensor_msgs/Imu")
    return ImuFields(stamp, frame_id, v[0:4], v[4:13], v[13:16], v[16:25], v[25:28], v[28:37])


class ForcesFields(NamedTuple):
    """The fields of a serialized usv_msgs/ThrusterCommand."""

    stamp: float  # s
    frame_id: str
    force: tuple[float, ...]  # N per thruster


def thruster_command(data: bytes) -> ForcesFields:
    """A serialized usv_msgs/ThrusterCommand (header, float64[] force) read without building
    the Python message (its take costs ~40 us here, this ~3 us). ValueError as ``odometry``."""
    stamp, frame_id, offset, little = _header(data)
    offset = _aligned(offset, 4)
    if offset + 4 > len(data):
        raise ValueError(f"{len(data)} bytes: too short for usv_msgs/ThrusterCommand")
    (n,) = _U32[little].unpack_from(data, offset)
    offset = _aligned(offset + 4, 8) if n else offset + 4
    if n > (len(data) - offset) // 8:
        raise ValueError(f"{len(data)} bytes: too short for {n} forces")
    return ForcesFields(
        stamp, frame_id, struct.unpack_from(f"{'<>'[little ^ 1]}{n}d", data, offset)
    )


_WRENCH = {0: struct.Struct(">6d"), 1: struct.Struct("<6d")}


class WrenchFields(NamedTuple):
    """The fields of a serialized geometry_msgs/WrenchStamped (frame as in the message)."""

    stamp: float  # s
    frame_id: str
    force: tuple[float, float, float]  # N
    torque: tuple[float, float, float]  # N m


def wrench_stamped(data: bytes) -> WrenchFields:
    """A serialized geometry_msgs/WrenchStamped read without building the Python message (its
    take costs ~90 us here: four nested objects). ValueError as ``odometry``."""
    stamp, frame_id, offset, little = _header(data)
    v = _float64_tail(data, offset, _WRENCH[little], "geometry_msgs/WrenchStamped")
    return WrenchFields(stamp, frame_id, v[0:3], v[3:6])


#: sensor_msgs/NavSatFix after its frame_id: status (int8 status, uint16 service) and, from the
#: next 8-byte boundary, latitude, longitude, altitude, the 9 covariances and the uint8 type.
_U16 = {0: struct.Struct(">H"), 1: struct.Struct("<H")}
_FIX_TAIL = {0: struct.Struct(">12dB"), 1: struct.Struct("<12dB")}


class NavSatFixFields(NamedTuple):
    """The fields of a serialized sensor_msgs/NavSatFix."""

    stamp: float  # s
    frame_id: str
    status: int  # NavSatStatus.status
    service: int  # NavSatStatus.service
    latitude: float  # deg
    longitude: float  # deg
    altitude: float  # m
    position_covariance: tuple[float, ...]  # 9, row-major, m^2 (ENU)
    position_covariance_type: int


def nav_sat_fix(data: bytes) -> NavSatFixFields:
    """A serialized sensor_msgs/NavSatFix read without building the Python message (its take
    costs ~70 us here). ValueError as ``odometry``."""
    stamp, frame_id, offset, little = _header(data)
    service_at = _aligned(offset + 1, 2)  # int8 status at offset, uint16 service aligned
    tail_at, tail = _aligned(service_at + 2, 8), _FIX_TAIL[little]
    if tail_at + tail.size > len(data):
        raise ValueError(f"{len(data)} bytes: too short for sensor_msgs/NavSatFix")
    status = data[offset] - 256 if data[offset] > 127 else data[offset]
    (service,) = _U16[little].unpack_from(data, service_at)
    v = tail.unpack_from(data, tail_at)
    return NavSatFixFields(stamp, frame_id, status, service, v[0], v[1], v[2], v[3:12], v[12])


# -- writing: a message as the bytes ``Publisher.publish`` sends ------------------------------
# ``publish(msg)`` converts the Python message to its C struct and serializes that: for an
# Odometry ~60 us here (two 36-element covariances, ten nested objects). Where a publisher's
# strings never change (frame ids), the whole message is one fixed little-endian layout, and
# ``publish(bytes)`` sends the bytes as they are (rclpy's serialized publish): ~3 us to pack.

#: Encapsulation header of little-endian plain CDR (what rmw_fastrtps writes).
_CDR_LE = b"\x00\x01\x00\x00"


class _Layout:
    """A struct format built field by field with CDR's alignment (counted from the end of the
    encapsulation header), for a message whose strings are fixed."""

    def __init__(self) -> None:
        self.fmt, self.offset = "<", 0

    def field(self, code: str, size: int, count: int = 1) -> None:
        pad = -self.offset % size
        self.fmt += "x" * pad + f"{count}{code}"
        self.offset += pad + size * count

    def string(self, text: str) -> tuple[int, bytes]:
        """A fixed string: (its length field, its bytes with the NUL) for ``pack``."""
        data = text.encode("utf-8") + b"\x00"
        self.field("I", 4)
        self.fmt += f"{len(data)}s"
        self.offset += len(data)
        return len(data), data

    def header(self, frame_id: str) -> tuple[int, bytes]:
        """std_msgs/Header: the stamp's two fields, then the fixed frame id."""
        self.field("i", 4)
        self.field("I", 4)
        return self.string(frame_id)


class FixedEncoder:
    """Bytes of one message type with fixed strings: ``encode(sec, nanosec, *values)``, where
    the values are the message's float64 fields in order (see the constructors below).

    The bytes deserialize to the same message as ``rclpy.serialization.serialize_message``'s
    (tests/usv_common/test_cdr.py; they differ at most in padding, which Fast CDR leaves
    undefined and these set to zero), so ``publisher.publish(encoder.encode(...))`` is the same
    message on the wire as ``publisher.publish(msg)``."""

    def __init__(self, strings: tuple[str, ...], doubles: int, sequence: bool = False) -> None:
        layout = _Layout()
        self._strings = layout.header(strings[0])
        for text in strings[1:]:
            self._strings += layout.string(text)
        if sequence:  # float64[] of a fixed length: its uint32 count first
            layout.field("I", 4)
            self._strings += (doubles,)
        layout.field("d", 8, doubles)
        self.doubles = doubles
        self._struct = struct.Struct(layout.fmt)

    def encode(self, sec: int, nanosec: int, *values: float) -> bytes:
        """The message stamped (sec, nanosec) with ``values`` (``doubles`` floats)."""
        return _CDR_LE + self._struct.pack(sec, nanosec, *self._strings, *values)


def odometry_encoder(frame_id: str, child_frame_id: str) -> FixedEncoder:
    """nav_msgs/Odometry: values = position 3, orientation 4 (x, y, z, w), pose covariance 36,
    linear 3, angular 3, twist covariance 36 (85)."""
    return FixedEncoder((frame_id, child_frame_id), 85)


def imu_encoder(frame_id: str) -> FixedEncoder:
    """sensor_msgs/Imu: values = orientation 4, its covariance 9, angular velocity 3, its
    covariance 9, linear acceleration 3, its covariance 9 (37)."""
    return FixedEncoder((frame_id,), 37)


def wrench_stamped_encoder(frame_id: str) -> FixedEncoder:
    """geometry_msgs/WrenchStamped: values = force 3, torque 3."""
    return FixedEncoder((frame_id,), 6)


def thruster_command_encoder(frame_id: str, thrusters: int) -> FixedEncoder:
    """usv_msgs/ThrusterCommand with ``thrusters`` forces: values = the forces (N)."""
    return FixedEncoder((frame_id,), thrusters, sequence=True)


_CLOCK = struct.Struct("<iI")


def clock_bytes(sec: int, nanosec: int) -> bytes:
    """rosgraph_msgs/Clock at (sec, nanosec)."""
    return _CDR_LE + _CLOCK.pack(sec, nanosec)
