"""stack_host: several nodes, each with its own ROS arguments, in one process over real DDS."""

from __future__ import annotations

import re
import time

import pytest
import yaml
from geometry_msgs.msg import WrenchStamped

from usv_bringup.launcher import ros_arguments
from usv_bringup.stack_host import SpecError, node_factory, read_spec
from usv_common import topics
from usv_common.ros.qos import COMMAND
from usv_control.allocator_node import ThrustAllocatorNode
from usv_msgs.msg import ThrusterCommand


@pytest.mark.parametrize(
    "text, why",
    [
        ("nodes: [", "not YAML"),
        ("[]", "non-empty list 'nodes'"),
        ("nodes: []", "non-empty list 'nodes'"),
        ("nodes: [3]", "nodes[0] is not a mapping"),
        ("nodes: [{package: usv_sim}]", "needs 'package' and 'executable'"),
        ("nodes: [{package: usv_sim, executable: simulator, ros_args: [1]}]", "list of strings"),
        ("nodes: [{package: usv_sim, executable: simulator, ros_args: -r}]", "list of strings"),
    ],
)
def test_a_malformed_spec_is_one_clear_error(text, why):
    with pytest.raises(SpecError, match=re.escape(why)):
        read_spec(text)


def test_the_factory_is_the_console_scripts_node_class():
    assert node_factory("usv_control", "thrust_allocator") is ThrustAllocatorNode
    with pytest.raises(SpecError, match="no console script 'nope' in package 'usv_control'"):
        node_factory("usv_control", "nope")
    with pytest.raises(SpecError, match="no console script 'simulator' in package 'usv_control'"):
        node_factory("usv_control", "simulator")
    with pytest.raises(SpecError, match="is not a node"):
        node_factory("usv_bringup", "evaluate")


def _spec(tmp_path, namespaces) -> str:
    nodes = [
        {
            "package": "usv_control",
            "executable": "thrust_allocator",
            "ros_args": ros_arguments(
                {"wrench_timeout": 1.0}, (), None, "thrust_allocator", tmp_path, ns.strip("/")
            )
            + ["-r", f"__ns:={ns}"],
        }
        for ns in namespaces
    ]
    path = tmp_path / "stack.yaml"
    path.write_text(yaml.safe_dump({"nodes": nodes}))
    return str(path)


@pytest.mark.ros
def test_namespaced_copies_of_a_node_share_one_process_and_stay_apart(
    node_process, ros_node, tmp_path
):
    host = node_process(
        "usv_bringup", "stack_host", args=[_spec(tmp_path, ["/boat1", "/boat2"])], ros_args=False
    )
    commands: dict[str, list] = {"/boat1": [], "/boat2": []}
    for ns, received in commands.items():
        ros_node.create_subscription(
            ThrusterCommand, f"{ns}/{topics.THRUSTER_COMMAND}", received.append, COMMAND
        )
    pub = ros_node.create_publisher(WrenchStamped, f"/boat1/{topics.CMD_WRENCH}", COMMAND)

    def wrench() -> WrenchStamped:
        msg = WrenchStamped()
        msg.header.frame_id = "base_link"
        msg.header.stamp = ros_node.get_clock().now().to_msg()
        msg.wrench.force.x = 5.0
        return msg

    def boat1_thrusts() -> bool:
        return any(any(f != 0.0 for f in m.force) for m in commands["/boat1"])

    # Both watchdogs run (zero thrust); only boat1's allocator hears boat1's wrench.
    timer = ros_node.create_timer(0.05, lambda: pub.publish(wrench()))
    assert ros_node.spin_until(lambda: boat1_thrusts() and commands["/boat2"], 30.0), host.output()[
        -2000:
    ]
    ros_node.destroy_timer(timer)
    assert all(f == 0.0 for m in commands["/boat2"] for f in m.force)
    assert host.alive()
    out = host.output()
    assert "[boat1.thrust_allocator]" in out and "[boat2.thrust_allocator]" in out
    # The fixture stops the host with SIGINT and asserts exit code 0.


@pytest.mark.ros
def test_a_bad_spec_ends_the_host_with_code_2_and_one_line(node_process, tmp_path):
    path = tmp_path / "bad.yaml"
    path.write_text("nodes: [{package: usv_control, executable: nope}]")
    host = node_process("usv_bringup", "stack_host", args=[str(path)], ros_args=False)
    deadline = time.monotonic() + 60.0
    while host.alive() and time.monotonic() < deadline:
        time.sleep(0.05)
    assert host.stop() == 2
    lines = host.output().strip().splitlines()
    assert lines[-1].startswith("[FATAL] stack_host:") and "nope" in lines[-1]
