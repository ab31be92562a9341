"""The paper's second-level MILP (eq:2nd) for one taxi, built directly on highspy.

Nodes are the source S, the pickups P_p, the drop-offs D_p and the sink E. With no pooling the arc
P_p -> D_p is always used, so eq:2nd_f/eq:2nd_g become AR_{D_p} = DP_{P_p} + TR[O_p, D_p]; the
binaries are x_{S,P_q}, x_{D_p,P_q} (p != q) and x_{D_p,E}. Beyond the paper, MTZ position
variables forbid subtours, which eq:2nd_i/eq:2nd_j alone do not when travel times can be 0.

Big-M: every time of a no-idle schedule lies in [t0, H], H = max(t0, max T) + sum_p (TR[O_p, D_p]
+ max_i TR[i, O_p]); times are bounded to that range (an optimal schedule stays feasible) and
M = H - t0 + max TR makes eq:2nd_i/eq:2nd_j inactive whenever the arc is unused.
"""

from __future__ import annotations

from collections.abc import Sequence

import highspy
import numpy as np

from modevolve.errors import SolverError

__all__ = ["solve_sequencing_milp"]


def solve_sequencing_milp(
    t0: int,
    requests: Sequence[int],
    serve: Sequence[int],
    trans: Sequence[Sequence[int]],
    *,
    time_limit: float = 60.0,
) -> list[int]:
    """Optimal order of eq:2nd. `serve[p]` = TR[O_p, D_p]; `trans[i][q]` = TR[D_i, O_q] and
    `trans[n][q]` = TR[S, O_q]. Raises SolverError unless HiGHS proves optimality."""
    n = len(requests)
    if n == 0:
        return []
    r = [int(v) for v in requests]
    horizon = max(t0, *r) + sum(
        int(serve[p]) + max(int(trans[i][p]) for i in range(n + 1)) for p in range(n)
    )
    big_m = float(horizon - t0 + max(max(int(v) for v in row) for row in trans))
    inf = highspy.kHighsInf

    lb: list[float] = []
    ub: list[float] = []
    cost: list[float] = []
    integer: list[int] = []

    def var(lo: float, hi: float, c: float = 0.0, is_int: bool = False) -> int:
        lb.append(lo)
        ub.append(hi)
        cost.append(c)
        integer.append(1 if is_int else 0)
        return len(lb) - 1

    x_s = [var(0, 1, is_int=True) for _ in range(n)]
    x_e = [var(0, 1, is_int=True) for _ in range(n)]
    x = {(p, q): var(0, 1, is_int=True) for p in range(n) for q in range(n) if p != q}
    ar_p = [var(t0, horizon) for _ in range(n)]
    dp_p = [var(max(t0, r[q]), horizon, 1.0) for q in range(n)]  # eq:2nd_0, eq:2nd_l
    ar_d = [var(t0, horizon) for _ in range(n)]
    dp_d = [var(t0, horizon) for _ in range(n)]
    pos = [var(1, n) for _ in range(n)]

    rows: list[tuple[float, float, list[int], list[float]]] = []

    def row(lo: float, hi: float, terms: dict[int, float]) -> None:
        rows.append((lo, hi, list(terms), list(terms.values())))

    row(1, 1, dict.fromkeys(x_s, 1.0))  # eq:2nd_a
    row(1, 1, dict.fromkeys(x_e, 1.0))  # eq:2nd_c
    for q in range(n):  # eq:2nd_e: one arc into each pickup (its arc out is P_q -> D_q)
        row(1, 1, {x_s[q]: 1.0, **{x[p, q]: 1.0 for p in range(n) if p != q}})
    for p in range(n):  # eq:2nd_d: one arc out of each drop-off (its arc in is P_p -> D_p)
        row(1, 1, {x_e[p]: 1.0, **{x[p, q]: 1.0 for q in range(n) if q != p}})
    for p in range(n):
        row(serve[p], serve[p], {ar_d[p]: 1.0, dp_p[p]: -1.0})  # eq:2nd_f, eq:2nd_g
        row(0, inf, {dp_d[p]: 1.0, ar_d[p]: -1.0})  # eq:2nd_h
        row(0, inf, {dp_p[p]: 1.0, ar_p[p]: -1.0})  # eq:2nd_k
    for q in range(n):  # eq:2nd_i, eq:2nd_j from S (DP_S = AR_S = t0, eq:2nd_b)
        tr = int(trans[n][q])
        row(-inf, t0 + tr + big_m, {ar_p[q]: 1.0, x_s[q]: big_m})
        row(t0 + tr - big_m, inf, {ar_p[q]: 1.0, x_s[q]: -big_m})
    for (p, q), xv in x.items():  # eq:2nd_i, eq:2nd_j between passengers, and MTZ
        tr = int(trans[p][q])
        row(-inf, tr + big_m, {ar_p[q]: 1.0, dp_d[p]: -1.0, xv: big_m})
        row(tr - big_m, inf, {ar_p[q]: 1.0, dp_d[p]: -1.0, xv: -big_m})
        row(1 - n, inf, {pos[q]: 1.0, pos[p]: -1.0, xv: -float(n)})

    h = highspy.Highs()
    h.setOptionValue("output_flag", False)
    h.setOptionValue("threads", 1)
    h.setOptionValue("time_limit", float(time_limit))
    h.setOptionValue("mip_rel_gap", 0.0)
    h.setOptionValue("mip_abs_gap", 0.5)  # waits are integers
    nv = len(lb)
    h.addVars(nv, np.array(lb, dtype=float), np.array(ub, dtype=float))
    h.changeColsCost(nv, np.arange(nv, dtype=np.int32), np.array(cost, dtype=float))
    h.changeColsIntegrality(nv, np.arange(nv, dtype=np.int32), np.array(integer, dtype=np.uint8))
    starts: list[int] = []
    index: list[int] = []
    value: list[float] = []
    for _, _, idx, val in rows:
        starts.append(len(index))
        index.extend(idx)
        value.extend(val)
    h.addRows(
        len(rows),
        np.array([rw[0] for rw in rows], dtype=float),
        np.array([rw[1] for rw in rows], dtype=float),
        len(index),
        np.array(starts, dtype=np.int32),
        np.array(index, dtype=np.int32),
        np.array(value, dtype=float),
    )
    h.run()
    status = h.getModelStatus()
    if status != highspy.HighsModelStatus.kOptimal:
        raise SolverError(
            f"HiGHS did not prove the sequencing MILP optimal: {h.modelStatusToString(status)}"
        )
    sol = np.asarray(h.getSolution().col_value)
    nxt = {p: q for (p, q), xv in x.items() if sol[xv] > 0.5}
    order = [int(np.argmax(sol[x_s]))]
    while len(order) < n:
        order.append(nxt[order[-1]])
    return order
