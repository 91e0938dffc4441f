"""usv_common.mission_header: the one reader of a mission file's datum, home and lane spacing."""

from __future__ import annotations

import json

import numpy as np
import pytest

from support.nodes import MISSIONS
from usv_common.mission_header import MissionFileError, read_header

HEADER = '"name": "x", "lane_spacing_m": {w}, "datum": {{"lat": {lat}, "lon": 127.0}}'


def test_the_header_is_the_files_datum_home_and_lane_spacing():
    path = MISSIONS / "paper_lake.geojson"
    header = read_header(path)
    usv = json.loads(path.read_text())["usv"]
    assert (header.frame.datum_lat, header.frame.datum_lon) == (
        usv["datum"]["lat"],
        usv["datum"]["lon"],
    )
    assert header.lane_spacing == usv["lane_spacing_m"] and header.name == usv["name"]
    lon, lat = usv["home"]
    expected = np.array([float(v) for v in header.frame.to_map(lat, lon)])
    np.testing.assert_allclose(header.home, expected, atol=1e-6)


def _doc(usv: str) -> str:
    return '{"type": "FeatureCollection", "features": [], "usv": {' + usv + "}}"


@pytest.mark.parametrize(
    "content, match",
    [
        (None, "cannot read"),
        ("{not json", "JSON"),
        ('{"type": "FeatureCollection"}', "usv"),
        (_doc(HEADER.format(w=2, lat=37.0) + ', "home": [127.0]'), "home"),
        (_doc(HEADER.format(w=2, lat=97.0) + ', "home": [127.0, 37.0]'), "datum"),
        (_doc(HEADER.format(w=2, lat="NaN") + ', "home": [127.0, 37.0]'), "JSON"),
        (_doc(HEADER.format(w=-1, lat=37.0) + ', "home": [127.0, 37.0]'), "lane_spacing"),
        (_doc(HEADER.format(w=2, lat=37.0) + ', "home": [127.5, 37.0]'), "10 km"),
        (
            _doc(HEADER.format(w=2, lat=37.0) + ', "home": [127.0, 37.0], "battery_wh": 0'),
            "battery",
        ),
        (
            _doc(HEADER.format(w=2, lat=37.0) + ', "home": [127.0, 37.0], "battery_wh": -5'),
            "battery",
        ),
        (
            _doc(HEADER.format(w=2, lat=37.0) + ', "home": [127.0, 37.0], "battery_wh": "x"'),
            "battery",
        ),
    ],
)
def test_bad_mission_files_give_one_line_errors(tmp_path, content, match):
    path = tmp_path / "m.geojson"
    if content is not None:
        path.write_text(content)
    with pytest.raises(MissionFileError) as err:
        read_header(path)
    assert "\n" not in str(err.value)
    assert match.lower() in str(err.value).lower()


def test_the_battery_capacity_is_optional_in_the_header(tmp_path):
    path = tmp_path / "m.geojson"
    path.write_text(_doc(HEADER.format(w=2, lat=37.0) + ', "home": [127.0, 37.0]'))
    assert read_header(path).battery_wh is None
    path.write_text(
        _doc(HEADER.format(w=2, lat=37.0) + ', "home": [127.0, 37.0], "battery_wh": 12.5')
    )
    assert read_header(path).battery_wh == 12.5
