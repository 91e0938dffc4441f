"""Typed node configuration: one dataclass per node, declared as ROS parameters in one call.

A node describes its parameters once, as a dataclass whose fields carry defaults, types and a
``doc`` in their metadata, and whose ``__post_init__`` validates values (raising ``ValueError``).
``declare_config`` declares one parameter per field, reads the values given on the command line
or in a ``--params-file``, and returns the validated dataclass, or raises ``ConfigError`` naming
the parameter and the fault. No declare/get chains in the nodes.

Field metadata:

* ``doc``: the description ``ros2 param describe`` shows;
* ``range``: ``(low, high)``, inclusive, for a float or int field: declared in the descriptor
  (FloatingPointRange / IntegerRange), so ``describe`` shows it and rclpy refuses a value
  outside it, at start-up and at run time, with the reason;
* ``live``: the parameter may change at run time. It is writable only if the node passes
  ``on_change``; every other parameter is declared read-only, so ``ros2 param set`` is refused
  ("Trying to set a read-only parameter") instead of answering success and changing nothing.

Types are static (no dynamic typing): a string for a float is refused with the reason. An
integer for a float in a parameter file (YAML ``k_i: 0``) is accepted at start-up. A live change
is validated by the dataclass (``__post_init__``, on a copy with the new values) before it is
accepted; ``on_change(new_config)`` then runs, after the values are stored, in the executor's
thread, so the node's next cycle uses them.

Example::

    @dataclass
    class FollowerConfig:
        rate_hz: float = field(default=50.0, metadata={"doc": "rate, Hz", "range": (1, 500)})
        eta: float = field(default=0.5, metadata={"doc": "speed, m/s", "live": True})

        def __post_init__(self):
            if not self.rate_hz > 0:
                raise ValueError("rate_hz must be > 0")

    cfg = declare_config(node, FollowerConfig, on_change=self.retune)
"""

from __future__ import annotations

import dataclasses
import math
import typing
from collections.abc import Callable
from typing import Any, TypeVar

from rcl_interfaces.msg import (
    FloatingPointRange,
    IntegerRange,
    ParameterDescriptor,
    SetParametersResult,
)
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


def _descriptor(f: dataclasses.Field, elem: type, writable: bool) -> ParameterDescriptor:
    descriptor = ParameterDescriptor(description=f.metadata.get("doc", ""), read_only=not writable)
    bounds = f.metadata.get("range")
    if bounds is not None:
        low, high = bounds
        if elem is float:
            descriptor.floating_point_range = [
                FloatingPointRange(from_value=float(low), to_value=float(high), step=0.0)
            ]
        elif elem is int:
            descriptor.integer_range = [
                IntegerRange(from_value=int(low), to_value=int(high), step=0)
            ]
        else:
            raise TypeError(f"field '{f.name}': a range needs a float or int field")
    return descriptor


def _float_override(node: Node, name: str) -> None:
    """Make an integer override of a float parameter (YAML ``k_i: 0``) a float.

    rclpy checks an override's type against the declared one and has no public accessor for
    the overrides, hence the private ``_parameter_overrides``.
    """
    overrides = getattr(node, "_parameter_overrides", {})
    param = overrides.get(name)
    if param is None:
        return
    if param.type_ == Parameter.Type.INTEGER:
        overrides[name] = Parameter(name, Parameter.Type.DOUBLE, float(param.value))
    elif param.type_ == Parameter.Type.INTEGER_ARRAY:
        overrides[name] = Parameter(
            name, Parameter.Type.DOUBLE_ARRAY, [float(v) for v in param.value]
        )


def declare_config(
    node: Node, cls: type[T], prefix: str = "", on_change: Callable[[T], None] | None = None
) -> T:
    """Declare ``cls``'s fields as parameters of ``node`` and return the validated config.

    Parameters
    ----------
    node : the node that owns the parameters.
    cls : a dataclass; field types float, int, bool, str or list of one of them; metadata as
        in the module docstring.
    prefix : prepended to each field name (``"ekf."`` gives ``ekf.rate_hz``).
    on_change : called with the new validated config after a run-time change of ``live``
        fields; without it every parameter is read-only.

    Raises
    ------
    ConfigError : a value has the wrong type, is out of range, is not finite, or ``cls``
        rejects it.
    """
    hints = typing.get_type_hints(cls)
    values: dict[str, Any] = {}
    kinds: dict[str, tuple[str, type, bool]] = {}  # parameter -> (field, element type, array)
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
        live = bool(f.metadata.get("live")) and on_change is not None
        descriptor = _descriptor(f, elem, live)
        if live:
            kinds[name] = (f.name, elem, is_array)
        if elem is float:
            _float_override(node, name)
        try:
            if default is None or (is_array and len(default) == 0):
                # Typed but unset (YAML [] reads as unset too): the default applies.
                param = node.declare_parameter(name, ros_type, descriptor)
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
        config = cls(**values)
    except ConfigError:
        raise
    except (ValueError, TypeError) as exc:
        raise ConfigError(f"{node.get_name()}: invalid parameters: {exc}") from None
    if kinds and on_change is not None:
        _LiveConfig(node, config, kinds, on_change)
    return config


class _LiveConfig:
    """The set-parameters callbacks of one config's live fields (see the module docstring)."""

    def __init__(
        self,
        node: Node,
        config: Any,
        kinds: dict[str, tuple[str, type, bool]],
        on_change: Callable[[Any], None],
    ) -> None:
        self.config, self.kinds, self.on_change = config, kinds, on_change
        node.add_on_set_parameters_callback(self._validate)
        node.add_post_set_parameters_callback(self._apply)

    def _candidate(self, params: list[Parameter]) -> Any:
        """The config with ``params`` applied; raises ConfigError / ValueError if invalid."""
        changes = {}
        for p in params:
            if p.name in self.kinds:
                field_name, elem, is_array = self.kinds[p.name]
                changes[field_name] = _coerce(p.name, p.value, elem, is_array)
        return dataclasses.replace(self.config, **changes) if changes else None

    def _validate(self, params: list[Parameter]) -> SetParametersResult:
        try:
            self._candidate(params)
        except (ValueError, TypeError) as exc:  # ConfigError is a ValueError
            return SetParametersResult(successful=False, reason=str(exc))
        return SetParametersResult(successful=True)

    def _apply(self, params: list[Parameter]) -> None:
        candidate = self._candidate(params)
        if candidate is not None:
            self.config = candidate
            self.on_change(candidate)
