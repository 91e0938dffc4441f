"""usv_common.energy and the vehicle's power model: calibration, battery voltage, the estimate."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
import yaml

from support.nodes import CONFIG
from usv_common.energy import (
    BatterySpec,
    SpeedLimits,
    Weather,
    check_capacity,
    check_reserve,
    estimate_path_energy,
    hold_power,
    turn_on_the_spot,
)
from usv_common.vehicle import DEFAULT_VEHICLE, HOTEL_LOAD_SOURCES, VehicleModel

V = DEFAULT_VEHICLE


def test_thruster_power_meets_the_t200_data_point_and_grows_with_thrust():
    # Blue Robotics T200 at 12 V: 3.71 kgf forward, 2.92 kgf reverse at 205 W full throttle.
    assert V.thruster_power([3.71 * 9.80665]) == pytest.approx([205.0], rel=0.01)
    assert V.thruster_power([-2.92 * 9.80665]) == pytest.approx([205.0], rel=0.01)
    assert V.thruster_power([0.0]) == pytest.approx([V.thruster_idle_power])
    thrust = np.linspace(-7.5, 10.0, 50)
    p = V.thruster_power(thrust)
    assert np.all(np.diff(p[thrust >= 0]) > 0) and np.all(np.diff(p[thrust <= 0]) < 0)
    # Reverse costs more per newton than forward.
    assert V.thruster_power([-5.0])[0] > V.thruster_power([5.0])[0]


def test_hotel_load_is_sourced_and_counted():
    assert (
        set(V.hotel_load)
        == set(HOTEL_LOAD_SOURCES)
        == {"nuc", "pixhawk", "gps", "teensy", "router"}
    )
    assert V.hotel_power == pytest.approx(sum(V.hotel_load.values()))
    assert V.electrical_power([0.0] * 4) == pytest.approx(V.hotel_power + 4 * 0.3)
    with pytest.raises(ValueError, match="power"):
        VehicleModel(hotel_nuc=-1.0)
    with pytest.raises(ValueError, match="power"):
        VehicleModel(thruster_power_coefficient=math.nan)


def test_battery_voltage_sags_with_state_of_charge_and_load():
    b = BatterySpec()
    assert b.capacity_wh == pytest.approx(14.8 * 18.0)
    assert b.open_circuit_voltage(1.0) == pytest.approx(16.8)
    assert b.open_circuit_voltage(0.0) == pytest.approx(12.0)
    socs = np.linspace(0, 1, 21)
    assert np.all(np.diff([b.open_circuit_voltage(s) for s in socs]) > 0)
    v_light, i_light = b.terminal(0.5, 30.0)
    v_heavy, i_heavy = b.terminal(0.5, 150.0)
    assert v_heavy < v_light < b.open_circuit_voltage(0.5)
    assert v_light * i_light == pytest.approx(30.0) and v_heavy * i_heavy == pytest.approx(150.0)


@pytest.mark.parametrize("bad", [0.0, -5.0, math.nan, math.inf, "x"])
def test_bad_capacity_is_refused_in_one_line(bad):
    with pytest.raises(ValueError, match="capacity") as err:
        check_capacity(bad)
    assert "\n" not in str(err.value)
    with pytest.raises(ValueError):
        BatterySpec(capacity_wh=bad)


@pytest.mark.parametrize("bad", [-0.01, 0.91, math.nan])
def test_bad_reserve_is_refused(bad):
    with pytest.raises(ValueError, match="reserve"):
        check_reserve(bad)
    assert check_reserve(0.0) == 0.0 and check_reserve(0.9) == 0.9


def test_speed_limits_are_the_followers():
    from usv_control.gains import FollowerGains

    shipped = yaml.safe_load((CONFIG / "follower.yaml").read_text())["/**/path_follower"][
        "ros__parameters"
    ]
    lim, gains = SpeedLimits(), FollowerGains()
    assert lim.cruise_speed == shipped["eta"]
    for name in ("lateral_accel", "longitudinal_accel", "corner_radius", "end_speed"):
        assert getattr(lim, name) == shipped[name], name
    assert lim.min_speed == shipped.get("min_speed", gains.min_speed)
    assert (lim.heading_kp, lim.heading_kd) == (shipped["k_p_psi"], shipped["k_d_psi"])


def test_straight_line_costs_hotel_and_drag_over_its_time():
    est = estimate_path_energy(np.array([[0.0, 0.0], [100.0, 0.0]]))
    # 100 m at 0.5 m/s plus speeding up from the start speed and slowing to end_speed.
    assert 200.0 < est.duration_s < 210.0
    drag = V.drag_quad_surge * 0.25 + V.drag_lin_surge * 0.5  # N at cruise
    per_thruster = drag / (4 * math.cos(V.thruster_tilt))
    p_cruise = V.electrical_power([per_thruster] * 4)
    assert est.energy_wh == pytest.approx(p_cruise * est.duration_s / 3600.0, rel=0.03)
    assert est.energy_at_waypoint[-1] == pytest.approx(est.energy_wh)
    assert est.hotel_wh == pytest.approx(V.hotel_power * est.duration_s / 3600.0)


def test_turns_cost_time_and_energy_beyond_their_length():
    straight = estimate_path_energy(np.array([[0.0, 0.0], [42.0, 0.0]]))
    # Same length, with a U-turn (two right angles) in the middle.
    u_turn = estimate_path_energy(np.array([[0.0, 0.0], [20.0, 0.0], [20.0, 2.0], [0.0, 2.0]]))
    assert u_turn.duration_s > straight.duration_s + 1.0
    assert u_turn.energy_wh > straight.energy_wh
    assert u_turn.turn_extra_wh > straight.turn_extra_wh
    # Slower corners (lower lateral acceleration) cost more.
    slow = estimate_path_energy(
        np.array([[0.0, 0.0], [20.0, 0.0], [20.0, 2.0], [0.0, 2.0]]),
        limits=dataclasses.replace(SpeedLimits(), lateral_accel=0.05),
    )
    assert slow.energy_wh > u_turn.energy_wh


def test_headwind_costs_more_than_tailwind_and_calm():
    path = np.array([[0.0, 0.0], [100.0, 0.0]])
    calm = estimate_path_energy(path)
    head = estimate_path_energy(path, weather=Weather(5.0, math.pi))
    tail = estimate_path_energy(path, weather=Weather(5.0, 0.0))
    assert head.propulsion_wh > calm.propulsion_wh
    assert head.energy_wh > tail.energy_wh
    assert head.duration_s == pytest.approx(calm.duration_s)  # speed is over ground


def test_degenerate_paths_cost_nothing():
    for path in (np.zeros((0, 2)), np.array([[1.0, 2.0]]), np.array([[1.0, 2.0], [1.0, 2.0]])):
        est = estimate_path_energy(path)
        assert est.energy_wh == 0.0 and est.duration_s == 0.0
        assert len(est.energy_at_waypoint) == len(path)


def test_a_turn_on_the_spot_costs_more_the_further_it_turns():
    """Starting off the path's heading costs the heading loop's moment and the broadside
    water while the hull swings round: nothing when aligned, more for a wider turn, and
    a few seconds (the heading loop's response), not minutes."""
    assert turn_on_the_spot(0.0) == (0.0, 0.0)
    costs = [turn_on_the_spot(math.radians(d)) for d in (30, 90, 180)]
    assert 0.0 < costs[0][0] < costs[1][0] < costs[2][0] < 0.2  # Wh
    assert all(0.5 < t < 20.0 for _, t in costs)  # s of the heading loop's response
    assert turn_on_the_spot(-math.pi) == turn_on_the_spot(math.pi)


def test_holding_position_costs_the_hotel_load_and_more_against_wind_and_current():
    calm = hold_power()
    assert DEFAULT_VEHICLE.hotel_power < calm < DEFAULT_VEHICLE.hotel_power + 5.0
    assert hold_power(weather=Weather(5.0, 0.0)) > calm
    assert hold_power(weather=Weather(current=(0.2, 0.0))) > calm
    # Broadside to the wind costs more than bow on (the larger side area).
    assert hold_power(weather=Weather(5.0, 0.0), heading=math.pi / 2) > hold_power(
        weather=Weather(5.0, 0.0)
    )
