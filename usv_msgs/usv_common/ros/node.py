"""The one main loop of every node: init, build, spin, clean shutdown on SIGINT or SIGTERM.

A bad configuration ends the process with a one-line error and exit code 2, not a traceback.
A node may define ``on_shutdown()`` (e.g. the Teensy bridge sends neutral PWM); it is called
once, after spinning stops and before the node is destroyed.
"""

from __future__ import annotations

import sys
from collections.abc import Callable

import rclpy
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node

from usv_common.ros.params import ConfigError


def run_node(factory: Callable[[], Node], args: list[str] | None = None) -> int:
    """Run the node ``factory()`` until shutdown; return the process exit code."""
    try:
        rclpy.init(args=args)
    except Exception as exc:  # RCLError: unreadable --params-file, malformed --ros-args
        first = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
        print(f"[FATAL] cannot start: {first}", file=sys.stderr)
        return 2
    node: Node | None = None
    code = 0
    try:
        node = factory()
        executor = SingleThreadedExecutor()
        executor.add_node(node)
        executor.spin()
    except ConfigError as exc:
        rclpy.logging.get_logger("usv").fatal(str(exc))
        code = 2
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except Exception as exc:
        # SIGINT/SIGTERM while a message was being taken: rclpy 7.1 then raises from
        # take_message ("Unable to convert call argument"), sometimes before the context
        # reports the shutdown. That is a clean exit; anything else is a real fault.
        if rclpy.ok() and "Unable to convert call argument" not in str(exc):
            raise
    finally:
        if node is not None:
            hook = getattr(node, "on_shutdown", None)
            if callable(hook):
                hook()
            node.destroy_node()
        rclpy.try_shutdown()
    return code


def main_for(factory: Callable[[], Node]) -> Callable[[list[str] | None], None]:
    """A console-script ``main`` for a node class or factory."""

    def main(args: list[str] | None = None) -> None:
        sys.exit(run_node(factory, args))

    return main
