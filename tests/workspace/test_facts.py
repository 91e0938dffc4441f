"""One place for each fact: the rules, checked on the source tree.

- The map datum is written only in mission files (config/missions): nodes take it from their
  ``mission_file`` or a ``datum`` parameter, never from a literal in code or config.
- The body-to-map rotation is usv_common.frames.body_to_map / map_to_body, not written inline.
- The planner's default safety distance is computed from the vehicle.
"""

from __future__ import annotations

import dataclasses
import re

import pytest

from support.nodes import DATUM_PARAMS, ROOT

PACKAGES = sorted(p for p in ROOT.glob("usv_*") if p.is_dir())


def source_files(*suffixes: str):
    """Code and config of the project (packages, scripts, config; not tests, not missions)."""
    roots = [*PACKAGES, ROOT / "scripts", ROOT / "config"]
    for root in roots:
        for path in sorted(root.rglob("*")):
            if path.suffix not in suffixes or not path.is_file():
                continue
            rel = path.relative_to(ROOT)
            if rel.parts[:2] == ("config", "missions") or "test" in rel.parts[1:2]:
                continue
            yield path


def test_the_datum_is_written_only_in_mission_files():
    lat, lon = DATUM_PARAMS["datum"]
    pattern = re.compile(rf"{re.escape(str(lat))}|{re.escape(str(lon))}")
    found = [
        f"{path.relative_to(ROOT)}:{n}"
        for path in source_files(".py", ".yaml", ".sh", ".json", ".geojson")
        for n, line in enumerate(path.read_text().splitlines(), 1)
        if pattern.search(line)
    ]
    assert not found, f"datum literal outside config/missions: {found}"


#: ``c, s = math.cos(yaw), math.sin(yaw)``-style rotations by a heading.
INLINE_ROTATION = re.compile(
    r"=\s*math\.cos\(([^()]*(?:yaw|psi|heading)[^()]*)\),\s*math\.sin\(\1\)", re.IGNORECASE
)
#: Where cos/sin of the heading are not only a rotation of a vector but the entries of a
#: Jacobian (the EKF's transition matrix holds R(yaw) itself, beside the rotated force).
ROTATION_ALLOWED = {"usv_common/usv_common/frames.py", "usv_estimation/usv_estimation/ekf_core.py"}
#: A line may rotate inline where it says why (a Jacobian, a hot loop) with this tag.
INLINE_TAG = "rotation inline:"


def lines_before(path, n: int) -> str:
    """The line above line ``n`` (1-based) of ``path``: where a tag comment may stand."""
    return path.read_text().splitlines()[n - 2] if n > 1 else ""


def test_body_to_map_rotation_is_the_one_helper():
    found = [
        f"{path.relative_to(ROOT)}:{n}: {line.strip()}"
        for path in source_files(".py")
        if str(path.relative_to(ROOT)) not in ROTATION_ALLOWED
        for n, line in enumerate(path.read_text().splitlines(), 1)
        if INLINE_ROTATION.search(line)
        and INLINE_TAG not in line
        and INLINE_TAG not in lines_before(path, n)
    ]
    assert not found, f"inline body/map rotation (use usv_common.frames.body_to_map): {found}"


def test_safety_distance_default_is_computed_from_the_vehicle():
    from usv_common.vehicle import DEFAULT_VEHICLE
    from usv_planner.mission import DEFAULT_SAFETY_DISTANCE, TRACKING_MARGIN, safety_distance

    assert DEFAULT_SAFETY_DISTANCE == safety_distance(DEFAULT_VEHICLE) == pytest.approx(1.0)
    assert DEFAULT_VEHICLE.footprint_radius == pytest.approx(0.512, abs=1e-3)  # 0.80 x 0.64 m
    # The hull's far corner plus the tracking margin, to 0.1 m.
    assert abs(DEFAULT_SAFETY_DISTANCE - DEFAULT_VEHICLE.footprint_radius - TRACKING_MARGIN) <= 0.05
    bigger = dataclasses.replace(DEFAULT_VEHICLE, length=2.0, beam=1.2)
    assert safety_distance(bigger) == pytest.approx(1.7)  # 1.166 + 0.525, rounded
