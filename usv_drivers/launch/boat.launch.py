"""The stack on the boat (apt Jazzy):

    ros2 launch usv_drivers boat.launch.py mission_file:=/path/to/lake.geojson gains:=experiment

Same source as the simulation (usv_common.stack), profile "boat": pixhawk_imu and rtk_gps in
place of the simulator, the Teensy on teensy_device (default /dev/ttyACM0), wall-clock time.
Device paths and all other parameters come from the config/*.yaml files installed with usv_msgs.
"""

from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument, OpaqueFunction

from usv_common.ros.launch import ARGUMENTS, options_from, stack_actions
from usv_common.stack import BOAT

BOAT_DEFAULTS = {**ARGUMENTS, "gains": "experiment", "teensy_device": "/dev/ttyACM0"}


def generate_launch_description() -> LaunchDescription:
    return LaunchDescription(
        [DeclareLaunchArgument(k, default_value=v) for k, v in BOAT_DEFAULTS.items()]
        + [OpaqueFunction(function=lambda context: stack_actions(options_from(context, BOAT)))]
    )
