"""The simulator node over real DDS: topics and conventions, bad commands, equal behaviour of
use_sim_time nodes at real-time factors 1 and 10, bad parameters."""

from __future__ import annotations

import json
import math
import re
import time

import pytest
import yaml
from nav_msgs.msg import Odometry
from rclpy.parameter import Parameter
from rclpy.qos import QoSProfile, ReliabilityPolicy
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import Imu, NavSatFix, NavSatStatus

from support.nodes import CONFIG, DATUM_PARAMS, MISSIONS
from usv_common import topics
from usv_common.frames import quaternion_to_yaw
from usv_common.geodesy import LocalFrame
from usv_common.ros.qos import COMMAND, SENSOR
from usv_msgs.msg import ThrusterCommand
from usv_sim.dynamics import HullParameters

pytestmark = pytest.mark.ros

SENSOR_DEPTH_1 = QoSProfile(depth=1, reliability=ReliabilityPolicy.BEST_EFFORT)
CALM = {"environment.disturbance_std": [0.0, 0.0, 0.0], "environment.disturbance_bound": [0.0] * 3}


def seconds(stamp) -> float:
    return stamp.sec + 1e-9 * stamp.nanosec


class Recorder:
    """Collects the simulator's four outputs on ``node``."""

    def __init__(self, node) -> None:
        self.imu: list[Imu] = []
        self.gps: list[NavSatFix] = []
        self.truth: list[Odometry] = []
        self.clock: list[tuple[float, float]] = []  # (sim s, wall s)
        node.create_subscription(Imu, topics.IMU, self.imu.append, SENSOR)
        node.create_subscription(NavSatFix, topics.GPS_FIX, self.gps.append, SENSOR)
        node.create_subscription(Odometry, topics.GROUND_TRUTH, self.truth.append, COMMAND)
        node.create_subscription(
            Clock,
            topics.CLOCK,
            lambda m: self.clock.append((seconds(m.clock), time.monotonic())),
            10,
        )

    @property
    def sim_time(self) -> float:
        return self.clock[-1][0] if self.clock else 0.0

    def truth_at(self, t: float) -> Odometry | None:
        return next((m for m in self.truth if seconds(m.header.stamp) >= t - 1e-9), None)


def sim_time_node(ros_node, name: str):
    """A second node in the test's context with use_sim_time, spun by ros_node.spin_until."""
    import rclpy

    node = rclpy.create_node(
        name,
        context=ros_node.context,
        parameter_overrides=[Parameter("use_sim_time", Parameter.Type.BOOL, True)],
    )
    ros_node.executor_.add_node(node)
    return node


def test_simulator_publishes_sensors_truth_and_clock(node_process, ros_node):
    rec = Recorder(ros_node)
    # The sim holds at t = 0 until it sees this publisher (and our /clock subscription).
    ros_node.create_publisher(ThrusterCommand, topics.THRUSTER_COMMAND, COMMAND)
    sim = node_process(
        "usv_sim",
        "simulator",
        params_files=[CONFIG / "sim.yaml"],
        params={
            **CALM,
            "real_time_factor": 5.0,
            "wait_for_command_publisher": True,
            "mission_file": str(MISSIONS / "paper_lake.geojson"),
            "yaw": 0.5,
            "gps.outages": [3.0, 4.0],
            "lidar.enabled": False,  # the scan has its own test (test_sim_obstacles)
        },
    )
    # Endpoints match one by one: wait until every output has flowed for a while.
    started = lambda: all((rec.imu, rec.gps, rec.truth, rec.clock))  # noqa: E731
    assert ros_node.spin_until(started, timeout=20.0), sim.output()
    t_start = max(seconds(m[0].header.stamp) for m in (rec.imu, rec.gps, rec.truth))
    assert t_start < 2.5, "the test subscribed too late to see the outage"
    assert ros_node.spin_until(lambda: rec.sim_time >= 5.0, timeout=20.0), sim.output()
    assert sim.alive()

    doc = json.loads((MISSIONS / "paper_lake.geojson").read_text())
    frame = LocalFrame(doc["usv"]["datum"]["lat"], doc["usv"]["datum"]["lon"])
    hx, hy = (float(v) for v in frame.to_map(doc["usv"]["home"][1], doc["usv"]["home"][0]))

    # Ground truth: map -> base_link, starting (and, in calm water, staying) at the home.
    first = rec.truth[0]
    assert (first.header.frame_id, first.child_frame_id) == ("map", "base_link")
    p = first.pose.pose
    assert (p.position.x, p.position.y) == pytest.approx((hx, hy), abs=1e-6)
    assert quaternion_to_yaw(
        p.orientation.x, p.orientation.y, p.orientation.z, p.orientation.w
    ) == (pytest.approx(0.5))
    truth_dt = {round(seconds(b.header.stamp) - seconds(a.header.stamp), 9)
                for a, b in zip(rec.truth, rec.truth[1:], strict=False)}  # fmt: skip
    # At ground_truth_hz of sim.yaml; reliable, yet a test process that falls behind may lose
    # some from its history.
    period = (
        1.0
        / yaml.safe_load((CONFIG / "sim.yaml").read_text())["simulator"]["ros__parameters"][
            "ground_truth_hz"
        ]
    )
    assert all(abs(dt / period - round(dt / period)) < 1e-6 for dt in truth_dt), truth_dt
    assert min(truth_dt) == pytest.approx(period)

    # IMU: imu_link, gravity on +z, stamps on the 100 Hz grid of sim time.
    assert len(rec.imu) >= 100  # of 500: best effort, a loaded test process loses some
    assert {m.header.frame_id for m in rec.imu} == {"imu_link"}
    az = [m.linear_acceleration.z for m in rec.imu]
    assert sum(az) / len(az) == pytest.approx(9.80665, abs=0.05)
    assert all(abs(seconds(m.header.stamp) * 100 - round(seconds(m.header.stamp) * 100)) < 1e-6
               for m in rec.imu)  # fmt: skip
    yaws = [quaternion_to_yaw(m.orientation.x, m.orientation.y, m.orientation.z, m.orientation.w)
            for m in rec.imu]  # fmt: skip
    assert sum(yaws) / len(yaws) == pytest.approx(0.5, abs=0.01)
    assert rec.imu[0].angular_velocity_covariance[8] > 0.0

    # GPS: gps_link, 10 Hz, RTK fixed (2 cm) except NO_FIX during the scheduled outage.
    assert len(rec.gps) >= 15  # of 50
    assert {m.header.frame_id for m in rec.gps} == {"gps_link"}
    for m in rec.gps:
        t = seconds(m.header.stamp)
        if 3.0 <= t < 4.0:
            assert m.status.status == NavSatStatus.STATUS_NO_FIX, t
            assert m.position_covariance_type == NavSatFix.COVARIANCE_TYPE_UNKNOWN
        else:
            assert m.status.status == NavSatStatus.STATUS_GBAS_FIX, t
            assert m.position_covariance[0] == pytest.approx(0.02**2)
            x, y = frame.to_map(m.latitude, m.longitude)
            assert math.hypot(float(x) - hx, float(y) - hy) < 0.1
    assert any(3.0 <= seconds(m.header.stamp) < 4.0 for m in rec.gps)

    # /clock: monotonic (the factor it reaches is a figure of scripts/bench_sim.py, not a test).
    sims = [c[0] for c in rec.clock]
    assert all(b > a for a, b in zip(sims, sims[1:], strict=False))


def test_bad_thruster_commands_are_rejected_and_timeout_zeroes_thrust(node_process, ros_node):
    node = sim_time_node(ros_node, "bad_commands")
    rec = Recorder(ros_node)
    pub = node.create_publisher(ThrusterCommand, topics.THRUSTER_COMMAND, COMMAND)
    sim = node_process(
        "usv_sim",
        "simulator",
        params={
            **CALM,
            **DATUM_PARAMS,
            "real_time_factor": 5.0,
            "enable_gps": False,
            "enable_imu": False,
            "ground_truth_hz": 50.0,  # fine samples for the coasting check
            "wait_for_command_publisher": True,
            "use_sim_time": True,  # as a launch file may set everywhere: pacing is wall time
        },
    )
    assert ros_node.spin_until(lambda: rec.sim_time > 0.5 and pub.get_subscription_count() > 0)

    def send(forces, stamp=None):
        msg = ThrusterCommand(force=[float(f) for f in forces])
        msg.header.stamp = stamp if stamp is not None else node.get_clock().now().to_msg()
        pub.publish(msg)

    stale = ThrusterCommand().header.stamp  # 0 s while the sim is at > 5.5 s (limit 5 s)
    wall_clock = node.get_clock().now().to_msg()
    wall_clock.sec += 1_700_000_000
    for _ in range(5):
        send([1.0, 2.0, 3.0])
        send([1.0, math.nan, 0.0, 0.0])
        send([math.inf, 0.0, 0.0, 0.0])
        send([1e9, 0.0, 0.0, 0.0])
        ros_node.spin_until(lambda: False, timeout=0.05)
    assert ros_node.spin_until(lambda: rec.sim_time > 5.5)
    send([9.0, 9.0, 9.0, 9.0], stale)
    send([9.0, 9.0, 9.0, 9.0], wall_clock)
    t_bad = rec.sim_time
    ros_node.spin_until(lambda: rec.sim_time > t_bad + 0.5)
    out = sim.output()
    for kind in ("length", "nonfinite", "magnitude", "stamp"):
        # Logged, and throttled (5 sent of each kind, within well under a 2 s throttle period
        # unless this shared machine stalls the test).
        assert 1 <= out.count(f"rejected thruster command ({kind})") < 5, out
    assert sim.alive()
    still = rec.truth[-1].twist.twist.linear
    assert (still.x, still.y) == (0.0, 0.0)  # no bad command reached the hull

    # Valid commands drive it; when they stop, thrust goes to zero after the timeout.
    t0 = rec.sim_time
    while rec.sim_time < t0 + 1.5:
        send([6.0, 6.0, 6.0, 6.0])
        ros_node.spin_until(lambda: False, timeout=0.02)
    moving = rec.truth[-1].twist.twist.linear.x
    assert moving > 0.3
    assert sim.wait_for_output("thrust zero from sim time", timeout=5.0)

    def last_zero() -> float:  # a command a loaded machine delivers late drives again
        return float(re.findall(r"thrust zero from sim time ([0-9.]+) s", sim.output())[-1])

    t_zero = -1.0
    while t_zero != last_zero():  # two seconds of sim time with no late command
        t_zero = last_zero()
        assert ros_node.spin_until(lambda t=t_zero: rec.sim_time > t + 2.0)
    # Coasting: the deceleration is the drag law's alone (thrust zero; its lag has decayed).
    p = HullParameters()
    coast = [(seconds(m.header.stamp), m.twist.twist.linear.x) for m in rec.truth
             if t_zero + 0.8 < seconds(m.header.stamp) <= t_zero + 2.0]  # fmt: skip
    pairs = [(a, b) for a, b in zip(coast, coast[1:], strict=False) if b[0] - a[0] < 0.021]
    assert len(pairs) > 20
    for (ta, ua), (tb, ub) in pairs:
        u = 0.5 * (ua + ub)
        drag = (p.dlu + (p.dqu + p.wind_u) * u) * u / p.m11
        assert (ub - ua) / (tb - ta) == pytest.approx(-drag, rel=0.02)
    assert coast[-1][1] < moving
    assert sim.alive()


def run_constant_surge(
    node_process, ros_node, factor: float, attempt: int = 0
) -> tuple[list, set, float, float, str]:
    """A use_sim_time node with a 10 Hz timer commands constant surge until sim t = 2 s.

    Returns (sim times of the timer ticks in (0, 2] s, the timer periods the test process
    could not have seen, hull x at t = 2 s, wall seconds the 2 s took, what a failure should
    show: the /clock gaps and the simulator's last output). The test
    process only takes /clock and 10 Hz ground truth, so that it is not the bottleneck.
    """
    node = sim_time_node(ros_node, f"surge_{int(factor)}_{attempt}")
    truth: list[tuple[float, float, float]] = []  # (sim s, x m, wall s)
    node.create_subscription(
        Odometry,
        topics.GROUND_TRUTH,
        lambda m: truth.append((seconds(m.header.stamp), m.pose.pose.position.x, time.monotonic())),
        COMMAND,
    )
    pubs: list = []  # the command publisher, made once this process hears /clock (below)
    ticks: list[float] = []
    # The /clock stream as the node's time source gets it (best effort, depth 1): a gap in it
    # spanning a whole timer period is a stall of this test process, not of the simulator.
    seen: list[float] = []
    node.create_subscription(
        Clock, topics.CLOCK, lambda m: seen.append(seconds(m.clock)), SENSOR_DEPTH_1
    )

    def on_tick():
        now = node.get_clock().now()
        t = now.nanoseconds * 1e-9
        if 0.0 < t < 2.1 - 1e-9:  # the tick of the period starting at 2.0 may come late
            ticks.append(t)
            pubs[0].publish(ThrusterCommand(header=_header(now), force=[4.0, 4.0, 4.0, 4.0]))

    node.create_timer(0.1, on_tick)
    sim = node_process(
        "usv_sim",
        "simulator",
        params={
            **CALM,
            **DATUM_PARAMS,
            "real_time_factor": factor,
            "wait_for_command_publisher": True,
            "enable_gps": False,
            "enable_imu": False,
            "ground_truth_hz": 10.0,
            # A starved simulator falls behind in 20 ms steps of sim time rather than jumping
            # up to 1 s in one tick (the default cap), which no 10 Hz timer can follow.
            "max_steps_per_tick": 2,
        },
        name=f"simulator_x{int(factor)}_{attempt}",
    )
    # The simulator's hold ends once its /clock writer has matched this process's readers, but
    # DDS matches each side on its own: the readers here may match the writer later, and lose
    # every /clock until then (2 s of sim time at factor 10 in a CI run). Hearing the held clock
    # (0, republished every 0.1 s) shows this side has matched; only then comes the publisher
    # the hold waits for.
    assert ros_node.spin_until(lambda: bool(seen), timeout=20.0), sim.output()
    pubs.append(node.create_publisher(ThrusterCommand, topics.THRUSTER_COMMAND, COMMAND))
    now = lambda: node.get_clock().now().nanoseconds * 1e-9  # noqa: E731
    done = lambda: now() > 2.15 and truth and truth[-1][0] >= 2.0  # noqa: E731
    assert ros_node.spin_until(done, timeout=20.0), sim.output()
    at_2 = next(s for s in truth if s[0] >= 2.0 - 1e-9)
    wall = at_2[2] - next(s for s in truth if s[0] > 0.0)[2]
    sim.stop()
    ros_node.executor_.remove_node(node)
    node.destroy_node()
    # Before the first /clock this node hears (discovery can lag the simulator's start by a
    # few periods at factor 10 on a loaded machine) its clock stands at 0: unseen too.
    gaps = [(0.0, seen[0]), *zip(seen, seen[1:], strict=False)] if seen else []
    stalled = {
        k for k in range(1, 21) for a, b in gaps if a < k / 10 - 1e-9 and b >= (k + 1) / 10 - 1e-9
    }
    jumps = [(a, b) for a, b in zip(seen, seen[1:], strict=False) if b - a > 0.1 + 1e-9]
    why = f"factor {factor:g}: /clock gaps {jumps[:5]} of {len(seen)} heard; {sim.output()[-600:]}"
    return ticks, stalled, at_2[1], wall, why


#: Runs of one factor before the test gives up on a machine too loaded to measure the timer.
MEASURE_ATTEMPTS = 5


def measured_surge(node_process, ros_node, factor: float) -> tuple[list, set, float, float]:
    """run_constant_surge until a run is not starved: more than 8 of the 20 timer periods
    unseen (this process stalled for 0.8 s of sim time, 80 ms of wall time at factor 10: seen
    with the whole suite running on both cores) measures nothing about the timer, so it is run
    again."""
    reasons = []
    for attempt in range(MEASURE_ATTEMPTS):
        ticks, stalled, x, wall, why = run_constant_surge(node_process, ros_node, factor, attempt)
        if len(stalled) <= 8:
            return ticks, stalled, x, wall
        reasons.append(why)
    raise AssertionError(f"every run starved: {reasons}")


def _header(now):
    from std_msgs.msg import Header

    return Header(stamp=now.to_msg(), frame_id="base_link")


def test_use_sim_time_nodes_behave_the_same_at_factor_1_and_10(node_process, ros_node):
    """Stated tolerance. Timer (10 Hz, sim time): one tick in each 0.1 s period of sim time, 20
    in 2 s, at most one missing, not counting periods the test process slept through (its
    /clock stream jumps over the whole period: rcl then skips the tick, as it must; seen on this
    shared 2-core machine at factor 10, where a period is 10 ms wall). Measured: 19-20 ticks
    at both factors, most on time, some one or more clock quanta late. Hull driven by the
    commands: x at 2 s (about 1 m) within 25 cm (measured 0-9 cm, once 19.6 cm in a fresh-clone
    CI run): the first command's wall transport delay (1-20 ms on a loaded machine) is factor
    times more sim time at factor 10 (missions remove it with max_command_lead),
    and the hull starts that much later; the physics itself is identical (same seed, same steps)."""
    ticks1, stalled1, x1, wall1 = measured_surge(node_process, ros_node, 1.0)
    ticks10, stalled10, x10, wall10 = measured_surge(node_process, ros_node, 10.0)
    for ticks, stalled in ((ticks1, stalled1), (ticks10, stalled10)):
        windows = [math.floor(t * 10.0 + 1e-6) for t in ticks]  # which 0.1 s period
        assert len(set(windows)) == len(windows) and set(windows) <= set(range(1, 21)), ticks
        missed = set(range(1, 21)) - set(windows) - stalled
        assert len(missed) <= 1, (ticks, stalled)
    assert x1 > 0.5  # it did move under the commands
    assert abs(x1 - x10) < 0.25, (x1, x10)
    # How fast each factor ran on the wall clock is a figure of scripts/bench_sim.py, not a test.
    print(f"factor 1: {len(ticks1)} ticks ({len(stalled1)} stalled), x {x1:.4f} m; factor 10: "
          f"{len(ticks10)} ticks ({len(stalled10)} stalled), x {x10:.4f} m; wall {wall1:.2f} s "
          f"vs {wall10:.2f} s")  # fmt: skip


@pytest.mark.parametrize(
    "params, fault",
    [
        ({"gps.outages": [3.0]}, "outages"),
        ({"mission_file": "/nonexistent/lake.geojson"}, "mission_file"),
        ({}, "no map datum: set parameter 'mission_file'"),  # no built-in datum
        ({"datum": [37.0]}, "'datum' must be [lat, lon]"),
        ({**DATUM_PARAMS, "clock_hz": 30.0}, "clock"),
        ({"environment.wind_speed": "strong"}, "wind_speed"),
    ],
)
def test_bad_parameters_exit_with_a_one_line_error(node_process, params, fault):
    sim = node_process("usv_sim", "simulator", params=params)
    deadline = time.monotonic() + 10.0
    while sim.alive() and time.monotonic() < deadline:
        time.sleep(0.05)
    out = sim.output()
    code = sim.stop()
    assert code == 2, out
    assert fault in out and "Traceback" not in out, out
