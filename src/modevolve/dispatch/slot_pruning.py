"""Level 1's slot assignment on the (taxi, slot) columns an optimum can use (issue 23).

The load-assignment route (`assignment.load_assignment`) matches passengers to (taxi, k-th slot)
columns priced cost[v, p] + marg[v, k]: P x V x K entries, with K up to P. `slot_bounds` proves
that every optimum gives passenger p a marginal cost of at most T[p] and taxi v at most cap[v]
passengers; optimal slots are contiguous (non-decreasing marginals), so every optimum of the full
problem keeps its value on the columns (v, j < cap[v]), and an optimum there is one of the full
problem: the pruned problem has the same optimal value, and the same assignment wherever the
optimum is unique. Among equal optima the solver's choice on the smaller matrix may differ from
its choice on the full one (docs/city-day.md, "Level 1 at scale"). At a busy step of a city day
(400 taxis, 170 passengers) the columns go from 12,000 to about 1,100.

The bounds cost O(V x P) array work (a partition per load level, one for all levels when the
marginals are the same for every taxi); the caps and edges only touch the (taxi, passenger)
pairs within the bound.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

#: How many load levels j `slot_bounds` tries (any subset of levels gives a valid bound).
BOUND_DEPTH = 4

#: A linear assignment solver: cost matrix -> (rows, columns) of an optimal matching.
SlotSolver = Callable[[np.ndarray], tuple[np.ndarray, np.ndarray]]


def _levels(nv: int, npas: int, k: int) -> list[tuple[int, int]]:
    """(load level j, 0-based rank) pairs `slot_bounds` uses."""
    first = 1 if nv > npas else -(-(npas - 1) // max(nv - 2, 1))  # smallest j with rank < V
    first = max(first, 1)
    out = []
    for j in range(first, min(k, npas, first + BOUND_DEPTH - 1) + 1):
        rank = (npas - 1) // j + 1  # the (floor((P-1)/j) + 2)-th smallest
        if rank < nv:
            out.append((j, rank))
    return out


def slot_bounds(cost: np.ndarray, marg: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Exact bounds for the slot assignment with non-decreasing marginals `marg` (V x K).

    Returns (T, cap): every optimum puts passenger p at a cost cost[v,p] + marg[v, load_v - 1]
    of at most T[p], and gives taxi v at most cap[v] passengers. At most floor((P-1)/j) taxis
    other than p's own hold j or more of the other passengers, so among the floor((P-1)/j) + 2
    cheapest taxis by cost[u,p] + marg[u, j-1] one other than p's holds fewer than j, and
    moving p there would cost no more than that (T is the least such value over j). A taxi
    holds L passengers only if L of them have cost[v,p] + marg[v, L-1] <= T[p]."""
    nv, npas = cost.shape
    k = marg.shape[1]
    bound = np.full(npas, np.inf)
    levels = _levels(nv, npas, k)
    cols = [j - 1 for j, _ in levels]
    if levels and (marg.strides[0] == 0 or bool((marg[:, cols] == marg[:1, cols]).all())):
        # the same marginals for every taxi: one partition of the costs serves every level
        part = column_partition(cost, sorted({r for _, r in levels}))
        for j, rank in levels:
            bound = np.minimum(bound, part[:, rank] + marg[0, j - 1])
    else:
        for j, rank in levels:
            vals = cost + marg[:, j - 1 : j]
            bound = np.minimum(bound, np.partition(vals, rank, axis=0)[rank])
    kk = min(k, npas)
    if not np.isfinite(bound).all():
        return bound, np.full(nv, kk, dtype=np.int64)
    tol = 1e-9 * max(1.0, float(np.abs(bound).max()))
    v_i, s_i = _within(cost, marg[:, :kk].min(axis=1, keepdims=True), bound, tol)
    order = np.lexsort((-s_i, v_i))
    v_s, s_s = v_i[order], s_i[order]
    rank_in = np.arange(v_s.size) - np.searchsorted(v_s, v_s, side="left")
    ok = (rank_in < kk) & (s_s + tol >= marg[v_s, np.minimum(rank_in, kk - 1)])
    cap = np.zeros(nv, dtype=np.int64)
    np.maximum.at(cap, v_s[ok], rank_in[ok] + 1)
    return bound, cap


def column_partition(cost: np.ndarray, kth: int | list[int]) -> np.ndarray:
    """`np.partition` of every column (passenger) of `cost`, as rows of its contiguous transpose
    (the same order statistics as partitioning along axis 0; a third of its time: no strided
    passes)."""
    return np.partition(np.ascontiguousarray(cost.T), kth, axis=1)


def _within(
    cost: np.ndarray, least: np.ndarray, bound: np.ndarray, tol: float
) -> tuple[np.ndarray, np.ndarray]:
    """(taxi, slack) of the pairs with slack = T[p] - cost[v, p] of at least the taxi's least
    marginal `least[v]`: the others are below every candidate and can fill no slot."""
    slack = bound[None, :] - cost
    v_i, p_i = np.nonzero(slack + tol >= least)
    return v_i, slack[v_i, p_i]


def pruned_slot_assignment(
    cost: np.ndarray,
    slots: np.ndarray,
    solver: SlotSolver,
    dense_limit: int,
    bounds: tuple[np.ndarray, np.ndarray] | None = None,
) -> np.ndarray | None:
    """Each passenger's taxi (index per column) on the columns (v, j < cap[v]), exactly; None
    when the bounds prove nothing (then the caller solves the full problem): marginals that
    decrease somewhere, no finite bound, fewer kept columns than passengers.

    Up to `dense_limit` entries the pruned matrix (every passenger against every kept column,
    in the full matrix's column order and with its very values) goes to `solver`; above, only
    the (passenger, column) pairs within T[p] become edges of a sparse min-weight full
    matching."""
    nv, npas = cost.shape
    scale = max(1.0, float(np.abs(slots).max())) if slots.size else 1.0
    if slots.shape[1] > 1 and not (np.diff(slots, axis=1) >= -1e-9 * scale).all():
        return None  # the bounds hold for non-decreasing marginals only
    bound, cap = bounds if bounds is not None else slot_bounds(cost, slots)
    if not np.isfinite(bound).all():
        return None
    cap = np.minimum(cap, slots.shape[1])
    col_v = np.repeat(np.arange(nv), cap)
    col_j = np.arange(col_v.size) - np.repeat(np.cumsum(cap) - cap, cap)
    if col_v.size < npas:
        return None
    if npas * col_v.size <= dense_limit:
        big = cost[col_v, :].T + slots[col_v, col_j][None, :]
        rows, cols = solver(big)
        taxi_of = np.empty(npas, dtype=np.int64)
        taxi_of[rows] = col_v[cols]
        return taxi_of
    try:
        return _sparse_matching(cost, slots, bound, cap)
    except ValueError:  # no full matching within the bounds (never expected: they are exact)
        return None


def _sparse_matching(
    cost: np.ndarray, slots: np.ndarray, bound: np.ndarray, cap: np.ndarray
) -> np.ndarray:
    """The pruned problem with only the (passenger, taxi, slot) edges within T[p], as a sparse
    min-weight full bipartite matching (same optimal value)."""
    nv, npas = cost.shape
    k = int(max(int(cap.max()), 1))
    tol = 1e-9 * max(1.0, float(np.abs(bound).max()))
    slack = bound[None, :] - cost
    v_i, p_i = np.nonzero(slack + tol >= slots[:, :1])
    s_i = slack[v_i, p_i]
    fits = (slots[v_i, :k] <= s_i[:, None] + tol) & (np.arange(k)[None, :] < cap[v_i, None])
    n = fits.sum(axis=1)
    e = np.repeat(np.arange(v_i.size), n)
    j = np.arange(e.size) - np.repeat(np.cumsum(n) - n, n)
    ve, pe = v_i[e], p_i[e]
    w = cost[ve, pe] + slots[ve, j]
    w = w - w.min() + 1.0  # a constant shift keeps the argmin; zeros would be dropped
    from scipy.sparse import csr_matrix  # at first use (as `load_assignment`'s solver)
    from scipy.sparse.csgraph import min_weight_full_bipartite_matching

    graph = csr_matrix((w, (pe, ve * k + j)), shape=(npas, nv * k))
    prow, pcol = min_weight_full_bipartite_matching(graph)
    taxi_of = np.empty(npas, dtype=np.int64)
    taxi_of[prow] = pcol // k
    return taxi_of
