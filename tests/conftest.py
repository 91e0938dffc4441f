"""Suite-wide fixtures.

DDS isolation: every pytest process (the session and each pytest-xdist worker) claims a ROS
domain of its own from 1..50 (usv_common.ros.domain: a lock per domain, machine-wide; the
checkouts' domains of scripts/env.sh are 51..101), with discovery limited to localhost, so
parallel runs and a stack running in a terminal never hear each other and nothing leaves
loopback. A ROS_DOMAIN_ID set by the caller (not by env.sh for the checkout) is kept as the
session's, its workers take the domains after it.
"""

from __future__ import annotations

import os
import time

import pytest

from usv_common.ros import domain

os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
_worker = os.environ.get("PYTEST_XDIST_WORKER", "")
if os.environ.get("USV_TEST_CALLER_DOMAIN"):
    # The caller chose the session's domain: a pytest-xdist worker takes it plus its index.
    _base = int(os.environ["USV_TEST_CALLER_DOMAIN"])
    os.environ["ROS_DOMAIN_ID"] = str(
        _base + int(_worker[2:]) if _worker.startswith("gw") else _base
    )
elif os.environ.get("ROS_DOMAIN_ID", "") not in (
    "",
    os.environ.get("USV_CHECKOUT_DOMAIN_ID"),
    os.environ.get("USV_TEST_CLAIMED_DOMAIN"),  # a pytest parent's claim, not the caller's
):
    os.environ["USV_TEST_CALLER_DOMAIN"] = os.environ["ROS_DOMAIN_ID"]
else:
    # Each pytest process (the session, each xdist worker) claims a free domain by lock, so
    # that test runs of other checkouts on this machine are never in the same domain (a random
    # pick collided: two sessions' simulators fed each other's filters).
    _CLAIM = domain.claim_free(domain.TEST_DOMAINS, purpose=f"pytest {_worker or 'session'}")
    os.environ["ROS_DOMAIN_ID"] = os.environ["USV_TEST_CLAIMED_DOMAIN"] = str(_CLAIM.domain)
os.environ.setdefault("RMW_IMPLEMENTATION", "rmw_fastrtps_cpp")

from hypothesis import settings  # noqa: E402

from support.nodes import NodeProcess  # noqa: E402

# CI runs the same examples every time (a failure reproduces); explore locally with
# HYPOTHESIS_PROFILE=explore.
settings.register_profile("ci", derandomize=True, deadline=None)
settings.register_profile("explore", deadline=None)
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "ci"))


@pytest.fixture
def node_process():
    """Factory: ``node_process(pkg, exe, params={...}, remaps={...})`` starts a node process.

    Every process is stopped with SIGINT at the end of the test; the test fails if one does not
    exit cleanly (code 0), so shutdown paths are tested too.
    """
    started: list[NodeProcess] = []

    def start(package: str, executable: str, **kwargs) -> NodeProcess:
        proc = NodeProcess(package, executable, **kwargs)
        started.append(proc)
        return proc

    yield start
    failures = []
    for proc in reversed(started):
        if proc.returncode is None:
            code = proc.stop()
            if code not in (0, None):
                failures.append(f"{proc.name} exited with {code}:\n{proc.output()[-2000:]}")
    assert not failures, "\n".join(failures)


@pytest.fixture
def ros_node():
    """An rclpy node in the test process, with its own context, spun by ``spin_until``."""
    import rclpy
    from rclpy.executors import SingleThreadedExecutor

    context = rclpy.Context()
    rclpy.init(context=context)
    node = rclpy.create_node(
        f"test_{os.getpid()}_{int(time.time() * 1e3) % 100000}", context=context
    )
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(node)

    def spin_until(predicate, timeout: float = 10.0) -> bool:
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            if predicate():
                return True
            executor.spin_once(timeout_sec=0.05)
        return bool(predicate())

    node.spin_until = spin_until  # type: ignore[attr-defined]
    node.executor_ = executor  # type: ignore[attr-defined]
    yield node
    executor.shutdown()
    node.destroy_node()
    rclpy.shutdown(context=context)
