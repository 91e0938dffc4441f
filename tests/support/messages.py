"""Build fully populated ROS messages of any type, deterministically, for round-trip tests."""

from __future__ import annotations

import importlib
import re

_INT_TYPES = {
    "int8",
    "int16",
    "int32",
    "int64",
    "uint8",
    "uint16",
    "uint32",
    "uint64",
    "byte",
    "char",
    "octet",
}
_FLOAT_TYPES = {"float32", "float64", "double", "float"}


def message_class(type_name: str):
    """Class of ``pkg/Type`` or ``pkg/msg/Type``."""
    parts = type_name.split("/")
    pkg, kind, name = (parts[0], "msg", parts[1]) if len(parts) == 2 else parts
    return getattr(importlib.import_module(f"{pkg}.{kind}"), name)


def _value(field_type: str, seed: int):
    seq = re.fullmatch(r"sequence<(.+?)(?:, \d+)?>", field_type)
    arr = re.fullmatch(r"(.+)\[(\d+)\]", field_type)
    if seq:
        return [_value(seq.group(1), seed + i) for i in range(2)]
    if arr:
        return [_value(arr.group(1), seed + i) for i in range(int(arr.group(2)))]
    if field_type == "boolean":
        return seed % 2 == 1
    if field_type in _INT_TYPES:
        return seed % 100 + 1
    if field_type in _FLOAT_TYPES:
        return float(seed) + 0.25
    if field_type.startswith("string") or field_type.startswith("wstring"):
        return f"value-{seed}"
    return populated(message_class(field_type), seed)


def populated(cls, seed: int = 1):
    """An instance of message class ``cls`` with every field set to a non-default value."""
    msg = cls()
    for i, (name, field_type) in enumerate(cls.get_fields_and_field_types().items()):
        value = _value(field_type, seed + 3 * i)
        if field_type == "uint8" and name == "type":
            value = 1  # a valid enumeration constant
        setattr(msg, name, value)
    return msg
