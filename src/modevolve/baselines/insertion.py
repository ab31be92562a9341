"""Batch insertion with re-optimisation (FleetPy / MATSim-DRT style).

At each decision step every request of the batch (new ones and re-planned queued ones, in
(request time, id) order) is inserted at the cheapest position of any taxi's route, the cost
being the marginal increase of that route's total planned wait (eq:2nd_0, routes starting from
the `VehicleView` state exactly as the simulator executes them). A deterministic relocate local
search then moves single passengers between routes or within a route while the total planned wait
strictly drops (ties: smaller added route end times, then smaller taxi index and position).
FleetPy's immediate-insertion operator (Engelhardt et al. 2022) and MATSim-DRT's insertion
heuristic (Bischoff et al. 2017) are the models; pooling is not allowed here (one passenger at a
time, as in the paper).

The result is never worse than the two append-only plans (each request appended to the end of the
route that raises the wait least, and the nearest-available greedy), which are searched from too.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from modevolve.dispatch.problem import AssignmentProblem
from modevolve.registry import PlannerRequest
from modevolve.sim.state import Plan, PlanningState

__all__ = ["InsertionPlanner", "InsertionSettings", "RouteSet", "insertion_routes"]

Key = tuple[int, int]  # (total wait, sum of route end times), compared lexicographically


@dataclass(frozen=True)
class InsertionSettings:
    """`max_passes` bounds the relocate local search (0: insertion only)."""

    max_passes: int = 20

    def __post_init__(self) -> None:
        if self.max_passes < 0:
            raise ValueError(f"max_passes must be >= 0, got {self.max_passes}")


class RouteSet:
    """Routes of one step over an `AssignmentProblem`: passenger columns per taxi row, with exact
    planned waits (pickup departs at max(arrival, request), as the simulator executes a queue)."""

    def __init__(self, problem: AssignmentProblem) -> None:
        p = problem
        self.p = p
        self.tt = p.tt.astype(np.int64).tolist()
        self.o, self.d, self.r = p.origin.tolist(), p.destination.tolist(), p.request.tolist()
        self.serve = [self.tt[o][d] for o, d in zip(self.o, self.d, strict=True)]
        self.start, self.t0 = p.start.tolist(), p.available.tolist()
        self.routes: list[list[int]] = [[] for _ in range(p.n_taxis)]
        self.keys: list[Key] = [(0, t) for t in self.t0]
        # vectorised data for empty routes
        self._arrive_empty = p.available[:, None] + p.tt[p.start[:, None], p.origin[None, :]]
        self._serve_np = p.tt[p.origin, p.destination]

    def route_key(self, v: int, route: list[int]) -> Key:
        """(total wait, end time) of `route` on taxi row `v`."""
        tt, o, d, r, serve = self.tt, self.o, self.d, self.r, self.serve
        t, z, w = self.t0[v], self.start[v], 0
        for j in route:
            a = t + tt[z][o[j]]
            dep = a if a > r[j] else r[j]
            w += dep - r[j]
            t = dep + serve[j]
            z = d[j]
        return (w, t)

    def total(self) -> Key:
        return (sum(k[0] for k in self.keys), sum(k[1] for k in self.keys))

    def set_route(self, v: int, route: list[int]) -> None:
        self.routes[v] = route
        self.keys[v] = self.route_key(v, route)

    def best_insertion(
        self, j: int, *, end_only: bool = False, skip: int = -1
    ) -> tuple[Key, int, int] | None:
        """Cheapest (delta key, taxi row, position) to insert passenger column j; route `skip`
        is left out (the caller evaluates it separately); None when no route is left."""
        best: tuple[Key, int, int] | None = None
        empty = np.array([not rt for rt in self.routes])
        if skip >= 0:
            empty[skip] = False
        if empty.any():
            rows = np.flatnonzero(empty)
            arr = self._arrive_empty[rows, j]
            dep = np.maximum(arr, self.r[j])
            dw = dep - self.r[j]
            end = dep + self._serve_np[j]
            dend = end - self.p.available[rows]
            k = int(np.lexsort((rows, dend, dw))[0])
            best = ((int(dw[k]), int(dend[k])), int(rows[k]), 0)
        for v, route in enumerate(self.routes):
            if not route or v == skip:
                continue
            cand = self.insertion_in(v, route, j, end_only)
            if best is None or (cand[0], v, cand[1]) < (best[0], best[1], best[2]):
                best = (cand[0], v, cand[1])
        return best

    def insertion_in(self, v: int, route: list[int], j: int, end_only: bool) -> tuple[Key, int]:
        """Cheapest (delta key, position) for j in `route` of taxi row v (delta vs `route`)."""
        base = self.route_key(v, route)
        positions = [len(route)] if end_only else range(len(route) + 1)
        best: tuple[Key, int] | None = None
        for pos in positions:
            k = self.route_key(v, [*route[:pos], j, *route[pos:]])
            delta = (k[0] - base[0], k[1] - base[1])
            if best is None or delta < best[0]:
                best = (delta, pos)
        assert best is not None
        return best

    def insert(self, j: int, v: int, pos: int) -> None:
        route = self.routes[v]
        self.set_route(v, [*route[:pos], j, *route[pos:]])

    def copy_routes(self) -> list[list[int]]:
        return [list(rt) for rt in self.routes]

    def load(self, routes: list[list[int]]) -> None:
        for v, rt in enumerate(routes):
            self.set_route(v, list(rt))


def _construct(rs: RouteSet, end_only: bool) -> None:
    for j in range(rs.p.n_passengers):
        best = rs.best_insertion(j, end_only=end_only)
        assert best is not None  # a problem has at least one taxi
        rs.insert(j, best[1], best[2])


def _construct_nearest(rs: RouteSet) -> None:
    """The nearest-available greedy (`GreedyDispatcher`): earliest arrival at the origin."""
    for j in range(rs.p.n_passengers):
        best = None
        for v, route in enumerate(rs.routes):
            if route:
                last = route[-1]
                t, z = rs.keys[v][1], rs.d[last]
            else:
                t, z = rs.t0[v], rs.start[v]
            a = t + rs.tt[z][rs.o[j]]
            if best is None or a < best[0]:
                best = (a, v)
        assert best is not None
        rs.insert(j, best[1], len(rs.routes[best[1]]))


def relocate_search(rs: RouteSet, max_passes: int) -> int:
    """Relocate local search: for each passenger (column order) take the best move of it to any
    position of any route when it strictly lowers the total key; passes until none improves.
    Returns the number of moves made."""
    where = {j: v for v, rt in enumerate(rs.routes) for j in rt}
    moves = 0
    for _ in range(max_passes):
        improved = False
        for j in range(rs.p.n_passengers):
            a = where[j]
            old = rs.routes[a]
            rest = [x for x in old if x != j]
            k_rest = rs.route_key(a, rest)
            gain = (rs.keys[a][0] - k_rest[0], rs.keys[a][1] - k_rest[1])
            # best position back in its own (shortened) route ...
            own_delta, own_pos = rs.insertion_in(a, rest, j, end_only=False)
            best = (own_delta, a, own_pos)
            # ... or in any other route
            other = rs.best_insertion(j, skip=a)
            if other is not None and other < best:
                best = other
            delta, v, pos = best
            net = (delta[0] - gain[0], delta[1] - gain[1])
            if net < (0, 0):
                rs.set_route(a, rest)
                rs.insert(j, v, pos)
                where[j] = v
                moves += 1
                improved = True
        if not improved:
            break
    return moves


def insertion_routes(
    problem: AssignmentProblem, settings: InsertionSettings | None = None
) -> tuple[list[list[int]], Key, dict[str, int]]:
    """Routes (passenger columns per taxi row), their (total wait, end-time sum), diagnostics."""
    s = settings or InsertionSettings()
    rs = RouteSet(problem)
    _construct(rs, end_only=False)
    constructed = rs.total()
    moves = relocate_search(rs, s.max_passes)
    best_routes, best_key, seed = rs.copy_routes(), rs.total(), "insertion"
    for name, build in (
        ("append", lambda x: _construct(x, end_only=True)),
        ("nearest", _construct_nearest),
    ):
        alt = RouteSet(problem)
        build(alt)
        if alt.total() < best_key:  # search from an append-only seed that beats ours
            relocate_search(alt, s.max_passes)
            if alt.total() < best_key:
                best_routes, best_key, seed = alt.copy_routes(), alt.total(), name
    info = {"constructed_wait_s": constructed[0], "relocations": moves, "seed": seed}
    return best_routes, best_key, info  # type: ignore[return-value]


class InsertionPlanner:
    """Cheapest insertion of the batch, then relocate local search (module docstring)."""

    name = "insertion"

    def __init__(self, settings: InsertionSettings | None = None) -> None:
        self.settings = settings or InsertionSettings()

    def plan(self, state: PlanningState) -> Plan:
        t0 = time.perf_counter()
        p = AssignmentProblem.from_state(state)
        routes, key, info = insertion_routes(p, self.settings)
        out = {
            int(p.taxi_ids[v]): tuple(int(p.passenger_ids[j]) for j in rt)
            for v, rt in enumerate(routes)
            if rt
        }
        stats = {
            "planned_wait_s": key[0],
            "max_route_len": max((len(rt) for rt in routes), default=0),
            "insertion_s": time.perf_counter() - t0,
            **info,
        }
        return Plan(out, stats)


def insertion_planner(request: PlannerRequest) -> InsertionPlanner:
    """Factory of the `insertion` method (`modevolve.registry`)."""
    return InsertionPlanner()
