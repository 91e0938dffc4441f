"""rclpy helpers shared by the nodes: typed parameters, QoS profiles, the node main loop.

Only nodes import this subpackage; the algorithm cores never do.
"""
