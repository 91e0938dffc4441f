"""Tour over cells x entry corners: exact DP = brute force; heuristic is a valid, good tour."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from usv_planner.tour import EXACT_MAX_CELLS, solve_exact, solve_heuristic, solve_tour, tour_cost


def random_instance(rng: np.random.Generator, n: int, c: int = 4):
    """Asymmetric costs from rectangular cells scattered on a lake (corner = rectangle corner)."""
    centre = rng.uniform(0, 200, (n, 2))
    half = rng.uniform(3, 15, (n, 2))
    signs = np.array([(-1, -1), (1, -1), (-1, 1), (1, 1)])[:c]
    corners = centre[:, None, :] + signs[None] * half[:, None, :]
    lanes = rng.integers(1, 9, n)
    # exit: the other lane, and the other end when the lane count is odd
    flip = np.array([[k ^ 2 ^ (1 if lanes[i] % 2 else 0) for k in range(c)] for i in range(n)])
    flip = flip % c
    exits = corners[np.arange(n)[:, None], flip]
    cover = (2 * half[:, 0] * lanes)[:, None] + rng.uniform(0, 3, (n, c))
    home = rng.uniform(0, 200, 2)
    start = np.linalg.norm(corners - home, axis=2) + cover
    step = (
        np.linalg.norm(exits[:, :, None, None] - corners[None, None], axis=-1) + cover[None, None]
    )
    for i in range(n):
        step[i, :, i, :] = np.inf
    finish = np.linalg.norm(exits - home, axis=2)
    return start, step, finish


def brute_force(start, step, finish) -> float:
    n, c = start.shape
    best = np.inf
    for order in itertools.permutations(range(n)):
        # all corner assignments at once: (c^n, n)
        corners = np.array(list(itertools.product(range(c), repeat=n)))
        o = np.array(order)
        total = start[o[0], corners[:, 0]] + finish[o[-1], corners[:, -1]]
        for t in range(n - 1):
            total = total + step[o[t], corners[:, t], o[t + 1], corners[:, t + 1]]
        best = min(best, float(total.min()))
    return best


@pytest.mark.parametrize("n", [1, 2, 3, 4, 5, 6])
def test_exact_tour_equals_brute_force_over_orders_and_corners(n):
    rng = np.random.default_rng(100 + n)
    for _ in range(3 if n < 6 else 1):
        start, step, finish = random_instance(rng, n)
        # fully random asymmetric costs too, not only geometric ones
        uniform = tuple(rng.uniform(1, 50, a.shape) for a in (start, step, finish))
        for costs in ((start, step, finish), uniform):
            tour = solve_exact(*costs)
            assert sorted(tour.order) == list(range(n))
            assert tour.cost == pytest.approx(brute_force(*costs))
            assert tour_cost(*costs, tour.order, tour.corners) == pytest.approx(tour.cost)


def test_heuristic_is_a_valid_tour_close_to_the_optimum():
    rng = np.random.default_rng(7)
    gaps = []
    for n in (7, 9, 11):
        start, step, finish = random_instance(rng, n)
        exact = solve_exact(start, step, finish)
        heur = solve_heuristic(start, step, finish)
        assert sorted(heur.order) == list(range(n)) and not heur.exact
        assert tour_cost(start, step, finish, heur.order, heur.corners) == pytest.approx(heur.cost)
        assert heur.cost >= exact.cost - 1e-9
        gaps.append(heur.cost / exact.cost - 1.0)
    assert max(gaps) < 0.02


def test_solve_tour_switches_to_the_heuristic_above_the_limit():
    rng = np.random.default_rng(3)
    assert solve_tour(*random_instance(rng, EXACT_MAX_CELLS)).exact
    big = solve_tour(*random_instance(rng, EXACT_MAX_CELLS + 6))
    assert not big.exact and sorted(big.order) == list(range(EXACT_MAX_CELLS + 6))
    with pytest.raises(ValueError, match="disagree"):
        solve_tour(np.zeros((2, 4)), np.zeros((2, 4, 3, 4)), np.zeros((2, 4)))


def test_the_block_exchanges_are_every_triple_with_one_short_block_in_order():
    from usv_planner.tour import exchange_triples

    for n_full, max_run in ((0, 3), (3, 3), (7, 1), (12, 3)):
        want = [
            (i, j, k)
            for i in range(1, n_full - 1)
            for j in range(i + 1, n_full - 1)
            for k in range(j + 1, n_full)
            if j - i <= max_run or k - j <= max_run
        ]
        got = exchange_triples(n_full, max_run)
        assert got.shape == (3, len(want))
        assert [tuple(int(v) for v in t) for t in got.T] == want
