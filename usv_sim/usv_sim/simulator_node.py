"""ROS 2 node ``simulator``: the hull, its sensors and the sim clock, paced on wall time.

Subscribes ``thrusters/command`` (usv_msgs/ThrusterCommand, N per thruster). Publishes
``imu/data`` (sensor_msgs/Imu, imu_link, SENSOR QoS), ``gps/fix`` (sensor_msgs/NavSatFix,
gps_link, SENSOR QoS), ``battery`` (sensor_msgs/BatteryState, the simulated pack:
usv_sim.battery, ``battery_hz``), ``sim/ground_truth`` (nav_msgs/Odometry map -> base_link, twist in
base_link) and ``/clock`` (rosgraph_msgs/Clock). Every stamp is sim time. Service
``battery/recharge`` (std_srvs/Trigger): refill the pack, accepted only within
``recharge_radius`` of home.

Obstacles and lidar (``obstacles``: '' none, ``random:K`` or an obstacle GeoJSON; usv_sim.obstacles
and usv_sim.lidar): ``scan`` (sensor_msgs/LaserScan in base_link, SENSOR QoS, ``lidar.rate_hz``
of sim time: shore, islands and obstacles) and ``sim/obstacles`` (usv_msgs/ObstacleArray, map,
the true states at the same instants: for scoring, never for control). A bad obstacle file
stops the node at start with one line (exit 2).

Pacing: a STEADY (wall) timer every ``batch_time / real_time_factor`` wall seconds; each tick
runs the batch of physics steps that brings sim time to ``real_time_factor`` x elapsed wall
time (the physics lives in usv_sim.simulation, not here). The node never paces on ROS time:
it is the source of /clock, so it works whether or not ``use_sim_time`` is set on it. When it
cannot keep up it re-anchors instead of bursting to catch up, and logs the achieved factor.

/clock rate (``clock_hz``, default 20 Hz sim): the stack's loop runs on data (the EKF on the IMU,
the follower on odometry, the allocator on wrenches), so /clock only times out and stamps, and
a sim-time timer fires on time to one clock quantum (50 ms sim). Every use_sim_time node takes
every /clock message: at factor 10 the rate costs 10 x clock_hz callbacks per wall second in
each node, which is why it is no finer.
"""

from __future__ import annotations

# First, before rclpy: from here a Ctrl-C during start-up is a clean stop (usv_common.ros).
import usv_common.ros  # noqa: F401

# isort: split
import json
import math
import time
from dataclasses import dataclass, field

import numpy as np
from builtin_interfaces.msg import Time
from nav_msgs.msg import Odometry
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rosgraph_msgs.msg import Clock as ClockMsg
from sensor_msgs.msg import BatteryState, Imu, LaserScan, NavSatFix, NavSatStatus
from std_srvs.srv import Trigger

from usv_common import frames, topics
from usv_common.energy import BatterySpec
from usv_common.mission_header import map_origin
from usv_common.ros import cdr
from usv_common.ros.cdr import header_stamp, thruster_command
from usv_common.ros.node import main_for
from usv_common.ros.params import ConfigError, declare_config
from usv_common.ros.qos import COMMAND, SENSOR
from usv_common.vehicle import DEFAULT_VEHICLE
from usv_common.water import read_water
from usv_msgs.msg import Obstacle as ObstacleMsg
from usv_msgs.msg import ObstacleArray, ThrusterCommand
from usv_sim.battery import Battery, BatteryReading
from usv_sim.dynamics import HullSimulator
from usv_sim.environment import EnvironmentConfig
from usv_sim.lidar import LidarConfig, LidarModel
from usv_sim.obstacles import ObstacleField, obstacle_source
from usv_sim.plant import NOMINAL_PLANT, draw_plant
from usv_sim.sensors import GpsConfig, GpsModel, GpsSample, ImuConfig, ImuModel, ImuSample
from usv_sim.simulation import (
    BATTERY_HZ,
    CLOCK_HZ,
    GROUND_TRUTH_HZ,
    CommandGate,
    CommandLimits,
    LoopSilence,
    Simulation,
    StepOutput,
)

#: Wall seconds between two logs of the same kind of command rejection.
REJECTION_LOG_PERIOD = 2.0

#: Shortest wall period of the pacing timer (s): above a factor of batch_time / MIN_TICK the
#: batches grow instead of the tick rate.
MIN_TICK = 0.001

#: Wall seconds the start-up hold waits for DDS to match endpoints the graph already shows.
MATCH_GRACE = 5.0


@dataclass(frozen=True)
class SimulatorConfig:
    """Node-level parameters (environment.*, imu.*, gps.* are the cores' configs)."""

    real_time_factor: float = field(
        default=1.0,
        metadata={
            "doc": "sim seconds per wall second (a node started alone runs in real time; the "
            "stack passes its own factor); <= 0 = as fast as possible"
        },
    )
    batch_time: float = field(
        default=0.02,
        metadata={"doc": "sim s per wall tick (tick = batch_time / factor, >= 1 ms wall), s"},
    )
    max_steps_per_tick: int = field(
        default=100, metadata={"doc": "cap on physics steps per tick (re-anchor beyond), -"}
    )
    fast_batch_time: float = field(
        default=0.1,
        metadata={"doc": "sim s per tick when real_time_factor <= 0 (command latency), s"},
    )
    dt: float = field(default=0.01, metadata={"doc": "physics step (RK4), s"})
    clock_hz: float = field(default=CLOCK_HZ, metadata={"doc": "/clock rate in sim time, Hz"})
    ground_truth_hz: float = field(
        default=GROUND_TRUTH_HZ, metadata={"doc": "sim/ground_truth rate, Hz"}
    )
    battery_wh: float = field(
        default=BatterySpec().capacity_wh,
        metadata={"doc": "battery capacity, Wh at the nominal voltage (<= 0: no battery)"},
    )
    battery_initial_soc: float = field(
        default=1.0, metadata={"doc": "state of charge at the start, 0-1"}
    )
    battery_hz: float = field(default=BATTERY_HZ, metadata={"doc": "battery rate, Hz"})
    recharge_radius: float = field(
        default=2.0, metadata={"doc": "battery/recharge is accepted this close to home, m"}
    )
    enable_imu: bool = field(default=True, metadata={"doc": "publish imu/data"})
    enable_gps: bool = field(default=True, metadata={"doc": "publish gps/fix"})
    publish_no_fix: bool = field(
        default=True,
        metadata={"doc": "during outages publish STATUS_NO_FIX fixes (false: publish nothing)"},
    )
    seed: int = field(default=0, metadata={"doc": "seed of disturbance and sensor noise"})
    plant_seed: int = field(
        default=-1,
        metadata={
            "doc": "-1: the hull is the controller's model; N >= 0: the perturbed hull "
            "usv_sim.plant.draw_plant(N) (mass, drag, thruster gains, dead band, delay, "
            "centre of mass)"
        },
    )
    boats: list[str] = field(
        default_factory=list,
        metadata={
            "doc": "a fleet in one world: one hull per namespace (e.g. [boat1, boat2]), each "
            "with its own /NS/ topics (commands in, sensors and truth out) and one /clock; "
            "[] = one hull on the node's own (relative) topics"
        },
    )
    boat_homes: list[float] = field(
        default_factory=list,
        metadata={"doc": "with boats: start positions [x1, y1, x2, y2, ...] in map, m"},
    )
    thrusters_fail_at: list[float] = field(
        default_factory=list,
        metadata={
            "doc": "fault injection, with boats: sim s from which each hull's thrusters give "
            "no thrust whatever they are commanded ([t1, t2, ...], < 0 never; [] = none)"
        },
    )
    obstacles: str = field(
        default="",
        metadata={
            "doc": "obstacles on the water: '' none, 'random:K' (K seeded), or an obstacle "
            "GeoJSON (config/missions/README.md); needs mission_file"
        },
    )
    obstacle_seed: int = field(
        default=-1, metadata={"doc": "seed of random obstacles and their walks; -1 = seed"}
    )
    x: float = field(default=0.0, metadata={"doc": "start x in map, m (mission home wins)"})
    y: float = field(default=0.0, metadata={"doc": "start y in map, m (mission home wins)"})
    yaw: float = field(default=0.0, metadata={"doc": "start yaw in map, rad from +x CCW"})
    mission_file: str = field(
        default="", metadata={"doc": "GeoJSON mission: start at its home, GPS in its datum"}
    )
    datum: list[float] = field(
        default_factory=list,
        metadata={"doc": "map origin [lat, lon], deg, without a mission_file; [] = unset"},
    )
    command_timeout: float = field(
        default=0.5, metadata={"doc": "zero thrust after this long without a valid command, s"}
    )
    max_command_age: float = field(
        default=5.0,
        metadata={
            "doc": "reject commands stamped further than this from sim time, s (a "
            "plausibility check: wrong clock, old run; the follower guards latency; honest "
            "commands arrive up to 2.6 s sim late at factor 10 on a loaded 2-core machine)"
        },
    )
    max_command_force: float = field(
        default=100.0, metadata={"doc": "reject commands with |force| above this, N"}
    )
    wait_for_command_publisher: bool = field(
        default=False,
        metadata={
            "doc": "hold sim time at 0 until thrusters/command has a publisher and /clock "
            "a subscriber, both matched by DDS"
        },
    )
    status_period: float = field(
        default=10.0, metadata={"doc": "wall seconds between achieved-factor logs"}
    )
    max_command_lead: float = field(
        default=0.0,
        metadata={
            "doc": "once commands flow, sim time runs at most this far ahead of the newest "
            "valid command's stamp: the sim waits for the control loop, so the loop's latency "
            "in sim time stays bounded at any factor and machine load; 0 = off, s"
        },
    )
    lead_estimate_topic: str = field(
        default="",
        metadata={
            "doc": "with max_command_lead: also wait for this nav_msgs/Odometry topic (e.g. "
            "odometry/filtered), so the estimator is inside the bound too; '' = commands only"
        },
    )
    lead_startup_factor: float = field(
        default=1.0,
        metadata={
            "doc": "with lead_estimate_topic: the real-time factor until the first estimate "
            "arrives, so that the estimator's start-up (DDS discovery, first fix) costs its "
            "wall time of unattended drift, not factor times that"
        },
    )
    lead_wait_timeout: float = field(
        default=0.5,
        metadata={
            "doc": "wall s the sim waits for a command before running on regardless (a dead "
            "controller must not freeze the world; the command timeout then zeroes thrust)"
        },
    )

    def __post_init__(self) -> None:
        for name in (
            "batch_time", "fast_batch_time", "dt", "clock_hz", "ground_truth_hz", "status_period"
        ):  # fmt: skip
            if not getattr(self, name) > 0.0:
                raise ValueError(f"{name} must be > 0, got {getattr(self, name)}")
        if not (math.isfinite(self.battery_wh) and 0.0 <= self.battery_initial_soc <= 1.0):
            raise ValueError("battery_wh must be finite and battery_initial_soc within 0-1")
        if self.max_steps_per_tick < 1:
            raise ValueError("max_steps_per_tick must be >= 1")
        if self.plant_seed < -1:
            raise ValueError(f"plant_seed must be -1 (the model) or >= 0, got {self.plant_seed}")
        if self.max_command_lead < 0.0 or self.lead_wait_timeout <= 0.0:
            raise ValueError("max_command_lead must be >= 0 and lead_wait_timeout > 0")
        if not self.lead_startup_factor > 0.0:
            raise ValueError(f"lead_startup_factor must be > 0, got {self.lead_startup_factor}")
        if self.boats and len(self.boat_homes) != 2 * len(self.boats):
            raise ValueError("boat_homes must hold an (x, y) pair for each of the boats")
        if self.thrusters_fail_at and len(self.thrusters_fail_at) != len(self.boats):
            raise ValueError("thrusters_fail_at must hold one sim time for each of the boats")
        if len(set(self.boats)) != len(self.boats) or not all(
            b.replace("_", "a").isalnum() and not b[0].isdigit() for b in self.boats
        ):
            raise ValueError(f"boats must be distinct namespace names, got {self.boats}")
        if self.batch_time < self.dt:
            raise ValueError(f"batch_time {self.batch_time} s must be >= dt {self.dt} s")


@dataclass(frozen=True)
class LakeEnvironment(EnvironmentConfig):
    """The node's ``environment.*``: the core's EnvironmentConfig (calm by default, for the
    physics' own tests) with the project's lake as the default: a light chop that moves the
    hull by a few cm (0.4 N is about 15 % of the hull drag at the 0.5 m/s cleaning speed)."""

    disturbance_std: tuple[float, float, float] = field(
        default=(0.4, 0.4, 0.05),
        metadata={"doc": "std of the Gaussian disturbance (surge N, sway N, yaw N m), base_link"},
    )
    disturbance_bound: tuple[float, float, float] = field(
        default=(1.2, 1.2, 0.15),
        metadata={"doc": "bound of the disturbance (surge N, sway N, yaw N m), 3 sigma"},
    )


#: The truth's covariances: not given (zeros, as an Odometry built without them).
_NO_COVARIANCE = (0.0,) * 36


def _set_stamp(stamp: Time, time_ns: int) -> None:
    """Write sim time (ns) into a message's stamp in place (no new message object per sample)."""
    stamp.sec, stamp.nanosec = divmod(time_ns, 1_000_000_000)


class _Hull:
    """One hull of the world: its physics and sensors (usv_sim.simulation), its command gate
    and its topics under ``prefix`` ('' = the node's own relative names, '/boat2/' = a boat of
    a fleet). The node steps every hull by the same sim time."""

    def __init__(self, node: Node, prefix: str, sim: Simulation, gate: CommandGate, home) -> None:
        self.node, self.prefix, self.sim, self.gate, self.home = node, prefix, sim, gate, home
        cfg = node.cfg
        self.name = prefix.strip("/") or node.get_name()
        self._imu_pub = node.create_publisher(Imu, self.topic(topics.IMU), SENSOR)
        self._gps_pub = node.create_publisher(NavSatFix, self.topic(topics.GPS_FIX), SENSOR)
        self._truth_pub = node.create_publisher(Odometry, self.topic(topics.GROUND_TRUTH), COMMAND)
        self._battery_pub = node.create_publisher(BatteryState, self.topic(topics.BATTERY), COMMAND)
        self._battery_msg = self._battery_template()
        node.create_service(Trigger, self.topic(topics.BATTERY_RECHARGE_SERVICE), self._on_recharge)
        # Raw: the forces and the stamp are read from the bytes (usv_common.ros.cdr), no
        # ThrusterCommand object per command.
        self._command_sub = node.create_subscription(
            ThrusterCommand,
            self.topic(topics.THRUSTER_COMMAND),
            self._on_command,
            COMMAND,
            raw=True,
        )
        self.newest_estimate: float | None = None
        self.fails_at = math.inf  # sim s its thrusters give nothing from (fault injection)
        if cfg.lead_estimate_topic and cfg.max_command_lead > 0.0:
            # Only the stamp is read: raw, no Odometry object (two 36-element covariances) per
            # estimate.
            node.create_subscription(
                Odometry, self.topic(cfg.lead_estimate_topic), self._on_estimate, SENSOR, raw=True
            )
        # The IMU, the truth and /clock go out as their bytes (usv_common.ros.cdr encoders):
        # no message object to convert per sample.
        self._imu_encoder = cdr.imu_encoder(frames.IMU_LINK)
        self._imu_covariances: tuple[object, tuple[float, ...]] = (None, ())
        self._gps_msg = NavSatFix()
        self._gps_msg.header.frame_id = frames.GPS_LINK
        self._gps_msg.status.service = NavSatStatus.SERVICE_GPS | NavSatStatus.SERVICE_GLONASS
        self._truth_encoder = cdr.odometry_encoder(frames.MAP, frames.BASE_LINK)
        self._rejections: dict[str, tuple[float, int]] = {}
        self.timed_out = True

    def topic(self, name: str) -> str:
        return name if name.startswith("/") else self.prefix + name

    def command_publishers(self) -> tuple[bool, bool]:
        """(a thrusters/command publisher is in the graph, every one the graph knows of is
        matched to this hull's subscription). The graph hears of an endpoint before DDS has
        matched it: counting the graph alone lets the first messages be lost."""
        graph = self.node.count_publishers(self.topic(topics.THRUSTER_COMMAND))
        return graph > 0, graph > 0 and self._command_sub.get_publisher_count() >= graph

    def said(self, text: str) -> str:
        """A log line about this hull (named in a fleet)."""
        return f"{self.name}: {text}" if self.prefix else text

    # -- commands ------------------------------------------------------------------------------
    def _on_command(self, data: bytes) -> None:
        try:
            msg = thruster_command(data)
        except ValueError as exc:
            self._log_rejection("bytes", f"not a ThrusterCommand: {exc}")
            return
        rejection = self.gate.offer(msg.force, msg.stamp, self.sim.time)
        if rejection is not None:
            self._log_rejection(rejection.kind, rejection.reason)
        else:
            self.node._silence.heard(self.prefix + "command", time.monotonic())
            if self.node.cfg.max_command_lead > 0.0:
                # In lockstep the world moves on when the loop has answered, not at the next
                # pacing tick: no polling for the command, and the tick may be coarse.
                self.node._tick()

    def _on_estimate(self, data: bytes) -> None:
        try:
            stamp = header_stamp(data)
        except ValueError:
            return
        if math.isfinite(stamp) and stamp <= self.sim.time + 1.0:  # ignore other clocks
            self.newest_estimate = max(stamp, self.newest_estimate or 0.0)
            self.node._silence.heard(self.prefix + "estimate", time.monotonic())

    def _log_rejection(self, kind: str, reason: str) -> None:
        """Warn once per kind per REJECTION_LOG_PERIOD wall seconds, counting the suppressed."""
        now = time.monotonic()
        last, suppressed = self._rejections.get(kind, (-math.inf, 0))
        if now - last >= REJECTION_LOG_PERIOD:
            more = f" ({suppressed} more since the last warning)" if suppressed else ""
            self.node.get_logger().warning(
                self.said(f"rejected thruster command ({kind}): {reason}{more}")
            )
            self._rejections[kind] = (now, 0)
        else:
            self._rejections[kind] = (last, suppressed + 1)

    def _on_recharge(self, _request, response):
        """Refill the pack if the hull is at home (within recharge_radius)."""
        st, battery = self.sim.hull.state, self.sim.battery
        radius = self.node.cfg.recharge_radius
        away = math.hypot(st.x - self.home[0], st.y - self.home[1])
        if battery is None:
            response.success, response.message = False, "no battery simulated (battery_wh <= 0)"
        elif away > radius:
            response.success = False
            response.message = f"refused: {away:.1f} m from home (recharge within {radius} m)"
        else:
            before = battery.soc
            battery.recharge()
            response.success = True
            response.message = f"recharged from {before:.3f} to 1.000 at sim {self.sim.time:.1f} s"
            self._publish_battery(self.sim.time_ns, battery.reading)
        self.node.get_logger().info(self.said(f"battery/recharge: {response.message}"))
        return response

    # -- stepping ------------------------------------------------------------------------------
    def advance(self, steps: int) -> list[StepOutput]:
        """``steps`` physics steps with the gate's command; publishes the sensors and truth
        due and returns the outputs (the node publishes /clock from the first hull's)."""
        sim = self.sim
        command = self.gate.command(sim.time)
        if sim.time >= self.fails_at:  # the injected thruster failure: nothing pushes
            if math.isfinite(self.fails_at):
                self.node.get_logger().warning(
                    self.said(f"thrusters failed (injected) at sim time {sim.time:.3f} s")
                )
                self.fails_at = -math.inf
            command = (0.0,) * len(command)
        timed_out = self.gate.timed_out(sim.time)
        if timed_out != self.timed_out:
            self.timed_out = timed_out
            if timed_out:
                timeout = self.node.cfg.command_timeout
                self.node.get_logger().warning(
                    self.said(
                        f"no valid thruster command for {timeout} s: thrust zero from sim "
                        f"time {sim.time:.3f} s"
                    )
                )
            else:
                self.node.get_logger().info(self.said("thruster commands received"))
        return sim.advance(command, steps)

    def publish(self, out: StepOutput) -> None:
        if out.imu is not None:
            self._publish_imu(out.time_ns, out.imu)
        if out.gps is not None:
            self._publish_gps(out.time_ns, out.gps)
        if out.ground_truth:
            self._publish_truth(out)
        if out.battery is not None:
            self._publish_battery(out.time_ns, out.battery)

    # -- output --------------------------------------------------------------------------------
    def _battery_template(self) -> BatteryState:
        m = BatteryState()
        m.header.frame_id = frames.BASE_LINK
        spec = self.sim.battery.spec if self.sim.battery else BatterySpec()
        m.design_capacity = m.capacity = float(spec.capacity_ah)
        m.temperature = math.nan
        m.power_supply_technology = BatteryState.POWER_SUPPLY_TECHNOLOGY_LION
        m.power_supply_health = BatteryState.POWER_SUPPLY_HEALTH_GOOD
        m.present = self.sim.battery is not None
        m.location = "hull"
        return m

    def _publish_battery(self, time_ns: int, r: BatteryReading) -> None:
        m = self._battery_msg
        _set_stamp(m.header.stamp, time_ns)
        m.voltage, m.current = float(r.voltage), -float(r.current)  # ROS: negative = discharging
        m.charge, m.percentage = float(r.charge_ah), float(r.soc)
        m.power_supply_status = (
            BatteryState.POWER_SUPPLY_STATUS_DISCHARGING
            if r.current > 0.0
            else BatteryState.POWER_SUPPLY_STATUS_NOT_CHARGING
        )
        self._battery_pub.publish(m)

    def _publish_imu(self, time_ns: int, s: ImuSample) -> None:
        source, cov = self._imu_covariances
        if s.orientation_covariance is not source:  # constant per model: converted once
            cov = tuple(
                np.concatenate(
                    [
                        s.orientation_covariance,
                        s.angular_velocity_covariance,
                        s.linear_acceleration_covariance,
                    ]
                ).tolist()
            )
            self._imu_covariances = (s.orientation_covariance, cov)
        self._imu_pub.publish(
            self._imu_encoder.encode(
                *divmod(time_ns, 1_000_000_000),
                *s.orientation,
                *cov[0:9],
                *s.angular_velocity,
                *cov[9:18],
                *s.linear_acceleration,
                *cov[18:27],
            )
        )

    def _publish_gps(self, time_ns: int, s: GpsSample) -> None:
        if not s.has_fix and not self.node.cfg.publish_no_fix:
            return
        m = self._gps_msg
        _set_stamp(m.header.stamp, time_ns)
        m.status.status = int(s.status)
        m.latitude, m.longitude, m.altitude = s.latitude, s.longitude, s.altitude
        m.position_covariance = s.covariance
        m.position_covariance_type = s.covariance_type
        self._gps_pub.publish(m)

    def _publish_truth(self, out: StepOutput) -> None:
        st = out.state
        self._truth_pub.publish(
            self._truth_encoder.encode(
                *divmod(out.time_ns, 1_000_000_000),
                st.x,
                st.y,
                0.0,
                *frames.yaw_to_quaternion(st.yaw),
                *_NO_COVARIANCE,
                st.u,
                st.v,
                0.0,
                0.0,
                0.0,
                st.r,
                *_NO_COVARIANCE,
            )
        )


class SimulatorNode(Node):
    """Thin shell around usv_sim.simulation.Simulation: one hull, or one per boat of a fleet
    (``boats``) in one world on one clock."""

    def __init__(self, **node_options) -> None:
        # node_options: rclpy Node keywords (cli_args, context, ...) when composed in one process
        super().__init__("simulator", **node_options)
        self.cfg = cfg = declare_config(self, SimulatorConfig)
        env = declare_config(self, LakeEnvironment, "environment.")
        imu_cfg = declare_config(self, ImuConfig, "imu.")
        gps_cfg = declare_config(self, GpsConfig, "gps.")
        lidar_cfg = declare_config(self, LidarConfig, "lidar.")
        try:
            frame, header = map_origin(cfg.mission_file, cfg.datum)
        except ValueError as exc:
            raise ConfigError(f"simulator: {exc}") from None
        self._setup_world(cfg, header, lidar_cfg)
        x, y = map(float, header.home) if header is not None else (cfg.x, cfg.y)
        starts = [(x, y, "")]
        if cfg.boats:  # a fleet: hull k at its own home, topics under /boatK/
            h = cfg.boat_homes
            starts = [(h[2 * k], h[2 * k + 1], f"/{b}/") for k, b in enumerate(cfg.boats)]
        try:
            plant = draw_plant(cfg.plant_seed) if cfg.plant_seed >= 0 else NOMINAL_PLANT
            self.hulls = [
                _Hull(
                    self, prefix, *self._world_hull(k, hx, hy, plant, env, imu_cfg, gps_cfg, frame)
                )
                for k, (hx, hy, prefix) in enumerate(starts)
            ]
        except ValueError as exc:
            raise ConfigError(f"simulator: invalid parameters: {exc}") from None
        for hull, at in zip(self.hulls, cfg.thrusters_fail_at, strict=False):
            hull.fails_at = float(at) if at >= 0.0 else math.inf
        self._clock_pub = self.create_publisher(ClockMsg, topics.CLOCK, COMMAND)
        # /clock as remapped (a namespaced world's /boat1/clock): the hold counts its readers.
        self._clock_topic = self.resolve_topic_name(topics.CLOCK)
        self._holding = cfg.wait_for_command_publisher
        self._seen_since: float | None = None  # wall s the hold's endpoints were all in the graph
        # With use_sim_time set on the simulator, its own time source subscribes /clock too.
        self._own_clock_subscriptions = int(bool(self.get_parameter("use_sim_time").value))
        self._fast = cfg.real_time_factor <= 0.0
        self._anchor: tuple[float, float] | None = None  # (wall s, sim s) of the pacing origin
        self._status = (time.monotonic(), 0.0)
        self._last_hold_clock = 0.0
        self._waits = 0  # ticks spent waiting for the control loop (max_command_lead)
        self._running_since: tuple[float, float] | None = None  # (wall s, sim s), start-up pace
        self._publish_clock(0)
        # A fixed SIM-time batch per tick makes command latency, counted in sim time, the same
        # at every factor (what keeps use_sim_time nodes' behaviour factor-independent).
        self._fast_steps = max(1, int(round(cfg.fast_batch_time / cfg.dt)))
        period = 1e-4 if self._fast else max(MIN_TICK, cfg.batch_time / cfg.real_time_factor)
        # The control loop's silence, not counting the simulator's own stalls (lockstep escape).
        self._silence = LoopSilence(period)
        self._ran_on = False  # the last tick ran on without the control loop (logged once)
        self.create_timer(period, self._tick, clock=Clock(clock_type=ClockType.STEADY_TIME))
        rtf = "as fast as possible" if self._fast else f"{cfg.real_time_factor:g}"
        where = (
            ", ".join(f"{h.name} ({h.home[0]:.2f}, {h.home[1]:.2f}) m" for h in self.hulls)
            if cfg.boats
            else f"({x:.2f}, {y:.2f}) m"
        )
        self.get_logger().info(
            f"hull at {where} yaw {cfg.yaw:.3f} rad, dt {cfg.dt} s RK4, real-time "
            f"factor {rtf}; imu {'on' if cfg.enable_imu else 'off'}, gps "
            f"{gps_cfg.mode if cfg.enable_gps else 'off'}; wind {env.wind_speed:g} m/s; "
            f"current ({env.current_velocity[0]:g}, {env.current_velocity[1]:g}) m/s"
            + ("; sim time held at 0 until a command publisher appears" * self._holding)
        )
        if not plant.nominal:
            self.get_logger().info(
                f"plant seed {cfg.plant_seed}: the hull differs from the model: "
                + json.dumps(plant.to_dict())
            )
        if env.has_gusts or env.has_waves:
            self.get_logger().info(
                f"gusts: speed std {env.gust_speed_std:g} m/s (T {env.gust_time_constant:g} s), "
                f"direction std {env.gust_direction_std:g} rad (T "
                f"{env.gust_direction_time_constant:g} s); waves: {env.wave_force_amplitude:g} N, "
                f"{env.wave_moment_amplitude:g} N m at {list(env.wave_frequencies)} Hz"
            )

    def _setup_world(self, cfg: SimulatorConfig, header, lidar_cfg: LidarConfig) -> None:
        """The lake the lidar sees and the obstacles on it (none without a mission file)."""
        self.lidar: LidarModel | None = None
        self.obstacles: ObstacleField | None = None
        if not cfg.mission_file:
            if cfg.obstacles:
                raise ConfigError("simulator: parameter 'obstacles' needs 'mission_file'")
            return
        seed = cfg.obstacle_seed if cfg.obstacle_seed >= 0 else cfg.seed
        try:
            _, water = read_water(cfg.mission_file)
            field_ = ObstacleField(obstacle_source(cfg.obstacles, header, water, seed), water, seed)
        except ValueError as exc:
            raise ConfigError(f"simulator: obstacles: {exc}") from None
        self.obstacles = field_
        self._scan_period_ns = int(round(1e9 / lidar_cfg.rate_hz))
        self._next_scan_ns = 0
        if lidar_cfg.enabled:
            self.lidar = LidarModel(lidar_cfg, water, seed + 7)
            self._scan_pub = self.create_publisher(LaserScan, topics.SCAN, SENSOR)
            m = self._scan_msg = LaserScan()
            m.header.frame_id = frames.BASE_LINK
            m.angle_min = float(lidar_cfg.angle_min)
            m.angle_increment = float(lidar_cfg.angle_increment)
            m.angle_max = float(
                lidar_cfg.angle_min + lidar_cfg.angle_increment * (lidar_cfg.beams - 1)
            )
            m.scan_time = float(1.0 / lidar_cfg.rate_hz)
            m.time_increment = 0.0  # every beam at the stamp (the world is stepped per scan)
            m.range_min, m.range_max = float(lidar_cfg.range_min), float(lidar_cfg.range_max)
        self._obstacles_pub = self.create_publisher(ObstacleArray, topics.OBSTACLES_TRUTH, COMMAND)
        kinds = {k: field_.kinds.count(k) for k in sorted(set(field_.kinds))}
        self.get_logger().info(
            f"{len(field_)} obstacles ({cfg.obstacles or 'none'}, seed {seed}): {kinds}; lidar "
            + (f"{lidar_cfg.beams} beams at {lidar_cfg.rate_hz:g} Hz" if self.lidar else "off")
        )

    def _publish_scan(self, out: StepOutput) -> None:
        """Move the obstacles to the scan's instant, publish the scan and their true states."""
        period = self._scan_period_ns
        field_ = self.obstacles
        field_.advance(out.time - field_.time)
        self._next_scan_ns = (out.time_ns // period + 1) * period
        st = out.state
        m = self._scan_msg
        _set_stamp(m.header.stamp, out.time_ns)
        m.ranges = self.lidar.scan(st.x, st.y, st.yaw, field_.position, field_.radius)
        self._scan_pub.publish(m)
        truth = ObstacleArray()
        _set_stamp(truth.header.stamp, out.time_ns)
        truth.header.frame_id = frames.MAP
        for o in field_.truth():
            msg = ObstacleMsg(id=o["id"], kind=o["kind"], radius=o["radius"])
            msg.position.x, msg.position.y = o["x"], o["y"]
            msg.velocity.x, msg.velocity.y = o["vx"], o["vy"]
            truth.obstacles.append(msg)
        self._obstacles_pub.publish(truth)

    def _world_hull(self, k, x, y, plant, env, imu_cfg, gps_cfg, frame):
        """Hull k's Simulation, command gate and home. Hull 0 keeps the single hull's seeds;
        each other hull has independent streams of its own."""
        cfg = self.cfg
        entropy = cfg.seed if k == 0 else [cfg.seed, k]
        # Independent streams, so switching a sensor off leaves the disturbance sequence alone.
        seeds = [int(c.generate_state(1)[0]) for c in np.random.SeedSequence(entropy).spawn(3)]
        hull = HullSimulator(DEFAULT_VEHICLE, env, cfg.dt, seeds[0], x, y, cfg.yaw, plant)
        sim = Simulation(
            hull,
            ImuModel(imu_cfg, seeds[1]) if cfg.enable_imu else None,
            GpsModel(gps_cfg, frame, seeds[2]) if cfg.enable_gps else None,
            cfg.clock_hz,
            cfg.ground_truth_hz,
            Battery(BatterySpec(cfg.battery_wh), DEFAULT_VEHICLE, cfg.battery_initial_soc)
            if cfg.battery_wh > 0.0
            else None,
            cfg.battery_hz,
        )
        gate = CommandGate(
            CommandLimits(
                DEFAULT_VEHICLE.thruster_count,
                cfg.max_command_force,
                cfg.max_command_age,
                cfg.command_timeout,
            )
        )
        return sim, gate, (x, y)

    @property
    def sim(self) -> Simulation:
        """The first (or only) hull's simulation: its time is the world's."""
        return self.hulls[0].sim

    @property
    def gate(self) -> CommandGate:
        return self.hulls[0].gate

    def _clock_subscribers(self) -> tuple[bool, bool]:
        """(/clock has a subscriber besides this node's own, every /clock subscription the
        graph knows of is matched to the publisher)."""
        graph = self.count_subscribers(self._clock_topic)
        seen = graph > self._own_clock_subscriptions
        return seen, seen and self._clock_pub.get_subscription_count() >= graph

    def _still_holding(self, now: float) -> bool:
        """wait_for_command_publisher: hold sim time at 0 until every hull's command publisher
        and a /clock subscriber are in the graph and matched. An endpoint that never matches
        (an incompatible QoS, a stale graph entry) releases the hold MATCH_GRACE wall seconds
        after the graph showed it, with a warning, rather than holding for ever."""
        states = [h.command_publishers() for h in self.hulls] + [self._clock_subscribers()]
        if all(seen for seen, _ in states):
            self._seen_since = self._seen_since or now
            if all(matched for _, matched in states):
                self.get_logger().info(
                    "thrusters/command publisher and /clock subscriber matched: running"
                )
                return False
            if now - self._seen_since > MATCH_GRACE:
                self.get_logger().warning(
                    f"an endpoint in the graph is still unmatched after {MATCH_GRACE:.0f} s "
                    "(incompatible QoS?): running anyway"
                )
                return False
        else:
            self._seen_since = None
        if now - self._last_hold_clock > 0.1:  # keep late joiners' clocks at 0
            self._publish_clock(0)
            self._last_hold_clock = now
        return True

    # -- pacing --------------------------------------------------------------------------------
    def _tick(self) -> None:
        now = time.monotonic()
        self._silence.tick(now)
        if self._holding:
            self._holding = self._still_holding(now)
            if self._holding:
                return
        sim = self.sim
        if self._fast:
            steps = self._fast_steps
        else:
            if self._anchor is None:
                self._anchor = (now, sim.time)
            wall0, sim0 = self._anchor
            target = sim0 + (now - wall0) * self.cfg.real_time_factor
            steps = int(math.floor((target - sim.time) / sim.hull.dt + 1e-9))
            if steps > self.cfg.max_steps_per_tick:
                steps = self.cfg.max_steps_per_tick
                self._anchor = (now, sim.time + steps * sim.hull.dt)  # fall behind, no burst
            if steps <= 0:
                return
        steps = self._limit_lead(steps, now)
        if steps <= 0:
            return
        outputs = [h.advance(steps) for h in self.hulls]
        # Clock first: a node then never holds data stamped later than its own time.
        for first in outputs[0]:
            if first.clock:
                self._publish_clock(first.time_ns)
            self.hulls[0].publish(first)
            if self.lidar is not None and first.time_ns >= self._next_scan_ns:
                self._publish_scan(first)
        for hull, outs in zip(self.hulls[1:], outputs[1:], strict=True):
            for out in outs:
                hull.publish(out)
        self._report(now)

    def _limit_lead(self, steps: int, now: float) -> int:
        """Steps allowed by max_command_lead: never more than the lead past the newest command
        (and the newest estimate, with lead_estimate_topic) that still arrives, of every hull."""
        lead, wait = self.cfg.max_command_lead, self.cfg.lead_wait_timeout
        if lead <= 0.0:
            return steps
        dt = self.sim.hull.dt
        estimates = [h.newest_estimate for h in self.hulls]
        if self.cfg.lead_estimate_topic and all(e is None for e in estimates):
            if self._running_since is None:
                self._running_since = (now, self.sim.time)
            wall0, sim0 = self._running_since
            limit = sim0 + (now - wall0) * self.cfg.lead_startup_factor
            steps = min(steps, max(int(math.floor((limit - self.sim.time) / dt + 1e-9)), 0))
        streams = [
            (key, stamp)
            for h in self.hulls
            for key, stamp in (
                (h.prefix + "command", h.gate.newest_stamp),
                (h.prefix + "estimate", h.newest_estimate),
            )
            if stamp is not None
        ]
        bounds = [stamp for key, stamp in streams if self._silence.silence(key, now) <= wait]
        ran_on = bool(streams) and not bounds
        if ran_on and not self._ran_on:
            self.get_logger().warning(
                f"the control loop has not answered for {wait:g} s (wall, while the simulator "
                "ran): running on without it"
            )
        self._ran_on = ran_on
        if not bounds:
            return steps
        newest = min(bounds)
        allowed = int(math.floor((newest + lead - self.sim.time) / dt + 1e-9))
        if allowed < steps:
            steps = max(allowed, 0)
            self._waits += 1
            if self._anchor is not None:  # pace on from here: waiting must not cause a burst
                self._anchor = (now, self.sim.time + steps * dt)
        return steps

    def _report(self, now: float) -> None:
        wall0, sim0 = self._status
        if now - wall0 >= self.cfg.status_period:
            factor = (self.sim.time - sim0) / (now - wall0)
            waits = f", waited for the control loop in {self._waits} ticks" if self._waits else ""
            self.get_logger().info(
                f"sim time {self.sim.time:.1f} s, achieved real-time factor {factor:.2f}{waits}"
            )
            self._status = (now, self.sim.time)
            self._waits = 0

    def _publish_clock(self, time_ns: int) -> None:
        self._clock_pub.publish(cdr.clock_bytes(*divmod(time_ns, 1_000_000_000)))


main = main_for(SimulatorNode)
