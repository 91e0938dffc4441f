"""Hull simulator: 3-DOF dynamics, drag, disturbances, wind and current, thrusters, IMU and RTK
GPS sensors, and the sim clock.

Cores (no rclpy): environment, dynamics, sensors, simulation.
Node: simulator_node (executable ``simulator``).
"""
