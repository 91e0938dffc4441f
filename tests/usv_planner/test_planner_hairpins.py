"""Hairpins: no leg shorter than the vehicle's min_reversal_leg at a heading reversal.

Whole plans are checked where they are already planned: the public missions in
test_planner_api.py, the seeded corpus in test_planner_corpus.py (``_plan_checked``).
"""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from usv_common.vehicle import DEFAULT_VEHICLE
from usv_planner.hairpins import MIN_REVERSAL_LEG, hairpins, mend_hairpins, reindex

#: The paper lake's plan near (63.55, -18.06) before the mend: a lane east ends, the turn
#: runs 1.95 m south, then 0.35 m east into a lane that starts westwards.
PAPER_LAKE_TURN = np.array(
    [
        [52.201, -16.003],
        [63.222, -16.102],
        [63.204, -18.052],
        [63.551, -18.055],
        [52.549, -17.957],
        [52.896, -19.911],
    ]
)


def test_the_minimum_is_the_vehicle_s_hull_length():
    assert MIN_REVERSAL_LEG == DEFAULT_VEHICLE.min_reversal_leg == DEFAULT_VEHICLE.length


def test_the_paper_lake_hairpin_is_found_and_its_corner_dropped():
    found = hairpins(PAPER_LAKE_TURN)
    assert [(h.start, h.end) for h in found] == [(2, 3)]
    assert found[0].length < 0.4 and abs(found[0].turn_end) > 179.0
    keep = mend_hairpins(PAPER_LAKE_TURN)
    assert keep.tolist() == [True, True, True, False, True, True]
    assert hairpins(PAPER_LAKE_TURN[keep]) == []
    assert reindex(keep, 3) == 2 and reindex(keep, 4) == 3


def test_a_boustrophedon_has_none():
    path = []
    for k in range(6):
        xs = (0.0, 50.0) if k % 2 == 0 else (50.0, 0.0)
        path += [(xs[0], 2.0 * k), (xs[1], 2.0 * k)]
    path = np.asarray(path)
    assert hairpins(path) == [] and mend_hairpins(path).all()


def test_a_short_out_and_back_tip_shrinks_to_its_last_long_leg():
    # a lane, then an excursion out along a jagged edge and back along itself
    out = [(10.0, 0.0), (12.0, 1.0), (12.3, 1.4), (12.5, 1.2)]
    path = np.array([(0.0, 0.0), *out, *out[-2::-1], (10.0, 3.0), (0.0, 3.0)])
    assert hairpins(path)
    keep = mend_hairpins(path)
    mended = path[keep]
    assert hairpins(mended) == []
    assert keep[0] and keep[-1]
    # the tip now is the last point at least a hull length along the excursion
    assert any(np.allclose(p, (12.0, 1.0)) for p in mended)
    assert not any(np.allclose(p, (12.5, 1.2)) for p in mended)


def test_a_hairpin_whose_chords_leave_free_space_stays():
    keep = mend_hairpins(PAPER_LAKE_TURN, visible=lambda a, b: np.zeros(len(a), dtype=bool))
    assert keep.all()
    assert len(hairpins(PAPER_LAKE_TURN[keep])) == 1


def test_a_u_turn_narrower_than_the_hull_is_a_hairpin():
    path = np.array([(0.0, 0.0), (20.0, 0.0), (20.0, 0.5), (0.0, 0.5)])
    found = hairpins(path)
    assert len(found) == 1 and abs(found[0].turn_across) == 180.0
    assert hairpins(path[mend_hairpins(path)]) == []


@settings(max_examples=60, deadline=None)
@given(
    st.lists(
        st.tuples(st.floats(0.05, 5.0), st.floats(-180.0, 180.0)),
        min_size=2,
        max_size=40,
    )
)
def test_with_every_chord_free_no_hairpin_is_left_and_the_ends_stay(steps):
    pts, heading = [np.zeros(2)], 0.0
    for length, turn in steps:
        heading += np.radians(turn)
        pts.append(pts[-1] + length * np.array([np.cos(heading), np.sin(heading)]))
    path = np.asarray(pts)
    keep = mend_hairpins(path)
    assert keep[0] and keep[-1]
    assert hairpins(path[keep]) == []
