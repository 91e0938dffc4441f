"""Mission loading: the format's validity rules, one-line errors, the map frame."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from planner_helpers import feature, mission_doc, rect, ring, write

from support.nodes import MISSIONS
from usv_planner.mission import MissionError, load_mission


def test_every_bundled_scenario_loads_in_the_map_frame():
    for path in sorted(MISSIONS.glob("*.geojson")):
        m = load_mission(path)
        assert m.name == path.stem
        assert m.lane_spacing > 0
        assert m.water.is_valid and m.cleanable.area > 0
        assert m.water.covers(m.cleanable.buffer(-0.01))
        # home converts back to the file's usv.home
        doc = json.loads(path.read_text())
        lat, lon = m.frame.to_geodetic(*m.home)
        assert abs(float(lon) - doc["usv"]["home"][0]) < 1e-8
        assert abs(float(lat) - doc["usv"]["home"][1]) < 1e-8


def test_cleanable_is_targets_in_water_minus_dead_zones_and_islands(tmp_path):
    doc = mission_doc(
        targets=[rect(-60, -20, 60, 20)],
        dead_zones=[rect(-10, -30, 10, 0)],
        islands=[rect(30, -5, 40, 5)],
    )
    # the island is a hole of the target too (a target over land is rejected, rule 9)
    _target(doc)["geometry"]["coordinates"].append(ring(rect(30, -5, 40, 5)[::-1]))
    m = load_mission(write(tmp_path, doc))
    expected = 120 * 40 - 20 * 20 - 10 * 10
    assert m.cleanable.area == pytest.approx(expected, rel=1e-4)
    assert len(m.targets) == 1 and m.target_names == ("t0",)
    np.testing.assert_allclose(m.home, [0.0, -40.0], atol=1e-3)


def _bad(tmp_path, mutate) -> str:
    doc = mission_doc(dead_zones=[rect(-5, -5, 5, 5)])
    mutate(doc)
    with pytest.raises(MissionError) as info:
        load_mission(write(tmp_path, doc, "bad.geojson"))
    text = str(info.value)
    assert "\n" not in text and text.startswith("bad.geojson")
    return text


def _target(doc):
    return next(f for f in doc["features"] if f["properties"]["role"] == "target")


def test_self_intersecting_ring_names_the_feature(tmp_path):
    bowtie = [(-60, -20), (-20, 20), (-20, -20), (-60, 20)]
    text = _bad(tmp_path, lambda d: _target(d)["geometry"].update(coordinates=[ring(bowtie)]))
    assert "target 't0'" in text and "not valid" in text and "Self-intersection" in text


def test_unclosed_ring(tmp_path):
    def mutate(d):
        _target(d)["geometry"]["coordinates"][0].pop()

    assert "not closed" in _bad(tmp_path, mutate)


def test_target_outside_the_water(tmp_path):
    text = _bad(
        tmp_path, lambda d: _target(d)["geometry"].update(coordinates=[ring(rect(80, 0, 150, 20))])
    )
    assert "target 't0'" in text and "not inside the water" in text


def test_overlapping_targets(tmp_path):
    def mutate(d):
        d["features"].append(feature("target", [ring(rect(-30, -10, 0, 10))], "t9"))

    text = _bad(tmp_path, mutate)
    assert "t9" in text and "overlaps" in text


def test_nan_and_infinity_are_not_json(tmp_path):
    raw = json.dumps(mission_doc())
    pos = raw.index('"coordinates": [[[') + len('"coordinates": [[[')
    for token in ("NaN", "Infinity", "-Infinity"):
        bad = raw[:pos] + token + raw[raw.index(",", pos) :]
        with pytest.raises(MissionError, match=f"not valid JSON: {token} is not valid JSON"):
            load_mission(write(tmp_path, bad))


def test_empty_coordinates_and_short_ring(tmp_path):
    assert "empty coordinates" in _bad(
        tmp_path, lambda d: _target(d)["geometry"].update(coordinates=[])
    )
    text = _bad(tmp_path, lambda d: _target(d)["geometry"].update(coordinates=[[]]))
    assert "ring 0 has 0 positions" in text


def test_bad_position(tmp_path):
    def mutate(d):
        _target(d)["geometry"]["coordinates"][0][1] = [127.0, "37.5"]

    assert "not 2 or 3 numbers" in _bad(tmp_path, mutate)

    def out_of_range(d):
        _target(d)["geometry"]["coordinates"][0][1] = [190.0, 37.5]

    assert "out of range" in _bad(tmp_path, out_of_range)


def test_unknown_role_and_wrong_geometry(tmp_path):
    def role(d):
        _target(d)["properties"]["role"] = "beach"

    assert "unknown role 'beach'" in _bad(tmp_path, role)

    def geom(d):
        _target(d)["geometry"] = {"type": "Point", "coordinates": [127.0, 37.5]}

    assert "does not match role target" in _bad(tmp_path, geom)


@pytest.mark.parametrize("spacing", [0, -2.0, "2", None, True])
def test_lane_spacing_must_be_finite_positive(tmp_path, spacing):
    def mutate(d):
        d["usv"]["lane_spacing_m"] = spacing

    assert "lane_spacing_m" in _bad(tmp_path, mutate)


def test_absurdly_many_vertices(tmp_path):
    t = np.linspace(0, 2 * math.pi, 20_001)[:-1]
    circle = np.column_stack([-40 + 15 * np.cos(t), 15 * np.sin(t)])
    text = _bad(tmp_path, lambda d: _target(d)["geometry"].update(coordinates=[ring(circle)]))
    assert "20001 positions" in text


def test_vertex_too_far_from_datum(tmp_path):
    def mutate(d):
        d["usv"]["datum"] = {"lat": 37.6, "lon": 127.0}  # 11 km north

    assert "km from the datum" in _bad(tmp_path, mutate)


def test_shoreline_and_target_counts(tmp_path):
    def no_target(d):
        d["features"] = [f for f in d["features"] if f["properties"]["role"] != "target"]

    assert "no target" in _bad(tmp_path, no_target)

    def two_shores(d):
        d["features"].append(d["features"][0])

    assert "exactly one shoreline" in _bad(tmp_path, two_shores)


def test_home_in_dead_zone_or_on_land(tmp_path):
    def in_dead(d):
        d["features"].append(feature("dead_zone", [ring(rect(-5, -45, 5, -35))], "dock"))

    assert "dead zone 'dock'" in _bad(tmp_path, in_dead)

    def on_land(d):
        from planner_helpers import lonlat

        d["usv"]["home"] = lonlat([(0, 80)])[0]
        d["features"] = [f for f in d["features"] if f["properties"]["role"] != "home"]

    assert "not in the water" in _bad(tmp_path, on_land)


def test_top_level_and_usv_member(tmp_path):
    assert "FeatureCollection" in _bad(tmp_path, lambda d: d.update(type="Feature"))
    assert "'usv'" in _bad(tmp_path, lambda d: d.pop("usv"))
    assert "usv.name" in _bad(tmp_path, lambda d: d["usv"].update(name=""))


def test_unreadable_and_garbage_files(tmp_path):
    with pytest.raises(MissionError, match="cannot read"):
        load_mission(tmp_path / "missing.geojson")
    with pytest.raises(MissionError, match="not valid JSON"):
        load_mission(write(tmp_path, "{not json"))
    p = tmp_path / "bin.geojson"
    p.write_bytes(b"\xff\xfe\x00garbage")
    with pytest.raises(MissionError, match="not valid JSON"):
        load_mission(p)
    with pytest.raises(MissionError, match="not valid JSON"):
        load_mission(write(tmp_path, "[" * 100_000))
