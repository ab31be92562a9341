"""Level 1 on the taxis an optimum can use, chosen before a step's big arrays are built.

Issue 23. A large step (more than `FLEET_LIMIT` taxis x passengers) of an objective `linear
cost + the same convex load function for every taxi` (a uniform load square w * load^2 with
w >= 0, or none) is solved on a subset of the fleet with the same optimal value.
The argument has two parts.

Dominance. Order the taxis of each start zone by available time (then index): a *chain*. When
cost[s, p] <= cost[u, p] for every passenger p whenever s comes before u in u's chain, a
passenger p on a later taxi u can move to an empty earlier one s at a change of
cost[s, p] + m(1) - cost[u, p] - m(load_u) <= 0 (m(k) = w (2k - 1), non-decreasing): the result
is again optimal. The manual objectives' components (c1, c2: the start zone only; c3 and the
first-job wait: non-decreasing in the available time) with non-negative weights have this by
construction (`structural_chains`); for objective code it is checked on the step's linear costs
(`checked_chains`, one pass over them).

How many of each chain. Let T[p] = (P+1)-th smallest cost[., p] + m(1) (`slot_bounds`' level
j = 1: among the P + 1 cheapest taxis one other than p's own is empty, so every optimum gives p
a cost + marginal of at most T[p]). The P + 1 smallest costs of a passenger lie in the first
P + 1 taxis of the chains (each chain is sorted for every p), so T is computed exactly on those
alone. A passenger q that sits on a taxi of zone z in an optimum has cost[head_z, q] + m(1) <=
cost[v, q] + m(load_v) <= T[q] (head_z: the chain's first taxi), so at most n_z = #{q :
cost[head_z, q] + m(1) <= T[q]} passengers sit on zone z's taxis. Keep the first n_z taxis of
each chain: a passenger p on a later taxi of zone z leaves at most n_z - 1 others for the n_z
kept ones, so one of them is empty and p moves there without loss. Repeating, some optimum uses
kept taxis only: the problem on them has the full problem's optimal value (dropped taxis are
empty and add f(0) = 0). Among equal optima the choice may differ from the full problem's
(docs/city-day.md, "Level 1 at scale"). Everything is array work on at most Z x (P + 1) taxis
(Z zones) for the manual objectives; no wall clock decides anything.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping

import numpy as np

from modevolve.dispatch.slot_pruning import column_partition
from modevolve.objective_code.canonical import CanonicalObjective

#: Steps with more taxis x passengers than this are solved on the taxis `kept_taxis` keeps
#: (smaller steps exactly as before).
FLEET_LIMIT = 50_000

#: Manual cost components that depend on a taxi only through its start zone and, non-decreasing,
#: its available time (`dispatch.objectives`).
MONOTONE_COMPONENTS = frozenset({"c1", "c2", "c3", "first_job_wait"})


def chains(start: np.ndarray, available: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The taxis ordered by (start zone, available time, index) and each one's rank in its zone."""
    order = np.lexsort((available, start))
    zs = start[order]
    rank = np.arange(order.size) - np.searchsorted(zs, zs, side="left")
    return order, rank


def structural_chains(weights: Mapping[str, float], load_weight: float) -> bool:
    """A manual objective whose costs are sorted along every chain by construction."""
    return (
        load_weight >= 0
        and set(weights) <= MONOTONE_COMPONENTS
        and all(w >= 0 for w in weights.values())
    )


def kept_taxis(
    start: np.ndarray,
    available: np.ndarray,
    n_passengers: int,
    first_marginal: float,
    costs_of: Callable[[np.ndarray], np.ndarray],
) -> tuple[np.ndarray, np.ndarray | None] | None:
    """The taxis (sorted indices) whose problem has the full problem's optimal value, given
    chains along which the costs are sorted (see the module docstring), and their cost rows
    when they were computed (None: not needed); `costs_of(rows)` gives the cost rows of those
    taxis. None when nothing is dropped.

    The costs are computed on as few taxis as the argument allows. Any upper bound on T serves
    (it only keeps more taxis), so T is first bounded on a sample, the first few taxis of each
    chain (`SAMPLE_FACTOR` (P + 1) in all), which also holds the chains' heads; the bound gives
    each zone's count n_z, only those taxis are added, and T is bounded again on everything
    computed (still an upper bound, never above the first one), which can only lower each n_z.
    On small steps (`SAMPLE_MIN_ENTRIES`), or where the sample would not be at most half of the
    first P + 1 of each chain, T is computed exactly on those."""
    nv, npas = start.size, n_passengers
    if npas == 0:
        return None
    order, rank = chains(start, available)
    first = rank <= npas  # the first P + 1 of each chain hold every passenger's P + 1 cheapest
    n_first = int(first.sum())
    if n_first <= npas:
        keep, cost = order[first], None
    else:
        depth = -(-SAMPLE_FACTOR * (npas + 1) // int((rank == 0).sum()))
        sample = rank < depth
        n_sample = int(sample.sum())
        sampled = n_first * npas >= SAMPLE_MIN_ENTRIES and npas < n_sample <= n_first // 2
        known = _Known(nv, order[sample if sampled else first], costs_of)
        n_zone = known.zone_counts(order, rank, npas, first_marginal)
        if sampled and (more := (rank < n_zone) & ~sample).any():
            known.add(order[more], costs_of)
            n_zone = known.zone_counts(order, rank, npas, first_marginal)
        keep = order[rank < n_zone]
        cost = known.rows(keep)
    if keep.size >= nv:
        return None
    by_index = np.argsort(keep)
    return keep[by_index], (None if cost is None else cost[by_index])


#: The sample that first bounds T holds about this many times P + 1 taxis (the first
#: ceil(factor (P + 1) / zones) of each chain).
SAMPLE_FACTOR = 4
#: ... and is taken only where the first P + 1 of each chain have this many taxis x passengers
#: and the sample is at most half of them (below that the second pass costs more than it saves).
SAMPLE_MIN_ENTRIES = 200_000


class _Known:
    """The cost rows computed so far, by taxi index."""

    def __init__(
        self, n_taxis: int, rows: np.ndarray, costs_of: Callable[[np.ndarray], np.ndarray]
    ) -> None:
        self.at = np.full(n_taxis, -1, dtype=np.int64)
        self.at[rows] = np.arange(rows.size)
        self.cost = np.asarray(costs_of(rows))

    def add(self, rows: np.ndarray, costs_of: Callable[[np.ndarray], np.ndarray]) -> None:
        self.at[rows] = self.cost.shape[0] + np.arange(rows.size)
        self.cost = np.concatenate([self.cost, np.asarray(costs_of(rows))])

    def rows(self, taxis: np.ndarray) -> np.ndarray:
        return np.asarray(self.cost[self.at[taxis]])

    def zone_counts(
        self, order: np.ndarray, rank: np.ndarray, npas: int, first_marginal: float
    ) -> np.ndarray:
        """Per position of `order`, its chain's n_z with T bounded on the rows known so far."""
        bound = column_partition(self.cost, npas)[:, npas] + first_marginal
        tol = 1e-9 * max(1.0, float(np.abs(bound).max()))
        heads = self.rows(order[rank == 0])
        n_head = (heads + first_marginal <= bound[None, :] + tol).sum(axis=1)
        return np.asarray(n_head[np.cumsum(rank == 0) - 1])


def checked_chains(canon: CanonicalObjective, start: np.ndarray, available: np.ndarray) -> bool:
    """The canonical linear costs are non-decreasing along every chain (checked, all pairs)."""
    order, rank = chains(start, available)
    lin = canon.linear[order]
    later = rank[1:] > 0  # consecutive taxis of one zone
    return bool((lin[1:][later] >= lin[:-1][later]).all())


def uniform_first_marginal(canon: CanonicalObjective) -> float | None:
    """m(1) when the load part is the same convex function for every taxi (w * load^2, w >= 0,
    or none), else None; only separable objectives qualify."""
    if not canon.is_separable:
        return None
    if not canon.loads:
        return 0.0
    w = canon.is_uniform_square
    return w if w is not None and w >= 0 else None
