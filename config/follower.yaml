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
    progress_timeout: 30.0     # s without progress_distance of progress -> advance past (0 = never)
    progress_distance: 0.5     # m
    # --- obstacle avoidance on scan (usv_control.avoidance; README "Obstacles") ------------
    mission_file: ""           # the water and dead zones it keeps to; '' = no map
    avoidance:
      enabled: true
      clearance: 2.0           # m, hull to any return
      margin: 0.6              # m, planning margin on the clearance
      still_margin: 0.6        # m, ... for an object seen still for 3 s (a buoy; <= margin)
      hull_radius: 0.5122499389946279  # m, the hull's far corner (usv_common.vehicle)
      horizon: 12.0            # s, velocity-obstacle look-ahead
      still_horizon: 3.0       # s, a still object: straight run checked (the path: horizon)
      heading_step_deg: 7.5
      max_speed: 0.8           # m/s
      map_tolerance: 0.75      # m: returns this close to the mapped shore are the map
      map_margin: 0.8          # m, centre from land and dead zones while avoiding
      map_lookahead: 5.0       # s
      cluster_gap: 1.0         # m
      track_gate: 2.5          # m
      track_timeout: 2.0       # s
      head_on_angle_deg: 30.0  # deg from a reciprocal course
      head_on_speed: 0.5       # m/s
      blocked_time: 40.0       # s avoiding without progress -> skip ahead
      blocked_progress: 2.0    # m
      event_gap: 5.0           # s clear before avoiding again is a new event
      scan_timeout: 1.0        # s
      laser_frame: ""          # a scan frame other than base_link ...
      laser_pose: [0.0, 0.0, 0.0]  # ... at [x, y, yaw] in base_link
