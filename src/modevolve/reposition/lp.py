"""The rebalancing transportation problem, solved exactly by HiGHS (`scipy.optimize.linprog`).

Zones with a surplus of movable idle taxis (`surplus`) send them to zones short of their target
(`deficit`) at minimum empty travel time; a deficit left uncovered costs `UNMET_COST_S` per taxi,
more than any move, so every deficit is covered while surplus lasts. The constraint matrix is a
transportation matrix with identity (slack) columns, totally unimodular: with whole supplies and
demands the simplex vertex HiGHS returns is whole (checked, not assumed).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from scipy.optimize import linprog

from modevolve.errors import PlanError

#: How far a solution value may be from a whole number (the LP is integral; this is rounding).
INTEGRAL_TOL = 1e-6


@dataclass(frozen=True, slots=True)
class Transport:
    """An optimal plan: `flows[i, j]` taxis from zone index i to j, its empty travel `cost_s`
    and the deficit it leaves uncovered (`unmet`)."""

    flows: np.ndarray
    cost_s: int
    unmet: int


def unmet_cost(tt: np.ndarray) -> float:
    """The price of an uncovered deficit: above every single move's travel time."""
    return float(tt.max()) + 1.0


def rebalance(
    surplus: np.ndarray,
    deficit: np.ndarray,
    tt: np.ndarray,
    cost_of: Callable[[int, int], float] | None = None,
    unmet: float | None = None,
) -> Transport:
    """Solve min sum c[i, j] x[i, j] + unmet * sum u[j] subject to sum_j x[i, j] <=
    surplus[i], sum_i x[i, j] + u[j] = deficit[j], x, u >= 0 (whole `surplus`, `deficit`).

    c is `tt` unless `cost_of(i, j)` (zone indices) gives the cost of a move (a repositioning
    objective: only the coefficients change, so the problem stays a transportation problem);
    `unmet` defaults to `unmet_cost(tt)`. `cost_s` is always the moves' travel time."""
    n = len(surplus)
    src = [i for i in range(n) if surplus[i] > 0]
    dst = [j for j in range(n) if deficit[j] > 0]
    flows = np.zeros((n, n), dtype=np.int64)
    if not src or not dst:
        return Transport(flows, 0, int(sum(deficit[j] for j in dst)))
    pairs = [(i, j) for i in src for j in dst]
    nx, nd = len(pairs), len(dst)
    price = (lambda i, j: float(tt[i, j])) if cost_of is None else cost_of
    short = unmet_cost(tt) if unmet is None else unmet
    cost = np.concatenate([[price(i, j) for i, j in pairs], np.full(nd, short)])
    a_ub = np.zeros((len(src), nx + nd))
    a_eq = np.zeros((nd, nx + nd))
    for col, (i, j) in enumerate(pairs):
        a_ub[src.index(i), col] = 1.0
        a_eq[dst.index(j), col] = 1.0
    a_eq[:, nx:] = np.eye(nd)
    res = linprog(
        cost,
        A_ub=a_ub,
        b_ub=np.array([float(surplus[i]) for i in src]),
        A_eq=a_eq,
        b_eq=np.array([float(deficit[j]) for j in dst]),
        bounds=(0, None),
        method="highs-ds",
    )
    if res.status != 0:
        raise PlanError(f"rebalancing LP: HiGHS status {res.status} ({res.message})")
    x = np.asarray(res.x)
    whole = np.rint(x)
    if np.abs(x - whole).max() > INTEGRAL_TOL:
        raise PlanError("rebalancing LP: HiGHS returned a fractional vertex")
    for col, (i, j) in enumerate(pairs):
        flows[i, j] = int(whole[col])
    moved = int(sum(int(tt[i, j]) * int(flows[i, j]) for i, j in pairs))
    return Transport(flows, moved, int(whole[nx:].sum()))
