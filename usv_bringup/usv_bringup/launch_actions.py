"""launch_ros actions for the nodes of usv_bringup.stack (used by the packages' launch files).

Imports launch and launch_ros, so only launch files import this module (on the boat; neither
is on PyPI).
"""

from __future__ import annotations

import dataclasses
import os
import pathlib
import tempfile
import typing

from launch.actions import ExecuteProcess
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node

from usv_bringup.fleet_stack import one_boat_nodes
from usv_bringup.launcher import executable_path
from usv_bringup.stack import SIM, StackOptions, teensy_standin

#: Launch arguments: the fields of StackOptions but the profile, with its defaults (strings, as
#: launch passes them), so that launch files and scripts/mission.sh share one set of defaults.
ARGUMENTS = {
    f.name: str(f.default)
    for f in dataclasses.fields(StackOptions)
    if f.name not in ("profile", "config")
}


def _parse(text: str, kind: type):
    """A launch argument (a string) as the StackOptions field type ``kind``."""
    if kind is bool:
        if text.lower() not in ("true", "false", "1", "0"):
            raise ValueError(f"expected true or false, got '{text}'")
        return text.lower() in ("true", "1")
    return kind(text)


def options_from(context, profile: str) -> StackOptions:
    """StackOptions from the launch arguments of ``context``."""
    kinds = typing.get_type_hints(StackOptions)
    values = {
        name: _parse(context.perform_substitution(LaunchConfiguration(name)), kinds[name])
        for name in ARGUMENTS
    }
    return StackOptions(profile=profile, **values)


def stack_actions(options: StackOptions) -> list:
    """One launch_ros Node per stack node, plus the Teensy stand-in in simulation.

    With a namespace or a boat number (one boat of a fleet per machine) the nodes are
    ``fleet_stack.one_boat_nodes``': each in the namespace, its parameter files rewritten under
    ``/**`` into a temporary directory (a file keyed ``ekf:`` does not reach ``/boat1/ekf``)."""
    actions = []
    if options.profile == SIM:
        program = teensy_standin(options)
        actions.append(
            ExecuteProcess(
                cmd=[str(executable_path(program.package, program.executable)), *program.args],
                name=program.name,
                output="screen",
            )
        )
    generated = pathlib.Path(tempfile.gettempdir(), f"usv-launch-{os.getpid()}")
    for spec in one_boat_nodes(options, generated):
        remaps = dict(spec.remaps)
        namespace = remaps.pop("__ns", "")
        actions.append(
            Node(
                package=spec.package,
                executable=spec.executable,
                name=spec.name,
                **({"namespace": namespace} if namespace else {}),
                parameters=[*spec.params_files, spec.params],
                remappings=list(remaps.items()),
                output="screen",
            )
        )
    return actions
