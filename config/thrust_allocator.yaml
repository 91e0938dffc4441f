# thrust_allocator (usv_control): body wrench (geometry_msgs/WrenchStamped, base_link) ->
# four thruster forces (usv_msgs/ThrusterCommand, N), by usv_control.allocation on the vehicle
# of usv_common.vehicle. Equal to the node's defaults (AllocatorConfig).
#   thrust_allocator --ros-args --params-file config/thrust_allocator.yaml
/**/thrust_allocator:
  ros__parameters:
    wrench_timeout: 0.5        # s without a valid cmd_wrench -> zero thrust
    watchdog_hz: 10.0          # Hz, rate of that check
