"""rclpy helpers shared by the nodes: typed parameters, QoS profiles, the node main loop.

Only nodes import this subpackage; the algorithm cores never do.

Stop signals from the first line: a node module imports this package before anything else
(``import usv_common.ros  # first``), and when the process is an installed executable
(``<prefix>/lib/<package>/<executable>``, what ``ros2 run`` and launch execute) SIGINT and
SIGTERM are recorded in `STOP` from then on instead of raising KeyboardInterrupt in the middle
of the imports that follow (rclpy, numpy: most of a node's start-up). ``usv_common.ros.node``
then exits 0 without starting. No rclpy here: this must stay cheap to import.
"""

from __future__ import annotations

import pathlib
import signal
import sys
from types import FrameType

#: The signals that stop a node cleanly.
STOP_SIGNALS = (signal.SIGINT, signal.SIGTERM)


class StopRequest:
    """Handlers for SIGINT and SIGTERM that only record the signal; they never raise.

    Raising from a handler would raise inside whatever Python code runs at that moment,
    possibly a callback that rclpy's C++ executor is running, which aborts the process. The
    object is true once a stop signal has arrived; ``signals`` lists them in order.
    """

    def __init__(self) -> None:
        self.signals: list[int] = []
        self.installed = False

    def install(self) -> StopRequest:
        for sig in STOP_SIGNALS:
            signal.signal(sig, self._record)
        self.installed = True
        return self

    def ignore(self) -> None:
        """Ignore the stop signals from now on (the process is exiting)."""
        for sig in STOP_SIGNALS:
            signal.signal(sig, signal.SIG_IGN)

    def _record(self, signum: int, _frame: FrameType | None) -> None:
        self.signals.append(signum)  # nothing else: see the class docstring

    def __bool__(self) -> bool:
        return bool(self.signals)


#: The process' stop request (signal handlers are process-wide, so is this).
STOP = StopRequest()


def _is_installed_executable() -> bool:
    """True in ``<prefix>/lib/<package>/<executable>`` processes, not in tests importing nodes."""
    path = getattr(sys.modules.get("__main__"), "__file__", None)
    return bool(path) and pathlib.Path(path).parent.parent.name == "lib"


if _is_installed_executable():
    STOP.install()
