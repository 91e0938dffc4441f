"""Typed node configuration: one dataclass per node, declared as ROS parameters in one call.

A node describes its parameters once, as a dataclass whose fields carry defaults, types and a
``doc`` in their metadata, and whose ``__post_init__`` validates values (raising ``ValueError``).
``declare_config`` declares one parameter per field, reads the values given on the command line
or in a ``--params-file``, and returns the validated dataclass, or raises ``ConfigError`` naming
the parameter and the fault. No declare/get chains in the nodes.

Example::

    @dataclass
    class FollowerConfig:
        rate_hz: float = field(default=50.0, metadata={"doc": "control rate, Hz"})

        def __post_init__(self):
            if not self.rate_hz > 0:
                raise ValueError("rate_hz must be > 0")

    cfg = declare_config(node, FollowerConfig)
"""

from __future__ import annotations

import dataclasses
import math
import typing
from typing import Any, TypeVar

from rcl_interfaces.msg import ParameterDescriptor
from rclpy.node import Node
from rclpy.parameter import Parameter

T = TypeVar("T")


class ConfigError(ValueError):
    """A parameter has the wrong type or an invalid value; the message names it."""


_SCALAR_TYPES = {
    float: Parameter.Type.DOUBLE,
    int: Parameter.Type.INTEGER,
    bool: Parameter.Type.BOOL,
    str: Parameter.Type.STRING,
}
_ARRAY_TYPES = {
    float: Parameter.Type.DOUBLE_ARRAY,
    int: Parameter.Type.INTEGER_ARRAY,
    bool: Parameter.Type.BOOL_ARRAY,
    str: Parameter.Type.STRING_ARRAY,
}


def _ros_type(annotation: Any) -> tuple[Parameter.Type, type, bool]:
    """(ROS parameter type, element type, is_array) of a field annotation."""
    origin = typing.get_origin(annotation)
    if origin in (list, tuple):
        (elem, *_) = typing.get_args(annotation) or (float,)
        return _ARRAY_TYPES[elem], elem, True
    return _SCALAR_TYPES[annotation], annotation, False


def _coerce(name: str, value: Any, elem: type, is_array: bool) -> Any:
    """Accept an integer where a float is expected (YAML writes ``k_i: 0``); reject the rest."""

    def one(v: Any) -> Any:
        if elem is float and isinstance(v, int) and not isinstance(v, bool):
            return float(v)
        if elem is float and isinstance(v, float):
            if not math.isfinite(v):
                raise ConfigError(f"parameter '{name}': must be finite, got {v}")
            return v
        if isinstance(v, elem) and not (elem is int and isinstance(v, bool)):
            return v
        raise ConfigError(
            f"parameter '{name}': expected {elem.__name__}{'[]' if is_array else ''}, "
            f"got {type(v).__name__} {v!r}"
        )

    if is_array:
        if not isinstance(value, (list, tuple)) and not hasattr(value, "tolist"):
            raise ConfigError(f"parameter '{name}': expected a list, got {value!r}")
        return [one(v) for v in (value.tolist() if hasattr(value, "tolist") else value)]
    return one(value)


def declare_config(node: Node, cls: type[T], prefix: str = "") -> T:
    """Declare ``cls``'s fields as parameters of ``node`` and return the validated config.

    Parameters
    ----------
    node : the node that owns the parameters.
    cls : a dataclass; field types float, int, bool, str or list of one of them.
    prefix : prepended to each field name (``"ekf."`` gives ``ekf.rate_hz``).

    Raises
    ------
    ConfigError : a value has the wrong type, is not finite, or ``cls`` rejects it.
    """
    hints = typing.get_type_hints(cls)
    values: dict[str, Any] = {}
    for f in dataclasses.fields(cls):
        if not f.init:
            continue
        name = prefix + f.name
        try:
            ros_type, elem, is_array = _ros_type(hints[f.name])
        except KeyError:
            # No ROS parameter type (e.g. VehicleModel.hotel_load, a table of (source, W)):
            # the field keeps its default rather than the node failing to start.
            continue
        if f.default is not dataclasses.MISSING:
            default = f.default
        elif f.default_factory is not dataclasses.MISSING:
            default = f.default_factory()
        else:
            default = None
        descriptor = ParameterDescriptor(
            description=f.metadata.get("doc", ""),
            # Floats accept integer values from YAML; the value is checked in _coerce.
            dynamic_typing=elem is float,
        )
        try:
            if default is None or (is_array and len(default) == 0):
                # rclpy refuses a type together with dynamic typing: floats declare untyped
                # (YAML [] then reads as unset, i.e. the default).
                param = node.declare_parameter(
                    name, None if descriptor.dynamic_typing else ros_type, descriptor
                )
            else:
                param = node.declare_parameter(
                    name, list(default) if is_array else default, descriptor
                )
        except Exception as exc:  # rclpy raises several types for a mistyped override
            raise ConfigError(f"parameter '{name}': {exc}") from None
        value = param.value
        if value is None:
            if default is None:
                raise ConfigError(f"parameter '{name}' is required")
            value = default
        values[f.name] = _coerce(name, value, elem, is_array)
    try:
        return cls(**values)
    except ConfigError:
        raise
    except (ValueError, TypeError) as exc:
        raise ConfigError(f"{node.get_name()}: invalid parameters: {exc}") from None
