"""The stack on the boat (apt Jazzy):

    ros2 launch usv_bringup boat.launch.py mission_file:=/path/to/lake.geojson gains:=experiment

Same source as the simulation (usv_bringup.stack), profile "boat": pixhawk_imu and rtk_gps in
place of the simulator, the Teensy on teensy_device (default: the bridge's device parameter,
config/teensy_bridge.yaml), wall-clock time.
Device paths and all other parameters come from the config/*.yaml files installed with usv_bringup.
"""

from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument, OpaqueFunction

from usv_bringup.launch_actions import ARGUMENTS, options_from, stack_actions
from usv_bringup.stack import BOAT

BOAT_DEFAULTS = {**ARGUMENTS, "gains": "experiment"}


def generate_launch_description() -> LaunchDescription:
    return LaunchDescription(
        [DeclareLaunchArgument(k, default_value=v) for k, v in BOAT_DEFAULTS.items()]
        + [OpaqueFunction(function=lambda context: stack_actions(options_from(context, BOAT)))]
    )
