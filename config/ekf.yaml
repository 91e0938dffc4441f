# State estimation EKF (usv_estimation ekf): documented defaults.
#   ros2 run usv_estimation ekf --ros-args --params-file config/ekf.yaml
# Units SI, angles rad. Sensor noise is taken from each message's covariance; the values below
# are floors, unmodelled-motion densities, priors, and the outlier-gate rule.
ekf:
  ros__parameters:
    # --- map frame and output ----------------------------------------------------------------
    # where map is: one of mission_file or datum is required (the stack passes the mission)
    mission_file: ""            # GeoJSON mission: its usv.datum is the map origin (wins)
    datum: []                   # [lat, lon] deg WGS84, the map origin without a mission file
    publish_rate_hz: 25.0       # odometry/filtered on the stamp grid; the follower runs on each one
    fix_hold_s: 0.5             # a fix ahead of the IMU waits (<= 0.5 s) for the IMU to reach its stamp
    publish_tf: true            # map -> base_link, where tf2_ros is installed (the boat)
    map_frame: map
    base_frame: base_link

    # --- geometry (base_link, x fwd, y left, z up; m) -----------------------------------------
    gps_lever_arm: [0.0, 0.0, 0.0]   # RTK antenna; must match the boat (sim: gps.antenna_x/y,
                                     #   antenna_height is the height above water, not base_link)
    imu_position: [0.0, 0.0, 0.0]    # Pixhawk; x, y remove the centripetal term of an offset IMU
    tilt_smoothing_s: 0.5            # s, roll/pitch for levelling: gyro-integrated, pulled to the
                                     #   IMU attitude (averages its noise; 0 = attitude as is)

    # --- process noise ---------------------------------------------------------------------------
    accel_noise_floor: 0.02     # m/s^2, lowest per-sample accelerometer sigma believed
    gyro_noise_floor: 0.001     # rad/s
    accel_process_psd: 1.0e-4   # (m/s^2)^2/Hz, horizontal acceleration the IMU does not explain
    gyro_process_psd: 1.0e-6    # (rad/s)^2/Hz
    accel_bias_walk: 1.0e-6     # (m/s^2)^2/s  (sim: accel_bias_walk 1e-3 m/s^2/sqrt(s))
    gyro_bias_walk: 1.0e-8      # (rad/s)^2/s  (sim: gyro_bias_walk 1e-4 rad/s/sqrt(s))
    attitude_bias_walk: 1.0e-7  # rad^2/s, drift of the autopilot's heading reference
    stale_imu_accel_psd: 0.5    # (m/s^2)^2/Hz, constant-velocity model when the IMU is silent

    # --- start ------------------------------------------------------------------------------------
    init_position_sigma: 5.0        # m, added to the first fix: one fix cannot prove its claimed accuracy
    init_velocity_sigma: 0.5        # m/s
    init_accel_bias_sigma: 0.1      # m/s^2
    init_gyro_bias_sigma: 0.01      # rad/s
    init_attitude_bias_sigma: 0.01  # rad, heading offset of the IMU attitude (raise if uncalibrated mag)
    unknown_yaw_sigma: 3.0          # rad, when the IMU gives no orientation

    # --- measurements -----------------------------------------------------------------------------
    min_gps_sigma: 0.005        # m, floor on the fix sigma (also floored per status: usv_common.gnss)
    min_yaw_sigma: 0.002        # rad, floor on the attitude yaw sigma
    attitude_period_s: 0.1      # s between attitude yaw updates (autopilot attitude is correlated)

    # --- outlier gate: chi-square on the innovation, and the way back in -----------------------
    gps_gate_d2: 16.0           # 2 dof: P(false reject) = 3e-4
    attitude_gate_d2: 16.0      # 1 dof: 4 sigma
    gate_reset_s: 5.0           # rejected fixes agreeing with each other for 5 s re-anchor the filter
    gps_consistency_m: 0.5      # "agreeing": each within 0.5 m of the run's mean residual
    attitude_consistency_rad: 0.05

    # --- timing -----------------------------------------------------------------------------------
    max_predict_step_s: 0.05    # s, longest single prediction step
    predict_period_s: 0.0       # s, IMU samples integrated per prediction (0: one each; the sim: 0.04)
    max_gap_s: 5.0              # s with no sample at all: restart from the next fix
    imu_timeout_s: 0.5          # s without IMU -> constant-velocity prediction
    max_gps_lag_s: 1.0          # fix up to 1 s behind the filter: lag-compensated update (at a
                                #   real-time factor 10, 50 ms wall of DDS skew is 0.5 s sim)
    max_future_s: 0.5           # stamps further ahead of the node clock are dropped
    max_age_s: 5.0              # stamps older than this behind the node clock are dropped (sim s:
                                #   0.5 s of wall backlog at a real-time factor 10)
    heave_sigma: 0.05           # m, reported z sigma (water plane, not estimated)
