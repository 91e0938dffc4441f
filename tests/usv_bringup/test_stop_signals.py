"""Every executable stops cleanly however it is stopped, as ``ros2 launch`` and a terminal do it.

A terminal's Ctrl-C reaches the whole process group and launch forwards one more, so a node gets
SIGINT twice, about 50 ms apart (here: ``os.killpg`` twice); launch escalates to SIGTERM; and a
Ctrl-C may come while the node is still starting. Each case runs while messages flow into the
node and while a service call is being handled (a parameter-service request for every node, a
plan request for the planner), and must end with exit code 0, no abort (``terminate called``)
and no traceback.
"""

from __future__ import annotations

import itertools
import os
import pathlib
import re
import signal
import time
from collections.abc import Callable
from dataclasses import dataclass, field

import pytest

from support.nodes import CONFIG, DATUM_PARAMS, MISSIONS, ROOT
from usv_common import topics
from usv_common.ros import qos

pytestmark = pytest.mark.ros

#: Console scripts that are not nodes run by launch: one-shot command-line tools and the
#: orchestrator (its own SIGINT handling is covered by the mission tests).
NOT_NODES = {"mission", "evaluate", "mcap_recover", "identify"}
#: Executables that arrived without a stop case yet: named, so the gap is visible, not hidden.
WITHOUT_CASE: set[str] = set()
BAD_OUTPUT = ("Traceback", "terminate called", "KeyboardInterrupt", "error_already_set")


def console_scripts() -> dict[str, str]:
    """Every ``console_scripts`` entry of the usv_* packages: executable -> package.

    An executable of one package that runs another package's module, or one name in two
    packages, is a fault of its own (``ros2 run`` would start the wrong or a broken program).
    """
    found: dict[str, str] = {}
    for setup in sorted(ROOT.glob("usv_*/setup.py")):
        package = setup.parent.name
        text = setup.read_text()
        block = text[text.find('"console_scripts"') :]
        for exe, module in re.findall(r'"(\w+)\s*=\s*([\w.]+):\w+"', block):
            assert module.split(".")[0] == package, f"{package}/{exe} runs {module}"
            assert exe not in found, f"{exe} in both {found.get(exe)} and {package}"
            found[exe] = package
    return found


class Pty:
    """The device end of a pseudo-terminal; the driver opens ``link``."""

    def __init__(self, link: pathlib.Path) -> None:
        import tty

        self.master, self.slave = os.openpty()
        tty.setraw(self.slave)
        os.set_blocking(self.master, False)
        self.link = link
        link.symlink_to(os.ttyname(self.slave))

    def write(self, data: bytes) -> None:
        try:
            os.write(self.master, data)
        except BlockingIOError:  # the driver is not reading (stopping): drop it
            pass
        try:
            os.read(self.master, 65536)  # what the driver sends (requests, PWM)
        except (BlockingIOError, OSError):
            pass

    def close(self) -> None:
        for fd in (self.master, self.slave):
            os.close(fd)


@dataclass
class Case:
    """How to start one executable and what traffic to give it."""

    node: str = ""  # node name (its parameter services); "" = a plain program
    params: Callable[[pathlib.Path], dict] = lambda tmp: {}
    params_files: tuple[str, ...] = ()
    args: Callable[[pathlib.Path, str], list[str]] = lambda tmp, ns: []  # (tmp dir, namespace)
    device: str = ""  # "nmea" or "mavlink": a pty fed with that stream, passed as ``device``
    http: bool = False  # an HTTP server: keep a page request and an event stream in flight
    ros_args: bool = True
    extra: dict = field(default_factory=dict)


def _replay_bag(tmp: pathlib.Path) -> dict:
    from support.mcap_testdata import evaluation_run, write_bag

    events, _, _ = evaluation_run()
    return {"bag": str(write_bag(tmp / "replayed", events)), "loop": True}


CASES: dict[str, Case] = {
    "simulator": Case(
        "simulator",
        lambda tmp: {"real_time_factor": 2.0, "mission_file": str(MISSIONS / "paper_lake.geojson")},
    ),
    "ekf": Case("ekf", lambda tmp: dict(DATUM_PARAMS)),
    "path_follower": Case("path_follower", params_files=(str(CONFIG / "follower.yaml"),)),
    "thrust_allocator": Case("thrust_allocator"),
    "coverage_planner": Case("coverage_planner"),
    "teensy_bridge": Case(
        "teensy_bridge",
        lambda tmp: {"device": str(tmp / "no_teensy")},
        params_files=(str(CONFIG / "teensy_bridge.yaml"),),
    ),
    "pixhawk_imu": Case(
        "pixhawk_imu", params_files=(str(CONFIG / "pixhawk_imu.yaml"),), device="mavlink"
    ),
    "rtk_gps": Case("rtk_gps", params_files=(str(CONFIG / "rtk_gps.yaml"),), device="nmea"),
    "mcap_recorder": Case(
        "mcap_recorder", lambda tmp: {"output": str(tmp / "bag"), "discovery_period": 0.2}
    ),
    "mcap_replay": Case("mcap_replay", _replay_bag),
    "teensy_standin": Case(
        "", args=lambda tmp, ns: ["--pty-link", str(tmp / "standin_link")], ros_args=False
    ),
    "manoeuvre": Case("manoeuvre", lambda tmp: {"start_delay": 0.0}),
    "fleet_coordinator": Case(
        "fleet_coordinator",
        lambda tmp: {
            "mission_file": str(MISSIONS / "01_convex_rect.geojson"),
            "boats": [f"stop_fleet_{os.getpid()}_a", f"stop_fleet_{os.getpid()}_b"],
        },
    ),
    "operator_station": Case(
        "operator_station",
        lambda tmp: {
            "port": 0,
            "mission_file": str(MISSIONS / "paper_lake.geojson"),
            "save_dir": str(tmp / "saved"),
        },
        http=True,
    ),
    # Several nodes in one process: the allocator and the follower, each in the namespace.
    "stack_host": Case(
        "thrust_allocator", args=lambda tmp, ns: [_host_spec(tmp, ns)], ros_args=False
    ),
}


def _host_spec(tmp: pathlib.Path, ns: str) -> str:
    import yaml

    nodes = [
        {
            "package": "usv_control",
            "executable": exe,
            "ros_args": ["--ros-args", "-r", f"__ns:={ns}"],
        }
        for exe in ("thrust_allocator", "path_follower")
    ]
    path = tmp / "stack.yaml"
    path.write_text(yaml.safe_dump({"nodes": nodes}))
    return str(path)


def test_every_executable_has_a_stop_case():
    scripts = console_scripts()
    assert set(scripts) - NOT_NODES - WITHOUT_CASE == set(CASES), "add a Case for each new one"


class Traffic:
    """What a running stack sends: every input topic at a few hundred Hz, and serial bytes."""

    def __init__(self, ros_node, ns: str, pty: Pty | None, device: str) -> None:
        from geometry_msgs.msg import WrenchStamped
        from nav_msgs.msg import Odometry
        from rosgraph_msgs.msg import Clock
        from sensor_msgs.msg import Imu, NavSatFix

        from usv_msgs.msg import ThrusterCommand

        self.node, self.pty, self.device = ros_node, pty, device
        self.t = time.time()  # stamps near now: the nodes run on the system clock here
        self.msgs = [
            (ros_node.create_publisher(Clock, topics.CLOCK, 10), Clock),
            (ros_node.create_publisher(Imu, f"{ns}/{topics.IMU}", qos.SENSOR), Imu),
            (ros_node.create_publisher(NavSatFix, f"{ns}/{topics.GPS_FIX}", qos.SENSOR), NavSatFix),
            (ros_node.create_publisher(Odometry, f"{ns}/{topics.ODOMETRY}", qos.COMMAND), Odometry),
            (
                ros_node.create_publisher(WrenchStamped, f"{ns}/{topics.CMD_WRENCH}", qos.COMMAND),
                None,
            ),
            (
                ros_node.create_publisher(
                    ThrusterCommand, f"{ns}/{topics.THRUSTER_COMMAND}", qos.COMMAND
                ),
                None,
            ),
        ]
        self.wrench, self.command = WrenchStamped, ThrusterCommand
        if device == "mavlink":
            from usv_drivers.mavlink_codec import MavlinkCodec

            self.codec = MavlinkCodec(1, 1)

    def step(self) -> None:
        """Publish one message on every topic (stamped at the advancing time) and feed the pty."""
        self.t = max(self.t + 0.001, time.time())
        sec, nsec = int(self.t), int((self.t % 1.0) * 1e9)
        for pub, cls in self.msgs:
            if cls is None:
                continue
            msg = cls()
            stamp = msg.clock if hasattr(msg, "clock") else msg.header.stamp
            stamp.sec, stamp.nanosec = sec, nsec
            if hasattr(msg, "latitude"):
                msg.latitude, msg.longitude, msg.status.status = 37.459, 126.952, 2
                msg.position_covariance[0] = msg.position_covariance[4] = 1e-4
            if hasattr(msg, "linear_acceleration"):
                msg.linear_acceleration.z = 9.81
                msg.orientation.w = 1.0
            if hasattr(msg, "pose"):
                msg.pose.pose.orientation.w = 1.0
            pub.publish(msg)
        wrench = self.wrench()
        wrench.header.stamp.sec, wrench.header.stamp.nanosec = sec, nsec
        wrench.wrench.force.x = 10.0
        self.msgs[4][0].publish(wrench)
        self.msgs[5][0].publish(self.command(force=[1.0, 1.0, 1.0, 1.0]))
        if self.pty is not None:
            self.pty.write(self._serial())

    def _serial(self) -> bytes:
        if self.device == "nmea":
            from usv_drivers.nmea import checksum

            hhmmss = time.strftime("%H%M%S", time.gmtime(self.t))
            body = f"GPGGA,{hhmmss}.00,3727.5400,N,12657.1200,E,4,12,0.7,35.0,M,18.0,M,1.0,0000"
            return f"${body}*{checksum(body)}\r\n".encode()
        from usv_drivers.mavlink_codec import mavlink

        return self.codec.encode(
            mavlink.MAVLink_highres_imu_message(
                int(self.t * 1e6), 0, 0, -9.81, 0, 0, 0, 0, 0, 0, 1013.0, 0, 0, 25.0, 0b111111
            )
        )


class ServiceLoad:
    """Keeps a request in flight: a new one as soon as the previous one is answered.

    A request sent before the server and client have fully matched may be lost, so one left
    unanswered for ``resend_after`` s is given up and sent again.
    """

    def __init__(self, client, make_request, resend_after: float = 1.0) -> None:
        self.client, self.make_request = client, make_request
        self.resend_after = resend_after
        self.future = None
        self.sent = 0.0
        self.answered = 0

    def step(self) -> None:
        if self.future is not None and self.future.done():
            self.answered += 1
            self.future = None
        stale = self.future is not None and time.monotonic() - self.sent > self.resend_after
        if (self.future is None or stale) and self.client.service_is_ready():
            self.future = self.client.call_async(self.make_request())
            self.sent = time.monotonic()


class HttpLoad:
    """Keeps the operator page busy from a thread: state requests back to back, one open stream."""

    def __init__(self, url: str) -> None:
        import threading

        self.base = url.split("?")[0].rstrip("/")
        self.answered = 0
        self.stop = threading.Event()
        self.threads = [
            threading.Thread(target=self._requests, daemon=True),
            threading.Thread(target=self._stream, daemon=True),
        ]
        for thread in self.threads:
            thread.start()

    def _requests(self) -> None:
        import urllib.request

        while not self.stop.is_set():
            try:
                with urllib.request.urlopen(f"{self.base}/api/state", timeout=2.0) as reply:
                    reply.read()
                self.answered += 1
            except OSError:  # the server is going away: that is the test
                time.sleep(0.05)

    def _stream(self) -> None:
        import urllib.request

        while not self.stop.is_set():
            try:
                with urllib.request.urlopen(f"{self.base}/api/stream", timeout=2.0) as reply:
                    while not self.stop.is_set() and reply.readline():
                        pass
            except OSError:
                time.sleep(0.05)

    def step(self) -> None:
        """Nothing to do on the test's thread (the threads keep the requests going)."""

    def close(self) -> None:
        self.stop.set()
        for thread in self.threads:
            thread.join(timeout=5.0)


def _operator_url(output: str) -> str:
    found = re.search(r"operator station on (http://\S+)", output)
    return found.group(1) if found else ""


def _start(exe, case: Case, tmp_path, node_process, pty: Pty | None, namespace: str):
    params = dict(case.params(tmp_path))
    if pty is not None:
        params["device"] = str(pty.link)
    package = console_scripts()[exe]
    return node_process(
        package,
        exe,
        params=params,
        params_files=list(case.params_files),
        remaps={"__ns": namespace} if case.ros_args else None,
        args=case.args(tmp_path, namespace),
        ros_args=case.ros_args,
    )


def _services(ros_node, exe: str, case: Case, ns: str) -> list[ServiceLoad]:
    """Parameter requests to the node; a plan of the bundled lake for the planner."""
    from rcl_interfaces.srv import ListParameters

    loads = [
        ServiceLoad(
            ros_node.create_client(ListParameters, f"{ns}/{case.node}/list_parameters"),
            ListParameters.Request,
        )
    ]
    if exe == "coverage_planner":
        from usv_msgs.srv import PlanMission

        def plan_request():
            return PlanMission.Request(
                mission_file=str(MISSIONS / "paper_lake.geojson"), lane_spacing=1.0, publish=True
            )

        loads.append(
            ServiceLoad(
                ros_node.create_client(PlanMission, f"{ns}/{topics.PLAN_MISSION_SERVICE}"),
                plan_request,
                resend_after=60.0,  # one plan at a time: planning takes seconds here
            )
        )
    return loads


_RUNS = itertools.count()
STOPS = {
    "sigint_twice": (signal.SIGINT, signal.SIGINT),
    "sigterm": (signal.SIGTERM,),
    "sigint_during_start_up": (signal.SIGINT,),
}


@pytest.mark.parametrize(
    ("exe", "stop"),
    [
        (exe, stop)
        for exe in sorted(CASES)
        for stop in STOPS
        # A plain program (the stand-in) has no rclpy start-up to interrupt.
        if CASES[exe].node or stop != "sigint_during_start_up"
    ],
)
def test_stop_is_clean_while_busy(exe, stop, tmp_path, node_process, ros_node):
    case = CASES[exe]
    pty = Pty(tmp_path / "device") if case.device else None
    http = None
    try:
        # A namespace of its own: no other node of that name (another test) can answer for it.
        ns = f"/stop_{os.getpid()}_{next(_RUNS)}"
        proc = _start(exe, case, tmp_path, node_process, pty, ns)
        traffic = Traffic(ros_node, ns, pty, case.device)
        loads = _services(ros_node, exe, case, ns) if case.node else []

        def busy(seconds: float, until=lambda: False) -> bool:
            deadline = time.monotonic() + seconds
            while time.monotonic() < deadline:
                traffic.step()
                for load in loads:
                    load.step()
                ros_node.executor_.spin_once(timeout_sec=0.003)
                if until():
                    return True
            return until()

        if stop == "sigint_during_start_up":
            # rclpy is initialising (the middleware is being loaded): the node is not up yet.
            assert busy(30.0, lambda: _initialising(proc.pid)), proc.output()
        else:
            if case.node:
                up = loads[0].client.service_is_ready
            else:
                up = lambda: "listening" in proc.output()  # noqa: E731
            assert busy(30.0, up), proc.output()
            if case.http:
                assert busy(30.0, lambda: bool(_operator_url(proc.output()))), proc.output()
                http = HttpLoad(_operator_url(proc.output()))
                loads.append(http)
            # Messages flowing, requests being answered (the planner: one plan answered, the
            # next one being computed).
            assert busy(60.0, lambda: all(load.answered for load in loads)), proc.output()
            busy(0.3)
        for i, sig in enumerate(STOPS[stop]):
            if i:
                busy(0.05)
            os.killpg(proc.pid, sig)
        assert busy(30.0, lambda: not proc.alive()), f"{exe} did not stop:\n{proc.output()}"
        out = proc.output()
        code = proc.stop()
    finally:
        if http is not None:
            http.close()
        if pty is not None:
            pty.close()
    assert code == 0, f"{exe} exited {code}:\n{out[-3000:]}"
    assert not [b for b in BAD_OUTPUT if b in out], out[-3000:]


def _initialising(pid: int) -> bool:
    """True once the process has loaded the middleware (``rclpy.init`` has begun)."""
    try:
        maps = pathlib.Path(f"/proc/{pid}/maps").read_text()
    except OSError:
        return False
    return "librmw_fastrtps" in maps
