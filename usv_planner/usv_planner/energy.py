"""A plan's energy before the start: usv_common.energy's model on the plan's path.

``plan_energy(plan, weather)`` -> the whole path's ``energy_wh`` and ``duration_s`` (lanes at
cruise speed, every corner's slowing and turning, transits, the return home) and the share of
each segment kind, for plan.json.
"""

from __future__ import annotations

from usv_common.energy import (
    CALM_WEATHER,
    FOLLOWER_LIMITS,
    EnergyEstimate,
    SpeedLimits,
    Weather,
    estimate_path_energy,
)
from usv_common.vehicle import DEFAULT_VEHICLE, VehicleModel


def path_energy(
    path,
    weather: Weather = CALM_WEATHER,
    limits: SpeedLimits = FOLLOWER_LIMITS,
    vehicle: VehicleModel = DEFAULT_VEHICLE,
) -> EnergyEstimate:
    """usv_common.energy.estimate_path_energy with the planner's defaults."""
    return estimate_path_energy(path, vehicle, limits, weather)


def energy_stats(
    plan, weather: Weather = CALM_WEATHER, limits: SpeedLimits = FOLLOWER_LIMITS
) -> dict:
    """plan.json's energy entries: totals (Wh, s), turn extra, and Wh per segment kind."""
    est = path_energy(plan.path, weather, limits)
    by_kind: dict[str, float] = {}
    for seg in plan.segments:
        by_kind[seg.kind] = by_kind.get(seg.kind, 0.0) + est.between(seg.start, seg.end)
    return {
        "energy_wh": round(est.energy_wh, 3),
        "duration_s": round(est.duration_s, 1),
        "propulsion_wh": round(est.propulsion_wh, 3),
        "hotel_wh": round(est.hotel_wh, 3),
        "turn_extra_wh": round(est.turn_extra_wh, 3),
        "energy_by_kind_wh": {k: round(v, 3) for k, v in by_kind.items()},
        "energy_weather": {
            "wind_speed_m_s": weather.wind_speed,
            "wind_direction_rad": weather.wind_direction,
            "current_m_s": list(weather.current),
        },
    }
