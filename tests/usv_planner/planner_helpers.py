"""Small mission files for the planner tests (written into tmp_path)."""

from __future__ import annotations

import json
import pathlib

import numpy as np

from usv_common.geodesy import LocalFrame

DATUM = (37.5, 127.0)
FRAME = LocalFrame(*DATUM)


def lonlat(xy) -> list[list[float]]:
    xy = np.asarray(xy, dtype=float).reshape(-1, 2)
    lat, lon = FRAME.to_geodetic(xy[:, 0], xy[:, 1])
    return [[round(float(a), 9), round(float(b), 9)] for a, b in zip(lon, lat, strict=True)]


def ring(xy) -> list[list[float]]:
    pts = lonlat(xy)
    return pts + [pts[0]]


def rect(x0, y0, x1, y1):
    return [(x0, y0), (x1, y0), (x1, y1), (x0, y1)]


def feature(role: str, coords, name: str | None = None, gtype: str = "Polygon") -> dict:
    props = {"role": role}
    if name:
        props["name"] = name
    return {
        "type": "Feature",
        "properties": props,
        "geometry": {"type": gtype, "coordinates": coords},
    }


def mission_doc(
    targets=None, dead_zones=(), islands=(), spacing=2.0, home=(0.0, -40.0), shore=None
) -> dict:
    """A lake 200 m x 100 m centred at the datum, with rectangular targets by default."""
    shore = shore or rect(-100, -50, 100, 50)
    targets = targets if targets is not None else [rect(-60, -20, -20, 20)]
    feats = [feature("shoreline", [ring(shore)] + [ring(i) for i in islands], "shore")]
    feats += [feature("target", [ring(t)], f"t{k}") for k, t in enumerate(targets)]
    feats += [feature("dead_zone", [ring(d)], f"d{k}") for k, d in enumerate(dead_zones)]
    home_ll = lonlat([home])[0]
    feats.append(feature("home", home_ll, "home", "Point"))
    return {
        "type": "FeatureCollection",
        "usv": {
            "name": "test",
            "datum": {"lat": DATUM[0], "lon": DATUM[1]},
            "lane_spacing_m": spacing,
            "home": home_ll,
        },
        "features": feats,
    }


def write(tmp_path: pathlib.Path, doc, name: str = "m.geojson") -> pathlib.Path:
    path = tmp_path / name
    path.write_text(doc if isinstance(doc, str) else json.dumps(doc))
    return path
