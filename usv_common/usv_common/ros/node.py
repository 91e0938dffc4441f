"""The one main loop of every node: init, build, spin, clean shutdown on SIGINT or SIGTERM.

A bad configuration ends the process with a one-line error and exit code 2, not a traceback.
A node may define ``on_shutdown()`` (e.g. the Teensy bridge sends neutral PWM); it is called
once, after spinning stops and before the node is destroyed.

The executor is rclpy's EventsExecutor where the installed rclpy has it (Jazzy 7.1.x ships it
as ``rclpy.experimental``): its event queue and timers live in C++, so a message or a /clock
tick costs a fraction of the Python wait-set executor's, which is what lets eight nodes run a
simulation ten times faster than real time on two cores. ``USV_EXECUTOR=single`` selects the
SingleThreadedExecutor (also the fallback on an rclpy without it).
"""

from __future__ import annotations

import gc
import os
import sys
from collections.abc import Callable, Sequence

import rclpy
from rclpy.executors import Executor, ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node

from usv_common.ros.params import ConfigError

#: Environment variable choosing the executor: "events" (default) or "single".
EXECUTOR_ENV = "USV_EXECUTOR"


def make_executor(context: rclpy.context.Context | None = None) -> Executor:
    """The stack's executor (see the module docstring), on ``context`` (default: global)."""
    choice = os.environ.get(EXECUTOR_ENV, "events").strip().lower()
    if choice not in ("events", "single"):
        raise ConfigError(f"{EXECUTOR_ENV} must be 'events' or 'single', got {choice!r}")
    if choice == "events":
        try:
            from rclpy.experimental import EventsExecutor
        except ImportError:
            pass
        else:
            return EventsExecutor(context=context)
    return SingleThreadedExecutor(context=context)


def run_node(factory: Callable[[], Node], args: list[str] | None = None) -> int:
    """Run the node ``factory()`` until shutdown; return the process exit code."""
    return run_nodes([factory], args)


def run_nodes(factories: Sequence[Callable[[], Node]], args: list[str] | None = None) -> int:
    """Run the nodes ``factory()`` of ``factories`` on one executor (built in order, shut down
    in reverse order) until shutdown; return the process exit code (2: bad configuration)."""
    try:
        rclpy.init(args=args)
    except Exception as exc:  # RCLError: unreadable --params-file, malformed --ros-args
        first = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
        print(f"[FATAL] cannot start: {first}", file=sys.stderr)
        return 2
    nodes: list[Node] = []
    code = 0
    try:
        executor = make_executor()
        for factory in factories:
            nodes.append(factory())
            executor.add_node(nodes[-1])
        # What start-up built (modules, plans, parameters) stays: the cyclic garbage collector
        # then walks only what the callbacks allocate, not the whole heap at every collection.
        gc.freeze()
        # spin_once in a loop, not spin(): the EventsExecutor's spin() stays in C++ and never
        # lets Python run the SIGINT handler; each return here does.
        while rclpy.ok():
            executor.spin_once(timeout_sec=0.2)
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
        for node in reversed(nodes):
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

    main.node_factory = factory  # type: ignore[attr-defined]  # for usv_bringup.stack_host
    return main
