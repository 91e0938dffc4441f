"""Several nodes in one process on one executor (ROS composition, the rclpy way).

    stack_host SPEC.yaml        (``ros2 run usv_bringup stack_host SPEC.yaml``)

SPEC lists the nodes exactly as ``ros2 run`` would start them, each with its own ROS arguments
(node name, namespace, parameter files, remappings), which apply to that node only::

    nodes:
      - {package: usv_sim, executable: simulator,
         ros_args: [--ros-args, -r, "__node:=simulator", -r, "__ns:=/boat1", --params-file, ...]}

Each node is the class behind the package's console script (``main_for`` keeps it as
``main.node_factory``), built with ``cli_args`` = its ROS arguments and no global ones. They talk
over DDS as separate processes would: one participant per process, so a message between two of
them never leaves the process (no socket, no process switch), but every publisher, subscription,
QoS and topic name is the one the boat has. Namespaced copies of a stack (``/boat1``, ``/boat2``)
share the process the same way. The boat keeps one process per node (``ros2 run``, launch).

Start in SPEC order, stop in reverse order (each node's ``on_shutdown`` then ``destroy_node``),
on SIGINT or SIGTERM, as ``usv_common.ros.node.run_nodes`` does for one node. Exit code 2 (one
line on stderr) for a bad SPEC or a node's bad configuration.
"""

from __future__ import annotations

import functools
import sys
from collections.abc import Callable
from dataclasses import dataclass
from importlib.metadata import entry_points

import yaml


class SpecError(ValueError):
    """A stack spec that cannot be hosted (one line, names the node and the problem)."""


@dataclass(frozen=True)
class HostedNode:
    """One node of a spec: which console script's node, with which ROS arguments."""

    package: str
    executable: str
    ros_args: tuple[str, ...] = ()


def read_spec(text: str) -> list[HostedNode]:
    """Parse a SPEC (YAML, see the module docstring); SpecError on anything malformed."""
    try:
        doc = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        raise SpecError(f"not YAML: {str(exc).splitlines()[0]}") from None
    nodes = doc.get("nodes") if isinstance(doc, dict) else None
    if not isinstance(nodes, list) or not nodes:
        raise SpecError("expected a mapping with a non-empty list 'nodes'")
    hosted = []
    for i, entry in enumerate(nodes):
        if not isinstance(entry, dict):
            raise SpecError(f"nodes[{i}] is not a mapping")
        package, executable = entry.get("package"), entry.get("executable")
        ros_args = entry.get("ros_args", [])
        if not (
            isinstance(package, str) and package and isinstance(executable, str) and executable
        ):
            raise SpecError(f"nodes[{i}] needs 'package' and 'executable' strings")
        if not (isinstance(ros_args, list) and all(isinstance(a, str) for a in ros_args)):
            raise SpecError(f"nodes[{i}] ({executable}): 'ros_args' must be a list of strings")
        hosted.append(HostedNode(package, executable, tuple(ros_args)))
    return hosted


def node_factory(package: str, executable: str) -> Callable:
    """The node class (or factory) behind ``package``'s console script ``executable``."""
    matches = [
        ep
        for ep in entry_points(group="console_scripts", name=executable)
        if ep.value.split(".", 1)[0].split(":", 1)[0] == package
    ]
    if not matches:
        raise SpecError(f"no console script '{executable}' in package '{package}'")
    try:
        main = matches[0].load()
    except Exception as exc:  # an import error in the node's module
        raise SpecError(f"{package}/{executable}: cannot load: {exc}") from None
    factory = getattr(main, "node_factory", None)
    if factory is None:
        raise SpecError(f"{package}/{executable} is not a node (no main_for factory)")
    return factory


def factories(spec: list[HostedNode]) -> list[Callable]:
    """One zero-argument factory per node, each with its own ROS arguments only."""
    return [
        functools.partial(
            node_factory(n.package, n.executable),
            cli_args=list(n.ros_args),
            use_global_arguments=False,
        )
        for n in spec
    ]


def main(argv: list[str] | None = None) -> None:
    from usv_common.ros.node import run_nodes

    argv = sys.argv[1:] if argv is None else argv
    if len(argv) != 1 or argv[0].startswith("-"):
        print("usage: stack_host SPEC.yaml", file=sys.stderr)
        sys.exit(2)
    try:
        with open(argv[0], encoding="utf-8") as f:
            built = factories(read_spec(f.read()))
    except (OSError, SpecError) as exc:
        print(f"[FATAL] stack_host: {argv[0]}: {exc}", file=sys.stderr)
        sys.exit(2)
    sys.exit(run_nodes(built, args=[]))


if __name__ == "__main__":
    main()
