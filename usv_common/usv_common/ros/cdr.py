"""Fields read straight from a serialized (CDR) message, for a subscriber that needs one field
of a large message and takes it ``raw=True`` instead of building the whole Python object.

A ROS 2 message on the wire is a 4-byte encapsulation header (byte 1: 1 = little-endian CDR,
0 = big-endian) followed by the fields in order; a message that starts with a
``std_msgs/Header`` starts with its ``builtin_interfaces/Time`` stamp (int32 sec, uint32
nanosec). Pure Python: no rclpy.
"""

from __future__ import annotations

import struct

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
