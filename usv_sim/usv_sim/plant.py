"""A hull that differs from the controller's model: the perturbed plant, a pure function of a seed.

The controller, the allocator and the EKF all assume ``usv_common.vehicle.DEFAULT_VEHICLE``. A
real boat differs: it was weighed with its battery elsewhere, its drag was guessed, each
thruster pushes a little more or less than its curve says, the ESC ignores small pulses, the
thrust reaches the water late and the centre of mass is not where the thrusters were measured
from. ``draw_plant(seed)`` draws one such hull within ``PlantBounds``, uniformly and
independently per quantity (seeded: the same seed gives the same hull on every machine)::

    mass, yaw inertia                  x U(1 - 0.25, 1 + 0.25)
    added masses (surge, sway, yaw)    x U(1 - 0.50, 1 + 0.50)
    drag, linear and quadratic (x3)    x U(1 - 0.50, 1 + 0.50)
    thruster gain (x4)                 x U(1 - 0.15, 1 + 0.15)   force per commanded newton
    ESC dead band (x4)                 U(0, 0.05)                fraction of the full PWM swing
    thrust-to-water delay              U(0, 0.100) s             (whole steps of the sim's dt)
    centre-of-mass offset              uniform in a disc of 0.05 m radius (base_link x, y)

How the simulator applies them (``usv_sim.dynamics``): the command is saturated to the
thruster limits, loses the dead band (``dead_band_force``), waits ``delay`` s, is lagged by the
thruster time constant and multiplied by the gain (``VehicleModel.thruster_gains``); the
thrusters' moment arms are taken about the true centre of mass, and every output (pose,
velocity, IMU) is that of base_link's origin, where the model put the centre of mass.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np

from usv_common.vehicle import DEFAULT_VEHICLE, VehicleModel

#: Seeds of the plant stream are kept apart from the disturbance and sensor streams.
_PLANT_STREAM = 0x504C414E  # "PLAN"

MASS_FIELDS = ("mass", "iz")
ADDED_MASS_FIELDS = ("added_mass_surge", "added_mass_sway", "added_inertia_yaw")
DRAG_FIELDS = (
    "drag_lin_surge", "drag_lin_sway", "drag_lin_yaw",
    "drag_quad_surge", "drag_quad_sway", "drag_quad_yaw",
)  # fmt: skip


@dataclass(frozen=True)
class PlantBounds:
    """Half-widths of the relative draws (fractions) and upper bounds of the others."""

    mass: float = 0.25  # relative, mass and yaw inertia
    added_mass: float = 0.5  # relative
    drag: float = 0.5  # relative, every linear and quadratic coefficient
    thruster_gain: float = 0.15  # relative, per thruster
    dead_band: float = 0.05  # fraction of the full PWM swing (neutral to end pulse)
    delay: float = 0.1  # s
    com_offset: float = 0.05  # m, radius

    def __post_init__(self) -> None:
        for f in dataclasses.fields(self):
            value = getattr(self, f.name)
            if not (math.isfinite(value) and value >= 0.0):
                raise ValueError(f"bound {f.name} must be finite and >= 0, got {value}")
        for name in ("mass", "added_mass", "drag", "thruster_gain", "dead_band"):
            if getattr(self, name) >= 1.0:
                raise ValueError(f"bound {name} must be < 1, got {getattr(self, name)}")


@dataclass(frozen=True)
class Plant:
    """The true hull: vehicle (with thruster gains) plus what the model has no place for.

    dead_band: per thruster, the fraction (0..1) of the PWM swing from neutral to full that
    gives no thrust; delay: s from command to thrust (before the lag); com_offset: (x, y) m of
    the true centre of mass in base_link; seed: the draw's seed (None = the nominal hull).
    """

    vehicle: VehicleModel = DEFAULT_VEHICLE
    dead_band: tuple[float, ...] = (0.0, 0.0, 0.0, 0.0)
    delay: float = 0.0
    com_offset: tuple[float, float] = (0.0, 0.0)
    seed: int | None = None

    def __post_init__(self) -> None:
        if len(self.dead_band) != self.vehicle.thruster_count or not all(
            0.0 <= d < 1.0 for d in self.dead_band
        ):
            raise ValueError(
                f"dead_band must be one value in [0, 1) per thruster: {self.dead_band}"
            )
        if not (math.isfinite(self.delay) and 0.0 <= self.delay <= 1.0):
            raise ValueError(f"delay must be in [0, 1] s, got {self.delay}")
        if len(self.com_offset) != 2 or not all(abs(c) <= 0.5 for c in self.com_offset):
            raise ValueError(f"com_offset must be (x, y) within 0.5 m, got {self.com_offset}")

    @property
    def nominal(self) -> bool:
        """True when this is exactly the controller's model."""
        return (
            self.vehicle == DEFAULT_VEHICLE
            and not any(self.dead_band)
            and self.delay == 0.0
            and not any(self.com_offset)
        )

    def to_dict(self) -> dict:
        """The true values, JSON-ready (what a run folder's plant.json holds)."""
        veh = self.vehicle
        fields = (*MASS_FIELDS, *ADDED_MASS_FIELDS, *DRAG_FIELDS)
        nominal = DEFAULT_VEHICLE
        return {
            "seed": self.seed,
            "vehicle": {name: getattr(veh, name) for name in fields},
            "ratio_to_model": {
                name: getattr(veh, name) / getattr(nominal, name) for name in fields
            },
            "thruster_gains": list(veh.thruster_gains),
            "dead_band_fraction_of_full_pwm": list(self.dead_band),
            "dead_band_force_N": [dead_band_force(veh, d) for d in self.dead_band],
            "delay_s": self.delay,
            "com_offset_m": list(self.com_offset),
            "units": "kg, kg m^2, N/(m/s), N/(m/s)^2, N m/(rad/s), N m/(rad/s)^2; gains N/N",
        }


def dead_band_force(vehicle: VehicleModel, dead_band: float) -> float:
    """Largest forward command (N) a dead band of ``dead_band`` (fraction of the PWM swing)
    swallows, with the propeller law thrust ~ (pulse offset)^2 the bridge's curves assume."""
    return vehicle.max_forward_thrust * dead_band * dead_band


def apply_dead_band(force: float, dead_band: float, limit: float) -> float:
    """Thrust (N) an ESC with ``dead_band`` delivers for a command ``force`` (N), relative to a
    thruster whose curve has none: the pulse fraction s = sqrt(|f| / limit) (propeller law) loses
    the dead band and the rest of the swing is stretched to full, f' = limit ((s - d)/(1 - d))^2.
    """
    if dead_band <= 0.0 or force == 0.0:
        return force
    s = math.sqrt(min(abs(force) / limit, 1.0))
    if s <= dead_band:
        return 0.0
    out = limit * ((s - dead_band) / (1.0 - dead_band)) ** 2
    return out if force > 0.0 else -out


def draw_plant(
    seed: int, nominal: VehicleModel = DEFAULT_VEHICLE, bounds: PlantBounds = PlantBounds()
) -> Plant:
    """The perturbed hull of ``seed`` (an integer >= 0), see the module docstring."""
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise ValueError(f"plant seed must be an integer >= 0, got {seed!r}")
    rng = np.random.default_rng(np.random.SeedSequence([_PLANT_STREAM, int(seed)]))

    def scaled(names: tuple[str, ...], half_width: float) -> dict[str, float]:
        factors = rng.uniform(1.0 - half_width, 1.0 + half_width, len(names))
        return {n: float(getattr(nominal, n) * k) for n, k in zip(names, factors, strict=True)}

    n = nominal.thruster_count
    changes = {
        **scaled(MASS_FIELDS, bounds.mass),
        **scaled(ADDED_MASS_FIELDS, bounds.added_mass),
        **scaled(DRAG_FIELDS, bounds.drag),
    }
    gains = rng.uniform(1.0 - bounds.thruster_gain, 1.0 + bounds.thruster_gain, n)
    changes["thruster_gains"] = tuple(
        float(g * k) for g, k in zip(nominal.thruster_gains, gains, strict=True)
    )
    dead_band = tuple(float(d) for d in rng.uniform(0.0, bounds.dead_band, n))
    delay = float(rng.uniform(0.0, bounds.delay))
    radius = bounds.com_offset * math.sqrt(float(rng.uniform()))  # uniform over the disc
    angle = float(rng.uniform(0.0, 2.0 * math.pi))
    return Plant(
        vehicle=dataclasses.replace(nominal, **changes),
        dead_band=dead_band,
        delay=delay,
        com_offset=(radius * math.cos(angle), radius * math.sin(angle)),
        seed=int(seed),
    )


#: The controller's own model as a plant (what the simulator runs without a plant seed).
NOMINAL_PLANT = Plant()
