"""Health levels of the drivers' diagnostics, without ROS (diagnostic_msgs/DiagnosticStatus)."""

from enum import IntEnum


class Level(IntEnum):
    """diagnostic_msgs/DiagnosticStatus levels."""

    OK = 0
    WARN = 1
    ERROR = 2
