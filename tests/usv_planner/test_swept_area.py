"""usv_planner.api.swept_area: a driven track's buffer, in chunks, equal to the one buffer."""

from __future__ import annotations

import numpy as np
import pytest
from shapely.geometry import LineString

from usv_planner import api


@pytest.mark.parametrize("seed", range(5))
def test_chunked_buffer_is_the_buffer_of_the_whole_track(seed):
    rng = np.random.default_rng(seed)
    n = 3 * api.SWEPT_CHUNK + 17  # several chunks and a short last one
    track = np.cumsum(rng.normal(0.0, 0.3, (n, 2)), axis=0)  # a wandering, self-crossing track
    whole = LineString(track).buffer(0.75, quad_segs=api.SWEPT_QUAD_SEGS)
    chunked = api.swept_area(track, 0.75)
    # Equal up to the arcs' approximation (a chunk's end cap vs the whole line's round join).
    assert chunked.area == pytest.approx(whole.area, rel=1e-5)
    assert chunked.symmetric_difference(whole).area < 1e-5 * whole.area


def test_a_long_hold_in_place_is_one_small_disc_of_coverage():
    # 33 min of station keeping at 20 Hz (40,000 points), creeping at ~1 cm/s round a few cm:
    # one buffer of such a driven hold ran for minutes and took GB (a starved stack's run).
    rng = np.random.default_rng(1)
    velocity = np.cumsum(rng.normal(0.0, 0.002, (40_000, 2)), axis=0)
    velocity -= np.linspace(0.0, 1.0, len(velocity))[:, None] * velocity[-1]
    hold = np.cumsum(0.05 * np.clip(velocity, -0.01, 0.01), axis=0)
    hold -= hold.mean(axis=0)
    area = api.swept_area(hold, 0.75).area
    spread = float(np.max(np.hypot(*hold.T)))
    assert np.pi * 0.75**2 < area < np.pi * (0.75 + spread) ** 2


def test_one_point_and_repeats_of_it_are_a_disc():
    disc = api.swept_area(np.array([[2.0, 3.0]] * 4), 1.0)
    assert disc.area == pytest.approx(np.pi, rel=1e-2)
