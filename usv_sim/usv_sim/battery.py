"""The simulated battery: integrates the boat's electrical load into a pack (no ROS).

``Battery.drain(thrust, dt)`` takes the actual thruster forces (N) of one physics step, turns
them into watts with ``VehicleModel.electrical_power`` (thrusters + hotel load, the same model
the planner's estimate uses) and draws the current ``BatterySpec.terminal`` gives at the present
state of charge (coulomb counting; the terminal voltage sags with SoC and with I R).
``recharge()`` is the refill at home.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

from usv_common.energy import DEFAULT_BATTERY, BatterySpec
from usv_common.vehicle import DEFAULT_VEHICLE, VehicleModel


@dataclass(frozen=True)
class BatteryReading:
    """What a power module reports: V, A (positive = discharging), SoC 0-1, Ah left, W, Wh used."""

    voltage: float
    current: float
    soc: float
    charge_ah: float
    power_w: float
    energy_used_wh: float


class Battery:
    """A pack at ``initial_soc`` (0-1) feeding ``vehicle``'s load."""

    def __init__(
        self,
        spec: BatterySpec = DEFAULT_BATTERY,
        vehicle: VehicleModel = DEFAULT_VEHICLE,
        initial_soc: float = 1.0,
    ) -> None:
        if not 0.0 <= initial_soc <= 1.0:
            raise ValueError(f"initial_soc must be within 0-1, got {initial_soc}")
        self.spec = spec
        self.vehicle = vehicle
        self._charge_ah = initial_soc * spec.capacity_ah
        self._energy_wh = 0.0  # delivered to the load since the start (recharges do not reset)
        self._last: BatteryReading | None = self._reading(0.0, 0.0)
        self._drawn = (0.0, 0.0, 0.0)  # (V, A, W) of the last draw: the reading, built lazily

    @property
    def soc(self) -> float:
        return max(self._charge_ah, 0.0) / self.spec.capacity_ah

    @property
    def depleted(self) -> bool:
        return self._charge_ah <= 0.0

    def drain(self, thrust: Sequence[float], dt: float) -> BatteryReading:
        """One step of ``dt`` s at actual thruster forces ``thrust`` (N); an empty pack delivers
        nothing more (the reading then shows 0 V)."""
        self.draw(thrust, dt)
        return self.reading

    def draw(self, thrust: Sequence[float], dt: float) -> None:
        """``drain`` without building the reading (the simulator reports it at 2 Hz, and draws
        at every 10 ms step)."""
        if self.depleted:
            self._last = BatteryReading(0.0, 0.0, 0.0, 0.0, 0.0, self._energy_wh)
            return
        power = float(self.vehicle.electrical_power(thrust))
        voltage, current = self.spec.terminal(self.soc, power)
        self._charge_ah -= current * dt / 3600.0
        self._energy_wh += power * dt / 3600.0
        self._last = None
        self._drawn = (voltage, current, power)

    def _reading(self, power: float, current: float) -> BatteryReading:
        voltage = self.spec.open_circuit_voltage(self.soc) - current * self.spec.internal_resistance
        return BatteryReading(
            voltage, current, self.soc, max(self._charge_ah, 0.0), power, self._energy_wh
        )

    @property
    def reading(self) -> BatteryReading:
        """The latest reading (after the last drain, or at rest after a recharge)."""
        if self._last is None:
            voltage, current, power = self._drawn
            self._last = BatteryReading(
                voltage, current, self.soc, max(self._charge_ah, 0.0), power, self._energy_wh
            )
        return self._last

    def recharge(self, soc: float = 1.0) -> None:
        """Refill to ``soc`` (0-1): the swap or charge at home."""
        if not 0.0 <= soc <= 1.0:
            raise ValueError(f"recharge soc must be within 0-1, got {soc}")
        self._charge_ah = soc * self.spec.capacity_ah
        self._last = self._reading(0.0, 0.0)
