"""usv_common.interp equals numpy.interp on scalars (bit for bit), inside and outside the table."""

import math

import numpy as np
from hypothesis import given
from hypothesis import strategies as st

from usv_common.interp import interp

TABLES = [
    ((0.0, 1.0), (3.0, 5.0)),
    ((0.0, 0.1, 0.5, 0.9, 1.0), (3.0, 3.6, 3.75, 4.0, 4.2)),
    (tuple(float(v) for v in 28.0 * np.linspace(0, 1, 9) ** 2), tuple(np.linspace(1530, 1900, 9))),
    ((0.0, 2.0, 4.0), (1470.0, 1300.0, 1100.0)),
]


@given(st.floats(-100.0, 100.0, allow_nan=False), st.sampled_from(TABLES))
def test_equals_numpy(x, table):
    xp, fp = table
    assert interp(x, xp, fp) == float(np.interp(x, xp, fp))


def test_table_points_ends_and_nan():
    xp, fp = TABLES[1]
    for x, f in zip(xp, fp, strict=True):
        assert interp(x, xp, fp) == f
    assert interp(-1.0, xp, fp) == fp[0] and interp(2.0, xp, fp) == fp[-1]
    assert math.isnan(interp(math.nan, xp, fp))
    assert interp(5.0, (1.0,), (7.0,)) == 7.0
