"""Run a package's executable as its own process, as ``ros2 run`` does, and stop it cleanly.

``ros2 run PKG EXE`` executes ``<prefix>/lib/PKG/EXE`` for the first prefix on
AMENT_PREFIX_PATH that has it; ``executable_path`` does the same lookup, so the mission script,
the tests and a user with apt ROS start exactly the same programs. Parameters go in a generated
``--params-file`` (no shell quoting), remappings as ``-r from:=to``. No rclpy here.

A process is reaped with ``wait4``, which keeps its resource usage: ``cpu_seconds()`` is the CPU
time (user + system, its waited-for children included) of a finished process, or, while it
runs, what ``/proc/PID/stat`` has counted so far.
"""

from __future__ import annotations

import os
import pathlib
import resource
import signal
import subprocess
import tempfile
import time
from collections.abc import Mapping, Sequence

import yaml


def executable_path(
    package: str, executable: str, prefixes: Sequence[str] | None = None
) -> pathlib.Path:
    """Path of ``executable`` of ``package`` on AMENT_PREFIX_PATH (or ``prefixes``).

    Raises FileNotFoundError naming the package and executable when no prefix has it.
    """
    search = (
        prefixes
        if prefixes is not None
        else os.environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep)
    )
    for prefix in filter(None, search):
        candidate = pathlib.Path(prefix, "lib", package, executable)
        if candidate.is_file() and os.access(candidate, os.X_OK):
            return candidate
    raise FileNotFoundError(
        f"no executable '{executable}' in package '{package}' on AMENT_PREFIX_PATH"
    )


def ros_arguments(
    params: Mapping[str, object] | None,
    params_files: Sequence[os.PathLike | str],
    remaps: Mapping[str, str] | None,
    node_name: str | None,
    params_dir: os.PathLike | str,
    label: str,
) -> list[str]:
    """The ``--ros-args ...`` tail of a node command line; writes the overrides file if needed."""
    args = ["--ros-args"]
    if node_name:
        args += ["-r", f"__node:={node_name}"]
    for f in params_files:
        args += ["--params-file", str(f)]
    if params:
        path = pathlib.Path(params_dir, f"{label}.params.yaml")
        path.write_text(yaml.safe_dump({"/**": {"ros__parameters": dict(params)}}))
        args += ["--params-file", str(path)]
    for src, dst in (remaps or {}).items():
        args += ["-r", f"{src}:={dst}"]
    return args


def proc_cpu_seconds(pid: int) -> float | None:
    """User + system CPU seconds of a running process (and its reaped children), from
    ``/proc/PID/stat``; None if it cannot be read."""
    try:
        stat = pathlib.Path(f"/proc/{pid}/stat").read_text()
    except OSError:
        return None
    fields = stat[stat.rindex(")") + 2 :].split()  # after "pid (comm) "; comm may hold spaces
    utime, stime, cutime, cstime = (int(v) for v in fields[11:15])
    return (utime + stime + cutime + cstime) / os.sysconf("SC_CLK_TCK")


class NodeProcess:
    """A running node process. ``stop()`` sends SIGINT (then SIGKILL) and returns the exit code.

    Output (stdout and stderr) goes to ``log_path``; ``output()`` reads it back.
    """

    def __init__(
        self,
        package: str,
        executable: str,
        params: Mapping[str, object] | None = None,
        params_files: Sequence[os.PathLike | str] = (),
        remaps: Mapping[str, str] | None = None,
        args: Sequence[str] = (),
        env: Mapping[str, str] | None = None,
        name: str | None = None,
        node_name: str | None = None,
        log_dir: os.PathLike | str | None = None,
        ros_args: bool = True,
    ) -> None:
        self.name = name or node_name or executable
        self.package, self.executable = package, executable
        log_dir = (
            pathlib.Path(log_dir) if log_dir else pathlib.Path(tempfile.mkdtemp(prefix="usv-"))
        )
        log_dir.mkdir(parents=True, exist_ok=True)
        path = executable_path(package, executable)
        self.cmd = [str(path), *args]
        if ros_args:  # a plain program (the Teensy stand-in) takes no --ros-args
            self.cmd += ros_arguments(params, params_files, remaps, node_name, log_dir, self.name)
        self.log_path = log_dir / f"{self.name}.log"
        self._log = open(self.log_path, "wb")
        self.proc = subprocess.Popen(
            self.cmd,
            stdout=self._log,
            stderr=subprocess.STDOUT,
            stdin=subprocess.DEVNULL,
            env={**os.environ, **(env or {})},
            start_new_session=True,  # a Ctrl-C in the terminal reaches the orchestrator only
        )
        self.returncode: int | None = None
        self.rusage: resource.struct_rusage | None = None  # set once reaped here

    @property
    def pid(self) -> int:
        return self.proc.pid

    def alive(self) -> bool:
        return not self._reap()

    def _reap(self) -> bool:
        """True once the process has exited; reaps it with wait4 to keep its rusage."""
        if self.proc.returncode is not None:
            return True
        try:
            pid, status, usage = os.wait4(self.proc.pid, os.WNOHANG)
        except ChildProcessError:  # reaped by Popen.wait() elsewhere: no rusage
            return self.proc.poll() is not None
        if pid == 0:
            return False
        self.rusage = usage
        self.proc.returncode = os.waitstatus_to_exitcode(status)
        return True

    def _wait(self, timeout: float) -> bool:
        """Wait up to ``timeout`` s for the exit; True if it exited."""
        deadline = time.monotonic() + timeout
        while not self._reap():
            if time.monotonic() >= deadline:
                return False
            time.sleep(0.01)
        return True

    def cpu_seconds(self) -> float | None:
        """CPU time used (user + system, s): final once reaped, so far while running; None
        when unknown (reaped elsewhere, or /proc unreadable)."""
        if self.rusage is not None:
            return self.rusage.ru_utime + self.rusage.ru_stime
        if self.proc.returncode is not None:
            return None
        return proc_cpu_seconds(self.proc.pid)

    def output(self) -> str:
        """Everything the process printed so far (also after ``stop()``)."""
        if not self._log.closed:
            self._log.flush()
        return self.log_path.read_text(errors="replace")

    def send_signal(self, sig: int) -> None:
        if self.alive():
            self.proc.send_signal(sig)

    def stop(self, sig: int = signal.SIGINT, timeout: float = 10.0) -> int:
        """Signal the process, wait up to ``timeout`` s (then SIGKILL its group); exit code."""
        if self.alive():
            self.proc.send_signal(sig)
            if not self._wait(timeout):
                os.killpg(self.proc.pid, signal.SIGKILL)
                self._wait(5.0)
        self.returncode = self.proc.returncode
        if not self._log.closed:
            self._log.close()
        return self.returncode

    def wait_for_output(self, text: str, timeout: float = 10.0) -> bool:
        """Wait until ``text`` appears in the output; False on timeout or exit without it."""
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            if text in self.output():
                return True
            if not self.alive():
                return text in self.output()
            time.sleep(0.05)
        return False
