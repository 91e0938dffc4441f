"""The stack on the boat (apt Jazzy):

    ros2 launch usv_bringup boat.launch.py mission_file:=/path/to/lake.geojson gains:=experiment

Same source as the simulation (usv_bringup.stack), profile "boat": pixhawk_imu and rtk_gps in
place of the simulator, the Teensy on teensy_device (default: the bridge's device parameter,
config/teensy_bridge.yaml), wall-clock time.
Device paths and all other parameters come from the config/*.yaml files installed with usv_bringup.
A fleet on one DDS domain, one boat per NUC: boat:=K (its nodes under /boatK, following the share
the fleet_coordinator sends it) and, on one of them, fleet:=N (the coordinator for boat1..boatN);
namespace and home as for sim.launch.py (usv_bringup.fleet_stack.one_boat_nodes).

The operator station (operator_station: the web page to edit, plan, start, pause, resume, call
home and stop) starts too, on operator_host:operator_port (default 127.0.0.1:8080; its token is
printed in its log, or set USV_OPERATOR_TOKEN), and the follower waits for its Start;
operator:=false leaves it out (the boat then starts on the plan, as scripts/mission.sh does).
"""

from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument, OpaqueFunction

from usv_bringup.launch_actions import ARGUMENTS, options_from, stack_actions
from usv_bringup.stack import BOAT

BOAT_DEFAULTS = {**ARGUMENTS, "gains": "experiment", "operator": "true"}


def generate_launch_description() -> LaunchDescription:
    return LaunchDescription(
        [DeclareLaunchArgument(k, default_value=v) for k, v in BOAT_DEFAULTS.items()]
        + [OpaqueFunction(function=lambda context: stack_actions(options_from(context, BOAT)))]
    )
