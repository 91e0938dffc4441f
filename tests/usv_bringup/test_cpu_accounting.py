"""CPU accounting of a run's processes (what bench_mission's cpu_ms_per_sim_s is made of)."""

import os
import signal
import sys

import pytest

from usv_bringup.launcher import NodeProcess, proc_cpu_seconds
from usv_bringup.mission_runner import cpu_figures

# Burns CPU until SIGINT, then exits 0 (a clean node's exit).
BURNER = """#!{python}
import signal, sys
signal.signal(signal.SIGINT, lambda *_: sys.exit(0))
print("burning", flush=True)
while True:
    sum(range(10000))
"""


@pytest.fixture
def burner_prefix(tmp_path, monkeypatch):
    exe = tmp_path / "prefix" / "lib" / "cpu_pkg" / "burner"
    exe.parent.mkdir(parents=True)
    exe.write_text(BURNER.format(python=sys.executable))
    exe.chmod(0o755)
    monkeypatch.setenv("AMENT_PREFIX_PATH", str(tmp_path / "prefix"))
    return tmp_path


def test_a_stopped_process_reports_its_rusage(burner_prefix):
    proc = NodeProcess("cpu_pkg", "burner", ros_args=False, log_dir=burner_prefix / "logs")
    assert proc.wait_for_output("burning", timeout=30.0)
    running = proc.cpu_seconds()
    assert running is not None and running >= 0.0
    assert proc.stop(signal.SIGINT, timeout=15.0) == 0
    assert proc.rusage is not None
    final = proc.cpu_seconds()
    assert final is not None and final >= running
    assert not proc.alive()


def test_a_process_reaped_elsewhere_has_unknown_cpu(burner_prefix):
    proc = NodeProcess("cpu_pkg", "burner", ros_args=False, log_dir=burner_prefix / "logs")
    assert proc.wait_for_output("burning", timeout=30.0)
    proc.proc.send_signal(signal.SIGINT)
    assert proc.proc.wait(15) == 0  # Popen reaps it: its rusage is gone
    assert not proc.alive()
    assert proc.cpu_seconds() is None
    assert proc.stop() == 0


def test_proc_stat_of_this_process_and_of_none():
    assert proc_cpu_seconds(os.getpid()) > 0.0
    assert proc_cpu_seconds(2**22 + 12345) is None  # above pid_max: never a process


def test_cpu_figures_sum_every_process_per_sim_second():
    figures = cpu_figures({"simulator": 3.0, "ekf": 1.5, "mission_runner": 0.5}, 100.0)
    assert figures["cpu_ms_per_sim_s"] == 50.0
    assert figures["cpu_total_s"] == 5.0
    assert figures["cpu_s"] == {"simulator": 3.0, "ekf": 1.5, "mission_runner": 0.5}


def test_cpu_figures_unknown_when_a_process_is_unknown_or_no_sim_time():
    assert cpu_figures({"a": 1.0, "b": None}, 100.0)["cpu_ms_per_sim_s"] is None
    assert cpu_figures({"a": 1.0}, 0.0)["cpu_ms_per_sim_s"] is None
