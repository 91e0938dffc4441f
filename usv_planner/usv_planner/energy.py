"""A plan's energy before the start: usv_common.energy's model on the plan's path.

``plan_energy(plan, weather)`` -> the whole path's ``energy_wh`` and ``duration_s`` (lanes at
cruise speed, every corner's slowing and turning, transits, the return home) and the share of
each segment kind, for plan.json.
"""

from __future__ import annotations

import numpy as np
import shapely
from shapely.geometry import Point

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


def cruise_wh_per_m(
    weather: Weather = CALM_WEATHER, limits: SpeedLimits = FOLLOWER_LIMITS
) -> float:
    """Energy per metre (Wh/m) on a long straight leg at cruise speed (calm unless given)."""
    leg = 1000.0
    return path_energy(np.array([[0.0, 0.0], [leg, 0.0]]), weather, limits).energy_wh / leg


def targets_beyond_reach(plan, battery_wh: float, reserve: float) -> list[tuple[str, float, float]]:
    """Targets no sortie can clean: some cleanable part farther from home than half the range of
    the usable battery (capacity x (1 - reserve)) at cruise. (name, distance m, half range m).

    The distance is the straight line from home to the target's farthest cleanable point, a lower
    bound on the way by water, so every target named is truly out of reach."""
    half_range = 0.5 * battery_wh * (1.0 - reserve) / cruise_wh_per_m()
    mission = plan.mission
    home = Point(np.asarray(mission.home, dtype=float))
    far = []
    for name, target in zip(mission.target_names, mission.targets, strict=True):
        part = target.intersection(mission.cleanable)
        if part.is_empty:
            continue
        distance = float(shapely.hausdorff_distance(home, part))
        if distance > half_range:
            far.append((name, distance, half_range))
    return far
