"""Clairvoyant reference and a valid lower bound on the mean wait of a scenario.

`clairvoyant_plan` knows every request at time 0 and plans the whole horizon once: it starts from
the best of several complete solutions (one-shot cheapest insertion over all requests, and the
routes that greedy, the default two-level dispatcher and insertion actually drove in a `paper`
simulation, plus any runs the caller passes), re-sequences every route exactly (level 2,
`modevolve.dispatch.sequencing.sequence`), then runs an inter-route local search (relocate one
passenger, swap two) whose every move is re-evaluated by the exact sequencer. It is not a policy:
it tells how much of the wait the scenario itself forces. Because a driven run's routes are a
feasible full-horizon solution and starting them earlier never raises a wait (max is monotone),
the reference is never worse than any run it is seeded with.

`wait_lower_bound` is a cheap bound (one linear assignment) that every planner under every
semantics respects.
"""

from __future__ import annotations

import time
from collections import defaultdict
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
from scipy.optimize import linear_sum_assignment

from modevolve.baselines.insertion import RouteSet, insertion_routes
from modevolve.dispatch.problem import AssignmentProblem
from modevolve.dispatch.sequencing import DEFAULT_EXACT_LIMIT, evaluate_order, sequence
from modevolve.errors import PlanError
from modevolve.registry import PlannerRequest, make_planner
from modevolve.scenarios import Scenario
from modevolve.sim import PassengerRecord, Plan, PlanningState, SimResult, VehicleView, simulate

__all__ = [
    "ClairvoyantPlan",
    "ClairvoyantPlanner",
    "ClairvoyantSettings",
    "clairvoyant_plan",
    "simulate_clairvoyant",
    "wait_lower_bound",
    "wait_lower_bound_s",
]

SEED_METHODS = ("greedy", "two-level", "insertion")


@dataclass(frozen=True)
class ClairvoyantSettings:
    """Local search: at most `max_passes` passes; per passenger, the `candidates` taxis with the
    cheapest plain insertion are re-sequenced exactly. `seed_methods`: planners whose `paper`
    runs seed the search (any of greedy, two-level, insertion)."""

    max_passes: int = 5
    candidates: int = 6
    exact_limit: int = DEFAULT_EXACT_LIMIT
    seed_methods: tuple[str, ...] = SEED_METHODS

    def __post_init__(self) -> None:
        if self.max_passes < 0 or self.candidates < 1:
            raise ValueError(
                f"need max_passes >= 0 and candidates >= 1, got {self.max_passes}, "
                f"{self.candidates}"
            )
        unknown = set(self.seed_methods) - set(SEED_METHODS)
        if unknown:
            raise ValueError(f"unknown seed method(s) {sorted(unknown)}; use {SEED_METHODS}")


@dataclass(frozen=True)
class ClairvoyantPlan:
    """Per taxi id the passenger ids in service order; planned total wait (s) and provenance."""

    routes: dict[int, tuple[int, ...]]
    planned_wait_s: int
    seed: str
    info: dict[str, float | int | str] = field(default_factory=dict)


def full_state(scenario: Scenario) -> PlanningState:
    """The planning state of a clairvoyant at time 0: every request, every taxi at its start."""
    vs = tuple(VehicleView(v.id, v.start, v.available, False) for v in scenario.vehicles)
    reqs = tuple(sorted(scenario.requests, key=lambda q: (q.time, q.id)))
    return PlanningState(
        time=0,
        step=0,
        n_steps=1,
        city=scenario.city,
        vehicles=vs,
        requests=reqs,
        new_ids=frozenset(q.id for q in reqs),
        replan_ids=frozenset(),
        semantics="paper",
        horizon=scenario.horizon,
    )


def _driven_routes(res: SimResult) -> dict[int, list[int]]:
    """Per taxi id the passenger ids in the order a finished run served them."""
    by_v: dict[int, list[PassengerRecord]] = defaultdict(list)
    for rec in res.records:
        if rec.served:
            by_v[rec.vehicle].append(rec)
    return {v: [r.id for r in sorted(rs, key=lambda r: r.pickup)] for v, rs in by_v.items()}


class _Search:
    """Routes as sets of passenger columns per taxi row; each costed by the exact sequencer."""

    def __init__(self, p: AssignmentProblem, exact_limit: int) -> None:
        self.p, self.exact_limit = p, exact_limit
        self.memo: dict[tuple[int, tuple[int, ...]], tuple[int, tuple[int, ...]]] = {}
        self.sets: list[tuple[int, ...]] = [() for _ in range(p.n_taxis)]
        self.cost = [0] * p.n_taxis
        self.order: list[tuple[int, ...]] = [() for _ in range(p.n_taxis)]

    def _job(
        self, v: int, cols: Sequence[int]
    ) -> tuple[int, int, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """The sequencing arguments of taxi row v serving the passenger columns `cols`."""
        p, c = self.p, list(cols)
        return (
            int(p.start[v]),
            int(p.available[v]),
            p.origin[c],
            p.destination[c],
            p.request[c],
            p.tt,
        )

    def exact(self, v: int, cols: tuple[int, ...]) -> tuple[int, tuple[int, ...]]:
        key = (v, cols)
        hit = self.memo.get(key)
        if hit is None:
            s = sequence(*self._job(v, cols), exact_limit=self.exact_limit)
            hit = (s.total_wait, tuple(cols[k] for k in s.order))
            self.memo[key] = hit
        return hit

    def set(self, v: int, cols: Sequence[int], keep_order: bool = False) -> None:
        """Route of row v := the set `cols`, sequenced exactly; with `keep_order`, the given
        order is kept when it is better (local search above the exact limit may miss it)."""
        key = tuple(sorted(cols))
        self.sets[v] = key
        self.cost[v], self.order[v] = self.exact(v, key)
        if keep_order and cols:
            w = evaluate_order(*self._job(v, cols), range(len(cols))).total_wait
            if w < self.cost[v]:
                self.cost[v], self.order[v] = w, tuple(cols)
                self.memo[(v, key)] = (w, tuple(cols))

    def load(self, routes: Sequence[Sequence[int]]) -> int:
        for v, cols in enumerate(routes):
            self.set(v, cols, keep_order=True)
        return sum(self.cost)

    def _screen(self, rs: RouteSet, j: int, a: int) -> list[int]:
        """The taxi rows (not a) where plainly inserting j into the current order is cheapest."""
        deltas = []
        arrive = rs._arrive_empty[:, j]
        for v in range(self.p.n_taxis):
            if v == a:
                continue
            if not self.order[v]:
                dw = max(int(arrive[v]) - rs.r[j], 0)
                deltas.append((dw, v))
            else:
                deltas.append((rs.insertion_in(v, list(self.order[v]), j, False)[0][0], v))
        deltas.sort()
        return [v for _, v in deltas]

    def improve(self, max_passes: int, candidates: int) -> dict[str, int]:
        rs = RouteSet(self.p)
        where = {j: v for v, cols in enumerate(self.sets) for j in cols}
        n_reloc = n_swap = passes = 0
        for _ in range(max_passes):
            passes += 1
            improved = False
            for j in range(self.p.n_passengers):
                a = where[j]
                rest = tuple(x for x in self.sets[a] if x != j)
                w_rest = self.exact(a, rest)[0]
                cands = self._screen(rs, j, a)
                empty_seen = False
                tried = []
                for v in cands:  # one empty taxi stands for all (they differ only by start)
                    if not self.sets[v]:
                        if empty_seen:
                            continue
                        empty_seen = True
                    tried.append(v)
                    if len(tried) == candidates:
                        break
                best: tuple[int, int, int, int] | None = None  # (net, kind, v, k)
                for v in tried:
                    w_in = self.exact(v, tuple(sorted((*self.sets[v], j))))[0]
                    net = w_in - self.cost[v] + w_rest - self.cost[a]
                    if best is None or (net, 0, v, -1) < best:
                        best = (net, 0, v, -1)
                    for k in self.sets[v]:  # swap j <-> k
                        wa = self.exact(a, tuple(sorted((*rest, k))))[0]
                        wb = self.exact(
                            v, tuple(sorted((*(x for x in self.sets[v] if x != k), j)))
                        )[0]
                        net = wa + wb - self.cost[a] - self.cost[v]
                        if (net, 1, v, k) < best:
                            best = (net, 1, v, k)
                if best is None or best[0] >= 0:
                    continue
                _, kind, v, k = best
                if kind == 0:
                    self.set(a, rest)
                    self.set(v, (*self.sets[v], j))
                    where[j] = v
                    n_reloc += 1
                else:
                    self.set(a, (*rest, k))
                    self.set(v, (*(x for x in self.sets[v] if x != k), j))
                    where[j], where[k] = v, a
                    n_swap += 1
                improved = True
            if not improved:
                break
        return {"relocations": n_reloc, "swaps": n_swap, "passes": passes}


def clairvoyant_plan(
    scenario: Scenario,
    settings: ClairvoyantSettings | None = None,
    seeds: Sequence[SimResult] = (),
) -> ClairvoyantPlan:
    """Plan the whole horizon with every request known at time 0 (module docstring).

    `seeds`: finished runs of the same scenario whose driven routes are searched from too, so the
    plan's total wait is at most theirs.
    """
    s = settings or ClairvoyantSettings()
    t0 = time.perf_counter()
    state = full_state(scenario)
    p = AssignmentProblem.from_state(state)
    col = {int(pid): j for j, pid in enumerate(p.passenger_ids)}
    row = {int(vid): v for v, vid in enumerate(p.taxi_ids)}
    starts: dict[str, list[list[int]]] = {"one-shot-insertion": insertion_routes(p)[0]}
    runs = [(m, simulate(scenario, make_planner(m))) for m in s.seed_methods]
    runs += [(f"seed:{r.metrics.get('method', k)}", r) for k, r in enumerate(seeds)]
    for name, res in runs:
        if res.scenario is not scenario and res.scenario.requests != scenario.requests:
            raise PlanError(f"seed run {name!r} is of another scenario")
        routes: list[list[int]] = [[] for _ in range(p.n_taxis)]
        for vid, pids in _driven_routes(res).items():
            routes[row[vid]] = [col[q] for q in pids]
        starts[name] = routes
    search = _Search(p, s.exact_limit)
    totals = {name: search.load(r) for name, r in starts.items()}
    seed = min(totals, key=lambda k: (totals[k], k))
    search.load(starts[seed])
    info: dict[str, float | int | str] = {f"seed_wait_s[{k}]": v for k, v in totals.items()}
    info.update(search.improve(s.max_passes, s.candidates))
    info["plan_s"] = time.perf_counter() - t0
    out = {
        int(p.taxi_ids[v]): tuple(int(p.passenger_ids[j]) for j in search.order[v])
        for v in range(p.n_taxis)
        if search.order[v]
    }
    return ClairvoyantPlan(out, sum(search.cost), seed, info)


class ClairvoyantPlanner:
    """Serves a fixed clairvoyant plan: at each step, each taxi's fixed order restricted to the
    passengers handed over. Under `simulate_clairvoyant` (one decision at time 0 seeing every
    request) it executes the plan exactly; under other semantics the batching delays it."""

    name = "clairvoyant"

    def __init__(
        self,
        scenario: Scenario,
        settings: ClairvoyantSettings | None = None,
        plan: ClairvoyantPlan | None = None,
    ) -> None:
        self.scenario = scenario
        self.settings = settings or ClairvoyantSettings()
        self._plan = plan

    @property
    def fixed(self) -> ClairvoyantPlan:
        if self._plan is None:
            self._plan = clairvoyant_plan(self.scenario, self.settings)
        return self._plan

    def plan(self, state: PlanningState) -> Plan:
        handed = {q.id for q in state.requests}
        routes = {
            v: tuple(q for q in order if q in handed) for v, order in self.fixed.routes.items()
        }
        routes = {v: r for v, r in routes.items() if r}
        covered = sum(len(r) for r in routes.values())
        if covered != len(handed):
            raise PlanError(f"clairvoyant plan does not cover this step's requests ({state.step})")
        return Plan(routes, {"planned_wait_s": self.fixed.planned_wait_s})


def simulate_clairvoyant(
    scenario: Scenario,
    settings: ClairvoyantSettings | None = None,
    seeds: Sequence[SimResult] = (),
) -> SimResult:
    """Simulate the clairvoyant plan: one `paper` decision at time 0 with lookahead = horizon, so
    every request is handed over at once and the fixed routes run exactly as planned."""
    planner = ClairvoyantPlanner(scenario, settings, clairvoyant_plan(scenario, settings, seeds))
    return simulate(scenario, planner, semantics="paper", interval=scenario.horizon)


def _shortest_paths(tt: np.ndarray) -> np.ndarray:
    """Shortest-path closure of a travel-time matrix, zero diagonal (Floyd-Warshall)."""
    sp = tt.astype(np.int64).copy()
    np.fill_diagonal(sp, 0)
    for k in range(sp.shape[0]):
        sp = np.minimum(sp, sp[:, k : k + 1] + sp[k : k + 1, :])
    return sp


def wait_lower_bound_s(scenario: Scenario) -> int:
    """A lower bound (s) on the total wait of `scenario` under any planner and semantics.

    With SP the shortest-path closure of TR (zero diagonal), every served passenger p is either
    (a) the first job of its taxi v, then wait_p >= F[v, p] = max(0, available_v +
    SP[start_v, O_p] - T_p), or (b) served right after some other passenger q, then
    wait_p >= N[p] = max(0, min_{q != p} (T_q + SP[O_q, D_q] + SP[D_q, O_p]) - T_p).
    Proof: the simulator moves a taxi only along matrix legs (to a pickup, pickup to drop-off),
    each taking TR[x, y] >= SP[x, y] seconds with non-negative idle time between, never before
    `available_v`; SP obeys the triangle inequality (TR need not), a pickup is never before its
    request and pickup >= arrival. So a taxi reaches O_p no earlier than available_v +
    SP[start_v, O_p], and, after serving q, no earlier than T_q + SP[O_q, D_q] + SP[D_q, O_p].
    Each taxi has at most one first job, so the run's total wait is at least the optimum of the
    relaxation "match each passenger to a distinct taxi at cost F or to its own slot at cost N",
    a rectangular linear assignment (scipy `linear_sum_assignment`).
    """
    city = scenario.city
    sp = _shortest_paths(city.tt)
    idx = city.index
    start = np.array([idx[v.start] for v in scenario.vehicles], dtype=np.int64)
    avail = np.array([v.available for v in scenario.vehicles], dtype=np.int64)
    o = np.array([idx[q.origin] for q in scenario.requests], dtype=np.int64)
    d = np.array([idx[q.destination] for q in scenario.requests], dtype=np.int64)
    r = np.array([q.time for q in scenario.requests], dtype=np.int64)
    n = len(r)
    if n == 0:
        return 0
    first = np.maximum(avail[None, :] + sp[start[None, :], o[:, None]] - r[:, None], 0)
    after = (r + sp[o, d])[:, None] + sp[d[:, None], o[None, :]]  # [q, p]: reach O_p after q
    np.fill_diagonal(after, np.iinfo(np.int64).max // 4)
    nonfirst = np.maximum(after.min(axis=0) - r, 0) if n > 1 else np.full(1, 2**40)
    cost = np.full((n, len(start) + n), 2**40, dtype=np.int64)  # 2**40: not allowed
    cost[:, : len(start)] = first
    cost[np.arange(n), len(start) + np.arange(n)] = nonfirst
    rows, cols = linear_sum_assignment(cost)
    return int(cost[rows, cols].sum())


def wait_lower_bound(scenario: Scenario) -> float:
    """`wait_lower_bound_s` as a mean wait in minutes (compare with `SimResult.mean_wait_min`)."""
    n = len(scenario.requests)
    return wait_lower_bound_s(scenario) / n / 60.0 if n else 0.0


def clairvoyant_planner(request: PlannerRequest) -> ClairvoyantPlanner:
    """Factory of the `clairvoyant` method (the registry checks that the scenario is given)."""
    assert request.scenario is not None
    return ClairvoyantPlanner(request.scenario)


def clairvoyant_simulation(scenario: Scenario, request: PlannerRequest) -> SimResult:
    """The `clairvoyant` method's own simulation (`simulate_clairvoyant`)."""
    return simulate_clairvoyant(scenario)
