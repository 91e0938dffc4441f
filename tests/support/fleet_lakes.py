"""Seeded small lakes for the fleet's closed-loop checks: a pond with one or two target
rectangles and a home on the shore side, in the local map frame (GeoJSON written)."""

from __future__ import annotations

import json
import pathlib

import numpy as np

from usv_common.geodesy import LocalFrame

DATUM = (37.5, 127.0)


def _ll(frame: LocalFrame, pts) -> list:
    out = []
    for x, y in pts:
        lat, lon = frame.to_geodetic(x, y)
        out.append([round(float(lon), 9), round(float(lat), 9)])
    return out


def _ring(frame, x0, y0, x1, y1) -> list:
    return _ll(frame, [(x0, y0), (x1, y0), (x1, y1), (x0, y1), (x0, y0)])


def pond(
    path: pathlib.Path, seed: int, homes: list | None = None, targets: list | None = None
) -> pathlib.Path:
    """A 70 m x 50 m pond; seed picks 1-2 targets (8-18 m x 6-10 m, 2 m lanes) and the home
    (a corner region). ``homes``: optional [[x, y], ...] m listed as ``usv.home``;
    ``targets``: optional [(x0, y0, x1, y1), ...] m instead of the seed's."""
    rng = np.random.default_rng(seed)
    frame = LocalFrame(*DATUM)
    wanted = int(rng.integers(1, 3))
    targets = list(targets or [])
    wanted = len(targets) or wanted
    while len(targets) < wanted:
        w, h = rng.uniform(8, 18), rng.uniform(6, 10)
        x0, y0 = rng.uniform(-25, 25 - w), rng.uniform(-15, 15 - h)
        t = (x0, y0, x0 + w, y0 + h)
        if all(
            t[0] > o[2] + 2 or t[2] < o[0] - 2 or t[1] > o[3] + 2 or t[3] < o[1] - 2
            for o in targets
        ):  # disjoint, 2 m apart
            targets.append(t)
    corner = rng.choice([-1.0, 1.0], size=2)
    home = (corner[0] * rng.uniform(20, 28), corner[1] * rng.uniform(12, 18))
    usv = {
        "name": f"fleet_pond_{seed}",
        "datum": {"lat": DATUM[0], "lon": DATUM[1]},
        "lane_spacing_m": 2.0,
        "home": _ll(frame, [home])[0] if homes is None else _ll(frame, homes),
    }
    features = [
        {
            "type": "Feature",
            "properties": {"role": "shoreline", "name": "shore"},
            "geometry": {"type": "Polygon", "coordinates": [_ring(frame, -35, -25, 35, 25)]},
        }
    ] + [
        {
            "type": "Feature",
            "properties": {"role": "target", "name": f"t{i}"},
            "geometry": {"type": "Polygon", "coordinates": [_ring(frame, *t)]},
        }
        for i, t in enumerate(targets)
    ]
    path.write_text(json.dumps({"type": "FeatureCollection", "usv": usv, "features": features}))
    return path
