"""EKF fusing the IMU and RTK GPS into odometry in the map frame (filterpy)."""
