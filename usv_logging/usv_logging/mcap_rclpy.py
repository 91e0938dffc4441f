"""rclpy QoS <-> the bag's QoS dicts (:mod:`usv_logging.mcap_bag`), for the two mcap nodes."""

from __future__ import annotations

from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

from usv_logging.mcap_bag import qos_dict


def offered_qos(p: QoSProfile) -> dict:
    """An endpoint's QoS as rosbag2 writes it in ``offered_qos_profiles``."""
    return qos_dict(
        history=p.history.name.lower(),
        depth=p.depth,
        reliability=p.reliability.name.lower(),
        durability=p.durability.name.lower(),
        deadline_ns=p.deadline.nanoseconds,
        lifespan_ns=p.lifespan.nanoseconds,
        liveliness=p.liveliness.name.lower(),
        liveliness_lease_duration_ns=p.liveliness_lease_duration.nanoseconds,
        avoid_ros_namespace_conventions=p.avoid_ros_namespace_conventions,
    )


def keep_last(reliability: str, durability: str, depth: int) -> QoSProfile:
    """Keep-last ``depth``; ``reliable`` or ``best_effort``, ``transient_local`` or ``volatile``."""
    return QoSProfile(
        history=HistoryPolicy.KEEP_LAST,
        depth=depth,
        reliability=ReliabilityPolicy.RELIABLE
        if reliability == "reliable"
        else ReliabilityPolicy.BEST_EFFORT,
        durability=DurabilityPolicy.TRANSIENT_LOCAL
        if durability == "transient_local"
        else DurabilityPolicy.VOLATILE,
    )
