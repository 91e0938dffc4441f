"""The node graph of a run, in one place: which nodes, with which parameter files, overrides
and remappings, for the simulation and for the boat.

``scripts/mission.sh`` (through ``usv_bringup.mission_runner``) and the ROS 2 launch files
(``usv_bringup/launch/sim.launch.py``, ``usv_bringup/launch/boat.launch.py``) both build their node
lists from ``stack_nodes``, so the main command and the launch files cannot drift apart.
Pure Python: no rclpy, no launch.
"""

from __future__ import annotations

import math
import os
import pathlib
from dataclasses import dataclass, field

from usv_common import topics

SIM, BOAT = "sim", "boat"
#: Each node's own parameter file in config/: the node's defaults, written out and documented
#: (tests/usv_bringup/test_params_files.py keeps each equal to the node's dataclass defaults).
PARAMS_FILE = {
    "mcap_recorder": "mcap_recorder.yaml",
    "simulator": "sim.yaml",
    "pixhawk_imu": "pixhawk_imu.yaml",
    "rtk_gps": "rtk_gps.yaml",
    "ekf": "ekf.yaml",
    "thrust_allocator": "thrust_allocator.yaml",
    "teensy_bridge": "teensy_bridge.yaml",
    "path_follower": "follower.yaml",
    "coverage_planner": "coverage_planner.yaml",
    "mcap_replay": "mcap_replay.yaml",  # not in the stack: replays a run's bag
}
#: Controller gains: the shipped defaults (config/follower.yaml) or a thesis set (Table 5.1)
#: layered on top of them.
GAIN_SETS = {"default": (), "sim": ("gains_sim.yaml",), "experiment": ("gains_experiment.yaml",)}


def config_dir() -> pathlib.Path:
    """The parameter files: ``$USV_ROOT/config`` in a checkout, else the installed copy."""
    root = os.environ.get("USV_ROOT")
    if root and pathlib.Path(root, "config").is_dir():
        return pathlib.Path(root, "config")
    for prefix in filter(None, os.environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep)):
        candidate = pathlib.Path(prefix, "share", "usv_bringup", "config")
        if candidate.is_dir():
            return candidate
    return pathlib.Path(__file__).resolve().parents[2] / "config"


#: The Teensy stand-in's pty link in simulation (on the boat the bridge's own ``device``
#: parameter, config/teensy_bridge.yaml, names the serial port).
SIM_TEENSY_LINK = "/tmp/usv_teensy_standin"
#: The Teensy bridge's most command frames per wall second in simulation (its keep-alive rate).
SIM_BRIDGE_FRAME_HZ = 50.0
#: Shortest wall period of the simulator's pacing timer in the stack, s.
PACING_TICK_S = 0.005
#: The simulated IMU in the stack: output rate (Hz) and internal 100 Hz samples averaged per
#: output (usv_sim.sensors.ImuConfig). The boat's Pixhawk stream stays at 100 Hz.
SIM_IMU_RATE_HZ, SIM_IMU_OVERSAMPLE = 25.0, 4


@dataclass(frozen=True)
class StackOptions:
    """What a run varies: the one set of defaults of scripts/mission.sh and both launch files.

    real_time_factor: the simulator's pacing factor, a cap (the control loop's lockstep,
    max_command_lead, sets the factor achieved: 50 is above what one stack sustains on two
    cores, so it runs as fast as its loop allows; a simulator started alone runs at its own
    default, real time). wind_speed m/s; wind_from_deg: the compass direction the wind blows
    FROM (deg clockwise from north, as a weather report; the simulator's
    ``environment.wind_from_deg``). teensy_device "": the profile's own (the stand-in's pty link
    SIM_TEENSY_LINK in simulation, the bridge's ``device`` parameter on the boat).
    """

    profile: str = SIM
    mission_file: str = ""
    gains: str = "default"
    real_time_factor: float = 50.0
    wind_speed: float = 0.0
    wind_from_deg: float = 270.0  # a west wind (toward +x), when wind_speed > 0
    seed: int = 0
    plant_seed: int = -1  # simulation: -1 = the model's hull, N = usv_sim.plant.draw_plant(N)
    gusts: bool = False  # simulation: gusts and chop (config/sim_wind.yaml + sim_gusty.yaml)
    # simulation: '' no obstacles (and no lidar: it costs CPU and sees only the mapped shore),
    # 'random:K' or an obstacle GeoJSON (usv_sim.obstacles); the lidar's scan runs with them.
    obstacles: str = ""
    identify: bool = False  # the identification manoeuvre instead of follower/allocator/planner
    identify_sequence: str = ""  # with identify: usv_control.manoeuvre.SEQUENCES' name ('' default)
    params_files: str = ""  # os.pathsep-separated files layered on follower and allocator
    teensy_device: str = ""
    bag_output: str = ""
    # The operator station (usv_bringup.operator_station): with it, the follower waits for the
    # operator's start. Its token comes from USV_OPERATOR_TOKEN (or is generated), never argv.
    operator: bool = False
    operator_host: str = "127.0.0.1"
    operator_port: int = 8080
    operator_save_dir: str = ""
    # Energy (simulation): battery_wh > 0 sets the simulated pack's capacity (0: the simulator's
    # own); plan_at_start False starts the planner without the mission (it waits for requests):
    # the mission runner sends the sorties itself.
    battery_wh: float = 0.0
    plan_at_start: bool = True
    # One boat of a fleet per machine, all on one DDS domain (usv_bringup.fleet_stack
    # .one_boat_nodes): namespace "" = the root (a lone boat); boat K (1-4) = boat K of a fleet,
    # under namespace boatK unless given, following the share the fleet_coordinator sends it
    # (no planner of its own); home "x,y" m in map: its start in simulation ("" = usv.home's K-th
    # entry, else the coordinator's rule, usv_planner.fleet.home_points); fleet N > 0: this
    # machine also runs the fleet_coordinator for boat1..boatN.
    namespace: str = ""
    boat: int = 0
    home: str = ""
    fleet: int = 0
    config: str = field(default_factory=lambda: str(config_dir()))

    def __post_init__(self) -> None:
        if self.profile not in (SIM, BOAT):
            raise ValueError(f"profile must be '{SIM}' or '{BOAT}', got '{self.profile}'")
        if self.gains not in GAIN_SETS:
            raise ValueError(f"gains must be one of {sorted(GAIN_SETS)}, got '{self.gains}'")
        if not self.real_time_factor > 0.0:
            raise ValueError(f"real-time factor must be > 0, got {self.real_time_factor}")
        if self.plant_seed < -1:
            raise ValueError(f"plant seed must be -1 (the model) or >= 0, got {self.plant_seed}")
        if not 0 <= self.operator_port <= 65535:
            raise ValueError(f"operator port must be in [0, 65535], got {self.operator_port}")
        if not 0.0 <= self.wind_speed < 40.0:
            raise ValueError(f"wind speed must be in [0, 40) m/s, got {self.wind_speed}")
        if not math.isfinite(self.wind_from_deg):
            raise ValueError(f"wind direction must be finite (deg), got {self.wind_from_deg}")
        if not (math.isfinite(self.battery_wh) and self.battery_wh >= 0.0):
            raise ValueError(f"battery_wh must be a finite number >= 0 Wh, got {self.battery_wh}")
        if not (0 <= self.boat <= 4 and 0 <= self.fleet <= 4):
            raise ValueError(f"boat and fleet must be 0-4, got {self.boat}, {self.fleet}")
        ns = self.namespace.strip("/")
        if ns and not (ns.replace("_", "a").isalnum() and not ns[0].isdigit()):
            raise ValueError(f"namespace must be a name (letters, digits, _), got '{ns}'")
        if self.home:
            parse_home(self.home)  # ValueError naming the text

    @property
    def boat_namespace(self) -> str:
        """The stack's namespace without slashes: ``namespace``, else boatK for boat K, else ""."""
        return self.namespace.strip("/") or (f"boat{self.boat}" if self.boat else "")

    @property
    def teensy_link(self) -> str:
        """The stand-in's pty link in simulation (teensy_device, else SIM_TEENSY_LINK, one per
        namespace)."""
        ns = self.boat_namespace
        return self.teensy_device or SIM_TEENSY_LINK + (f"_{ns}" if ns else "")


def parse_home(text: str) -> tuple[float, ...]:
    """'x,y' (m) as floats; ValueError naming the text if it is not two finite numbers."""
    try:
        values = tuple(float(v) for v in text.split(","))
    except ValueError:
        values = ()
    if len(values) != 2 or not all(math.isfinite(v) for v in values):
        raise ValueError(f"home must be 'x,y' (m, map), got '{text}'")
    return values


@dataclass(frozen=True)
class NodeSpec:
    """One node of the graph, as ``ros2 run package executable --ros-args ...`` would start it."""

    package: str
    executable: str
    name: str
    params_files: tuple[str, ...] = ()
    params: dict = field(default_factory=dict)
    remaps: dict = field(default_factory=dict)


@dataclass(frozen=True)
class ProgramSpec:
    """A plain program of the run (no ROS arguments), e.g. the Teensy stand-in in simulation."""

    package: str
    executable: str
    name: str
    args: tuple[str, ...] = ()


def teensy_standin(options: StackOptions, record: str = "") -> ProgramSpec:
    """The Teensy stand-in that answers the bridge in simulation, on a pty at teensy_device."""
    args = ("--pty-link", options.teensy_link) + (("--record", record) if record else ())
    return ProgramSpec("usv_drivers", "teensy_standin", "teensy_standin", args)


def stack_nodes(options: StackOptions) -> list[NodeSpec]:
    """The nodes of a run, in start order (recorder first, so that it misses nothing)."""
    cfg = pathlib.Path(options.config)
    sim = options.profile == SIM
    mission = {"mission_file": options.mission_file} if options.mission_file else {}
    clock = {"use_sim_time": True} if sim else {}
    if sim:
        device = {"device": options.teensy_link}
    else:  # the bridge's own default (config/teensy_bridge.yaml) unless given
        device = {"device": options.teensy_device} if options.teensy_device else {}

    def files(node: str, *layers: str) -> tuple[str, ...]:
        """The node's own file, then ``layers`` over it."""
        return tuple(str(cfg / n) for n in (PARAMS_FILE[node], *layers))

    nodes = [
        NodeSpec(
            "usv_logging",
            "mcap_recorder",
            "mcap_recorder",
            files("mcap_recorder"),
            {
                **clock,
                **({"output": options.bag_output} if options.bag_output else {}),
                # /clock is not recorded (as rosbag2): replay regenerates it from log time,
                # and at a real-time factor of 10 it would be the busiest topic.
                "topics": [t for t in topics.ALL if t != topics.CLOCK],
                # A simulated run has no power to lose: its chunks need no fsync (a kill keeps
                # them all the same), and an fsync blocks the host's one executor thread.
                **({"fsync": False} if sim else {}),
            },
        ),
    ]
    if sim:
        nodes.append(
            NodeSpec(
                "usv_sim",
                "simulator",
                "simulator",
                # The gusty lake day is the preset pair over sim.yaml (as bench_robustness):
                # sim_wind.yaml's surface drift and chop, sim_gusty.yaml's gusts and waves.
                files("simulator", *(("sim_wind.yaml", "sim_gusty.yaml") if options.gusts else ())),
                {
                    **mission,
                    "real_time_factor": float(options.real_time_factor),
                    # Wait for the control loop rather than outrun it on a busy machine.
                    "max_command_lead": 0.1,
                    # In lockstep each command steps the world (simulator_node._on_command):
                    # the pacing timer only caps the factor, at batch_time / factor wall s
                    # (at most every 5 ms, not 1 ms: a timer callback costs ~0.1 ms of CPU here).
                    "batch_time": max(0.1, PACING_TICK_S * options.real_time_factor),
                    "lead_estimate_topic": topics.ODOMETRY,
                    "seed": int(options.seed),
                    "plant_seed": int(options.plant_seed),
                    "obstacles": options.obstacles,
                    "lidar.enabled": bool(options.obstacles),
                    # The IMU as an integrating one: 25 Hz, each sample the mean of four at
                    # 100 Hz (bench_ekf: the same errors, 10 s outage 0.16 m against 0.19 m,
                    # a quarter of the IMU messages: a fifth of the stack's CPU).
                    "imu.rate_hz": SIM_IMU_RATE_HZ,
                    "imu.oversample": SIM_IMU_OVERSAMPLE,
                    "environment.wind_speed": float(options.wind_speed),
                    "environment.wind_from_deg": float(options.wind_from_deg) % 360.0,
                    **({"battery_wh": float(options.battery_wh)} if options.battery_wh > 0 else {}),
                },
            )
        )
    else:
        nodes += [
            NodeSpec("usv_drivers", "pixhawk_imu", "pixhawk_imu", files("pixhawk_imu")),
            NodeSpec("usv_drivers", "rtk_gps", "rtk_gps", files("rtk_gps")),
        ]
    extra = tuple(f for f in options.params_files.split(os.pathsep) if f)
    nodes += [
        NodeSpec(
            "usv_estimation",
            "ekf",
            "ekf",
            files("ekf"),
            # Simulation: the 100 Hz IMU integrated per odometry period (25 Hz, one prediction
            # where there were four; bench_ekf: the same errors at a third of the filter's CPU).
            {**clock, **mission, **({"predict_period_s": 0.04} if sim else {})},
        ),
        NodeSpec(
            "usv_control",
            "thrust_allocator",
            "thrust_allocator",
            files("thrust_allocator", *extra),
            dict(clock),
        ),
        NodeSpec(
            "usv_drivers",
            "teensy_bridge",
            "teensy_bridge",
            files("teensy_bridge"),
            # Simulation: command frames at the keep-alive rate at most (wall), not 100/s: at
            # 10-20x real time each command would otherwise be a frame, a thrusters/pwm message
            # and the stand-in's work, while the simulator takes thrusters/command itself.
            {**clock, **device, **({"max_command_rate_hz": SIM_BRIDGE_FRAME_HZ} if sim else {})},
        ),
        NodeSpec(
            "usv_control",
            "path_follower",
            "path_follower",
            files("path_follower", *GAIN_SETS[options.gains], *extra),
            # In simulation the status' readers are the recorder and the mission runner in
            # another process (progress, the end): 2 Hz serves both (changes go out at once),
            # and each message to another process costs ~1 ms of the stack's time here. The
            # operator station's live page wants the shipped rate (>= 5 Hz).
            {
                **clock,
                **mission,  # the avoidance layer's map of the water
                **({"status_rate_hz": 2.0} if sim and not options.operator else {}),
                **({"wait_for_start": True} if options.operator else {}),
            },
        ),
        NodeSpec(
            "usv_planner",
            "coverage_planner",
            "coverage_planner",
            files("coverage_planner"),
            {**clock, **(mission if options.plan_at_start else {})},
        ),
    ]
    if options.identify:  # open-loop manoeuvre: nothing else commands the thrusters
        control = {"thrust_allocator", "path_follower", "coverage_planner"}
        nodes = [n for n in nodes if n.name not in control]
        seq = {"sequence": options.identify_sequence} if options.identify_sequence else {}
        nodes.append(NodeSpec("usv_control", "manoeuvre", "manoeuvre", (), {**clock, **seq}))
    if options.operator:
        nodes.append(
            NodeSpec(
                "usv_bringup",
                "operator_station",
                "operator_station",
                (),
                {
                    **clock,
                    **mission,
                    "host": options.operator_host,
                    "port": int(options.operator_port),
                    **(
                        {"save_dir": options.operator_save_dir} if options.operator_save_dir else {}
                    ),
                },
            )
        )
    return nodes
