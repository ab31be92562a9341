"""The simulator: the paper's state transition (Alg. "State Transition Model") and command update
(Alg. "Command Update Protocol"), event driven and exact at whole seconds.

Each taxi holds a queue of tasks; the head is the task in execution and is never reassigned. On
becoming head a task departs at once to the pickup (a = dep + TR[zone][o]), the taxi departs the
pickup at max(a, request) and drops off TR[o][d] later; then the next task becomes head at that
time. A taxi with no task stays at its last destination. Events at time t are processed before a
decision at t, as in the release's one-second stepping.

A repositioning move (`Plan.moves`, `docs/repositioning.md`) sends an idle taxi empty from its zone
to another: it departs at the decision time and arrives TR[zone][target] later; a task assigned
meanwhile departs from the target at that arrival.
"""

from __future__ import annotations

import array
import itertools
import math
import time as _time
from collections.abc import Iterator
from contextlib import contextmanager
from contextvars import ContextVar
from dataclasses import dataclass, field
from typing import Any, Protocol

import numpy as np

from modevolve.errors import DataError, PlanError
from modevolve.scenarios import DECISION_INTERVAL_S, Request, Scenario
from modevolve.sim.metrics import Event, Move, PassengerRecord, SimResult, summarise
from modevolve.sim.records import RecordBook, compact_mode
from modevolve.sim.state import (
    ArrayMapping,
    Fleet,
    Plan,
    Planner,
    PlanningState,
    RequestArrays,
    Semantics,
    check_semantics,
    plans_every_step,
)

ONLINE_INTERVAL_S = 30


class StepWatcher(Protocol):
    """Follows a run's progress (the CLI's progress display): `start` once per run (its number
    of decision steps, `step_s` apart), then `step` as each decision step begins (idle
    stretches are skipped)."""

    def start(self, n_steps: int, step_s: int) -> None: ...

    def step(self, step: int, time_s: int) -> None: ...


#: The watcher of the runs in this context (`watching`); None: nobody watches.
_watcher: ContextVar[StepWatcher | None] = ContextVar("modevolve_sim_watcher", default=None)


@contextmanager
def watching(watcher: StepWatcher) -> Iterator[None]:
    """Let `watcher` follow every `simulate` run in the block."""
    token = _watcher.set(watcher)
    try:
        yield
    finally:
        _watcher.reset(token)


@dataclass(frozen=True)
class SimSettings:
    """How a run is simulated.

    `paper`: a decision every `interval` (300 s) s; at step k the planner gets the requests of
    [k*interval, (k+1)*interval) ahead of time (the release's clairvoyant batching).
    `online`: a request is known only from its request time; decisions every `interval` (30 s).
    """

    semantics: Semantics = "paper"
    interval: int | None = None

    def __post_init__(self) -> None:
        check_semantics(self.semantics)
        if self.interval is not None and self.interval <= 0:
            raise DataError(f"interval must be a positive number of seconds, got {self.interval}")

    @property
    def step_s(self) -> int:
        if self.interval is not None:
            return self.interval
        return DECISION_INTERVAL_S if self.semantics == "paper" else ONLINE_INTERVAL_S

    @property
    def lookahead_s(self) -> int:
        """A request is visible at decision time t when request_time < t + lookahead."""
        return self.step_s if self.semantics == "paper" else 1


def n_decisions(scenario: Scenario, settings: SimSettings) -> int:
    """The number of decision steps: every step up to the horizon, and on until the last request
    is visible (the smallest n >= ceil(horizon / step) with (n - 1) * step + lookahead > last)."""
    step, look = settings.step_s, settings.lookahead_s
    last = max((r.time for r in scenario.requests), default=-1)
    return max(-(-scenario.horizon // step), (last - look) // step + 2)


def decision_times(scenario: Scenario, settings: SimSettings) -> list[int]:
    """Decision times: step k is at k * step seconds (`n_decisions` of them)."""
    step = settings.step_s
    return [k * step for k in range(n_decisions(scenario, settings))]


def _first_step_seeing(request_time: int, settings: SimSettings) -> int:
    """The first decision step at which a request of `request_time` is visible."""
    return (request_time - settings.lookahead_s) // settings.step_s + 1


class _Arrays:
    """Every taxi's zone, free time, head drop-off, busy and moving flags as arrays (index =
    position in the scenario), kept in step by `_Taxi`'s setters: a decision step reads them
    instead of every taxi object (`_fleet`), and only the taxis whose head or move ends by then
    are advanced."""

    __slots__ = ("busy", "drop", "free_at", "moving", "zone")

    def __init__(self, n: int) -> None:
        self.zone = np.zeros(n, dtype=np.int64)
        self.free_at = np.zeros(n, dtype=np.int64)
        self.drop = np.zeros(n, dtype=np.int64)
        self.busy = np.zeros(n, dtype=bool)
        self.moving = np.zeros(n, dtype=bool)


class _Queues:
    """Every taxi's queue behind its head, as the last plan laid its routes end to end: `ks`
    (request indices, route after route), taxi `at` owning ks[lo[at]:hi[at]] and taking them
    from the front as it drops off (`pop`). A decision takes every queue back at once
    (`take_all`: the positions not yet taken), so no taxi's queue is walked in Python."""

    __slots__ = ("hi", "ks", "lo", "owner")

    def __init__(self, n: int) -> None:
        self.ks: list[int] = []
        self.owner = np.empty(0, dtype=np.int64)  # each position's taxi
        self.lo = np.zeros(n, dtype=np.int64)
        self.hi = np.zeros(n, dtype=np.int64)

    def has(self, at: int) -> bool:
        return bool(self.lo[at] < self.hi[at])

    def pop(self, at: int) -> int:
        i = int(self.lo[at])
        self.lo[at] = i + 1
        return self.ks[i]

    def take_all(self) -> np.ndarray:
        """The request indices still queued (every taxi's queue emptied)."""
        if not self.ks:
            return np.empty(0, dtype=np.int64)
        pos = np.arange(len(self.ks))
        left = (pos >= self.lo[self.owner]) & (pos < self.hi[self.owner])
        out = np.array(self.ks, dtype=np.int64)[left]
        self.ks, self.owner = [], self.owner[:0]
        self.lo[:] = 0
        self.hi[:] = 0
        return out

    def set_all(self, ks: list[int], owner: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> None:
        """The plan's queues: taxi owner[i] holds ks[lo:hi] of its own positions (after
        `take_all`, so every other taxi's queue is empty)."""
        self.ks, self.owner = ks, owner
        at = owner[lo] if lo.size else lo
        self.lo[at] = lo
        self.hi[at] = hi


class _Taxi:
    """Mutable run-time state of one taxi (kept inside the engine); setting `zone`, `free_at`
    or `head` also writes the taxi's entry of the run's `_Arrays`."""

    __slots__ = ("_free_at", "_head", "_moving", "_zone", "arrays", "at", "id")

    def __init__(self, vid: int, zone: int, free_at: int, arrays: _Arrays, at: int) -> None:
        self.id = vid
        self.arrays = arrays
        self.at = at  # this taxi's entry in `arrays`
        self.zone = zone  # zone index where it is, or the destination of its head task or move
        self.free_at = free_at  # when the head (or the last task, or the move) ends
        self.head = None  # (req, dep, arr, pick, drop)
        self.moving = False  # driving empty to `zone` (a repositioning move), until `free_at`

    @property
    def zone(self) -> int:
        return self._zone

    @zone.setter
    def zone(self, value: int) -> None:
        self._zone = value
        self.arrays.zone[self.at] = value

    @property
    def free_at(self) -> int:
        return self._free_at

    @free_at.setter
    def free_at(self, value: int) -> None:
        self._free_at = value
        self.arrays.free_at[self.at] = value

    @property
    def head(self) -> tuple[int, int, int, int, int] | None:
        return self._head

    @head.setter
    def head(self, value: tuple[int, int, int, int, int] | None) -> None:
        self._head = value
        self.arrays.busy[self.at] = value is not None
        self.arrays.drop[self.at] = value[4] if value is not None else 0

    @property
    def moving(self) -> bool:
        return self._moving

    @moving.setter
    def moving(self, value: bool) -> None:
        self._moving = value
        self.arrays.moving[self.at] = value


@dataclass
class _Run:
    scenario: Scenario
    o: np.ndarray
    d: np.ndarray
    r: np.ndarray
    tt: np.ndarray
    events: list[Event] = field(default_factory=list)
    vehicle_of: dict[int, int] = field(default_factory=dict)
    times: dict[int, tuple[int, int, int]] = field(default_factory=dict)
    assigned_at: dict[int, int] = field(default_factory=dict)
    driven_empty: dict[int, int] = field(default_factory=dict)
    moves: list[Move] = field(default_factory=list)
    book: RecordBook | None = None  # a compact run's records (no events, no dicts)
    queues: _Queues = field(default_factory=lambda: _Queues(0))  # what each taxi does next

    def start_move(self, taxi: _Taxi, target: int, at: int) -> None:
        """Send the idle `taxi` empty to zone index `target` at time `at`."""
        arr = at + int(self.tt[taxi.zone, target])
        z = self.scenario.city.zone_ids
        self.moves.append(Move(taxi.id, z[taxi.zone], z[target], at, arr))
        self.driven_empty[taxi.id] = self.driven_empty.get(taxi.id, 0) + (arr - at)
        taxi.zone, taxi.free_at, taxi.moving = target, arr, True

    def start_head(self, taxi: _Taxi, k: int, at: int) -> None:
        """Task k becomes the head of `taxi` at time `at`: compute its whole timeline."""
        arr = at + int(self.tt[taxi.zone, self.o[k]])
        pick = max(arr, int(self.r[k]))
        drop = pick + int(self.tt[self.o[k], self.d[k]])
        taxi.head = (k, at, arr, pick, drop)
        taxi.moving = False
        taxi.zone = int(self.d[k])
        taxi.free_at = drop
        self.driven_empty[taxi.id] = self.driven_empty.get(taxi.id, 0) + (arr - at)

    def advance(self, taxi: _Taxi, until: float) -> None:
        """Finish every head task whose drop-off is at or before `until`."""
        reqs = self.scenario.requests
        if taxi.moving and taxi.head is None and taxi.free_at <= until:
            taxi.moving = False
        while taxi.head is not None and taxi.head[4] <= until:
            k, _dep, arr, pick, drop = taxi.head
            if self.book is not None:
                self.book.finished(k, taxi.id, arr, pick, drop)
                taxi.head = None
                if self.queues.has(taxi.at):
                    self.start_head(taxi, self.queues.pop(taxi.at), drop)
                continue
            pid = reqs[k].id
            zone_o, zone_d = self.o[k], self.d[k]
            z = self.scenario.city.zone_ids
            self.events.append(Event(arr, "reached_pickup", taxi.id, pid, z[zone_o]))
            self.events.append(Event(pick, "picked_up", taxi.id, pid, z[zone_o]))
            self.events.append(Event(drop, "dropped_off", taxi.id, pid, z[zone_d]))
            self.times[k] = (arr, pick, drop)
            self.vehicle_of[k] = taxi.id
            taxi.head = None
            if self.queues.has(taxi.at):
                self.start_head(taxi, self.queues.pop(taxi.at), drop)


def simulate(
    scenario: Scenario,
    planner: Planner,
    semantics: Semantics = "paper",
    interval: int | None = None,
    *,
    skip_idle: bool = True,
) -> SimResult:
    """Run `planner` on `scenario` and measure every passenger's wait (the paper's fitness).

    A decision step with no new request and no queued task does nothing (the planner is not
    called), so the loop jumps from such a step to the first step at which the next request is
    visible (`skip_idle`; False steps through every one, as the release does: same result).
    In compact mode (`sim.records.compact_records`) the records are kept as arrays and the event
    log not at all (`SimResult.arrays`): the same summary, in bounded memory."""
    settings = SimSettings(semantics, interval)
    t_start = _time.perf_counter()
    city = scenario.city
    reqs = scenario.requests
    idx = city.index
    o = np.array([idx[q.origin] for q in reqs], dtype=np.int64)
    d = np.array([idx[q.destination] for q in reqs], dtype=np.int64)
    r = np.array([q.time for q in reqs], dtype=np.int64)
    run = _Run(scenario, o, d, r, city.tt)
    book = run.book = RecordBook(len(reqs)) if compact_mode() else None
    queues = run.queues = _Queues(len(scenario.vehicles))
    arrays = _Arrays(len(scenario.vehicles))
    taxis = [
        _Taxi(v.id, idx[v.start], v.available, arrays, i) for i, v in enumerate(scenario.vehicles)
    ]
    ids = np.array([v.id for v in scenario.vehicles], dtype=np.int64)
    by_vid = {t.id: t for t in taxis}
    rid_np = np.array([q.id for q in reqs], dtype=np.int64)
    lookup = _Lookup(rid_np, ids)
    order = sorted(range(len(reqs)), key=lambda k: (reqs[k].time, reqs[k].id))
    rank = np.empty(len(reqs), dtype=np.int64)  # each request's position in `order`
    rank[order] = np.arange(len(reqs))
    order_np = np.array(order, dtype=np.int64)
    released = 0  # requests in `order[:released]` have been handed to a planner
    n_steps = n_decisions(scenario, settings)
    steps: list[dict[str, Any]] = []
    decision_s: list[float] = []  # wall time of each decision step, from its start to its plan
    planner_s = 0.0
    every_step = plans_every_step(planner)
    watcher = _watcher.get()
    if watcher is not None:
        watcher.start(n_steps, settings.step_s)
    planned_zone = np.full(len(reqs), -1, dtype=np.int64)  # each request's taxi's zone index
    taxi_of_k = np.full(len(reqs), -1, dtype=np.int64)  # when last assigned, and its id
    zone_ids_np = np.array(city.zone_ids, dtype=np.int64)
    step = -1
    while step + 1 < n_steps:
        step += 1
        t = step * settings.step_s
        t_step = _time.perf_counter()
        if watcher is not None:
            watcher.step(step, t)
        due = (arrays.busy & (arrays.drop <= t)) | (arrays.moving & (arrays.free_at <= t))
        for i in np.flatnonzero(due).tolist():
            run.advance(taxis[i], t)  # the others have nothing to finish by t
        new: list[int] = []
        while released < len(order) and reqs[order[released]].time < t + settings.lookahead_s:
            new.append(order[released])
            released += 1
        replan = queues.take_all()  # every queued passenger is planned again
        if not new and not replan.size and not every_step:  # nothing happens before a request
            if skip_idle:
                rest = released < len(order)
                nxt = _first_step_seeing(reqs[order[released]].time, settings) if rest else n_steps
                step = max(step, nxt - 1)
            continue
        # by (request time, id): the replanned were released before the new, in `order`
        back = order_np[np.sort(rank[replan])]
        pool = np.concatenate([back, np.array(new, dtype=np.int64)])
        pool_ids = rid_np[pool]
        back_ids = pool_ids[: back.size]
        views = _fleet(arrays, ids, t, city.zone_ids)
        zone_before = views.zone  # where each taxi is planned from (its copy of the zones)
        requests = tuple(map(reqs.__getitem__, pool.tolist()))
        before = np.full((2, pool.size), -1, dtype=np.int64)  # previous zone index, taxi id
        before[0, : back.size] = planned_zone[back]
        before[1, : back.size] = taxi_of_k[back]
        state = PlanningState(
            time=t,
            step=step,
            n_steps=n_steps,
            city=city,
            vehicles=views,
            requests=requests,
            new_ids=frozenset(pool_ids[back.size :].tolist()),
            replan_ids=frozenset(back_ids.tolist()),
            semantics=settings.semantics,
            horizon=scenario.horizon,
            lookahead=settings.lookahead_s,
            previous_zones=ArrayMapping(back_ids, zone_ids_np[before[0, : back.size]]),
            previous_taxis=ArrayMapping(back_ids, before[1, : back.size]),
            request_arrays=RequestArrays(
                requests, pool_ids, o[pool], d[pool], r[pool], before[0], before[1]
            ),
        )
        t0 = _time.perf_counter()
        plan = planner.plan(state)
        planner_s += _time.perf_counter() - t0
        routed = _routed(plan, state, by_vid, lookup)
        _check_moves(plan, state, by_vid, idx, queues)
        if routed is not None:  # the routes end to end: a taxi's first task is its head if none
            ats, lens, ks_np = routed
            ks = ks_np.tolist()
            if book is None:
                per_taxi = np.split(ks_np, np.cumsum(lens)[:-1])
                for at, route in zip(ats.tolist(), per_taxi, strict=True):
                    for k in route.tolist():
                        run.assigned_at.setdefault(k, t)
                        vid, q = taxis[at].id, reqs[k]
                        run.events.append(Event(t, "assigned", vid, q.id, q.origin))
            ends = np.cumsum(lens)
            starts = ends - lens
            idle = ~arrays.busy[ats]
            for i in np.flatnonzero(idle).tolist():
                taxi = taxis[int(ats[i])]
                run.start_head(taxi, ks[int(starts[i])], max(t, taxi.free_at))
            owner = np.repeat(ats, lens)
            lo = starts + idle
            behind = lo < ends
            queues.set_all(ks, owner, lo[behind], ends[behind])
            planned_zone[ks_np] = zone_before[owner]
            taxi_of_k[ks_np] = ids[owner]
            if book is not None:
                book.assigned_many(ks_np, taxi_of_k[ks_np], t)
        for vid in sorted(plan.moves):
            run.start_move(by_vid[vid], idx[plan.moves[vid]], t)
        steps.append(
            {
                "step": step,
                "time": t,
                "n_new": len(new),
                "n_replan": len(replan),
                "planner_s": _time.perf_counter() - t0,
                **dict(plan.stats),
            }
        )
        decision_s.append(_time.perf_counter() - t_step)
    for taxi in taxis:
        run.advance(taxi, math.inf)
    records = () if book is not None else tuple(_record(reqs[k], run, k) for k in range(len(reqs)))
    wall = _time.perf_counter() - t_start
    return summarise(
        scenario=scenario,
        planner_name=getattr(planner, "name", type(planner).__name__),
        semantics=settings.semantics,
        interval=settings.step_s,
        records=records,
        events=tuple(sorted(run.events, key=Event.sort_key)),
        steps=tuple(steps),
        driven_empty=run.driven_empty,
        moves=tuple(run.moves),
        wall_s=wall,
        planner_s=planner_s,
        decision_s=tuple(decision_s),
        arrays=book.arrays if book is not None else None,
    )


def _fleet(arrays: _Arrays, ids: np.ndarray, t: int, zone_ids: tuple[int, ...]) -> Fleet:
    """What the planner sees of every taxi at time t (the scenario's order): a busy taxi at its
    head's destination, available at its drop-off; a repositioning one at its move's target,
    available at its arrival; an idle one at its zone, available at max(t, free_at)."""
    busy = arrays.busy.copy()
    moving = arrays.moving & ~busy
    avail = np.where(
        busy, arrays.drop, np.where(moving, arrays.free_at, np.maximum(arrays.free_at, t))
    )
    return Fleet(ids, arrays.zone.copy(), avail, busy, zone_ids, moving)


class _Lookup:
    """Request ids and taxi ids to their positions (request index k, taxi entry), by
    binary search over the sorted ids."""

    def __init__(self, request_ids: np.ndarray, taxi_ids: np.ndarray) -> None:
        self.k_by_id = np.argsort(request_ids, kind="stable")
        self.request_ids = request_ids[self.k_by_id]
        self.at_by_id = np.argsort(taxi_ids, kind="stable")
        self.taxi_ids = taxi_ids[self.at_by_id]

    def taxis(self, vids: np.ndarray) -> np.ndarray | None:
        """Each taxi id's entry, or None if one is not a taxi of the run."""
        if not self.taxi_ids.size:
            return None if vids.size else vids
        i = np.minimum(np.searchsorted(self.taxi_ids, vids), self.taxi_ids.size - 1)
        return self.at_by_id[i] if bool((self.taxi_ids[i] == vids).all()) else None

    def requests(self, pids: np.ndarray) -> np.ndarray:
        """Each request id's index (the ids are the run's: `_routed` checked them)."""
        return self.k_by_id[np.searchsorted(self.request_ids, pids)]


def _routed(
    plan: Plan, state: PlanningState, by_vid: dict[int, _Taxi], lookup: _Lookup
) -> tuple[np.ndarray, np.ndarray, np.ndarray] | None:
    """The plan's non-empty routes in taxi id order as arrays: each route's taxi entry, its
    length and the request indices of the routes end to end (None: no route). A plan must
    route every passenger handed over exactly once, to known taxis only (checked on sorted
    arrays; a plan that fails is walked through again to say how: `_check_plan`)."""
    routes = plan.routes
    try:  # `array` takes integers only (no float, string or None: those go to the walk)
        vids = np.frombuffer(array.array("q", routes.keys()), dtype=np.int64)
        lens = np.fromiter(map(len, routes.values()), dtype=np.int64, count=len(routes))
        flat = array.array("q", itertools.chain.from_iterable(routes.values()))
        pids = np.frombuffer(flat, dtype=np.int64)
    except (TypeError, ValueError, OverflowError):
        _check_plan(plan, state, by_vid)
        raise PlanError(
            f"step {state.step}: the plan's taxi or passenger ids are not integers"
        ) from None
    given = state.arrays()
    ids = given.ids if given is not None else [q.id for q in state.requests]
    asked = np.sort(np.asarray(ids, dtype=np.int64))
    routed = np.sort(pids)
    ats = lookup.taxis(vids)
    if not (
        ats is not None
        and routed.size == asked.size
        and (routed == asked).all()
        and (routed[1:] != routed[:-1]).all()
    ):
        _check_plan(plan, state, by_vid)
        raise PlanError(f"step {state.step}: the plan does not route each passenger once")
    some = lens > 0
    if not some.any():
        return None
    order = np.argsort(vids, kind="stable")
    order = order[some[order]]
    starts = np.cumsum(lens) - lens
    lens_out = lens[order]
    segment = np.repeat(starts[order] - (np.cumsum(lens_out) - lens_out), lens_out)
    pids = pids[np.arange(int(lens_out.sum())) + segment]
    return ats[order], lens_out, lookup.requests(pids)


def _check_plan(plan: Plan, state: PlanningState, by_vid: dict[int, _Taxi]) -> None:
    """Walk a plan that failed `_routed`'s check through, to say what is wrong (a PlanError)."""
    expected = {q.id for q in state.requests}
    seen: set[int] = set()
    for vid, route in plan.routes.items():
        if vid not in by_vid:
            raise PlanError(f"step {state.step}: plan names unknown taxi {vid}")
        for pid in route:
            if pid not in expected:
                raise PlanError(f"step {state.step}: plan names passenger {pid}, not in this batch")
            if pid in seen:
                raise PlanError(f"step {state.step}: passenger {pid} assigned twice")
            seen.add(pid)
    missing = expected - seen
    if missing:
        raise PlanError(
            f"step {state.step}: plan leaves passenger(s) {sorted(missing)[:10]} unassigned"
        )


def _check_moves(
    plan: Plan,
    state: PlanningState,
    by_vid: dict[int, _Taxi],
    idx: dict[int, int],
    queues: _Queues,
) -> None:
    """Only a taxi idle at the decision (no passenger, no move, available) and routed nowhere in
    this plan may be moved, to a known zone other than its own."""
    for vid, target in plan.moves.items():
        taxi = by_vid.get(vid)
        if taxi is None:
            raise PlanError(f"step {state.step}: plan moves unknown taxi {vid}")
        idle = taxi.head is None and not queues.has(taxi.at) and not taxi.moving
        if not idle or taxi.free_at > state.time or plan.routes.get(vid):
            raise PlanError(f"step {state.step}: plan moves taxi {vid}, which is not idle")
        if target not in idx:
            raise PlanError(f"step {state.step}: plan moves taxi {vid} to unknown zone {target}")
        if idx[target] == taxi.zone:
            raise PlanError(f"step {state.step}: plan moves taxi {vid} to its own zone {target}")


def _record(q: Request, run: _Run, k: int) -> PassengerRecord:
    arr, pick, drop = run.times.get(k, (-1, -1, -1))
    served = k in run.times
    return PassengerRecord(
        id=q.id,
        origin=q.origin,
        destination=q.destination,
        request=q.time,
        assigned=run.assigned_at.get(k, -1),
        vehicle=run.vehicle_of.get(k, -1),
        pickup_arrival=arr,
        pickup=pick,
        dropoff=drop,
        wait=max(pick - q.time, 0) if served else -1,
        served=served,
    )
