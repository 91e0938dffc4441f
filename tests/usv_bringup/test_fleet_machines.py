"""One boat of a fleet per machine (usv_bringup.fleet_stack.one_boat_nodes, the launch files'
namespace / boat / home / fleet arguments): each boat's stack under its own namespace, so N
machines share one DDS domain without hearing each other's commands."""

from __future__ import annotations

import json
import math
import pathlib
import time

import pytest
import yaml

from support.nodes import ROOT, NodeProcess
from usv_bringup import fleet_stack
from usv_bringup.launcher import ros_arguments
from usv_bringup.stack import SIM, StackOptions, stack_nodes, teensy_standin
from usv_common import topics
from usv_drivers.pwm import PULSE_NEUTRAL_US

POND = ROOT / "tests" / "data" / "small_pond.geojson"


def test_a_lone_boat_without_a_namespace_is_todays_stack(tmp_path):
    options = StackOptions(mission_file=str(POND))
    assert fleet_stack.one_boat_nodes(options, tmp_path) == stack_nodes(options)
    assert not any(tmp_path.iterdir())


def test_boat_k_runs_its_stack_under_its_namespace_without_a_planner(tmp_path):
    options = StackOptions(mission_file=str(POND), boat=2, home="3.5,-2")
    nodes = fleet_stack.one_boat_nodes(options, tmp_path)
    names = [n.name for n in nodes]
    assert "coverage_planner" not in names and fleet_stack.COORDINATOR not in names
    assert {"mcap_recorder", "simulator", "ekf", "path_follower", "teensy_bridge"} <= set(names)
    for n in nodes:
        assert n.remaps["__ns"] == "/boat2"
        assert n.remaps[topics.CLOCK] == "/boat2/clock"  # its own world's clock
        for f in n.params_files:  # under /** so that /boat2/<node> gets them
            assert list(yaml.safe_load(open(f))) == ["/**"]
    by_name = {n.name: n for n in nodes}
    assert by_name["simulator"].params["boats"] == ["boat2"]
    assert by_name["simulator"].params["boat_homes"] == [3.5, -2.0]
    assert by_name["teensy_bridge"].params["device"].endswith("_boat2")  # its own stand-in
    assert teensy_standin(options).args[1] == by_name["teensy_bridge"].params["device"]


def test_the_coordinators_machine_runs_it_for_the_whole_fleet(tmp_path):
    options = StackOptions(mission_file=str(POND), boat=1, fleet=3)
    nodes = fleet_stack.one_boat_nodes(options, tmp_path)
    coordinator = nodes[-1]
    assert coordinator.name == fleet_stack.COORDINATOR
    assert coordinator.params["boats"] == ["boat1", "boat2", "boat3"]
    assert coordinator.params["boat_homes"] == []  # its rule: the homes the boats start at
    assert "__ns" not in coordinator.remaps and coordinator.remaps[topics.CLOCK] == "/boat1/clock"
    sim = next(n for n in nodes if n.name == "simulator")
    # Boat 1 without a home of its own starts at the mission's home (usv.home's first).
    from usv_common.mission_header import read_header

    assert sim.params["boat_homes"] == pytest.approx(list(read_header(POND).home))


def test_boat_k_without_a_home_starts_where_the_coordinator_puts_it():
    from usv_planner import fleet
    from usv_planner.api import plan_mission_file

    homes = fleet.home_points(plan_mission_file(POND), 3)
    for k in (2, 3):
        got = fleet_stack.boat_home(StackOptions(mission_file=str(POND), boat=k))
        assert got == pytest.approx(tuple(homes[k - 1]))


@pytest.mark.parametrize(
    "kwargs, why",
    [
        ({"boat": 5}, "boat and fleet"),
        ({"fleet": -1}, "boat and fleet"),
        ({"namespace": "2boat"}, "namespace"),
        ({"namespace": "boat 1"}, "namespace"),
        ({"home": "1"}, "home"),
        ({"home": "1,nan"}, "home"),
        ({"home": "a,b"}, "home"),
    ],
)
def test_bad_fleet_arguments_are_one_clear_error(kwargs, why):
    with pytest.raises(ValueError, match=why):
        StackOptions(**kwargs)


# --------------------------------------------------------------------------- two machines


def _start_boat(options: StackOptions, run, started: list[NodeProcess]) -> pathlib.Path:
    """One boat's stack as its own machine would start it: its Teensy stand-in, then its nodes
    (one stack_host process: the launch file's nodes, the same ROS arguments)."""
    ns = options.boat_namespace
    logs = run / ns
    program = teensy_standin(options, record=str(run / f"{ns}_received.jsonl"))
    started.append(
        NodeProcess(
            program.package,
            program.executable,
            args=program.args,
            name=f"standin_{ns}",
            log_dir=logs,
            ros_args=False,
        )
    )
    deadline = time.monotonic() + 10.0
    while not pathlib.Path(options.teensy_link).exists() and time.monotonic() < deadline:
        time.sleep(0.05)
    nodes = [
        {
            "package": s.package,
            "executable": s.executable,
            "ros_args": ros_arguments(s.params, s.params_files, s.remaps, s.name, logs, s.name),
        }
        for s in fleet_stack.one_boat_nodes(options, logs)
    ]
    spec = logs / "stack.yaml"
    spec.write_text(yaml.safe_dump({"nodes": nodes}))
    started.append(
        NodeProcess(
            "usv_bringup",
            "stack_host",
            args=[str(spec)],
            name=f"stack_{ns}",
            log_dir=logs,
            ros_args=False,
        )
    )
    return run / f"{ns}_received.jsonl"


def _pulses(path: pathlib.Path) -> list[int]:
    """Every pulse (us) the stand-in recorded in its frames."""
    if not path.exists():
        return []
    lines = [json.loads(line) for line in path.read_text().splitlines()]
    return [p for line in lines if line["event"] == "frame" for p in line["pulse_us"]]


@pytest.mark.ros
def test_two_boats_stacks_in_separate_processes_never_hear_each_other(ros_node, tmp_path):
    from nav_msgs.msg import Odometry

    from usv_common.ros.qos import SENSOR

    common = dict(mission_file=str(POND), profile=SIM)
    boat1 = StackOptions(
        **common,
        namespace="boat1",
        teensy_device=str(tmp_path / "t1.pty"),
        bag_output=str(tmp_path / "bag1"),
    )
    # Boat 2 starts 6 m off with no plan: its follower idles, its PWM must stay neutral.
    boat2 = StackOptions(
        **common,
        namespace="boat2",
        home="6,0",
        plan_at_start=False,
        teensy_device=str(tmp_path / "t2.pty"),
        bag_output=str(tmp_path / "bag2"),
    )
    started: list[NodeProcess] = []
    truth: dict[str, list] = {"boat1": [], "boat2": []}
    for ns, seen in truth.items():

        def on_truth(m, seen=seen):
            p, v = m.pose.pose.position, m.twist.twist.linear
            seen.append((p.x, p.y, math.hypot(v.x, v.y)))

        ros_node.create_subscription(Odometry, f"/{ns}/{topics.GROUND_TRUTH}", on_truth, SENSOR)
    try:
        received = [_start_boat(o, tmp_path, started) for o in (boat1, boat2)]

        def moved(track):
            return len(track) > 1 and math.dist(track[0][:2], track[-1][:2]) > 0.5

        # Discovery first (both worlds publish their truth), then boat 1 under way.
        assert ros_node.spin_until(lambda: all(truth.values()), 60.0), [
            p.output()[-1500:] for p in started
        ]
        assert ros_node.spin_until(lambda: moved(truth["boat1"]), 60.0), started[1].output()[-2000:]
        # Both bridges on their links (boat 2's sends its neutral keep-alive).
        assert ros_node.spin_until(lambda: all(map(_pulses, received)), 20.0)
        graph: dict = {}

        def known() -> bool:
            """Every endpoint's node discovered (its namespace known), and the endpoints checked
            below among them: discovery reports endpoints one by one, so a graph without an
            UNKNOWN can still lack some (CI at 6683cc2 saw no subscriber on boat 2's commands)."""
            graph.clear()
            for name, _ in ros_node.get_topic_names_and_types():
                graph[name] = (
                    [i.node_namespace for i in ros_node.get_publishers_info_by_topic(name)],
                    [i.node_namespace for i in ros_node.get_subscriptions_info_by_topic(name)],
                )
            if any("UNKNOWN" in n for ends in graph.values() for n in ends[0] + ends[1]):
                return False
            expected = (("/boat1/thrusters/command", 0), ("/boat2/thrusters/command", 1))
            return "/boat2/clock" in graph and all(
                graph.get(name, ([], []))[side] for name, side in expected
            )

        assert ros_node.spin_until(known, 20.0), graph
    finally:
        codes = {p.name: p.stop() for p in reversed(started)}
    assert all(c == 0 for c in codes.values()), codes
    # The topic graph: a boat's topics have only its own nodes at either end (the test node
    # aside), and no node publishes the root /clock (each world has its own).
    for name, (pubs, subs) in graph.items():
        for ns in ("/boat1", "/boat2"):
            if name.startswith(ns + "/"):
                ends = [n for n in pubs + subs if n != ros_node.get_namespace()]
                assert set(ends) <= {ns}, (name, ends)
    assert graph["/boat1/thrusters/command"][0] == ["/boat1"]  # the allocator's
    assert graph["/boat2/thrusters/command"][1] and "/boat2/clock" in graph
    assert not graph.get(topics.CLOCK, ([], []))[0]
    # Boat 1's commands moved boat 1's hull and reached boat 1's Teensy only; boat 2's hull
    # only drifts (the world's small random disturbance, thesis eq. 5.1), from its own home.
    assert truth["boat2"][0][:2] == pytest.approx((6.0, 0.0), abs=0.5)  # seen after discovery
    assert max(v for *_, v in truth["boat2"]) < 0.1 < max(v for *_, v in truth["boat1"])

    one, two = _pulses(received[0]), _pulses(received[1])
    assert any(p != PULSE_NEUTRAL_US for p in one)
    assert two and all(p == PULSE_NEUTRAL_US for p in two)
