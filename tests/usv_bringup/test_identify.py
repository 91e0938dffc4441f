"""scripts/identify.sh's front end: reading a log, refusing one that cannot identify the hull,
and the parameter file the follower and allocator take."""

from __future__ import annotations

import pytest
import yaml

from support.mcap_testdata import evaluation_run, write_bag
from usv_bringup.identify import main, read_series


def test_a_log_without_the_manoeuvre_is_refused_with_a_reason(tmp_path, capsys):
    events, _, _ = evaluation_run(offset=0.1)
    bag = write_bag(tmp_path / "run", events)
    ct, cf, ot, ov = read_series([str(bag)])
    assert cf.shape[1] == 4 and ov.shape[1] == 3 and len(ct) and len(ot)
    assert main([str(bag), "--out", str(tmp_path / "out")]) == 1
    err = capsys.readouterr().err
    assert "identify: error" in err
    assert not (tmp_path / "out" / "identified.yaml").exists()


def test_a_log_without_commands_is_refused(tmp_path, capsys):
    events, _, _ = evaluation_run(offset=0.1)
    bag = write_bag(tmp_path / "run", [e for e in events if e[1] != "thrusters/command"])
    assert main([str(bag), "--out", str(tmp_path / "out")]) == 1
    assert "thrusters/command" in capsys.readouterr().err


def test_parameter_file_sets_vehicle_for_follower_and_allocator():
    from usv_bringup.identify import parameter_file
    from usv_common.vehicle import DEFAULT_VEHICLE

    class Fit:
        vehicle = DEFAULT_VEHICLE
        delay = 0.05
        dead_band = (0.01,) * 4
        com_offset = (0.01, -0.02)

    doc = yaml.safe_load(parameter_file(Fit(), "run/bag"))
    for node in ("/**/path_follower", "/**/thrust_allocator"):
        veh = doc[node]["ros__parameters"]["vehicle"]
        assert veh["mass"] == DEFAULT_VEHICLE.mass
        assert veh["thruster_gains"] == [1.0, 1.0, 1.0, 1.0]


def test_the_fit_sees_the_manoeuvre_not_the_idle_log_around_it():
    import numpy as np

    from usv_bringup.identify import IDLE_KEPT, manoeuvre_span

    ct = np.arange(0.0, 600.0, 0.04)
    cf = np.zeros((len(ct), 4))
    cf[(ct >= 50.0) & (ct < 260.0)] = 1.0  # the manoeuvre; idle before and for 340 s after
    ot = np.arange(0.0, 600.0, 0.02)
    ov = np.zeros((len(ot), 3))
    c, f, o, v = manoeuvre_span(ct, cf, ot, ov)
    assert c[0] >= 50.0 - IDLE_KEPT[0] - 1e-9 and c[-1] <= 260.0 + IDLE_KEPT[1]
    assert o[0] >= 50.0 - IDLE_KEPT[0] - 1e-9 and o[-1] <= 260.0 + IDLE_KEPT[1]
    assert np.any(f != 0.0) and len(f) == len(c) and len(v) == len(o)
    idle = manoeuvre_span(ct, np.zeros_like(cf), ot, ov)  # nothing moved: left as it is
    assert len(idle[0]) == len(ct)


def test_the_gps_and_imu_are_read_for_the_output_error_stage(tmp_path):
    """Fixes become metres in a plane at the first fix (no datum needed), the IMU yaw and rate."""
    import numpy as np

    from support.mcap_testdata import sensor_run
    from usv_bringup.identify import read_sensors

    bag = write_bag(tmp_path / "run", sensor_run(duration=4.0))
    sensors = read_sensors([str(bag)])
    assert sensors is not None and len(sensors.gps_t) == 40 and len(sensors.imu_t) == 400
    travelled = sensors.gps_xy[-1] - sensors.gps_xy[0]
    assert np.hypot(*travelled) == pytest.approx(0.5 * 3.9, abs=0.1)  # 0.5 m/s for 3.9 s
    assert np.arctan2(travelled[1], travelled[0]) == pytest.approx(0.2, abs=0.1)
    assert np.allclose(sensors.yaw, 0.2) and np.allclose(sensors.yaw_rate, 0.0)
    events, _, _ = evaluation_run(offset=0.1)  # no gps/fix, no imu/data: the first stage only
    assert read_sensors([str(write_bag(tmp_path / "eval", events))]) is None
