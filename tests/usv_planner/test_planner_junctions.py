"""The tour's junction test and the smoothed headland laps' shape."""

from __future__ import annotations

import math

import numpy as np
import shapely

from usv_planner.candidates import SMOOTH_RADII, smoothed_outline
from usv_planner.turns import count_reversals, junction_reverses


def _polyline(before, first, last, length, after, w):
    """A lane of 4 w with heading ``before``, a transit (first leg, then last leg, each half
    of ``length``), a lane of 4 w with heading ``after``."""
    p0 = np.zeros(2)
    p1 = p0 + 4 * w * before
    p2 = p1 + 0.5 * length * first
    p3 = p2 + 0.5 * length * last
    p4 = p3 + 4 * w * after
    return np.array([p0, p1, p2, p3, p4])


def _unit(deg):
    return np.array([math.cos(math.radians(deg)), math.sin(math.radians(deg))])


def test_junction_test_agrees_with_the_counter_on_simple_transits():
    w = 3.0
    cases = [
        (0, 90, 90, 1.0 * w, 180),  # a U-turn one lane over: a reversal
        (0, 90, 90, 10.0 * w, 180),  # a wide loop: two 90 deg bends 10 w apart, none
        (0, 180, 180, 5.0 * w, 180),  # straight back: a reversal
        (0, 45, 45, 8.0 * w, 0),  # a jog sideways: none
        (0, 90, 180, 8.0 * w, 270),  # three quarters round, far apart: none
    ]
    for b, f, la, length, a in cases:
        line = _polyline(_unit(b), _unit(f), _unit(la), length, _unit(a), w)
        expect = count_reversals(line, w) > 0
        got = junction_reverses(_unit(b), _unit(f), _unit(la), np.array(length), _unit(a), w)
        assert bool(got) == expect, (b, f, la, length, a)


def test_no_heading_at_the_start_or_home_is_no_reversal_there():
    w = 2.0
    none = np.zeros(2)
    got = junction_reverses(none, _unit(0), _unit(0), np.array(20.0), _unit(0), w)
    assert not bool(got)
    got = junction_reverses(_unit(0), _unit(180), _unit(180), np.array(20.0), none, w)
    assert bool(got)


def test_smoothed_laps_stay_inside_a_jagged_piece():
    rng = np.random.default_rng(3)
    t = np.linspace(0, 2 * math.pi, 600, endpoint=False)
    r = 60 + rng.uniform(-2.5, 2.5, len(t))
    piece = shapely.Polygon(np.column_stack([r * np.cos(t), r * np.sin(t)]))
    for w in (1.5, 2.55, 5.0):
        for radius in SMOOTH_RADII:
            shapes = smoothed_outline(piece, w, radius)
            assert shapes
            for sh in shapes:  # a lap on it keeps the piece's distance from land
                assert piece.buffer(1e-9).covers(sh)


def test_the_last_laps_follow_slips_narrower_than_the_width():
    """A marina's lane region: slips 1.6 m wide off a basin, at w = 2.37 m. The openings
    remove the slips; the last radius (0) laps the piece itself, just inside it."""
    w = 2.37
    slips = [shapely.box(3.0 + 5.0 * k, 5.0, 4.6 + 5.0 * k, 20.0) for k in range(6)]
    piece = shapely.union_all([shapely.box(0.0, 0.0, 32.0, 5.0), *slips])
    assert SMOOTH_RADII[-1] == 0.0
    opened = shapely.union_all(smoothed_outline(piece, w, SMOOTH_RADII[-2]))
    assert opened.intersection(shapely.union_all(slips)).area < 0.5 * slips[0].area
    last = smoothed_outline(piece, w, SMOOTH_RADII[-1])
    assert len(last) == 1 and piece.buffer(1e-9).covers(last[0])
    # within 0.03 w of the piece's edge everywhere: a lap on it sweeps the slips' sides
    assert piece.buffer(-0.03 * w).difference(last[0]).area < 1e-3
