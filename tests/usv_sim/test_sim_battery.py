"""usv_sim.battery: the electrical load integrated into the pack; the Simulation's schedule."""

from __future__ import annotations

import numpy as np
import pytest

from usv_common.energy import BatterySpec
from usv_common.vehicle import DEFAULT_VEHICLE
from usv_sim.battery import Battery
from usv_sim.dynamics import HullSimulator
from usv_sim.simulation import Simulation


def test_idle_hour_draws_the_hotel_load():
    battery = Battery(BatterySpec(100.0))
    for _ in range(3600):
        r = battery.drain([0.0] * 4, 1.0)
    idle = DEFAULT_VEHICLE.electrical_power([0.0] * 4)
    assert r.energy_used_wh == pytest.approx(idle, rel=1e-9)
    assert r.power_w == pytest.approx(idle)
    # Coulomb counting: the charge drawn is the energy over the (sagging) terminal voltage.
    assert 0.0 < 1.0 - r.soc < 1.1 * idle / 100.0
    assert r.current > 0.0 and r.voltage < BatterySpec(100.0).open_circuit_voltage(r.soc)


def test_thrust_drains_faster_and_voltage_falls_with_charge():
    idle, busy = Battery(BatterySpec(50.0)), Battery(BatterySpec(50.0))
    volts = []
    for _ in range(600):
        idle.drain([0.0] * 4, 1.0)
        volts.append(busy.drain([8.0, 8.0, -5.0, 8.0], 1.0).voltage)
    assert busy.soc < idle.soc
    assert np.all(np.diff(volts) <= 1e-12) and volts[-1] < volts[0] - 0.2


def test_empty_pack_delivers_nothing_and_recharge_refills():
    battery = Battery(BatterySpec(1.0), initial_soc=0.01)
    for _ in range(100):
        r = battery.drain([10.0] * 4, 1.0)
    assert battery.depleted and r.voltage == 0.0 and r.soc == 0.0
    used = r.energy_used_wh
    battery.recharge()
    assert battery.soc == 1.0 and battery.reading.voltage == pytest.approx(16.8)
    assert battery.reading.energy_used_wh == used  # the run's total survives the refill
    with pytest.raises(ValueError):
        battery.recharge(1.5)
    with pytest.raises(ValueError):
        Battery(initial_soc=-0.1)


def test_simulation_drains_every_step_and_reports_at_battery_rate():
    hull = HullSimulator(dt=0.01)
    battery = Battery()
    sim = Simulation(hull, None, None, battery=battery, battery_hz=2.0)
    outs = sim.advance([5.0, 5.0, 5.0, 5.0], 400)
    readings = [o for o in outs if o.battery is not None]
    assert [round(o.time, 6) for o in readings] == [0.5, 1.0, 1.5, 2.0, 2.5, 3.0, 3.5, 4.0]
    # Thrust rises with the thruster lag, so the energy is below 4 s at full 5 N each.
    full = DEFAULT_VEHICLE.electrical_power([5.0] * 4) * 4.0 / 3600.0
    assert 0.9 * full < battery.reading.energy_used_wh < full
    assert Simulation(HullSimulator(), None, None).battery is None
