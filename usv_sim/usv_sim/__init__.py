"""Hull simulator: 3-DOF dynamics, drag, disturbances, wind and current, thrusters, IMU and RTK GPS sensors, sim clock."""
