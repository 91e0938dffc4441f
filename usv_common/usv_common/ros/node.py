"""The one main loop of every node: init, build, spin, clean shutdown on SIGINT or SIGTERM.

A bad configuration ends the process with a one-line error and exit code 2, not a traceback.
A node may define ``on_shutdown()`` (e.g. the Teensy bridge sends neutral PWM); it is called
once, after spinning stops and before the node is destroyed.

The executor is rclpy's EventsExecutor where the installed rclpy has it (Jazzy 7.1.x ships it
as ``rclpy.experimental``): its event queue and timers live in C++, so a message or a /clock
tick costs a fraction of the Python wait-set executor's, which is what lets eight nodes run a
simulation ten times faster than real time on two cores. ``USV_EXECUTOR=single`` selects the
SingleThreadedExecutor (also the fallback on an rclpy without it).

Several nodes in one process (``run_nodes``, usv_bringup.stack_host) share one ``/clock``
subscription (``share_sim_clock``): each rclpy node would otherwise take every clock message
itself.

Signals: a terminal's Ctrl-C under ``ros2 launch`` reaches a node twice (the process group gets
one, launch forwards another), and launch escalates to SIGTERM. rclpy's own handlers shut the
context down from another thread and raise KeyboardInterrupt in whatever Python code runs next,
often a callback the C++ executor is running: pybind11 cannot carry that through C++, and the
process aborts (``terminate called after throwing ... error_already_set``). So ``run_node``
initialises rclpy with ``SignalHandlerOptions.NO`` and installs handlers that only record the
request (``usv_common.ros.STOP``, installed already while the node module imports if it
imports ``usv_common.ros`` first); the loop sees it when a spin slice returns (within
``SPIN_TIMEOUT_S``), lets the running callback finish, and shuts down from the main thread, so
every stop (SIGINT once or twice, during start-up, SIGTERM) is a clean exit 0.
"""

from __future__ import annotations

import gc
import os
import sys
from collections.abc import Callable, Sequence

import rclpy
from rclpy.clock import Clock, ClockType
from rclpy.executors import Executor, ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node
from rclpy.signals import SignalHandlerOptions
from rclpy.task import Future
from rclpy.time_source import CLOCK_TOPIC

from usv_common.ros import STOP, StopRequest
from usv_common.ros.params import ConfigError

#: Environment variable choosing the executor: "events" (default) or "single".
EXECUTOR_ENV = "USV_EXECUTOR"
#: Length of one spin slice, s: how late the loop may notice a stop request.
SPIN_TIMEOUT_S = 0.1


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
    in reverse order) until shutdown; return the process exit code.

    0 after a stop signal (see the module docstring) or an external shutdown, 2 for a bad
    configuration. A signal during start-up stops the nodes once they are built, before
    spinning. When this returns the process is ending and further stop signals are ignored:
    Python's finalisation resets handlers to the default action, and the second Ctrl-C of a
    pair would then kill the exiting process (exit -2).
    """
    if not STOP.installed:
        STOP.install()
    try:
        if STOP:  # stopped while the node module was importing: nothing to start or clean up
            return 0
        return _run(factories, args, STOP)
    finally:
        STOP.ignore()


def _run(factories: Sequence[Callable[[], Node]], args: list[str] | None, stop: StopRequest) -> int:
    try:
        rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    except Exception as exc:  # RCLError: unreadable --params-file, malformed --ros-args
        first = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
        print(f"[FATAL] cannot start: {first}", file=sys.stderr)
        return 2
    nodes: list[Node] = []
    executor: Executor | None = None
    code = 0
    try:
        executor = make_executor()
        for factory in factories:
            nodes.append(factory())
            executor.add_node(nodes[-1])
        share_sim_clock(nodes)
        # What start-up built (modules, plans, parameters) stays: the cyclic garbage collector
        # then walks only what the callbacks allocate, not the whole heap at every collection.
        gc.freeze()
        # Spin in slices of SPIN_TIMEOUT_S, not spin(): each return lets the loop see a stop
        # request. A slice is spun against a future only a stop completes: the EventsExecutor
        # runs every event of the slice in C++, where spin_once would return to this loop (and
        # its rclpy.ok() check) after each one, ~7 % of the stack's CPU in simulation. While
        # events keep coming (a simulation that never waits) it does not honour the slice's
        # timeout, so a steady timer looks at the stop request too and completes the future.
        stopped = Future()
        if nodes:
            nodes[0].create_timer(
                SPIN_TIMEOUT_S,
                lambda: stopped.done() or not stop or stopped.set_result(True),
                clock=Clock(clock_type=ClockType.STEADY_TIME),
            )
        while rclpy.ok() and not stop:
            executor.spin_until_future_complete(stopped, timeout_sec=SPIN_TIMEOUT_S)
    except ConfigError as exc:
        rclpy.logging.get_logger("usv").fatal(str(exc))
        code = 2
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        for node in reversed(nodes):
            hook = getattr(node, "on_shutdown", None)
            if callable(hook):
                hook()
        if executor is not None:
            executor.shutdown()
        for node in reversed(nodes):
            node.destroy_node()
        rclpy.try_shutdown()
    return code


def share_sim_clock(nodes: Sequence[Node]) -> int:
    """Let the ``use_sim_time`` nodes of one process share one ``/clock`` subscription.

    Each rclpy node's time source subscribes ``/clock`` itself, so N hosted nodes take every
    clock message N times (a take, a deserialisation and a Python callback each). Here the
    first sim-time node's time source keeps its subscription and drives the other nodes'
    clocks too; theirs is removed. Every node's clock, and the sim-time timers on it, then
    move together at each /clock, as before. Returns the number of subscriptions removed.
    A node whose ``use_sim_time`` is set to false later reads the system time as rclpy's own
    time source would make it do (the shared source only overrides the ROS time).
    """
    sim = [n for n in nodes if n.get_parameter("use_sim_time").value is True]
    if len(sim) < 2:
        return 0
    # rclpy keeps a node's TimeSource private (Node._time_source): there is no public handle.
    shared = sim[0]._time_source  # noqa: SLF001
    removed = 0
    for node in sim[1:]:
        if not any(sub.topic_name == CLOCK_TOPIC for sub in node.subscriptions):
            continue  # shared already
        node._time_source.detach_node()  # noqa: SLF001  (destroys its /clock subscription)
        shared.attach_clock(node.get_clock())
        removed += 1
    return removed


def main_for(factory: Callable[[], Node]) -> Callable[[list[str] | None], None]:
    """A console-script ``main`` for a node class or factory."""

    def main(args: list[str] | None = None) -> None:
        sys.exit(run_node(factory, args))

    main.node_factory = factory  # type: ignore[attr-defined]  # for usv_bringup.stack_host
    return main
