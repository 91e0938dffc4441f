"""Simulated cleaning mission (apt Jazzy):

    ros2 launch usv_bringup sim.launch.py mission_file:=$PWD/config/missions/paper_lake.geojson

The node list, parameter files, overrides and remappings come from usv_bringup.stack, the source
scripts/mission.sh uses too, so the two cannot drift apart. Arguments (usv_bringup.launch_actions):
mission_file (required: its datum is the map origin), gains (default | sim | experiment),
real_time_factor, wind_speed (m/s), wind_from_deg (compass direction the wind blows FROM, deg
clockwise from north, as mission.sh --wind), seed, teensy_device (the stand-in's pty link),
bag_output; defaults are StackOptions' (usv_bringup.stack).
One boat of a fleet per machine: boat (K = 1..4), namespace (default boatK), home ("x,y" m in
map), fleet (N > 0: the fleet_coordinator for boat1..boatN runs here too); a namespaced stack
is its own world on /<ns>/clock (usv_bringup.fleet_stack.one_boat_nodes; README "Several boats").

The operator station (operator_station: the web page to edit, plan, start, pause, resume, call
home and stop) starts too, on operator_host:operator_port (default 127.0.0.1:8080; its token is
printed in its log, or set USV_OPERATOR_TOKEN), and the follower waits for its Start;
operator:=false leaves it out (the boat then starts on the plan, as scripts/mission.sh does).
"""

from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument, OpaqueFunction

from usv_bringup.launch_actions import ARGUMENTS, options_from, stack_actions
from usv_bringup.stack import SIM

SIM_DEFAULTS = {**ARGUMENTS, "operator": "true"}  # the operator station with the stack


def generate_launch_description() -> LaunchDescription:
    return LaunchDescription(
        [DeclareLaunchArgument(k, default_value=v) for k, v in SIM_DEFAULTS.items()]
        + [OpaqueFunction(function=lambda context: stack_actions(options_from(context, SIM)))]
    )
