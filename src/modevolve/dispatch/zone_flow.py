"""Level 1's load assignment as a flow over zones, where a taxi's costs are its zone's plus a
constant (issue 23).

A step's linear costs are *zone-separable* when cost[v, p] = A[z(v), p] + b[v] for every taxi v
and passenger p: what a taxi adds to a passenger's cost beyond its start zone's does not depend
on the passenger. The built-in objectives are, in online semantics, where every taxi is
available no earlier than the decision and every passenger has already asked (so
c3 = available_v - request_p and the first-job wait = available_v + TR[z(v)][o_p] - request_p:
the max(., 0) never binds). It is checked on the step's numbers, exactly (`separable_rows`).

With the load square w * load^2 (w > 0) on every taxi, the slot assignment (passengers to
(taxi, k-th slot) columns priced cost[v, p] + w (2k - 1)) then has columns that differ within a
zone only by a constant b[v] + w (2k - 1): the k-th passenger a zone takes pays the k-th
smallest of those constants, whoever it is. The problem is a transportation problem from the P
passengers to the Z zones with convex costs per zone, solved exactly by successive shortest
augmenting paths, one passenger at a time (the row-by-row Hungarian method): the passengers
already placed stay optimally placed among themselves, so the residual graph has no negative
cycle and the shortest path from the new passenger to a zone's next slot, through reassignments
of placed passengers between zones (arc z -> z': min over q in z of A[z', q] - A[z, q]), is
read off the closure of those arcs (Floyd-Warshall over the Z zones) or found by Bellman-Ford.
A path ends by taking the cheapest next slot of its last zone (one heap per zone over its taxis'
slots, generated as they are taken). A step of 1,262 passengers on 19 zones is 1,262 searches
over a 19 x 19 matrix instead of one assignment over 1,262 x 3,600 (taxi, slot) columns.

Warm start: where the previous decision put each replanned passenger (`hint`) is placed first,
and every cycle through a released slot that pays is cancelled along the cheapest chain of
moves. With the chain's distances d from the released zone as potentials every residual arc
keeps a non-negative reduced cost (a passenger q moved u -> v on a tight arc has
A[w, q] - A[v, q] >= d[w] - d[v] for every w), so no negative cycle among the zones appears;
the placement is then optimal for its passengers and the new ones are added as above. A hint
that does not fit (a negative cycle among the zones) starts cold. Within a zone any matching of
its passengers to its taken slots costs the same: `keep` keeps each on its previous taxi where
it can.

The optimal value is the slot assignment's (tested against it); among equal optima the choice
may differ (docs/city-day.md, "Level 1 at scale").
"""

from __future__ import annotations

import heapq
import itertools
from collections.abc import Mapping
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from modevolve.dispatch.problem import AssignmentProblem


def separable_rows(
    cost: np.ndarray, start: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray] | None:
    """(A, b, pos) with cost[v] == A[pos[v]] + b[v] exactly, or None: A holds one row per start
    zone (in `np.unique(start)` order: the zone's first taxi's row), pos each taxi's row of A
    and b the taxis' offsets."""
    nv, npas = cost.shape
    if nv == 0 or npas == 0:
        return None
    _, first, pos = np.unique(start, return_index=True, return_inverse=True)
    head = first[pos]
    b = cost[:, 0] - cost[head, 0]
    if not bool((cost == cost[head] + b[:, None]).all()):
        return None
    return cost[first], b, pos


def zone_flow_assignment(
    cost: np.ndarray, start: np.ndarray, weight: float, previous: np.ndarray | None = None
) -> np.ndarray | None:
    """Each passenger's taxi (row index per column) minimising sum cost + weight * sum load^2,
    exactly, when the costs are zone-separable and weight > 0; None otherwise (the caller then
    solves the slot assignment). `previous`: `hint_rows`' input, a warm start."""
    if weight <= 0 or not np.isfinite(cost).all():
        return None
    rows = separable_rows(cost, start)
    return None if rows is None else zone_flow(*rows, weight, hint_rows(start, previous))


def hint_rows(start: np.ndarray, previous: np.ndarray | None) -> np.ndarray | None:
    """Each passenger's previous start zone index (`AssignmentProblem.previous_zone`, -1 none)
    as a row of the zone tables (`np.unique(start)` order), -1 where that zone has no taxi."""
    if previous is None:
        return None
    zones = np.unique(start)
    if not zones.size:
        return None
    at = np.minimum(np.searchsorted(zones, previous), zones.size - 1)
    return np.where((previous >= 0) & (zones[at] == previous), at, -1)


#: The manual cost components that are zone-separable once no max(., 0) binds
#: (`dispatch.objectives`).
SEPARABLE_COMPONENTS = frozenset({"c1", "c2", "c3", "first_job_wait"})


def manual_zone_rows(
    problem: AssignmentProblem, weights: Mapping[str, float], load_weight: float
) -> tuple[np.ndarray, np.ndarray, np.ndarray] | None:
    """`separable_rows` of a manual objective's costs, built from the step's zones without its
    taxis x passengers matrix, or None. Where every taxi is available no earlier than the last
    request (always so online), c3 = available_v - request_p and the first-job wait is
    available_v + TR[z(v)][o_p] - request_p (travel times are non-negative), so the costs are
    A[z, p] + b[v]; integer-valued parts keep every sum exact, the very numbers of
    `LinearLoadObjective.cost_matrix`."""
    if load_weight <= 0 or set(weights) - SEPARABLE_COMPONENTS or not problem.n_passengers:
        return None
    if not problem.n_taxis or int(problem.available.min()) < int(problem.request.max()):
        return None
    zones, pos = np.unique(problem.start, return_inverse=True)
    tt = np.asarray(problem.tt, dtype=np.float64)[zones]
    if (tt < 0).any():
        return None
    w1, w2, w3, w4 = (float(weights.get(k, 0.0)) for k in ("c1", "c2", "c3", "first_job_wait"))
    request = problem.request.astype(np.float64)
    a = (w1 + w4) * tt[:, problem.origin] + w2 * tt[:, problem.destination]
    a -= (w3 + w4) * request[None, :]
    b = (w3 + w4) * problem.available.astype(np.float64)
    exact = all(
        bool((x == np.round(x)).all()) and float(np.abs(x).max(initial=0.0)) < 2.0**50
        for x in (a, b)
    )
    return (a, b, pos) if exact else None


def zone_flow(
    a: np.ndarray,
    b: np.ndarray,
    pos: np.ndarray,
    weight: float,
    hint: np.ndarray | None = None,
    keep: np.ndarray | None = None,
) -> np.ndarray | None:
    """The flow over zones for costs a[pos[v], p] + b[v] and the load square weight * load^2
    (weight > 0): each passenger's taxi, or None when a search meets a cycle of negative length
    (rounding in non-integer costs; never seen). A zone's slots are generated cheapest first,
    only as far as they are taken. `hint` (a row of `a` per passenger, -1 for
    none: where the previous decision put it) is a warm start: those passengers are placed
    there first and the placement is made optimal by cancelling the cycles that pay (release a
    zone's dearest slot, move passengers along the cheapest chain, take another zone's next
    slot), so the result is as exact as without it. Within a zone every matching of its
    passengers to its taken slots costs the same: `keep` (each passenger's previous taxi row,
    -1 none) keeps a passenger on its taxi where that taxi has a slot taken in its zone, so
    that a queue that did not change keeps its taxis (and level 2 its sequences)."""
    flow = _Flow(a, b, pos, weight)
    if hint is not None and hint.shape == (a.shape[1],) and bool((hint >= 0).any()):
        placed = np.where((hint >= 0) & (hint < a.shape[0]), hint, -1)
        if not flow.warm(placed):
            flow = _Flow(a, b, pos, weight)
    if not flow.place_all():
        return None
    return flow.matching(keep if keep is not None and keep.shape == (a.shape[1],) else None)


#: `_Flow._slot` generates this many slots or more at once in array passes (fewer: the heap).
BULK_SLOTS = 64
#: A zone a member leaves has its move costs computed anew below this many members (cheaper
#: than updating the columns the leaver was the mover of; the same row either way).
FEW_MEMBERS = 128


class _Flow:
    """The state of `zone_flow`: each passenger's zone, each zone's taken slots (the cheapest
    count[z] of its taxis' slots b[v] + w (2j + 1), generated in order as needed), the move
    costs between zones and their closure."""

    def __init__(self, a: np.ndarray, b: np.ndarray, pos: np.ndarray, weight: float) -> None:
        nz, npas = a.shape
        self.a, self.w, self.nz, self.npas = a, weight, nz, npas
        self.by_passenger = np.ascontiguousarray(a.T)
        order = np.lexsort((b, pos))
        cuts = np.searchsorted(pos[order], np.arange(1, nz))
        self.zone_taxis = np.split(order, cuts)  # each zone's taxis by b, and their b
        self.zone_b = np.split(np.asarray(b, dtype=np.float64)[order], cuts)
        self.order = [z.tolist() for z in self.zone_taxis]
        self.taxi_zone = np.asarray(pos, dtype=np.int64)
        self.bl: list[float] = b.tolist()
        # each zone's next slots: (value, rank of the taxi in its zone, slot j); a taxi's first
        # slot enters when the one before it in the zone leaves (theirs is no dearer)
        self.heaps = [[(self.bl[z[0]] + weight, 0, 0)] if z else [] for z in self.order]
        self.values: list[list[float]] = [[] for _ in range(nz)]  # each zone's slots in order
        self.taxis: list[list[int]] = [[] for _ in range(nz)]
        self.count = [0] * nz
        self.nxt = np.array([self._slot(z, 0) for z in range(nz)])
        self.zone_of = np.full(npas, -1, dtype=np.int64)
        self.size = [0] * nz  # members per zone
        self.reach = np.full((nz, nz), np.inf)  # cheapest move of a passenger of z to z'
        np.fill_diagonal(self.reach, 0.0)
        self.mover = np.full((nz, nz), -1, dtype=np.int64)
        self.every = np.arange(nz)
        self.closure: np.ndarray | None = None

    def _slot(self, z: int, k: int) -> float:
        """Zone z's k-th cheapest slot value (inf for a zone without taxis)."""
        if k - len(self.values[z]) >= BULK_SLOTS and len(self.order[z]) > 1:
            self._slots_at_once(z, k + 1)
        return self._slots_by_heap(z, k)

    def _slots_by_heap(self, z: int, k: int) -> float:
        """`_slot`, the slots it lacks generated one by one from the zone's heap."""
        values, heap = self.values[z], self.heaps[z]
        while len(values) <= k:
            if not heap:
                return np.inf
            value, r, j = heapq.heappop(heap)
            taxis = self.order[z]
            v = taxis[r]
            heapq.heappush(heap, (self.bl[v] + self.w * (2 * j + 3), r, j + 1))
            if j == 0 and r + 1 < len(taxis):
                heapq.heappush(heap, (self.bl[taxis[r + 1]] + self.w, r + 1, 0))
            values.append(value)
            self.taxis[z].append(v)
        return values[k]

    def _slots_at_once(self, z: int, n: int) -> None:
        """Zone z's n cheapest slots in array passes, in the heap's (value, rank, j) order, and
        the heap as generating them one by one leaves it (a warm start asks for a zone's
        hundreds of slots in one call). Slot (r, j) of the rank-r taxi is b_r + w (2j + 1), so
        with U = b_0 + w (2J + 1) (the cheapest slot of j >= J) every slot below U precedes
        every slot of j >= J: J doubles until at least n slots lie below U."""
        taxis = self.order[z]
        b = self.zone_b[z]
        w, m = self.w, len(taxis)
        big = -(-n // m)
        while True:
            bound = b[0] + w * (2 * big + 1)
            # one slot more than the division says per taxi (its rounding), then the exact test
            per = np.clip(np.ceil((bound - b - w) / (2 * w)) + 1, 0, big).astype(np.int64)
            rank = np.repeat(np.arange(m), per)
            j = np.arange(rank.size) - np.repeat(np.cumsum(per) - per, per)
            value = b[rank] + w * (2 * j + 1)
            below = value < bound
            if int(below.sum()) >= n:
                break
            big *= 2
        rank, j, value = rank[below], j[below], value[below]
        first = np.lexsort((j, rank, value))[:n]
        rank, j = rank[first], j[first]
        self.values[z] = value[first].tolist()
        self.taxis[z] = self.zone_taxis[z][rank].tolist()
        count = np.bincount(rank, minlength=m)
        entered = int((count > 0).sum())  # a prefix of the ranks (first slots come in rank order)
        heap = [
            (self.bl[taxis[r]] + w * (2 * c + 1), r, c)
            for r, c in enumerate(count[:entered].tolist())
        ]
        if entered < m:
            heap.append((self.bl[taxis[entered]] + w, entered, 0))
        heapq.heapify(heap)
        self.heaps[z] = heap

    def _take(self, z: int) -> None:
        self.count[z] += 1
        self.nxt[z] = self._slot(z, self.count[z])

    def _release(self, z: int) -> None:
        self.count[z] -= 1
        self.nxt[z] = self._slot(z, self.count[z])

    def _row_anew(self, z: int) -> None:
        """Zone z's row of the move costs, from its members anew."""
        members = np.flatnonzero(self.zone_of == z)
        if not members.size:
            self.reach[z] = np.inf
            self.reach[z, z] = 0.0
            return
        costs = self.by_passenger[members]  # (members, zones): rows gathered whole
        gain = costs - costs[:, z, None]
        k = gain.argmin(axis=0)  # the first of the least: the member of smallest index
        self.reach[z] = gain[k, self.every]
        self.mover[z] = members[k]
        self.reach[z, z] = 0.0

    def _rows_anew(self, zones: list[int]) -> None:
        for z in zones:
            self._row_anew(z)
        self.closure = _closure(self.reach)

    def _move_along(self, path: list[int], joined: int | None = None) -> None:
        """Move each hop's mover (prev -> z) along `path` (`joined`: a new passenger placed in
        path[0] already), then bring the path's rows up to date: a zone's row changes only in
        the columns whose mover left (those are recomputed over its members) and where a
        joining member moves cheaper or as cheap with a smaller index (the first of the least,
        as `_row_anew` picks), so each row is the one `_row_anew` would compute."""
        moved = [int(self.mover[prev, z]) for prev, z in itertools.pairwise(path)]
        for q, prev, z in zip(moved, path, path[1:], strict=False):
            self.zone_of[q] = z
            self.size[prev] -= 1
            self.size[z] += 1
        for i, z in enumerate(path):
            if i < len(moved) and self.size[z] < FEW_MEMBERS:  # anew is cheaper
                self._row_anew(z)
                continue
            gained = moved[i - 1] if i else joined
            if i < len(moved):
                self._row_after_leaving(z, moved[i])
            if gained is not None:
                self._row_after_joining(z, gained)

    def _row_after_leaving(self, z: int, q: int) -> None:
        """Zone z's row once member q has left: the columns q was the mover of, anew."""
        cols = np.flatnonzero(self.mover[z] == q)
        if not cols.size:
            return
        members = np.flatnonzero(self.zone_of == z)
        if not members.size:
            self.reach[z] = np.inf
            self.reach[z, z] = 0.0
            return
        here = self.a[z, members]
        for c in cols.tolist():  # one row of `a` each: contiguous, few columns
            gain = self.a[c, members] - here
            k = int(gain.argmin())  # the first of the least, as `_row_anew` picks
            self.reach[z, c] = gain[k]
            self.mover[z, c] = members[k]
        self.reach[z, z] = 0.0

    def _row_after_joining(self, z: int, q: int) -> bool:
        """Zone z's row once q has joined it: where q's move is cheaper, or as cheap with a
        smaller index than the mover's. True when some move got cheaper."""
        gain = self.by_passenger[q] - self.by_passenger[q, z]
        row = self.reach[z]
        some = gain <= row
        some[z] = False
        if not some.any():
            return False
        who = self.mover[z]
        cheaper = gain < row
        better = some & (cheaper | (q < who))
        row[better] = gain[better]
        who[better] = q
        return bool(cheaper[better].any())

    def warm(self, hint: np.ndarray) -> bool:
        """Place the hinted passengers, then cancel every cycle through a released slot that
        pays; False when a cycle of negative length among the zones is met (start cold)."""
        placed = np.flatnonzero(hint >= 0)
        self.zone_of[placed] = hint[placed]
        self.size = np.bincount(hint[placed], minlength=self.nz).tolist()
        for z, n in enumerate(self.size):
            if n and not np.isfinite(self._slot(z, n - 1)):
                return False
            self.count[z] = n
            self.nxt[z] = self._slot(z, n)
        self._rows_anew(list(range(self.nz)))
        for _ in range(4 * self.npas + self.nz):
            assert self.closure is not None
            if (np.diag(self.closure) < 0).any():
                return False
            dearest = np.array(
                [self.values[z][n - 1] if n else -np.inf for z, n in enumerate(self.count)]
            )
            gain = dearest[:, None] - self.closure - self.nxt[None, :]
            z, z2 = divmod(int(gain.argmax()), self.nz)
            if not gain[z, z2] > 0:
                return True
            path = _walk(z, z2, self.reach, self.closure)
            if path is None:  # a zero-length detour: search the chain instead
                only = np.full(self.nz, np.inf)
                only[z2] = 0.0
                path = _shortest_path(np.where(self.every == z, 0.0, np.inf), self.reach, only)
            if path is None or path[0] != z or path[-1] != z2:
                return False
            self._move_along(path)
            self._release(z)
            self._take(z2)
            self.closure = _closure(self.reach)
        return False

    def place_all(self) -> bool:
        """Every unplaced passenger by a shortest augmenting path (largest regret first); False
        on a cycle of negative length."""
        a, nz = self.a, self.nz
        second = np.partition(a, 1, axis=0)[:2] if nz > 1 else np.zeros((2, self.npas))
        todo = np.flatnonzero(self.zone_of < 0)
        todo = todo[np.argsort((second[0] - second[1])[todo], kind="stable")]
        reach = self.reach
        for p in todo.tolist():
            if self.closure is None:
                self.closure = _closure(reach)
            closure = self.closure
            path = _path_by_closure(a[:, p], reach, closure, self.nxt)
            if path is None:
                path = _shortest_path(a[:, p], reach, self.nxt)
            if path is None:
                return False
            last = path[-1]
            self._take(last)
            self.zone_of[p] = path[0]
            self.size[path[0]] += 1
            if len(path) > 1:  # members left zones: their rows, and the closure anew
                self._move_along(path, joined=p)
                self.closure = None
                continue
            # one member more: only its own moves can be cheaper (or tie with a smaller index)
            if self._row_after_joining(last, p):
                row = np.minimum(closure[last], (reach[last][:, None] + closure).min(axis=0))
                np.minimum(closure, closure[:, last, None] + row[None, :], out=closure)
        return True

    def matching(self, keep: np.ndarray | None) -> np.ndarray:
        """Each zone's members on its taken slots: first those whose previous taxi (`keep`)
        holds a taken slot there (as many as it holds, in passenger order), the others in
        passenger order on the rest, in slot order; every zone at once, in array passes."""
        order = np.argsort(self.zone_of, kind="stable")  # by zone, then passenger
        per_zone = np.bincount(self.zone_of, minlength=self.nz).tolist()
        slot_taxi = np.fromiter(
            itertools.chain.from_iterable(t[:n] for t, n in zip(self.taxis, per_zone, strict=True)),
            dtype=np.int64,
            count=self.npas,
        )  # each zone's taken slots in slot order, zone after zone
        taxi_of = np.empty(self.npas, dtype=np.int64)
        if keep is None:
            taxi_of[order] = slot_taxi
            return taxi_of
        nv = self.taxi_zone.size
        held = np.bincount(slot_taxi, minlength=nv)  # taken slots per taxi
        prev = keep[order]
        ok = (prev >= 0) & (prev < nv)
        ok[ok] &= self.taxi_zone[prev[ok]] == self.zone_of[order[ok]]
        kept = np.zeros(self.npas, dtype=bool)
        kept[ok] = _rank_within(prev[ok]) < held[prev[ok]]
        taxi_of[order[kept]] = prev[kept]
        free = held - np.bincount(prev[kept], minlength=nv)
        taxi_of[order[~kept]] = slot_taxi[_rank_within(slot_taxi) < free[slot_taxi]]
        return taxi_of


def _rank_within(keys: np.ndarray) -> np.ndarray:
    """Each entry's rank among the entries of equal key before it (0 for the first)."""
    if not keys.size:
        return keys
    by = np.argsort(keys, kind="stable")
    sk = keys[by]
    head = np.flatnonzero(np.r_[True, sk[1:] != sk[:-1]])
    first = np.repeat(head, np.diff(np.r_[head, sk.size]))
    rank = np.empty_like(keys)
    rank[by] = np.arange(sk.size) - first
    return rank


def _closure(reach: np.ndarray) -> np.ndarray:
    """The cheapest chain of moves between every two zones (Floyd-Warshall over `reach`)."""
    out = reach.copy()
    for k in range(out.shape[0]):
        np.minimum(out, out[:, k, None] + out[None, k, :], out=out)
    return out


def _path_by_closure(
    first: np.ndarray, reach: np.ndarray, closure: np.ndarray, nxt: np.ndarray
) -> list[int] | None:
    """`_shortest_path` read off the closure: the best last zone and entry zone in one step, the
    chain between them by following moves whose cost plus the rest's closure is exact; None when
    that walk fails (non-integer rounding, a cycle of zero length), and the caller searches."""
    via = first[:, None] + closure
    entry = via.argmin(axis=0)
    dist = via[entry, np.arange(first.size)]
    last = int((dist + nxt).argmin())
    cur = int(entry[last])
    if first[last] <= dist[last]:
        return [last]
    return _walk(cur, last, reach, closure)


def _walk(cur: int, last: int, reach: np.ndarray, closure: np.ndarray) -> list[int] | None:
    """The zones of a cheapest chain of moves from `cur` to `last`, each move one whose cost
    plus the rest's closure is the closure (the last move first where it is one: no zero-length
    detour); None where no move is exact (rounding, a cycle of zero length)."""
    path = [cur]
    while cur != last:
        if reach[cur, last] == closure[cur, last]:
            cur = last
        else:
            step = reach[cur] + closure[:, last]
            step[path] = np.inf
            cur = int(step.argmin())
            if step[cur] != closure[path[-1], last]:
                return None
        path.append(cur)
    return path


def _shortest_path(first: np.ndarray, reach: np.ndarray, nxt: np.ndarray) -> list[int] | None:
    """The zones of a shortest path from a new passenger (cost `first[z]` to enter zone z) through
    moves of placed passengers to the cheapest next slot `nxt` of its last zone (Bellman-Ford
    over the zones), or None on a cycle."""
    nz = first.size
    dist = first.astype(np.float64, copy=True)
    pred = np.full(nz, -1, dtype=np.int64)
    for _ in range(nz):
        via = dist[:, None] + reach
        best = via.min(axis=0)
        better = best < dist
        if not better.any():
            break
        dist[better] = best[better]
        pred[better] = via[:, better].argmin(axis=0)
    else:
        return None
    last = int((dist + nxt).argmin())
    path = [last]
    while pred[path[-1]] >= 0:
        path.append(int(pred[path[-1]]))
        if len(path) > nz:
            return None
    path.reverse()
    return path
