"""The cell tour: an asymmetric TSP over cells x entry corners, from a start back home.

Costs (m) come as three arrays, with C = 4 corners per cell:

* ``start[j, c]``: start -> entry corner c of cell j, plus covering cell j from that corner;
* ``step[i, c, j, d]``: exit of cell i (entered at c) -> entry d of cell j, plus covering j;
* ``finish[i, c]``: exit of cell i (entered at c) -> home.

The cost of a tour (order pi, corners k) is
start[pi0, k0] + sum step[pi_t, k_t, pi_t+1, k_t+1] + finish[pi_last, k_last].

``solve_tour`` is exact (Held-Karp dynamic programming over (visited set, last cell, corner),
O(2^n n^2 C^2), vectorised per subset size) up to ``EXACT_MAX_CELLS`` cells; above that it runs a
heuristic: iterated local search (nearest-neighbour construction, double-bridge kicks, and
best-improvement descent over 2-opt
reversals and block exchanges (Or-opt moves of 1-3 cells, and more), where every candidate order
is scored exactly with its optimal corners in O(C^3) from min-plus products of the current order.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

#: Largest cell count solved exactly: 2^14 * 14 * 4 states, about 0.2 s CPU and 11 MB here
#: (15 cells: 0.35 s, 16: 0.8 s; the benchmark reports the heuristic's gap below this).
EXACT_MAX_CELLS = 14


@dataclass(frozen=True)
class Tour:
    """A solved tour: visiting order of cells, entry corner of each, total cost (m)."""

    order: tuple[int, ...]
    corners: tuple[int, ...]
    cost: float
    exact: bool


def tour_cost(start: np.ndarray, step: np.ndarray, finish: np.ndarray, order, corners) -> float:
    """Cost (m) of visiting cells in ``order`` entering them at ``corners``."""
    if len(order) == 0:
        return 0.0
    total = start[order[0], corners[0]] + finish[order[-1], corners[-1]]
    for t in range(len(order) - 1):
        total += step[order[t], corners[t], order[t + 1], corners[t + 1]]
    return float(total)


def best_corners(
    start: np.ndarray, step: np.ndarray, finish: np.ndarray, order
) -> tuple[tuple[int, ...], float]:
    """Optimal entry corners for a fixed order (Viterbi); returns (corners, cost)."""
    order = list(order)
    if not order:
        return (), 0.0
    value = start[order[0]].copy()  # (C,)
    back = []
    for t in range(1, len(order)):
        total = value[:, None] + step[order[t - 1], :, order[t], :]  # (C_prev, C)
        back.append(np.argmin(total, axis=0))
        value = total.min(axis=0)
    value = value + finish[order[-1]]
    c = int(np.argmin(value))
    cost = float(value[c])
    corners = [c]
    for b in reversed(back):
        c = int(b[c])
        corners.append(c)
    return tuple(corners[::-1]), cost


def solve_exact(start: np.ndarray, step: np.ndarray, finish: np.ndarray) -> Tour:
    """Held-Karp over (subset of visited cells, last cell, its entry corner)."""
    n, c = start.shape
    if n == 0:
        return Tour((), (), 0.0, True)
    full = 1 << n
    dp = np.full((full, n, c), np.inf)
    # parent[mask, j, d] = previous cell * c + its corner (-1 for the first cell)
    parent = np.full((full, n, c), -1, dtype=np.int32)
    for j in range(n):
        dp[1 << j, j] = start[j]
    masks = np.arange(full)
    popcount = np.array([bin(m).count("1") for m in range(full)])
    for size in range(2, n + 1):
        layer = masks[popcount == size]
        for j in range(n):
            with_j = layer[(layer >> j) & 1 == 1]
            prev = with_j ^ (1 << j)
            # (m, n, c) + (n, c, c') -> min over (previous cell, its corner)
            cand = dp[prev][:, :, :, None] + step[None, :, :, j, :]
            flat = cand.reshape(len(prev), n * c, c)
            arg = np.argmin(flat, axis=1)
            dp[with_j, j] = np.take_along_axis(flat, arg[:, None, :], axis=1)[:, 0, :]
            parent[with_j, j] = arg
    final = dp[full - 1] + finish  # (n, c)
    best = int(np.argmin(final))
    j, d = divmod(best, c)
    cost = float(final[j, d])
    order, corners = [j], [d]
    mask = full - 1
    while True:
        p = int(parent[mask, j, d])
        if p < 0:
            break
        mask ^= 1 << j
        j, d = divmod(p, c)
        order.append(j)
        corners.append(d)
    return Tour(tuple(order[::-1]), tuple(corners[::-1]), cost, True)


def _nearest_neighbour(start, step, finish) -> list[int]:
    n = start.shape[0]
    left = set(range(n))
    first = int(np.argmin(start.min(axis=1)))
    order = [first]
    left.remove(first)
    while left:
        i = order[-1]
        rest = sorted(left)
        # cheapest continuation over any corner pair, from the cell just added
        cost = step[i][:, rest, :].min(axis=(0, 2))
        nxt = rest[int(np.argmin(cost))]
        order.append(nxt)
        left.remove(nxt)
    return order


def batch_costs(
    start: np.ndarray, step: np.ndarray, finish: np.ndarray, orders: np.ndarray
) -> np.ndarray:
    """Vectorised: cost (m) of each order in ``orders`` (m, n) with its optimal corners."""
    value = start[orders[:, 0]]  # (m, C)
    for t in range(1, orders.shape[1]):
        trans = step[orders[:, t - 1], :, orders[:, t], :]  # (m, C_prev, C)
        value = (value[:, :, None] + trans).min(axis=1)
    return (value + finish[orders[:, -1]]).min(axis=1)


def _vm(v: np.ndarray, m: np.ndarray) -> np.ndarray:
    """Min-plus vector x matrix, batched: (k, C) x (k, C, C) -> (k, C)."""
    return (v[:, :, None] + m).min(axis=1)


def _mm(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Min-plus matrix x matrix, batched: (k, C, C) x (k, C, C) -> (k, C, C)."""
    return (a[:, :, :, None] + b[:, None, :, :]).min(axis=2)


def _augment(start, step, finish) -> np.ndarray:
    """Cost tensor with a start node S = n and an end node E = n + 1, so every tour is
    S, cells..., E and no move needs a boundary case. S is entered at corner 0 only."""
    n, c = start.shape
    big = np.full((n + 2, c, n + 2, c), np.inf)
    big[:n, :, :n, :] = step
    big[n, :, :n, :] = start[None, :, :]
    big[:n, :, n + 1, :] = finish[:, :, None]
    return big


def exchange_triples(n_full: int, max_run: int) -> np.ndarray:
    """(3, M) positions (i, j, k) of the block exchanges of a full order of ``n_full``
    (``_best_move``): 1 <= i < j < k <= n_full - 1 with one block, [i, j) or [j, k), of at
    most ``max_run`` cells; in lexicographic order (the first of equal moves wins)."""
    jj, kk = np.meshgrid(np.arange(n_full), np.arange(n_full), indexing="ij")
    out = []
    for i in range(1, n_full - 1):
        ok = (jj > i) & (jj < n_full - 1) & (kk > jj) & ((jj - i <= max_run) | (kk - jj <= max_run))
        j, k = np.nonzero(ok)
        out.append(np.vstack([np.full(len(j), i), j, k]))
    return np.concatenate(out, axis=1) if out else np.empty((3, 0), dtype=np.int64)


def _best_move(
    big: np.ndarray, order: np.ndarray, max_run: int = 3, triples: np.ndarray | None = None
) -> tuple[float, np.ndarray]:
    """Best 2-opt reversal or block exchange (one block <= max_run cells) of the full order
    S, ..., E, each scored exactly with optimal corners in O(C^3) from min-plus prefix, suffix
    and segment products of the current order. ``triples``: ``exchange_triples`` of the
    order's length and ``max_run``, if already made. Returns (cost, order)."""
    n_full, c = len(order), big.shape[1]
    eye = np.full((c, c), np.inf)
    np.fill_diagonal(eye, 0.0)
    m_fwd = big[order[:-1], :, order[1:], :]  # (N-1, C, C): position t -> t + 1
    m_rev = big[order[1:], :, order[:-1], :]  # position t + 1 -> t
    f = np.full((n_full, c), np.inf)
    f[0, 0] = 0.0
    for t in range(1, n_full):
        f[t] = _vm(f[t - 1][None], m_fwd[t - 1][None])[0]
    g = np.zeros((n_full, c))
    for t in range(n_full - 2, -1, -1):
        g[t] = (m_fwd[t] + g[t + 1][None, :]).min(axis=1)
    # P[i, j]: block [i, j) forward; R[i, j]: block [i, j) reversed (from o_{j-1} down to o_i).
    p = np.full((n_full + 1, n_full + 1, c, c), np.inf)
    r = np.full((n_full + 1, n_full + 1, c, c), np.inf)
    idx = np.arange(n_full)
    p[idx, idx + 1] = eye
    r[idx, idx + 1] = eye
    for length in range(2, n_full + 1):
        i = np.arange(0, n_full - length + 1)
        j = i + length
        p[i, j] = _mm(p[i, j - 1], m_fwd[j - 2])
        r[i, j] = _mm(r[i + 1, j], m_rev[i])
    best_cost, best_order = float(f[-1].min()), order
    o = order
    # 2-opt: reverse positions [a, b), 1 <= a, a + 2 <= b <= N - 1
    a, b = np.triu_indices(n_full, 2)
    keep = (a >= 1) & (b <= n_full - 1)
    a, b = a[keep], b[keep]
    if len(a):
        v = _vm(f[a - 1], big[o[a - 1], :, o[b - 1], :])
        v = _vm(v, r[a, b])
        cost = (_vm(v, big[o[a], :, o[b], :]) + g[b]).min(axis=1)
        k = int(np.argmin(cost))
        if cost[k] < best_cost:
            best_cost = float(cost[k])
            best_order = np.concatenate([o[: a[k]], o[a[k] : b[k]][::-1], o[b[k] :]])
    # Block exchange: o[:i] + o[j:k] + o[i:j] + o[k:], 1 <= i < j < k <= N - 1
    i, j, k3 = exchange_triples(n_full, max_run) if triples is None else triples
    if len(i):
        v = _vm(f[i - 1], big[o[i - 1], :, o[j], :])
        v = _vm(v, p[j, k3])
        v = _vm(v, big[o[k3 - 1], :, o[i], :])
        v = _vm(v, p[i, j])
        cost = (_vm(v, big[o[j - 1], :, o[k3], :]) + g[k3]).min(axis=1)
        q = int(np.argmin(cost))
        if cost[q] < best_cost:
            best_cost = float(cost[q])
            ii, jj, kk = i[q], j[q], k3[q]
            best_order = np.concatenate([o[:ii], o[jj:kk], o[ii:jj], o[kk:]])
    return best_cost, best_order


def _descend(
    big: np.ndarray, order: np.ndarray, cost: float, max_rounds: int
) -> tuple[np.ndarray, float]:
    triples = exchange_triples(len(order), 3)
    for _ in range(max_rounds):
        new_cost, new_order = _best_move(big, order, 3, triples)
        if new_cost >= cost - 1e-9:
            break
        order, cost = new_order, new_cost
    return order, cost


def _double_bridge(order: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """Random double-bridge kick of the inner part (S and E stay at the ends)."""
    inner = order[1:-1]
    n = len(inner)
    if n < 4:
        return order
    a, b, c = np.sort(rng.choice(np.arange(1, n), size=3, replace=False))
    kicked = np.concatenate([inner[:a], inner[b:c], inner[a:b], inner[c:]])
    return np.concatenate([order[:1], kicked, order[-1:]])


def solve_heuristic(
    start: np.ndarray,
    step: np.ndarray,
    finish: np.ndarray,
    kicks: int | None = None,
    seed: int = 0,
    max_rounds: int = 500,
) -> Tour:
    """Iterated local search: nearest neighbour, best-improvement descent over 2-opt reversals
    and block exchanges (every move scored with optimal corners, see _best_move), then
    ``kicks`` double-bridge perturbations, each followed by descent, keeping the best tour.
    Deterministic for a given ``seed``; default kicks = max(10, 600 // n)."""
    n = start.shape[0]
    if n == 0:
        return Tour((), (), 0.0, False)
    big = _augment(start, step, finish)
    rng = np.random.default_rng(seed)
    order = np.concatenate([[n], _nearest_neighbour(start, step, finish), [n + 1]]).astype(np.int64)
    cost = float(batch_costs(start, step, finish, order[None, 1:-1])[0])
    order, cost = _descend(big, order, cost, max_rounds)
    for _ in range(max(10, 600 // n) if kicks is None else kicks):
        cand = _double_bridge(order, rng)
        cand_cost = float(batch_costs(start, step, finish, cand[None, 1:-1])[0])
        cand, cand_cost = _descend(big, cand, cand_cost, max_rounds)
        if cand_cost < cost - 1e-9:
            order, cost = cand, cand_cost
    inner = [int(i) for i in order[1:-1]]
    corners, cost = best_corners(start, step, finish, inner)
    return Tour(tuple(inner), corners, cost, False)


def solve_tour(
    start: np.ndarray,
    step: np.ndarray,
    finish: np.ndarray,
    exact_max_cells: int = EXACT_MAX_CELLS,
) -> Tour:
    """Exact tour up to ``exact_max_cells`` cells, heuristic above (see module doc)."""
    start = np.asarray(start, dtype=float)
    step = np.asarray(step, dtype=float)
    finish = np.asarray(finish, dtype=float)
    n = start.shape[0]
    if step.shape != (n, start.shape[1], n, start.shape[1]) or finish.shape != start.shape:
        raise ValueError(f"cost arrays disagree: {start.shape}, {step.shape}, {finish.shape}")
    if n <= exact_max_cells:
        return solve_exact(start, step, finish)
    return solve_heuristic(start, step, finish)
