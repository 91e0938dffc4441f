"""The ``ekf`` node over real DDS: odometry out of IMU and GPS in, bad messages dropped."""

from __future__ import annotations

import math
import time

import numpy as np
import pytest

from support.nodes import DATUM_PARAMS
from usv_common import topics
from usv_common.frames import yaw_to_quaternion
from usv_common.geodesy import LocalFrame
from usv_common.ros.qos import COMMAND, SENSOR

pytestmark = pytest.mark.ros

DATUM = LocalFrame(*DATUM_PARAMS["datum"])
BOAT_XY = (5.0, -3.0)  # m, base_link of a boat at rest
BOAT_YAW = 0.7  # rad
LEVER = (0.3, 0.1, 0.0)  # m, antenna in base_link


def _stamp(msg_stamp, t: float) -> None:
    msg_stamp.sec = int(math.floor(t))
    msg_stamp.nanosec = int(round((t - math.floor(t)) * 1e9)) % 1_000_000_000


def imu_msg(t: float):
    from sensor_msgs.msg import Imu

    m = Imu()
    _stamp(m.header.stamp, t)
    m.header.frame_id = "imu_link"
    m.orientation.x, m.orientation.y, m.orientation.z, m.orientation.w = yaw_to_quaternion(BOAT_YAW)
    m.orientation_covariance = list(np.diag([1e-4, 1e-4, 1e-4]).ravel())
    m.angular_velocity_covariance = list(np.diag([4e-6] * 3).ravel())
    m.linear_acceleration.z = 9.80665
    m.linear_acceleration_covariance = list(np.diag([2.5e-3] * 3).ravel())
    return m


def gps_msg(t: float):
    from sensor_msgs.msg import NavSatFix, NavSatStatus

    c, s = math.cos(BOAT_YAW), math.sin(BOAT_YAW)
    ax = BOAT_XY[0] + c * LEVER[0] - s * LEVER[1]
    ay = BOAT_XY[1] + s * LEVER[0] + c * LEVER[1]
    lat, lon = DATUM.to_geodetic(ax, ay)
    m = NavSatFix()
    _stamp(m.header.stamp, t)
    m.header.frame_id = "gps_link"
    m.status.status = NavSatStatus.STATUS_GBAS_FIX
    m.latitude, m.longitude, m.altitude = float(lat), float(lon), 0.3
    m.position_covariance = list(np.diag([4e-4, 4e-4, 1.6e-3]).ravel())
    m.position_covariance_type = NavSatFix.COVARIANCE_TYPE_DIAGONAL_KNOWN
    return m


def bad_messages(t: float):
    """One of each fault the node must drop (stamps relative to the good stream at ``t``)."""
    nan_imu = imu_msg(t + 0.001)
    nan_imu.angular_velocity.z = math.nan
    zero_cov = imu_msg(t + 0.002)
    zero_cov.linear_acceleration_covariance = [0.0] * 9
    old_imu = imu_msg(t - 6.0)  # beyond max_age_s (5 s) behind the clock
    future_imu = imu_msg(t + 60.0)
    unknown = gps_msg(t + 0.003)
    unknown.status.status = 7
    neg_cov = gps_msg(t + 0.004)
    neg_cov.position_covariance = list(np.diag([-1.0, -1.0, 1.0]).ravel())
    inf_fix = gps_msg(t + 0.005)
    inf_fix.latitude = math.inf
    no_fix = gps_msg(t + 0.006)  # not bad: an outage sample, logged at info level
    no_fix.status.status = -1
    no_fix.latitude = no_fix.longitude = no_fix.altitude = math.nan
    return [nan_imu, zero_cov, old_imu, future_imu], [unknown, neg_cov, inf_fix, no_fix]


def drive(
    ros_node, clock_pub, t0: float, duration: float, sim: bool, bad_every: int = 0, until=None
):
    """Publish a 100 Hz IMU and a 10 Hz GPS (and /clock if ``sim``) for ``duration`` s, then on
    (up to 15 s more, for a loaded machine) until ``until()`` holds."""
    from rosgraph_msgs.msg import Clock
    from sensor_msgs.msg import Imu, NavSatFix

    imu_pub = ros_node.create_publisher(Imu, topics.IMU, SENSOR)
    gps_pub = ros_node.create_publisher(NavSatFix, topics.GPS_FIX, SENSOR)
    start = time.monotonic()
    k = 0
    while time.monotonic() - start < duration or (
        until is not None and not until() and time.monotonic() - start < duration + 15.0
    ):
        t = t0 + 0.01 * k if sim else ros_node.get_clock().now().nanoseconds * 1e-9
        if sim:
            c = Clock()
            _stamp(c.clock, t)
            clock_pub.publish(c)
        imu_pub.publish(imu_msg(t))
        if k % 10 == 5:
            gps_pub.publish(gps_msg(t))
        if bad_every and k % bad_every == 7:
            bad_imu, bad_gps = bad_messages(t)
            for m in bad_imu:
                imu_pub.publish(m)
            for m in bad_gps:
                gps_pub.publish(m)
        ros_node.executor_.spin_once(timeout_sec=0.0)
        k += 1
        time.sleep(0.01)


def collect_odometry(ros_node):
    from nav_msgs.msg import Odometry

    received = []
    ros_node.create_subscription(Odometry, topics.ODOMETRY, received.append, COMMAND)
    return received


def odometry_faults(msg, t_min: float) -> list[str]:
    """What is wrong with an odometry message of the boat at rest (empty if nothing)."""
    faults = []
    if msg.header.frame_id != "map" or msg.child_frame_id != "base_link":
        faults.append(f"frames {msg.header.frame_id} -> {msg.child_frame_id}")
    p = msg.pose.pose.position
    if math.hypot(p.x - BOAT_XY[0], p.y - BOAT_XY[1]) >= 0.05:
        faults.append(f"position ({p.x:.3f}, {p.y:.3f})")
    q = msg.pose.pose.orientation
    yaw = math.atan2(2.0 * (q.w * q.z + q.x * q.y), 1.0 - 2.0 * (q.y * q.y + q.z * q.z))
    if abs(yaw - BOAT_YAW) >= math.radians(2.0):
        faults.append(f"yaw {yaw:.4f}")
    cov = np.array(msg.pose.covariance).reshape(6, 6)
    if not (np.all(np.isfinite(cov)) and np.all(np.diag(cov) > 0.0)):
        faults.append(f"pose covariance diagonal {np.diag(cov)}")
    elif not (math.sqrt(cov[0, 0]) < 0.05 and math.sqrt(cov[5, 5]) < math.radians(3.0)):
        faults.append(f"pose sigmas {np.sqrt(np.diag(cov))}")
    if not np.all(np.isfinite(msg.twist.covariance)):
        faults.append("twist covariance not finite")
    v = msg.twist.twist.linear
    if abs(v.x) >= 0.1 or abs(v.y) >= 0.1:
        faults.append(f"velocity ({v.x:.3f}, {v.y:.3f}) at rest")
    stamp = msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9
    if stamp < t_min:
        faults.append(f"stamp {stamp} before {t_min}")
    return faults


def test_odometry_from_imu_and_gps_and_bad_messages_dropped(node_process, ros_node):
    ekf = node_process(
        "usv_estimation",
        "ekf",
        params={**DATUM_PARAMS, "gps_lever_arm": list(LEVER), "publish_rate_hz": 20.0},
    )
    assert ekf.wait_for_output("odometry at", timeout=20.0), ekf.output()
    received = collect_odometry(ros_node)
    t0 = ros_node.get_clock().now().nanoseconds * 1e-9
    drive(
        ros_node, None, t0, duration=4.0, sim=False, bad_every=20, until=lambda: len(received) > 40
    )
    assert ros_node.spin_until(lambda: len(received) >= 20, timeout=5.0), ekf.output()
    assert ekf.alive()
    faults = odometry_faults(received[-1], t0)
    assert not faults, (faults, ekf.output())
    stamps = [m.header.stamp.sec + m.header.stamp.nanosec * 1e-9 for m in received]
    assert all(b > a for a, b in zip(stamps, stamps[1:], strict=False))
    out = ekf.output()
    for words in (
        "no fix: gps: receiver reports no fix",  # info and warnings from one node: rclpy is picky
        "angular_velocity is not a finite",
        "not positive definite",
        "unknown NavSatStatus status 7",
        "latitude/longitude not finite",
        "too old",  # the IMU sample 5 s behind the clock: stale, not "out of order"
    ):
        assert words in out, out  # fmt: skip
    # Throttled: twenty or more of each fault were sent; each kind is logged once per 5 s.
    # (4 s of driving, 20 s on a loaded machine at most: 1 to 4 lines of each kind.)
    assert 1 <= out.count("angular_velocity is not a finite") <= 4
    assert out.count("dropped: imu:") <= 16 and out.count("dropped: gps:") <= 12
    assert "out of order" not in out


def test_runs_on_sim_time(node_process, ros_node):
    from rosgraph_msgs.msg import Clock

    ekf = node_process(
        "usv_estimation",
        "ekf",
        params={**DATUM_PARAMS, "gps_lever_arm": list(LEVER), "use_sim_time": True},
    )
    assert ekf.wait_for_output("odometry at", timeout=20.0), ekf.output()
    received = collect_odometry(ros_node)
    clock_pub = ros_node.create_publisher(Clock, topics.CLOCK, 10)
    t0 = 1000.0  # sim time far from wall time: stamps must follow the clock, not the wall
    drive(ros_node, clock_pub, t0, duration=3.0, sim=True, until=lambda: len(received) > 40)
    assert ros_node.spin_until(lambda: len(received) >= 20, timeout=5.0), ekf.output()
    faults = odometry_faults(received[-1], t0)
    assert not faults, (faults, ekf.output())
    last = received[-1].header.stamp.sec
    assert t0 <= last < t0 + 10.0


def test_bad_parameter_is_one_line_error(node_process):
    ekf = node_process(
        "usv_estimation", "ekf", params={**DATUM_PARAMS, "gps_lever_arm": [0.1, 0.2]}
    )
    ekf.proc.wait(20.0)
    out = ekf.output()
    assert ekf.stop() == 2
    assert "gps_lever_arm must be 3 finite numbers" in out and "Traceback" not in out


def test_datum_from_mission_file_or_parameter_and_none_built_in(tmp_path):
    from support.nodes import PAPER_LAKE
    from usv_common.ros.params import ConfigError
    from usv_estimation.ekf_node import map_frame

    frame = map_frame(str(PAPER_LAKE), [])
    assert [frame.datum_lat, frame.datum_lon] == DATUM_PARAMS["datum"]
    assert map_frame(str(PAPER_LAKE), [1.0, 2.0]).datum_lat == frame.datum_lat  # the file wins
    assert map_frame("", [45.0, 7.0]).datum_lon == 7.0
    bad = tmp_path / "broken.geojson"
    bad.write_text("{not json")
    for mission, datum, words in (
        (str(bad), [], "parameter 'mission_file'"),
        ("", [], "no map datum: set parameter 'mission_file'"),
        ("", [45.0], "'datum' must be [lat, lon]"),
        ("", [95.0, 7.0], "parameter 'datum'"),
    ):
        with pytest.raises(ConfigError) as err:
            map_frame(mission, datum)
        assert words in str(err.value) and "\n" not in str(err.value)


def test_config_file_declares_exactly_the_node_parameters():
    import dataclasses

    import yaml

    from support.nodes import CONFIG
    from usv_estimation.ekf_core import EkfConfig
    from usv_estimation.ekf_node import EkfNodeConfig

    params = yaml.safe_load((CONFIG / "ekf.yaml").read_text())["ekf"]["ros__parameters"]
    node_fields = {f.name for f in dataclasses.fields(EkfNodeConfig)}
    core_fields = {f.name for f in dataclasses.fields(EkfConfig)}
    assert set(params) == node_fields | core_fields  # no typo silently ignored, none missing
    core = EkfConfig(**{k: v for k, v in params.items() if k in core_fields})
    assert core == EkfConfig()  # the file documents the defaults
    EkfNodeConfig(**{k: v for k, v in params.items() if k in node_fields})


def test_transform_matches_the_odometry():
    """map -> base_link as broadcast where tf2_ros exists (not here): same pose as odometry."""
    from types import SimpleNamespace

    from nav_msgs.msg import Odometry
    from rclpy.serialization import deserialize_message

    from usv_common.ros.cdr import odometry_encoder
    from usv_estimation.ekf_node import EkfNode, EkfNodeConfig
    from usv_estimation.estimator import OdometryEstimate

    od = OdometryEstimate(
        stamp=12.25, x=3.0, y=-4.0, roll=0.01, pitch=-0.02, yaw=2.5, body_velocity=(0.5, 0.1),
        body_rates=(0.0, 0.0, 0.2), pose_covariance=np.eye(6).ravel(),
        twist_covariance=np.eye(6).ravel(), velocity_map=(0.0, 0.0),
    )  # fmt: skip
    shell = SimpleNamespace(cfg=EkfNodeConfig(), _odom_encoder=odometry_encoder("map", "base_link"))
    tf = EkfNode.transform_msg(shell, od)
    odom = EkfNode.odometry_msg(shell, od)
    # What the node publishes: the same message, as its bytes.
    assert deserialize_message(EkfNode.odometry_bytes(shell, od), Odometry) == odom
    assert (tf.header.frame_id, tf.child_frame_id) == ("map", "base_link")
    assert (tf.header.stamp.sec, tf.header.stamp.nanosec) == (12, 250_000_000)
    assert tf.header.stamp == odom.header.stamp
    p, q = odom.pose.pose.position, odom.pose.pose.orientation
    assert (tf.transform.translation.x, tf.transform.translation.y) == (p.x, p.y)
    r = tf.transform.rotation
    assert (r.x, r.y, r.z, r.w) == (q.x, q.y, q.z, q.w)
    assert (odom.twist.twist.linear.x, odom.twist.twist.angular.z) == (0.5, 0.2)
