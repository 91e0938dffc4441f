"""Start a package's executable as its own process, as ``ros2 run`` would, and stop it cleanly.

``ros2 run PKG EXE`` runs ``<prefix>/lib/PKG/EXE`` found through AMENT_PREFIX_PATH; so do we,
from the colcon ``install/`` tree, with ``--ros-args`` for parameters and remappings.
"""

from __future__ import annotations

import os
import pathlib
import signal
import subprocess
import tempfile
import time
from collections.abc import Mapping, Sequence

import yaml

ROOT = pathlib.Path(__file__).resolve().parents[2]
INSTALL = ROOT / "install"
CONFIG = ROOT / "config"
MISSIONS = ROOT / "config" / "missions"


def executable_path(package: str, executable: str) -> pathlib.Path:
    """Where ``ros2 run package executable`` finds the program in this workspace."""
    return INSTALL / package / "lib" / package / executable


class NodeProcess:
    """A running node process; ``stop()`` sends SIGINT and returns the exit code."""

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
    ) -> None:
        path = executable_path(package, executable)
        if not path.exists():
            raise FileNotFoundError(f"{package}/{executable} is not installed at {path}")
        self.name = name or executable
        cmd = [str(path), *args, "--ros-args"]
        for f in params_files:
            cmd += ["--params-file", str(f)]
        if params:
            # One YAML file for all parameters: no shell quoting of lists and strings.
            tmp = tempfile.NamedTemporaryFile(
                "w", suffix=".yaml", prefix=f"{self.name}-", delete=False
            )
            yaml.safe_dump({"/**": {"ros__parameters": dict(params)}}, tmp)
            tmp.close()
            self._params_file = tmp.name
            cmd += ["--params-file", tmp.name]
        else:
            self._params_file = None
        for src, dst in (remaps or {}).items():
            cmd += ["-r", f"{src}:={dst}"]
        self.log_path = pathlib.Path(tempfile.mkstemp(prefix=f"{self.name}-", suffix=".log")[1])
        self._log = open(self.log_path, "wb")
        self.cmd = cmd
        self.proc = subprocess.Popen(
            cmd,
            stdout=self._log,
            stderr=subprocess.STDOUT,
            env={**os.environ, **(env or {})},
            start_new_session=True,
        )
        self.returncode: int | None = None

    def alive(self) -> bool:
        return self.proc.poll() is None

    def output(self) -> str:
        """Everything the process printed so far (stdout and stderr)."""
        self._log.flush()
        return self.log_path.read_text(errors="replace")

    def send_signal(self, sig: int) -> None:
        if self.alive():
            self.proc.send_signal(sig)

    def stop(self, sig: int = signal.SIGINT, timeout: float = 10.0) -> int:
        """Signal the node, wait for it to exit (kill after ``timeout`` s); return its code."""
        if self.alive():
            self.proc.send_signal(sig)
            try:
                self.proc.wait(timeout)
            except subprocess.TimeoutExpired:
                os.killpg(self.proc.pid, signal.SIGKILL)
                self.proc.wait(5)
        self.returncode = self.proc.returncode
        self._log.close()
        if self._params_file:
            os.unlink(self._params_file)
        return self.returncode

    def wait_for_output(self, text: str, timeout: float = 10.0) -> bool:
        """Wait until ``text`` appears in the output; False on timeout or exit."""
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            if text in self.output():
                return True
            if not self.alive():
                return text in self.output()
            time.sleep(0.05)
        return False
