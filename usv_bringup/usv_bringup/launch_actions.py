"""launch_ros actions for the nodes of usv_bringup.stack (used by the packages' launch files).

Imports launch and launch_ros, so only launch files import this module (on the boat; neither
is on PyPI).
"""

from __future__ import annotations

import dataclasses

from launch.actions import ExecuteProcess
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node

from usv_bringup.launcher import executable_path
from usv_bringup.stack import SIM, StackOptions, stack_nodes, teensy_standin

#: Launch arguments: the fields of StackOptions but the profile, with its defaults (strings, as
#: launch passes them), so that launch files and scripts/mission.sh share one set of defaults.
ARGUMENTS = {
    f.name: str(f.default)
    for f in dataclasses.fields(StackOptions)
    if f.name not in ("profile", "config")
}


def options_from(context, profile: str) -> StackOptions:
    """StackOptions from the launch arguments of ``context``."""
    value = {k: context.perform_substitution(LaunchConfiguration(k)) for k in ARGUMENTS}
    return StackOptions(
        profile=profile,
        mission_file=value["mission_file"],
        gains=value["gains"],
        real_time_factor=float(value["real_time_factor"]),
        wind_speed=float(value["wind_speed"]),
        wind_from_deg=float(value["wind_from_deg"]),
        seed=int(value["seed"]),
        teensy_device=value["teensy_device"],
        bag_output=value["bag_output"],
    )


def stack_actions(options: StackOptions) -> list:
    """One launch_ros Node per stack node, plus the Teensy stand-in in simulation."""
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
    actions += [
        Node(
            package=spec.package,
            executable=spec.executable,
            name=spec.name,
            parameters=[*spec.params_files, spec.params],
            remappings=list(spec.remaps.items()),
            output="screen",
        )
        for spec in stack_nodes(options)
    ]
    return actions
