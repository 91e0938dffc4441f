"""ImuClockedMerge: IMU and GPS into the filter in stamp order, whatever their arrival order."""

from __future__ import annotations

import math

import ekf_synthetic as syn
import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from usv_estimation.ekf_core import EkfConfig
from usv_estimation.estimator import Estimator
from usv_estimation.reorder import ImuClockedMerge


def arrival_order(events, fix_early: list[float], imu_late: list[float]):
    """Re-order a stamp-ordered stream as two subscriptions would deliver it: each stream in
    order, a fix arriving ``fix_early`` s early, IMU samples ``imu_late`` s late (cycled)."""
    keyed = []
    n_fix = n_imu = 0
    for i, (kind, s) in enumerate(events):
        if kind == "gps":
            shift = -fix_early[n_fix % len(fix_early)]
            n_fix += 1
        else:
            shift = imu_late[n_imu % len(imu_late)]
            n_imu += 1
        keyed.append((s.stamp + shift, i, kind, s))
    # Per-stream order is kept (a subscription delivers in order): arrival times made monotone.
    last = {"imu": -math.inf, "gps": -math.inf}
    out = []
    for t, i, kind, s in sorted(keyed, key=lambda k: k[1]):
        t = max(t, last[kind])
        last[kind] = t
        out.append((t, i, kind, s))
    return [(kind, s) for _, _, kind, s in sorted(out)]


def feed(estimator: Estimator, events, merge: ImuClockedMerge | None):
    steps = []
    for kind, s in events:
        if merge is None:
            steps.append([("imu" if kind == "imu" else "fix", s.stamp, s)])
        else:
            steps.append(merge.imu(s.stamp, s) if kind == "imu" else merge.fix(s.stamp, s))
    if merge is not None:
        steps.append(merge.expire(math.inf))  # the last fix, stamped after the last IMU sample
    for due in steps:
        for k, _, sample in due:
            if k == "imu":
                estimator.add_imu(sample, sample.stamp)
            else:
                estimator.add_gps(sample, sample.stamp)
    return estimator.odometry()


def test_arrival_order_gives_the_stamp_order_estimate():
    sc = syn.Scenario(duration=20.0, seed=3)
    events = syn.stream(sc)
    # Fixes up to 0.3 s early, IMU bursts up to 0.2 s late: a stalled executor at 10x.
    shuffled = arrival_order(events, fix_early=[0.0, 0.05, 0.3, 0.12], imu_late=[0.0, 0.2, 0.01])
    assert [k for k, _ in shuffled] != [k for k, _ in events]  # the test input is disordered
    reference = feed(Estimator(EkfConfig(), syn.DATUM), events, None)
    merged = feed(Estimator(EkfConfig(), syn.DATUM), shuffled, ImuClockedMerge(0.5))
    assert merged.stamp == reference.stamp
    assert merged.x == pytest.approx(reference.x, abs=1e-9)
    assert merged.y == pytest.approx(reference.y, abs=1e-9)
    assert merged.yaw == pytest.approx(reference.yaw, abs=1e-9)
    # Without the merge the same arrival order changes the estimate (IMU samples are lost).
    raw = feed(Estimator(EkfConfig(), syn.DATUM), shuffled, None)
    assert math.hypot(raw.x - reference.x, raw.y - reference.y) > 1e-6


@given(
    st.lists(st.floats(0.0, 0.4), min_size=1, max_size=6),
    st.lists(st.floats(0.0, 0.3), min_size=1, max_size=6),
)
def test_every_sample_once_and_fixes_before_the_imu_that_overtakes_them(early, late):
    imu = [("imu", round(0.01 * k, 2)) for k in range(120)]
    fixes = [("gps", round(0.1 * k + 0.003, 3)) for k in range(12)]
    stamped = sorted(imu + fixes, key=lambda e: e[1])
    events = [(kind, _Stamped(t)) for kind, t in stamped]
    arrived = arrival_order(events, early, late)
    merge = ImuClockedMerge(0.5)
    out = []
    arrival_index = {}
    for n, (kind, s) in enumerate(arrived):
        arrival_index[(kind, s.stamp)] = n
        out += merge.imu(s.stamp, s) if kind == "imu" else merge.fix(s.stamp, s)
    out += merge.expire(math.inf)
    assert sorted((k, s) for k, s, _ in out) == sorted(
        ("imu" if k == "imu" else "fix", t) for k, t in stamped
    )
    imu_out = [s for k, s, _ in out if k == "imu"]
    assert imu_out == sorted(imu_out)
    position = {(k, s): i for i, (k, s, _) in enumerate(out)}
    for _k, t in fixes:
        for _, ti in imu:
            if ti > t and arrival_index[("gps", t)] < arrival_index[("imu", ti)]:
                assert position[("fix", t)] < position[("imu", ti)]


class _Stamped:
    def __init__(self, stamp: float) -> None:
        self.stamp = stamp


def test_fix_behind_the_imu_passes_at_once():
    m = ImuClockedMerge(0.5)
    m.imu(2.0, "a")
    assert [x for _, _, x in m.fix(1.9, "late")] == ["late"]
    assert len(m) == 0


def test_fix_waits_for_the_imu_and_equal_stamps_follow_the_imu():
    m = ImuClockedMerge(0.5)
    m.imu(1.0, "a")
    assert m.fix(1.02, "f1") == [] and m.fix(1.05, "f2") == []
    assert len(m) == 2 and m.held_max == 2
    assert [x for _, _, x in m.imu(1.02, "b")] == ["b", "f1"]
    assert [x for _, _, x in m.imu(1.06, "c")] == ["f2", "c"]


def test_silent_imu_lets_fixes_through_and_expire_flushes():
    m = ImuClockedMerge(0.5)
    m.imu(1.0, "a")
    assert m.fix(1.3, "held") == []
    # The IMU stopped: a fix 0.5 s beyond its last sample releases the held one and itself.
    assert [x for _, _, x in m.fix(1.6, "f")] == ["held", "f"]
    assert [x for _, _, x in m.fix(1.7, "g")] == ["g"]
    m2 = ImuClockedMerge(0.5)
    m2.imu(1.0, "a")
    m2.fix(1.2, "h")
    assert m2.expire(1.5) == []
    assert [x for _, _, x in m2.expire(1.71)] == ["h"]


def test_clock_reset_and_bad_stamps():
    m = ImuClockedMerge(0.5)
    m.imu(100.0, "a")
    m.fix(100.2, "old run")
    out = m.imu(0.5, "replayed")  # a bag played again: old fixes go first, then the new run
    assert [x for _, _, x in out] == ["old run", "replayed"]
    assert m.newest_imu == 0.5
    assert [x for _, _, x in m.fix(float("nan"), "nan")] == ["nan"]
    assert [x for _, _, x in m.imu(float("inf"), "inf")] == ["inf"]
    with pytest.raises(ValueError, match="max_hold"):
        ImuClockedMerge(0.0)


def test_merge_on_the_estimator_never_loses_imu_samples():
    """Fixes arriving early no longer make the filter drop the IMU samples before them."""
    sc = syn.Scenario(duration=10.0, seed=5)
    shuffled = arrival_order(syn.stream(sc), fix_early=[0.2], imu_late=[0.0])
    est = Estimator(EkfConfig(), syn.DATUM)
    feed(est, shuffled, ImuClockedMerge(0.5))
    assert est.counts.get("invalid", 0) == 0
    assert np.isfinite(est.odometry().x)
