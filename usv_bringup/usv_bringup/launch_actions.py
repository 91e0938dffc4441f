"""launch_ros actions for the nodes of usv_bringup.stack (used by the packages' launch files).

Imports launch and launch_ros, so only launch files import this module (on the boat; neither
is on PyPI).
"""

from __future__ import annotations

import math

from launch.actions import ExecuteProcess
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node

from usv_bringup.launcher import executable_path
from usv_bringup.stack import SIM, StackOptions, stack_nodes, teensy_standin

#: Launch arguments and their defaults (strings, as launch passes them).
ARGUMENTS = {
    "mission_file": "",
    "gains": "default",
    "real_time_factor": "1.0",
    "wind_speed": "0.0",
    "wind_direction": "0.0",
    "seed": "0",
    "teensy_device": "/tmp/usv_teensy_standin",
    "bag_output": "",
    # The operator's web page (usv_bringup operator_station); the follower then waits for start.
    "operator": "true",
    "operator_host": "127.0.0.1",
    "operator_port": "8080",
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
        wind_direction=float(value["wind_direction"]) % (2.0 * math.pi),
        seed=int(value["seed"]),
        teensy_device=value["teensy_device"],
        bag_output=value["bag_output"],
        operator=value["operator"].strip().lower() in ("true", "1", "yes"),
        operator_host=value["operator_host"],
        operator_port=int(value["operator_port"]),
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
