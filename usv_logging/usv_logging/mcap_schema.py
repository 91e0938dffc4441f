"""ROS 2 message definitions as rosbag2 stores them in mcap schemas (encoding ``ros2msg``).

rosbag2 (``LocalMessageDefinitionSource``) writes a schema's data as the ``.msg`` file of the
type, followed, for every nested type met depth-first (dependencies of one file sorted by name,
each type once), by a delimiter line of 80 ``=``, a line ``MSG: pkg/Type`` and that type's
``.msg`` file. The files are found in ``<prefix>/share/<pkg>/msg/<Type>.msg`` for each prefix of
``AMENT_PREFIX_PATH`` (the venv of the ROS wheels is one such prefix, each colcon ``install/pkg``
another). Doing the same here makes our files byte-compatible with what ``ros2 bag record``
writes, so Foxglove, ``ros2 bag`` and mcap-ros2 decoders read them.

Also here: whether a type starts with a ``std_msgs/Header`` (so the recorder can take the
publish time from the serialized header stamp without decoding the message).
"""

from __future__ import annotations

import importlib
import os
import re
import struct
from collections.abc import Sequence
from pathlib import Path

DELIMITER = "=" * 80 + "\n"

_PRIMITIVES = frozenset(
    {
        "bool",
        "byte",
        "char",
        "float32",
        "float64",
        "int8",
        "uint8",
        "int16",
        "uint16",
        "int32",
        "uint32",
        "int64",
        "uint64",
        "string",
        "wstring",
    }
)
# A field line: optional indentation, the type (maybe with an array suffix), whitespace.
# Same rule as rosbag2's, so the dependency set (and hence the text) is the same.
_FIELD_TYPE = re.compile(r"(?:^|\n)\s*([a-zA-Z0-9_/]+)(?:\[[^\]]*\])?\s+")
_NAME = r"[a-zA-Z][a-zA-Z0-9_]*"
_TYPE_2 = re.compile(rf"^({_NAME})/({_NAME})$")
_TYPE_3 = re.compile(rf"^({_NAME})/({_NAME})/({_NAME})$")
_MAX_DEPTH = 50


class DefinitionNotFoundError(LookupError):
    """No ``.msg`` file for a type (or one of its nested types) under any prefix."""


def split_type_name(type_name: str) -> tuple[str, str, str]:
    """``"sensor_msgs/msg/Imu"`` or ``"sensor_msgs/Imu"`` -> ``("sensor_msgs", "msg", "Imu")``.

    Raises ValueError for a name that is not a ROS interface type name.
    """
    if m := _TYPE_3.match(type_name):
        return m.group(1), m.group(2), m.group(3)
    if m := _TYPE_2.match(type_name):
        return m.group(1), "msg", m.group(2)
    raise ValueError(f"not a ROS message type name: {type_name!r}")


def normalize_type_name(type_name: str) -> str:
    """The ``pkg/msg/Type`` form rosbag2 uses for schema and topic type names."""
    pkg, ns, name = split_type_name(type_name)
    return f"{pkg}/{ns}/{name}"


def import_message_class(type_name: str) -> type:
    """The Python class of a message type (``pkg/msg/Type``) from its generated package.

    Raises ImportError (no such package) or AttributeError (no such type in it).
    """
    pkg, ns, name = split_type_name(type_name)
    module = importlib.import_module(f"{pkg}.{ns}")
    cls = getattr(module, name, None)
    if cls is None:
        raise AttributeError(f"{pkg}.{ns} has no type {name}")
    return cls


def ament_prefixes(env: dict[str, str] | None = None) -> list[Path]:
    """Prefixes to search: ``AMENT_PREFIX_PATH`` in order, then ``$VIRTUAL_ENV`` (wheels)."""
    env = dict(os.environ) if env is None else env
    prefixes = [Path(p) for p in env.get("AMENT_PREFIX_PATH", "").split(os.pathsep) if p]
    if env.get("VIRTUAL_ENV"):
        prefixes.append(Path(env["VIRTUAL_ENV"]))
    unique: list[Path] = []
    for p in prefixes:
        if p not in unique:
            unique.append(p)
    return unique


def msg_dependencies(text: str, package: str) -> list[str]:
    """Nested message types named in a ``.msg`` text, as sorted ``pkg/Type`` names."""
    deps: set[str] = set()
    for m in _FIELD_TYPE.finditer(text):
        field_type = m.group(1)
        if field_type in _PRIMITIVES:
            continue
        deps.add(field_type if "/" in field_type else f"{package}/{field_type}")
    return sorted(deps)


class MessageDefinitionSource:
    """Finds ``.msg`` files and builds rosbag2's full definition text; caches both."""

    def __init__(self, prefixes: Sequence[os.PathLike | str] | None = None) -> None:
        self._prefixes = [Path(p) for p in prefixes] if prefixes is not None else ament_prefixes()
        self._files: dict[tuple[str, str, str], str] = {}
        self._full: dict[str, str] = {}

    def msg_text(self, type_name: str) -> str:
        """The ``.msg`` file of one type, verbatim. Raises DefinitionNotFoundError."""
        key = split_type_name(type_name)
        if key not in self._files:
            pkg, ns, name = key
            for prefix in self._prefixes:
                path = prefix / "share" / pkg / ns / f"{name}.msg"
                if path.is_file():
                    self._files[key] = path.read_text(encoding="utf-8")
                    break
            else:
                raise DefinitionNotFoundError(
                    f"no {pkg}/{ns}/{name}.msg under share/ of {len(self._prefixes)} prefixes "
                    "(AMENT_PREFIX_PATH)"
                )
        return self._files[key]

    def full_text(self, type_name: str) -> str:
        """rosbag2's ``ros2msg`` schema text of ``type_name`` with every nested definition.

        Raises DefinitionNotFoundError (naming the missing type) or ValueError (bad name).
        """
        root = normalize_type_name(type_name)
        if root in self._full:
            return self._full[root]
        seen: set[str] = set()

        def append(name: str, depth: int) -> str:
            if depth <= 0:
                raise DefinitionNotFoundError(f"definition of {root} nests too deeply")
            text = self.msg_text(name)
            pkg = split_type_name(name)[0]
            out = text
            for dep in msg_dependencies(text, pkg):
                if dep not in seen:
                    seen.add(dep)
                    out += "\n" + DELIMITER + f"MSG: {dep}\n" + append(dep, depth - 1)
            return out

        try:
            full = append(root, _MAX_DEPTH)
        except DefinitionNotFoundError as exc:
            raise DefinitionNotFoundError(f"{root}: {exc}") from None
        self._full[root] = full
        return full


def first_field_is_header(definition_text: str) -> bool:
    """True when the first field of the root message is a ``std_msgs/Header``.

    Then the serialized CDR message starts (after the 4-byte encapsulation) with the header
    stamp: int32 sec, uint32 nanosec.
    """
    root = definition_text.split(DELIMITER, 1)[0]
    for raw in root.splitlines():
        line = raw.split("#", 1)[0].strip()
        if not line:
            continue
        parts = line.split()
        if len(parts) >= 3 and parts[2].startswith("="):
            continue  # a constant, not a field
        if "=" in line and len(parts) >= 2 and "=" in parts[1]:
            continue  # constant written without spaces ("uint8 A=1")
        return parts[0] in ("std_msgs/Header", "Header")
    return False


def cdr_header_stamp_ns(data: bytes | memoryview) -> int | None:
    """The header stamp (ns) of a serialized message whose first field is a Header.

    None when the bytes are too short or the stamp is negative (not a usable time).
    """
    if len(data) < 12:
        return None
    little = data[1] in (0x01, 0x03)  # CDR_LE / PL_CDR_LE encapsulation identifiers
    sec, nsec = struct.unpack_from("<iI" if little else ">iI", data, 4)
    if sec < 0 or nsec >= 1_000_000_000:
        return None
    return sec * 1_000_000_000 + nsec
