# pixhawk_imu: Pixhawk 6X MAVLink (HIGHRES_IMU + ATTITUDE_QUATERNION) -> sensor_msgs/Imu (FLU/ENU).
pixhawk_imu:
  ros__parameters:
    device: /dev/ttyACM1          # Pixhawk USB (or udpin:0.0.0.0:14550 over Ethernet)
    baud: 921600
    imu_message: HIGHRES_IMU      # or SCALED_IMU (milli-g, milli-rad/s)
    source_system: 1              # Pixhawk sysid / component (0 = any)
    source_component: 1
    system_id: 1
    component_id: 192             # MAV_COMP_ID_ONBOARD_COMPUTER2 (the bridge is 191)
    request_rate_hz: 100.0        # MAV_CMD_SET_MESSAGE_INTERVAL on connect (0 = leave as is)
    attitude_timeout_s: 0.1       # older attitude: orientation_covariance[0] = -1
    # 1-sigma noise, rad / rad/s / m/s^2 (ICM-42688-class IMU and the EKF2 attitude)
    orientation_stddev: [0.01, 0.01, 0.03]        # roll, pitch, yaw (yaw: magnetometer)
    angular_velocity_stddev: [0.003, 0.003, 0.003]
    linear_acceleration_stddev: [0.05, 0.05, 0.05]
    data_timeout_s: 0.5
    reconnect_period_s: 1.0
    diagnostics_period_s: 1.0
