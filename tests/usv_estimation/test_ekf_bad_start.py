"""A wrong start does not poison the EKF (issue 14, fault 2).

Seeded matrix: the first fix alone, or the first 3 s of fixes, 0.3, 1 or 5 m off in a random
direction and still declared RTK fixed (2 cm), at the start and after a filter restart (both
sensors silent for longer than ``max_gap_s``), with the boat at rest and under way (0.3 m/s on a
15 m circle). Every estimate from 12 s after the bad fixes end is within 5 cm of the truth, and
while the estimate is wrong (> 5 cm) its reported covariance covers the error: the normalised
error sqrt(e^T P^-1 e) of the position stays within ``NSIGMA_BOUND``.

The normalised error is judged from the moment the data can tell: from the initialisation when
only the first fix is bad (the prior must cover it), and from the first good fix after a 3 s bad
run (while every fix agrees with the bad anchor, nothing can reveal it).
"""

from __future__ import annotations

import dataclasses
import itertools
import math

import ekf_synthetic as syn
import numpy as np
import pytest

from usv_estimation.ekf_core import EkfConfig, InnovationGate
from usv_estimation.estimator import Estimator

#: Bound on sqrt(e^T P^-1 e) while the estimate is wrong (error > 5 cm). 3.44 is the 99.7 %
#: quantile of a consistent 2-dof estimate; the filter's own start-up transient reaches 4.4 on
#: some seeds even with a perfect first fix (velocity and accelerometer bias still being
#: learnt), hence 5. Before the fix this figure was 10 to 500 while the error grew to 100 m.
NSIGMA_BOUND = 5.0
RECOVERY_S = 12.0  # s after the bad fixes end
TOLERANCE_M = 0.05
RESTART_AT = (8.0, 14.5)  # s: silence of both sensors (> max_gap_s = 5 s): the filter restarts

OFFSETS_M = (0.3, 1.0, 5.0)
BAD_RUNS = ("first fix", "first 3 s")
MOTIONS = ("at rest", "under way")
WHEN = ("at start", "after restart")
CASES = list(itertools.product(OFFSETS_M, BAD_RUNS, MOTIONS, WHEN))


def bad_start_case(offset_m: float, bad_run: str, motion: str, when: str, seed: int):
    """(scenario, estimator, bad fixes' start and end s, first stamp judged for the sigma)."""
    rng = np.random.default_rng(seed)
    angle = rng.uniform(-math.pi, math.pi)
    offset = (offset_m * math.cos(angle), offset_m * math.sin(angle))
    start = RESTART_AT[1] if when == "after restart" else 0.0
    first_fix = max(1, math.ceil((start - 0.005) * 10.0 - 1e-9)) / 10.0 + 0.005  # k/10 + 5 ms
    end = first_fix + (0.05 if bad_run == "first fix" else 2.95)  # 1 or 30 fixes
    sc = syn.Cruise(
        duration=end + RECOVERY_S + 3.0,
        speed=0.0 if motion == "at rest" else 0.3,
        radius=15.0,
        course=float(rng.uniform(-math.pi, math.pi)),
        seed=seed,
        jumps=[(start, end, offset)],
        silences=[RESTART_AT] if when == "after restart" else [],
    )
    est = Estimator(EkfConfig(gps_lever_arm=list(sc.lever)), syn.DATUM)
    judged_from = first_fix if bad_run == "first fix" else end + 0.05  # the first good fix
    return sc, est, start, end, judged_from


def run_case(sc: syn.Scenario, est: Estimator):
    """Rows (t, position error m, normalised error) at every IMU epoch, and GPS outcomes."""
    rows, outcomes = [], []
    for kind, s in syn.stream(sc):
        if kind == "imu":
            est.add_imu(s, s.stamp)
            od = est.odometry()
            if od is None:
                continue
            p, _yaw, _v = syn.truth_at(sc, od.stamp)
            e = np.array([od.x - p[0], od.y - p[1]])
            P = od.pose_covariance.reshape(6, 6)[:2, :2]
            rows.append((od.stamp, math.hypot(*e), math.sqrt(float(e @ np.linalg.solve(P, e)))))
        else:
            outcomes.append((s.stamp, est.add_gps(s, s.stamp).status))
    return np.array(rows), outcomes


@pytest.mark.parametrize(
    ("offset_m", "bad_run", "motion", "when"),
    CASES,
    ids=[f"{o}m-{b}-{m}-{w}".replace(" ", "_") for o, b, m, w in CASES],
)
def test_recovers_from_a_wrong_start(offset_m, bad_run, motion, when):
    seed = 1400 + CASES.index((offset_m, bad_run, motion, when))
    sc, est, start, end, judged_from = bad_start_case(offset_m, bad_run, motion, when, seed)
    rows, outcomes = run_case(sc, est)
    t, err, nsig = rows[:, 0], rows[:, 1], rows[:, 2]
    assert est.resets == (1 if when == "after restart" else 0)
    recovered = t >= end + RECOVERY_S
    assert recovered.sum() > 200
    assert err[recovered].max() <= TOLERANCE_M, (err[recovered].max(), outcomes)
    # Not locked out: every good fix from then on is used.
    assert {s for st, s in outcomes if st >= end + RECOVERY_S} == {"used"}
    judged = (t >= judged_from) & (err > TOLERANCE_M)
    if judged.any():
        assert nsig[judged].max() <= NSIGMA_BOUND, (nsig[judged].max(), t[judged][0])
    # The bad fixes did make it wrong (the case tests something), and the start was taken.
    assert err[(t >= start) & (t < end)].max() > 0.5 * offset_m


@pytest.mark.parametrize("offset_m", [0.3, 5.0])
def test_isolated_outlier_mid_run_is_still_rejected(offset_m):
    sc = syn.Cruise(duration=30.0, speed=0.3, radius=15.0, seed=7)
    sc = dataclasses.replace(sc, jumps=[(20.0, 20.05, (0.0, offset_m))])  # the fix at 20.005 s
    est = Estimator(EkfConfig(gps_lever_arm=list(sc.lever)), syn.DATUM)
    rows, outcomes = run_case(sc, est)
    t, err, _nsig = rows[:, 0], rows[:, 1], rows[:, 2]
    assert dict(outcomes)[20.005] == "gated"
    assert {s for st, s in outcomes if 20.05 < st < 22.0} == {"used"}  # back at once
    assert err[t > 10.0].max() < TOLERANCE_M


def test_gate_takes_a_fix_only_if_nearer_the_filter_than_the_open_run():
    gate = InnovationGate(threshold=16.0, reset_after_s=5.0, consistency=0.5)
    S = np.eye(2) * 0.04  # m^2
    assert gate.judge(0.0, np.array([1.0, 0.0]), 25.0, S) == gate.REJECT  # opens a run at 1 m
    assert gate.offset == pytest.approx([1.0, 0.0])
    # The filter's covariance grew: a fix 0.7 m off is inside the gate (d2 12.25) but nearer the
    # run than the filter: it is the same conflict, and it counts towards the re-anchor.
    assert gate.judge(0.1, np.array([0.7, 0.0]), 12.25, S) == gate.REJECT
    assert gate.rejecting_since == 0.0
    # A fix back at the filter ends the run at once.
    assert gate.judge(0.2, np.array([0.05, 0.0]), 0.0625, S) == gate.ACCEPT
    assert gate.offset is None


def test_reported_covariance_covers_an_open_run_of_gated_fixes():
    sc = syn.Cruise(duration=12.0, speed=0.0, seed=3, jumps=[(10.0, 13.0, (2.0, 0.0))])
    est = Estimator(EkfConfig(gps_lever_arm=list(sc.lever)), syn.DATUM)
    for kind, s in syn.stream(sc):
        (est.add_imu if kind == "imu" else est.add_gps)(s, s.stamp)
    P = est.odometry().pose_covariance.reshape(6, 6)[:2, :2]
    assert math.sqrt(P[0, 0]) > 2.0  # "here, or 2 m east": both are inside the reported sigma
    assert math.sqrt(P[1, 1]) < 0.05
