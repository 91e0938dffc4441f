"""Facts shared by every node of the USV stack, with no dependency on rclpy.

Modules
-------
topics   : topic and service names (relative, so a fleet can namespace each boat).
frames   : frame ids (REP-103/105) and planar angle / quaternion conversions.
geodesy  : WGS84 <-> ``map`` (local ENU at the mission datum); the only place that converts.
vehicle  : the hull, its thruster geometry and limits, and the thruster matrix B.
ros      : rclpy helpers (parameters from dataclasses, QoS profiles, node main). Nodes only.
"""
