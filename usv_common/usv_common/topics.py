"""Topic and service names of the stack (SPEC section 2).

Names are relative so that a fleet can run each boat under its own namespace; ``/clock`` and
``/diagnostics`` are absolute by ROS convention.
"""

IMU = "imu/data"
GPS_FIX = "gps/fix"
ODOMETRY = "odometry/filtered"
COVERAGE_PLAN = "coverage/plan"
COVERAGE_PATH = "coverage/path"
CMD_WRENCH = "cmd_wrench"
THRUSTER_COMMAND = "thrusters/command"
THRUSTER_PWM = "thrusters/pwm"
FOLLOWER_STATUS = "follower/status"
GROUND_TRUTH = "sim/ground_truth"
SCAN = "scan"  # sensor_msgs/LaserScan in base_link (or a frame given by the message): the lidar
OBSTACLES_TRUTH = (
    "sim/obstacles"  # usv_msgs/ObstacleArray: the simulator's true obstacles (scoring)
)
#: usv_msgs/ObstacleArray (map, latched): the still objects the follower's avoidance layer has
#: seen (its estimate, not the truth; kind "still"), what a re-clean plan keeps clear of.
AVOIDANCE_STILL_OBJECTS = "avoidance/still_objects"
CLOCK = "/clock"
DIAGNOSTICS = "/diagnostics"
STOP = "thrusters/stop"  # std_msgs/Bool: true = neutral thrust until false (teensy_bridge)
THRUSTER_ARM = "thrusters/arm"  # std_srvs/SetBool: false = neutral until true (teensy_bridge)
BATTERY = "battery"  # sensor_msgs/BatteryState: the power module (simulator), operator_station
ROSOUT = "/rosout"  # rcl_interfaces/Log: the nodes' log lines (operator_station's event pane)

PLAN_MISSION_SERVICE = "coverage/plan_mission"  # usv_msgs/srv/PlanMission
BATTERY_RECHARGE_SERVICE = "battery/recharge"  # std_srvs/Trigger: refill at home (simulator)
FOLLOWER_COMMAND_SERVICE = "follower/command"  # usv_msgs/srv/FollowerCommand (operator_station)

#: Every topic the stack itself publishes: the recorder's default set.
ALL = (
    IMU,
    GPS_FIX,
    ODOMETRY,
    COVERAGE_PLAN,
    COVERAGE_PATH,
    CMD_WRENCH,
    THRUSTER_COMMAND,
    THRUSTER_PWM,
    FOLLOWER_STATUS,
    GROUND_TRUTH,
    OBSTACLES_TRUTH,
    AVOIDANCE_STILL_OBJECTS,
    BATTERY,
    STOP,
    CLOCK,
    DIAGNOSTICS,
)

#: Published but not recorded by default: 720 ranges at 10 Hz are ~30 kB/s, a 30-min mission
#: ~55 MB (add it to the recorder's topics to keep the raw scans; sim/obstacles is recorded).
NOT_RECORDED = (SCAN,)
