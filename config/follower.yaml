# path_follower (usv_control): the shipped tuning, equal to the node's defaults
# (usv_control.gains.FollowerGains, FollowerNodeConfig; tests/usv_bringup/test_params_files.py
# keeps them equal). The thesis' two gain sets are gains_sim.yaml and gains_experiment.yaml,
# layered on top of this file. Measured with scripts/bench_control.py.
#   path_follower --ros-args --params-file config/follower.yaml
# Units: eta m/s, k_f 1/m, k_p N/(m/s), k_i N/m, k_d N/(m/s^2), k_p_psi N m/rad,
# k_i_psi N m/(rad s), k_d_psi N m s/rad.
/**/path_follower:
  ros__parameters:
    rate_hz: 25.0              # most control cycles per second (one per odometry message, 25 Hz)
    watchdog_hz: 10.0          # node-clock cycles when no odometry comes (zero wrench, status)
    status_rate_hz: 10.0       # follower/status, and at once on a change of state
    odom_timeout: 0.5          # s; older odometry -> zero wrench (STOPPED)
    max_position_std: 0.5      # m; a less certain position -> zero wrench (STOPPED)
    path_source: plan          # coverage/plan (usv_msgs/CoveragePlan); 'path' = coverage/path
    eta: 0.5
    k_f: 8.0
    k_p: 20.0
    k_i: 2.0                   # removes the steady offset of wind and current
    k_d: 0.0
    k_p_psi: 5.0
    k_i_psi: 0.0
    k_d_psi: 1.0               # damps the yaw loop (k_p_psi alone rings)
    drag_feedforward: 1.0      # model hull drag at the desired velocity (usv_common.vehicle)
    integral_force_limit: 6.0  # N, anti-windup bound of the velocity integral term
    corner_radius: 0.25        # m; the rounded path passes within r tan(phi/4) <= r of each corner
    lateral_accel: 0.3         # m/s^2 on the corner arcs
    longitudinal_accel: 0.3    # m/s^2 along the path
    end_speed: 0.1             # m/s
    arrival_radius: 0.3        # m
    search_back: 0.5           # m of arc behind the progress
    search_ahead: 1.0          # m of arc ahead (below the 2 m lane spacing)

