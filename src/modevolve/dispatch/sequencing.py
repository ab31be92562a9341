"""Second-level sequencing (eq:2nd): order one taxi's assigned passengers to minimise total wait.

The taxi starts at zone `start`, free at `t0`, and serves its passengers one at a time (pickup then
drop-off, no pooling). For an order (o_1, ..., o_n), exactly as the simulator executes a queue:

    a_1 = t0 + TR[S, O_1],  dep_k = max(a_k, T_k)                (eq:2nd_b, eq:2nd_k, eq:2nd_l)
    drop_k = dep_k + TR[O_k, D_k]                                (eq:2nd_f, eq:2nd_g)
    a_{k+1} = drop_k + TR[D_k, O_{k+1}]                          (eq:2nd_i, eq:2nd_j)
    J_2nd = sum_k (dep_k - T_k)                                  (eq:2nd_0)

Ties between orders of equal total wait go to the lexicographically smallest order (indices into
the input lists), so every solver here that is exact returns the same order.

`sequence_exact` is a dynamic program over (served set, last passenger) states keeping Pareto labels
(accumulated wait, time free) with a Lipschitz dominance rule and lower-bound pruning;
`sequence_local_search` is a deterministic best-improvement search (relocate / or-opt, swap, 2-opt)
whose every neighbour is re-evaluated from the start of the route; `sequence` picks between them.
`sequence_milp` solves the paper's MILP itself (`modevolve.dispatch.sequencing_milp`).
"""

from __future__ import annotations

import itertools
import os
from collections.abc import Sequence
from dataclasses import dataclass
from functools import lru_cache

import numpy as np

__all__ = [
    "DEFAULT_EXACT_LIMIT",
    "ENUMERATION_LIMIT",
    "LOCAL_SEARCH_LIMIT",
    "IntVec",
    "Matrix",
    "SequenceJob",
    "SequenceResult",
    "estimate_work",
    "evaluate_order",
    "sequence",
    "sequence_brute_force",
    "sequence_exact",
    "sequence_local_search",
    "sequence_many",
    "sequence_milp",
    "sequence_same_size",
]

DEFAULT_EXACT_LIMIT = 12
"""Largest n solved exactly by `sequence`. Measured on the NYC matrix (benchmarks/
bench_sequencing.py, CPU time): n=12 median ~15 ms, max ~55 ms; n=13-15 medians 25-65 ms but
tails of 0.15-0.4 s, n>=16 tails of seconds; above 12 local search is within ~0.2% on average."""

LOCAL_SEARCH_LIMIT = 40
"""Largest n that `sequence` improves by local search; above it the construction alone (cheapest
insertion or request order, O(n^2) array passes). The full neighbourhood has O(n^2) moves of n
entries each, evaluated per round: at n = 130 a round is ~0.1 s and 80 MB and a descent hundreds
of rounds, so a degenerate objective that queues a whole step's passengers on one taxi would stall
the simulation (seen: an offline individual on a day window). Only such objectives go above 40."""

ENUMERATION_LIMIT = 6
"""Largest n that `sequence_same_size` solves for many taxis at once by enumerating all n!
orders in array passes (720 orders of 6 per taxi); larger jobs go through `sequence`."""

IntVec = Sequence[int] | np.ndarray
"""Per-passenger integers: zone indices or request times (s)."""
Matrix = np.ndarray | Sequence[Sequence[int]]
"""Travel times TR (s), zone index x zone index, non-negative; need not be symmetric or metric."""

_DFS_LIMIT = 6  # exact: depth-first branch and bound up to here, label DP above (measured)
_BRUTE_FORCE_LIMIT = 10
_POOL_MIN_WORK_S = 0.3  # estimated serial seconds below which `sequence_many` stays in-process
_BIG = np.int64(1) << 40


@dataclass(frozen=True)
class SequenceResult:
    """A served order with its planned times (seconds), all per position in `order`."""

    order: tuple[int, ...]
    pickup_arrival: tuple[int, ...]
    pickup: tuple[int, ...]
    dropoff: tuple[int, ...]
    total_wait: int
    method: str

    @property
    def finish(self) -> int | None:
        """Time of the last drop-off (None for an empty order)."""
        return self.dropoff[-1] if self.dropoff else None


@dataclass(frozen=True)
class SequenceJob:
    """One taxi's level-2 instance: start zone index, free time and its passengers."""

    start: int
    t0: int
    origins: tuple[int, ...]
    dests: tuple[int, ...]
    requests: tuple[int, ...]

    def __post_init__(self) -> None:
        for name in ("origins", "dests", "requests"):
            object.__setattr__(self, name, tuple(int(v) for v in getattr(self, name)))


class _Inst:
    """An instance reduced to passenger space: trans[i, j] = TR[D_i, O_j], row n = TR[S, O_j]."""

    __slots__ = ("n", "r", "r_l", "serve", "serve_l", "t0", "trans", "trans_l")

    def __init__(
        self, start: int, t0: int, origins: IntVec, dests: IntVec, requests: IntVec, tt: Matrix
    ) -> None:
        tt = np.asarray(tt)
        if tt.ndim != 2 or tt.shape[0] != tt.shape[1]:
            raise ValueError(f"travel-time matrix must be square, got shape {tt.shape}")
        o = np.asarray(origins, dtype=np.int64).reshape(-1)
        d = np.asarray(dests, dtype=np.int64).reshape(-1)
        r = np.asarray(requests, dtype=np.int64).reshape(-1)
        n = len(o)
        if len(d) != n or len(r) != n:
            raise ValueError(f"origins/dests/requests lengths differ: {n}, {len(d)}, {len(r)}")
        zones = tt.shape[0]
        for label, z in (("start", np.array([start])), ("origin", o), ("destination", d)):
            if z.size and (z.min() < 0 or z.max() >= zones):
                raise ValueError(f"{label} zone index out of range 0..{zones - 1}: {z.tolist()}")
        tt = tt.astype(np.int64, copy=False)
        trans = np.empty((n + 1, n), dtype=np.int64)
        trans[:n] = tt[d[:, None], o[None, :]]
        trans[n] = tt[int(start), o]
        serve = tt[o, d]
        if (trans < 0).any() or (serve < 0).any():
            raise ValueError("travel times must be non-negative")
        self.n, self.t0, self.r, self.serve, self.trans = n, int(t0), r, serve, trans
        self.r_l, self.serve_l, self.trans_l = r.tolist(), serve.tolist(), trans.tolist()


def _result(inst: _Inst, order: Sequence[int], method: str) -> SequenceResult:
    """Schedule `order` from the start (eq:2nd_b..eq:2nd_l) and total its waits (eq:2nd_0)."""
    r, serve, trans = inst.r_l, inst.serve_l, inst.trans_l
    t, prev, wait = inst.t0, inst.n, 0
    arr, pick, drop = [], [], []
    for j in order:
        a = t + trans[prev][j]
        dep = a if a > r[j] else r[j]
        wait += dep - r[j]
        t = dep + serve[j]
        arr.append(a)
        pick.append(dep)
        drop.append(t)
        prev = j
    return SequenceResult(
        tuple(int(j) for j in order), tuple(arr), tuple(pick), tuple(drop), wait, method
    )


def _wait(inst: _Inst, order: Sequence[int]) -> int:
    r, serve, trans = inst.r_l, inst.serve_l, inst.trans_l
    t, prev, wait = inst.t0, inst.n, 0
    for j in order:
        dep = max(t + trans[prev][j], r[j])
        wait += dep - r[j]
        t = dep + serve[j]
        prev = j
    return wait


def _wait_batch(inst: _Inst, orders: np.ndarray) -> np.ndarray:
    """Total wait (eq:2nd_0) of every row of `orders`, each evaluated from the start."""
    t = np.full(len(orders), inst.t0, dtype=np.int64)
    wait = np.zeros(len(orders), dtype=np.int64)
    prev = np.full(len(orders), inst.n, dtype=np.int64)
    for k in range(orders.shape[1]):
        j = orders[:, k]
        rj = inst.r[j]
        dep = np.maximum(t + inst.trans[prev, j], rj)
        wait += dep - rj
        t = dep + inst.serve[j]
        prev = j
    return wait


def _best_row(waits: np.ndarray, orders: np.ndarray) -> int:
    """Row with the smallest (wait, order) in lexicographic order."""
    ties = np.flatnonzero(waits == waits.min())
    if len(ties) == 1:
        return int(ties[0])
    keys = orders[ties]
    return int(ties[np.lexsort(keys.T[::-1])[0]])


def _check_order(n: int, order: Sequence[int]) -> list[int]:
    out = [int(j) for j in order]
    if sorted(out) != list(range(n)):
        raise ValueError(f"order {out} is not a permutation of 0..{n - 1}")
    return out


def evaluate_order(
    start: int,
    t0: int,
    origins: IntVec,
    dests: IntVec,
    requests: IntVec,
    tt: Matrix,
    order: Sequence[int],
    *,
    method: str = "evaluated",
) -> SequenceResult:
    """Planned arrival, pickup and drop-off times of `order` and its total wait (eq:2nd_0)."""
    inst = _Inst(start, t0, origins, dests, requests, tt)
    return _result(inst, _check_order(inst.n, order), method)


# ---------------------------------------------------------------------------------------------
# exact
# ---------------------------------------------------------------------------------------------


def _reach(inst: _Inst) -> np.ndarray:
    """reach[i, q]: lower bound on the time from dropping i (row n: from the start) to reaching O_q,
    over any route through other passengers (no triangle inequality is assumed for TR)."""
    n, trans, serve = inst.n, inst.trans, inst.serve
    fin = trans[:n] + serve[None, :]  # drop i -> drop q when q is served next
    for k in range(n):  # Floyd-Warshall closure over drop-to-drop times
        fin = np.minimum(fin, fin[:, k : k + 1] + fin[k : k + 1, :])
    via = np.concatenate([fin, trans[n : n + 1] + serve[None, :]], axis=0)
    via = np.minimum(via, np.min(via[:, :, None] + fin[None, :, :], axis=1))  # start -> ... -> q
    reach: np.ndarray = np.minimum(trans, np.min(via[:, :, None] + trans[None, :n, :], axis=1))
    return reach


def _lower_bound(
    reach: np.ndarray,
    legs: np.ndarray,
    r: np.ndarray,
    free: np.ndarray,
    last: np.ndarray,
    t: np.ndarray,
) -> np.ndarray:
    """Lower bound on the waits still to come for labels (unserved bit matrix `free`, last
    passenger, time free): the larger of (1) each unserved passenger reached directly and (2) a
    serial bound, sum_q a_q - T_q with a_(k+1) >= a_(k) + leg, smallest legs first (columns of
    `free` and `legs` are sorted by leg, legs[q] = TR[O_q, D_q] + min_p TR[D_q, O_p])."""
    m = free.sum(axis=1)
    rl = reach[last]
    late = np.maximum(t[:, None] + rl - r[None, :], 0)
    lb1 = (late * free).sum(axis=1)
    first = np.where(free, rl, _BIG).min(axis=1)
    first = np.where(m > 0, first, 0)
    pos = np.cumsum(free, axis=1)  # 1-based position among the unserved, in leg order
    serial = (free * (m[:, None] - pos) * legs[None, :]).sum(axis=1)
    lb2 = m * (t + first) + serial - (free * r[None, :]).sum(axis=1)
    bound: np.ndarray = np.maximum(lb1, lb2)
    return bound


def _group_excl_cummin(vals: np.ndarray, gid: np.ndarray) -> np.ndarray:
    """Minimum of `vals` over the strictly earlier rows of the same (sorted, non-decreasing) gid."""
    shifted = vals - gid * _BIG
    cm = np.minimum.accumulate(shifted) + gid * _BIG
    out: np.ndarray = np.empty_like(cm)
    out[0] = _BIG
    out[1:] = np.where(gid[1:] == gid[:-1], cm[:-1], _BIG)
    return out


def _pareto_keep(
    key: np.ndarray, w: np.ndarray, t: np.ndarray, code: np.ndarray, m: int
) -> tuple[np.ndarray, np.ndarray]:
    """Permutation sorting the labels and a mask of the non-dominated ones in that order.

    With m passengers left, a label's future waits grow by at most m * delta when it is delta
    seconds later (max is 1-Lipschitz), so (w1, t1) dominates (w2, t2) in the same state when
    w1 + m * max(t1 - t2, 0) < w2, or equality and a lexicographically smaller prefix (code).
    """
    rank_w = np.empty(len(w), dtype=np.int64)
    rank_w[np.lexsort((code, w))] = np.arange(len(w))
    rank_u = np.empty(len(w), dtype=np.int64)
    rank_u[np.lexsort((code, w + m * t))] = np.arange(len(w))
    perm = np.lexsort((code, w, t, key))
    ks = key[perm]
    gid = np.concatenate(([0], np.cumsum(ks[1:] != ks[:-1])))
    rw, ru = rank_w[perm], rank_u[perm]
    dominated = _group_excl_cummin(rw, gid) < rw  # by an earlier-or-equal-time label
    rgid = gid[-1] - gid[::-1]
    dominated |= (_group_excl_cummin(ru[::-1], rgid) < ru[::-1])[::-1]  # by a later label
    return perm, ~dominated


def _exact_dp(inst: _Inst, ub: int) -> list[int]:
    """Label-setting DP over (served set, last) with Pareto labels (wait, time); labels whose
    wait plus lower bound exceeds `ub` (the wait of a known order) are dropped."""
    n = inst.n
    r, serve, trans = inst.r, inst.serve, inst.trans
    reach = _reach(inst)
    off = serve[:, None] + trans[:n]  # pickup q -> next pickup p, at least
    np.fill_diagonal(off, _BIG)
    legs = off.min(axis=1) if n > 1 else np.zeros(n, dtype=np.int64)
    by_leg = np.argsort(legs, kind="stable")
    legs, r_leg, reach_leg = legs[by_leg], inst.r[by_leg], reach[:, by_leg]
    bits = np.int64(1) << np.arange(n, dtype=np.int64)
    last = np.arange(n, dtype=np.int64)
    dep = np.maximum(inst.t0 + trans[n], r)
    w, t = dep - r, dep + serve
    mask, code, parent = bits.copy(), last.copy(), np.full(n, -1, dtype=np.int64)
    history = [(last, parent)]
    for size in range(2, n + 1):
        cand_i, cand_j = np.nonzero((mask[:, None] & bits[None, :]) == 0)
        j = cand_j.astype(np.int64)
        dep = np.maximum(t[cand_i] + trans[last[cand_i], j], r[j])
        nw = w[cand_i] + dep - r[j]
        nt = dep + serve[j]
        nmask = mask[cand_i] | bits[j]
        ncode = code[cand_i] * n + j
        if size < n:
            perm, nd = _pareto_keep(nmask * n + j, nw, nt, ncode, n - size)
            sel = perm[nd]
            free = (nmask[sel, None] & bits[None, by_leg]) == 0
            lb = _lower_bound(reach_leg, legs, r_leg, free, j[sel], nt[sel])
            sel = sel[nw[sel] + lb <= ub]
        else:
            sel = np.lexsort((ncode, nw))[:1]
        last, parent, w, t, mask = j[sel], cand_i[sel], nw[sel], nt[sel], nmask[sel]
        code = np.empty(len(sel), dtype=np.int64)  # dense prefix rank keeps codes small
        code[np.argsort(ncode[sel], kind="stable")] = np.arange(len(sel))
        history.append((last, parent))
    order, idx = [], 0
    for last_k, parent_k in reversed(history):
        order.append(int(last_k[idx]))
        idx = int(parent_k[idx])
    return order[::-1]


def _exact_dfs(inst: _Inst, ub_order: list[int]) -> list[int]:
    """Depth-first branch and bound in index order from the incumbent `ub_order`: a node is cut
    when its wait plus lower bound exceeds the incumbent; equal waits go to the smaller order."""
    n, r, serve, trans = inst.n, inst.r_l, inst.serve_l, inst.trans_l
    reach = _reach(inst).tolist()
    best_w, best = _wait(inst, ub_order), list(ub_order)
    path: list[int] = []
    left = set(range(n))

    def rec(prev: int, t: int, w: int) -> None:
        nonlocal best_w, best
        if not left:
            if w < best_w or (w == best_w and path < best):
                best_w, best = w, list(path)
            return
        row = reach[prev]
        lb = 0
        for q in left:
            late = t + row[q] - r[q]
            if late > 0:
                lb += late
        if w + lb > best_w:
            return
        tr = trans[prev]
        for j in sorted(left):
            dep = max(t + tr[j], r[j])
            nw = w + dep - r[j]
            if nw > best_w:
                continue
            left.remove(j)
            path.append(j)
            rec(j, dep + serve[j], nw)
            path.pop()
            left.add(j)

    rec(n, inst.t0, 0)
    return best


def _solve_exact(inst: _Inst, algorithm: str = "auto") -> list[int]:
    n = inst.n
    if algorithm not in ("auto", "dp", "bnb"):
        raise ValueError(f"unknown exact algorithm {algorithm!r}: use 'auto', 'dp' or 'bnb'")
    if n == 0:
        return []
    if n <= 2 and algorithm == "auto":
        orders = [list(p) for p in itertools.permutations(range(n))]
        return min(orders, key=lambda o: (_wait(inst, o), o))
    if algorithm == "bnb" or (algorithm == "auto" and n <= _DFS_LIMIT):
        return _exact_dfs(inst, _construct(inst))
    ub_order = _local_search(inst, 5 if n >= 10 else 2, 1000)
    return _exact_dp(inst, _wait(inst, ub_order))


def sequence_exact(
    start: int,
    t0: int,
    origins: IntVec,
    dests: IntVec,
    requests: IntVec,
    tt: Matrix,
    *,
    algorithm: str = "auto",
) -> SequenceResult:
    """Optimal order for eq:2nd (minimum total wait, eq:2nd_0; ties to the smallest order).

    `algorithm`: "bnb" (depth-first branch and bound), "dp" (Pareto-label DP seeded with a
    local-search bound) or "auto" (enumeration for n <= 2, bnb for n <= 6, dp above). The DP
    takes ~15 ms (max ~55 ms) at n = 12 and ~65 ms (max ~0.4 s) at n = 15 on the NYC matrix.
    """
    inst = _Inst(start, t0, origins, dests, requests, tt)
    return _result(inst, _solve_exact(inst, algorithm), "exact")


def sequence_brute_force(
    start: int, t0: int, origins: IntVec, dests: IntVec, requests: IntVec, tt: Matrix
) -> SequenceResult:
    """Optimal order for eq:2nd by enumerating all n! orders (n <= 10; for testing)."""
    inst = _Inst(start, t0, origins, dests, requests, tt)
    if inst.n > _BRUTE_FORCE_LIMIT:
        raise ValueError(f"brute force is limited to n <= {_BRUTE_FORCE_LIMIT}, got {inst.n}")
    best_w: int | None = None
    best: tuple[int, ...] = ()
    for perm in itertools.permutations(range(inst.n)):  # lexicographic: keep the first optimum
        w = _wait(inst, perm)
        if best_w is None or w < best_w:
            best_w, best = w, perm
    return _result(inst, best, "brute-force")


@lru_cache(maxsize=ENUMERATION_LIMIT + 1)
def _orders(n: int) -> np.ndarray:
    """All orders of n passengers, lexicographic, as rows (read-only)."""
    out = np.array(list(itertools.permutations(range(n))), dtype=np.intp).reshape(-1, n)
    out.flags.writeable = False
    return out


_ENUMERATION_CHUNK = 1 << 16  # (taxi, order) pairs per array pass: at n = 6, 3 MB per array


def sequence_same_size(
    start: np.ndarray,
    t0: np.ndarray,
    origins: np.ndarray,
    dests: np.ndarray,
    requests: np.ndarray,
    tt: np.ndarray,
) -> tuple[np.ndarray, np.ndarray]:
    """Optimal orders of J taxis' jobs of n <= `ENUMERATION_LIMIT` passengers each, at once:
    every order of each job is scheduled as `evaluate_order` does (eq:2nd_b..eq:2nd_l) in array
    passes over (taxi, order), and the first of least total wait (eq:2nd_0) in lexicographic
    order is kept, which is the order `sequence` returns. `start`, `t0`: (J,); `origins`,
    `dests`, `requests`: (J, n); `tt` non-negative. Returns (orders (J, n), total waits (J,))."""
    jobs, n = origins.shape
    if n > ENUMERATION_LIMIT:
        raise ValueError(f"enumeration is limited to n <= {ENUMERATION_LIMIT}, got {n}")
    if tt.size and tt.min() < 0:
        raise ValueError("travel times must be non-negative")
    if n == 1:  # one order: its wait max(t0 + TR[start][origin] - request, 0)
        late = t0 + tt[start, origins[:, 0]] - requests[:, 0]
        return np.zeros((jobs, 1), dtype=np.intp), np.maximum(late, 0).astype(np.int64)
    perms = _orders(n)
    best_order = np.empty((jobs, n), dtype=np.intp)
    best_wait = np.empty(jobs, dtype=np.int64)
    step = max(1, _ENUMERATION_CHUNK // len(perms))
    for lo in range(0, jobs, step):
        hi = min(jobs, lo + step)
        o, d, r = (a[lo:hi][:, perms] for a in (origins, dests, requests))  # (J', n!, n)
        t = t0[lo:hi, None].astype(np.int64)  # broadcast over the orders
        prev = start[lo:hi, None]
        wait = np.zeros((hi - lo, len(perms)), dtype=np.int64)
        for k in range(n):
            dep = np.maximum(t + tt[prev, o[:, :, k]], r[:, :, k])
            wait += dep - r[:, :, k]
            t = dep + tt[o[:, :, k], d[:, :, k]]
            prev = d[:, :, k]
        pick = wait.argmin(axis=1)  # the first least wait: the lexicographically smallest order
        best_order[lo:hi] = perms[pick]
        best_wait[lo:hi] = wait[np.arange(hi - lo), pick]
    return best_order, best_wait


# ---------------------------------------------------------------------------------------------
# construction and local search
# ---------------------------------------------------------------------------------------------


def _construct(inst: _Inst) -> list[int]:
    """Best of: sorted by request time, and cheapest insertion (exact wait) in request order."""
    n = inst.n
    by_request = sorted(range(n), key=lambda j: (inst.r_l[j], j))
    if n <= _DFS_LIMIT:  # small: plain Python is cheaper than numpy set-up
        cur: list[int] = []
        for j in by_request:
            cands = [[*cur[:pos], j, *cur[pos:]] for pos in range(len(cur) + 1)]
            cur = min(cands, key=lambda o: (_wait(inst, o), o))
        inserted = cur
    else:
        arr = np.empty((1, 0), dtype=np.int64)
        for j in by_request:
            k = arr.shape[1]
            cands_a = np.empty((k + 1, k + 1), dtype=np.int64)
            for pos in range(k + 1):
                cands_a[pos, :pos] = arr[0, :pos]
                cands_a[pos, pos] = j
                cands_a[pos, pos + 1 :] = arr[0, pos:]
            arr = cands_a[_best_row(_wait_batch(inst, cands_a), cands_a)][None, :]
        inserted = arr[0].tolist()
    return min([by_request, inserted], key=lambda o: (_wait(inst, o), o))


@lru_cache(maxsize=64)
def _neighbourhood(n: int) -> np.ndarray:
    """Position maps of all relocate/or-opt (segments of 1-3), swap and 2-opt moves of n items."""
    base = list(range(n))
    moves: set[tuple[int, ...]] = set()
    for i in range(n):
        for j in range(i + 1, n):
            sw = base.copy()
            sw[i], sw[j] = sw[j], sw[i]
            moves.add(tuple(sw))
            moves.add(tuple(base[:i] + base[i : j + 1][::-1] + base[j + 1 :]))
    for length in (1, 2, 3):
        for i in range(n - length + 1):
            seg, rest = base[i : i + length], base[:i] + base[i + length :]
            for pos in range(len(rest) + 1):
                if pos != i:
                    moves.add(tuple(rest[:pos] + seg + rest[pos:]))
    moves.discard(tuple(base))
    return np.array(sorted(moves), dtype=np.int64).reshape(-1, n)


def _improve(inst: _Inst, order: list[int], max_rounds: int) -> list[int]:
    """Best-improvement descent; every neighbour is scheduled from the taxi's start (no carried
    position between evaluations); the best (wait, order) neighbour is taken while it improves."""
    if inst.n < 2:
        return order
    moves = _neighbourhood(inst.n)
    cur = np.array(order, dtype=np.int64)
    cur_w = _wait(inst, order)
    for _ in range(max_rounds):
        cands = cur[moves]
        waits = _wait_batch(inst, cands)
        best = _best_row(waits, cands)
        if waits[best] >= cur_w:
            break
        cur, cur_w = cands[best], int(waits[best])
    return [int(j) for j in cur]


def _local_search(
    inst: _Inst, starts: int, max_rounds: int, initial: list[int] | None = None
) -> list[int]:
    """Descent from each start: `initial` alone if given, else the construction, request order,
    reversed request order, then fixed-seed random orders (`starts` in all); best (wait, order)."""
    n = inst.n
    if initial is not None:
        firsts = [initial]
    else:
        by_request = sorted(range(n), key=lambda j: (inst.r_l[j], j))
        firsts = [_construct(inst), by_request, by_request[::-1]][: max(starts, 1)]
        rng = np.random.default_rng(0)
        firsts += [rng.permutation(n).tolist() for _ in range(starts - len(firsts))]
    outs = [_improve(inst, first, max_rounds) for first in firsts]
    return min(outs, key=lambda o: (_wait(inst, o), o))


def sequence_local_search(
    start: int,
    t0: int,
    origins: IntVec,
    dests: IntVec,
    requests: IntVec,
    tt: Matrix,
    *,
    max_rounds: int = 1000,
    starts: int = 5,
    initial: Sequence[int] | None = None,
) -> SequenceResult:
    """Heuristic order for eq:2nd: best-improvement relocate / or-opt / swap / 2-opt descents,
    every move evaluated exactly with eq:2nd_0, from `starts` deterministic starting orders (or
    from `initial` only); never worse than any order it starts from."""
    inst = _Inst(start, t0, origins, dests, requests, tt)
    first = None if initial is None else _check_order(inst.n, initial)
    return _result(inst, _local_search(inst, starts, max_rounds, first), "local-search")


def sequence(
    start: int,
    t0: int,
    origins: IntVec,
    dests: IntVec,
    requests: IntVec,
    tt: Matrix,
    *,
    exact_limit: int = DEFAULT_EXACT_LIMIT,
) -> SequenceResult:
    """Exact sequencing for n <= exact_limit, local search up to `LOCAL_SEARCH_LIMIT`, the
    construction above."""
    if len(origins) == 1 and exact_limit >= 1:
        one = _single(start, t0, origins[0], dests[0], requests[0], tt)
        if one is not None:
            return one
    inst = _Inst(start, t0, origins, dests, requests, tt)
    if inst.n <= exact_limit:
        return _result(inst, _solve_exact(inst), "exact")
    if inst.n > LOCAL_SEARCH_LIMIT:
        return _result(inst, _construct(inst), "construction")
    return _result(inst, _local_search(inst, 5, 1000), "local-search")


def _single(start: int, t0: int, o: int, d: int, r: int, tt: Matrix) -> SequenceResult | None:
    """One passenger, its only order, without building an `_Inst` (most of a city day's jobs);
    None where `_Inst` would refuse the data (it then says why)."""
    if not isinstance(tt, np.ndarray) or tt.ndim != 2 or tt.shape[0] != tt.shape[1]:
        return None
    n = tt.shape[0]
    start, o, d, r = int(start), int(o), int(d), int(r)
    if not (0 <= start < n and 0 <= o < n and 0 <= d < n):
        return None
    reach, serve, back = int(tt[start, o]), int(tt[o, d]), int(tt[d, o])
    if reach < 0 or serve < 0 or back < 0:
        return None
    a = int(t0) + reach
    dep = a if a > r else r
    return SequenceResult((0,), (a,), (dep,), (dep + serve,), dep - r, "exact")


def sequence_milp(
    start: int,
    t0: int,
    origins: IntVec,
    dests: IntVec,
    requests: IntVec,
    tt: Matrix,
    *,
    time_limit: float = 60.0,
) -> SequenceResult:
    """Optimal order from the paper's big-M MILP (eq:2nd) solved with HiGHS (for testing)."""
    from modevolve.dispatch.sequencing_milp import solve_sequencing_milp  # (loads highspy)

    inst = _Inst(start, t0, origins, dests, requests, tt)
    order = solve_sequencing_milp(
        inst.t0, inst.r_l, inst.serve_l, inst.trans_l, time_limit=time_limit
    )
    return _result(inst, order, "milp")


# ---------------------------------------------------------------------------------------------
# many taxis
# ---------------------------------------------------------------------------------------------


def estimate_work(n: int, exact_limit: int = DEFAULT_EXACT_LIMIT) -> float:
    """Rough CPU seconds of `sequence` on n passengers (fitted to benchmarks/bench_sequencing.py:
    enumeration / branch and bound ~6e-5 * 1.5^n, label DP ~1.3e-4 * 1.53^n, local search
    ~3.5e-7 * n^4, the construction ~2e-5 * n^2)."""
    if n <= 2:
        return 7e-5
    if n <= exact_limit:
        return 6e-5 * 1.5**n if n <= _DFS_LIMIT else 1.3e-4 * 1.53**n
    if n > LOCAL_SEARCH_LIMIT:
        return 2e-5 * float(n) ** 2
    return 3.5e-7 * float(n) ** 4


_WORKER_TT: np.ndarray | None = None


def _init_worker(tt: np.ndarray) -> None:
    global _WORKER_TT
    _WORKER_TT = tt


def _run_batch(jobs: list[SequenceJob], exact_limit: int) -> list[SequenceResult]:
    assert _WORKER_TT is not None, "the pool's initializer sets the travel times"
    return [
        sequence(j.start, j.t0, j.origins, j.dests, j.requests, _WORKER_TT, exact_limit=exact_limit)
        for j in jobs
    ]


def sequence_many(
    jobs: Sequence[SequenceJob],
    tt: Matrix,
    *,
    workers: int = 1,
    exact_limit: int = DEFAULT_EXACT_LIMIT,
    min_pool_work_s: float = _POOL_MIN_WORK_S,
) -> list[SequenceResult]:
    """`sequence` for every job, in order. With workers > 1 a process pool is used only when the
    estimated serial work (`estimate_work`) reaches `min_pool_work_s` and no single job holds
    most of it; jobs are spread over the workers longest-estimate-first. Results equal the
    serial ones."""
    tt = np.asarray(tt, dtype=np.int64)
    jobs = list(jobs)
    est = [estimate_work(len(j.origins), exact_limit) for j in jobs]
    workers = min(workers, os.cpu_count() or 1, len(jobs))
    if workers <= 1 or sum(est) < min_pool_work_s or max(est) > 0.8 * sum(est):
        return [
            sequence(j.start, j.t0, j.origins, j.dests, j.requests, tt, exact_limit=exact_limit)
            for j in jobs
        ]
    bins: list[list[int]] = [[] for _ in range(workers)]
    loads = [0.0] * workers
    for k in sorted(range(len(jobs)), key=lambda k: (-est[k], k)):
        b = loads.index(min(loads))
        bins[b].append(k)
        loads[b] += est[k]
    out: list[SequenceResult | None] = [None] * len(jobs)
    from concurrent.futures import ProcessPoolExecutor  # only with workers > 1

    with ProcessPoolExecutor(workers, initializer=_init_worker, initargs=(tt,)) as pool:
        futures = [pool.submit(_run_batch, [jobs[k] for k in b], exact_limit) for b in bins if b]
        for group, fut in zip([b for b in bins if b], futures, strict=True):
            for k, res in zip(group, fut.result(), strict=True):
                out[k] = res
    return [res for res in out if res is not None]
