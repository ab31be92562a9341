"""The two-level dispatcher: level-1 assignment (pluggable objective), level-2 sequencing per taxi.

At each decision step: solve level 1; if it fails (no incumbent, infeasible, error) re-solve with
the fallback objective (the paper's default) and record it; then order each taxi's passengers
with the exact sequencer (local search above its size limit), taxis in parallel when it pays.

The fallback is what an evolution does with a bad answer (as in the paper: counted in the error
rate). An objective a user gave is never silently replaced: `fallbacks="error"` stops at the
first fallback, `fallbacks="error_whole_step"` at a step where every solve fell back (a steps
folder, whose run may have fallen back in some rounds of a step: its replay does the same).
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from modevolve.dispatch.assignment import (
    AssignmentResult,
    AssignmentSettings,
    Objective,
    ObjectiveBuilder,
    RouteError,
    canonical_objective,
    slot_solver,
    solve_assignment,
)
from modevolve.dispatch.objectives import LinearLoadObjective, manual_objective
from modevolve.dispatch.problem import AssignmentProblem
from modevolve.dispatch.rounds import LEVEL1_MODES, assign_in_rounds
from modevolve.dispatch.sequencing import (
    DEFAULT_EXACT_LIMIT,
    ENUMERATION_LIMIT,
    SequenceJob,
    SequenceResult,
    sequence_many,
    sequence_same_size,
)
from modevolve.errors import ModevolveError
from modevolve.objective_code.canonical import CanonicalObjective
from modevolve.sim.state import Plan, PlanningState

ObjectiveSource = Objective | Callable[[PlanningState, AssignmentProblem], Objective]
#: What level 1 does when a step's objective fails (see the module docstring).
FALLBACK_POLICIES = ("default", "error", "error_whole_step")


class ObjectiveRefused(ModevolveError):
    """A level-1 objective that may not fall back failed at a step (`fallbacks`)."""


@dataclass(frozen=True)
class SequencingSettings:
    """Level 2: exact up to `exact_limit` passengers per taxi, local search above; `workers`."""

    exact_limit: int = DEFAULT_EXACT_LIMIT
    workers: int = 1


TaxiColumns = list[tuple[int, np.ndarray]]


def level2_jobs(
    problem: AssignmentProblem, taxi_of: np.ndarray, columns: np.ndarray | None = None
) -> tuple[list[SequenceJob], TaxiColumns]:
    """One sequencing job per taxi that level 1 gave passengers (only those of `columns`, all
    taxis' by default), and its (taxi id, columns)."""
    jobs: list[SequenceJob] = []
    taxis: TaxiColumns = []
    if columns is not None:
        by_taxi = columns[np.argsort(taxi_of[columns], kind="stable")]
    else:
        by_taxi = np.argsort(taxi_of, kind="stable")  # each taxi's columns in increasing order
    if not by_taxi.size:
        return jobs, taxis
    vs, firsts = np.unique(taxi_of[by_taxi], return_index=True)
    o, d, r = (a.tolist() for a in (problem.origin, problem.destination, problem.request))
    groups = np.split(by_taxi, firsts[1:])
    ids, starts, free = (
        a[vs].tolist() for a in (problem.taxi_ids, problem.start, problem.available)
    )
    for vid, start, t0, cols in zip(ids, starts, free, groups, strict=True):
        c = cols.tolist()
        jobs.append(
            SequenceJob(
                start,
                t0,
                tuple(o[x] for x in c),
                tuple(d[x] for x in c),
                tuple(r[x] for x in c),
            )
        )
        taxis.append((vid, cols))
    return jobs, taxis


class Level2Memo:
    """The sequencing results of a dispatcher's previous step, by job: a queued taxi keeps its
    start, free time and passengers from one step to the next, and `sequence` is a
    deterministic function of them (and of the travel times, which the memo is kept for)."""

    def __init__(self) -> None:
        self.tt: np.ndarray | None = None
        self.results: dict[SequenceJob, SequenceResult] = {}

    def known(self, tt: np.ndarray) -> dict[SequenceJob, SequenceResult]:
        return self.results if self.tt is tt else {}

    def keep(self, tt: np.ndarray, results: dict[SequenceJob, SequenceResult]) -> None:
        self.tt, self.results = tt, results


def level2_plan(
    problem: AssignmentProblem,
    taxi_of: np.ndarray,
    settings: SequencingSettings,
    memo: Level2Memo | None = None,
) -> tuple[dict[int, tuple[int, ...]], int, int]:
    """Level 2 for a step: (per taxi id, in taxi order, its passenger ids in the order chosen;
    the planned wait; the longest route). The taxis with n passengers, for each n up to
    `ENUMERATION_LIMIT` that `sequence` solves exactly, are sequenced together by
    `sequence_same_size`, which returns the very orders `sequence` would (most taxis of a city
    day's step hold one to five); the others are sequenced one by one, or taken from `memo`
    where the previous step sequenced the very same job."""
    if not taxi_of.size:
        return {}, 0, 0
    counts = np.bincount(taxi_of, minlength=problem.n_taxis)
    tt = np.asarray(problem.tt, dtype=np.int64)
    # enumerated: one passenger (one order) and the sizes `sequence` solves exactly; with a
    # negative travel time, nothing, so that `sequence` says what is wrong with the data
    upto = max(1, min(settings.exact_limit, ENUMERATION_LIMIT)) if tt.min() >= 0 else 0
    by_taxi = np.argsort(taxi_of, kind="stable")  # each taxi's columns in increasing order
    size = counts[taxi_of[by_taxi]]
    pids = problem.passenger_ids
    rows: list[np.ndarray] = []  # the taxis (rows) of `planned`, group after group
    planned: list[tuple[int, ...]] = []
    wait = 0
    for n in np.unique(size[size <= upto]).tolist():
        cols = by_taxi[size == n].reshape(-1, n)
        v = taxi_of[cols[:, 0]]
        orders, waits = sequence_same_size(
            problem.start[v],
            problem.available[v],
            problem.origin[cols],
            problem.destination[cols],
            problem.request[cols],
            tt,
        )
        rows.append(v)
        chosen = cols if n == 1 else cols[np.arange(v.size)[:, None], orders]
        planned += map(tuple, pids[chosen].tolist())
        wait += int(waits.sum())
    rest = by_taxi[size > upto]
    kept: dict[SequenceJob, SequenceResult] = {}  # what the memo keeps for the next step
    if rest.size:
        jobs, taxis = level2_jobs(problem, taxi_of, rest)
        known = memo.known(problem.tt) if memo is not None else {}
        todo = [job for job in jobs if job not in known]
        done = sequence_many(
            todo, problem.tt, workers=settings.workers, exact_limit=settings.exact_limit
        )
        fresh = dict(zip(todo, done, strict=True))
        seqs = [known[job] if job in known else fresh[job] for job in jobs]
        rows.append(taxi_of[[int(cols[0]) for _, cols in taxis]])
        planned += level2_routes(problem, taxis, seqs).values()
        wait += sum(q.total_wait for q in seqs)
        kept = dict(zip(jobs, seqs, strict=True))
    if memo is not None:
        memo.keep(problem.tt, kept)
    every = np.concatenate(rows)
    in_order = np.argsort(every).tolist()  # taxi order (each taxi once)
    ids = problem.taxi_ids[every].tolist()
    routes = {ids[k]: planned[k] for k in in_order}
    return routes, wait, int(counts.max())


def level2_routes(
    problem: AssignmentProblem, taxis: TaxiColumns, seqs: Sequence[SequenceResult]
) -> dict[int, tuple[int, ...]]:
    """Per taxi id its passenger ids in the order level 2 chose."""
    return {
        vid: tuple(int(problem.passenger_ids[cols[k]]) for k in s.order)
        for (vid, cols), s in zip(taxis, seqs, strict=True)
    }


class _Compiled:
    """A step's objective already in canonical form (compiled once per round)."""

    def __init__(self, name: str, canon: CanonicalObjective) -> None:
        self.name = name
        self._canon = canon

    def canonical(self, problem: AssignmentProblem) -> CanonicalObjective:
        return self._canon


class TwoLevelDispatcher:
    """Planner of the paper's hierarchical framework (Methodology, Sec. 3.1).

    `objective` is a fixed objective or a callable returning the objective for a step (the LLM
    loop: one proposal per step in closed loop). `level1_mode`: "batch" (the paper's level 1,
    one solve per step) or "rounds" (`modevolve.dispatch.rounds`: the step's objective re-solved
    on updated taxi states until every passenger is committed). Step diagnostics land in
    `Plan.stats`. `fallbacks` (`FALLBACK_POLICIES`) says whether a failing objective falls back
    to the default (the paper) or is an `ObjectiveRefused` error.
    """

    def __init__(
        self,
        objective: ObjectiveSource | None = None,
        *,
        assignment: AssignmentSettings | None = None,
        sequencing: SequencingSettings | None = None,
        fallback: Objective | None = None,
        name: str | None = None,
        level1_mode: str = "batch",
        fallbacks: str = "default",
    ) -> None:
        if level1_mode not in LEVEL1_MODES:
            raise ValueError(f"level1_mode must be one of {LEVEL1_MODES}, got {level1_mode!r}")
        if fallbacks not in FALLBACK_POLICIES:
            raise ValueError(f"fallbacks must be one of {FALLBACK_POLICIES}, got {fallbacks!r}")
        self.fallbacks = fallbacks
        self._failures: list[str | None] = []  # this step's solves: why each fell back (or None)
        self.level1_mode = level1_mode
        self.objective = objective if objective is not None else manual_objective("default")
        self.assignment = assignment or AssignmentSettings()
        self.sequencing = sequencing or SequencingSettings()
        self._level2_memo = Level2Memo()
        self.fallback = fallback if fallback is not None else manual_objective("default")
        self.name = name or f"two-level[{getattr(self.objective, 'name', 'dynamic')}]"
        slot_solver()  # imported now, not inside the first decision step's timing

    def _objective_for(self, state: PlanningState, problem: AssignmentProblem) -> Objective:
        obj = self.objective
        if isinstance(obj, LinearLoadObjective | ObjectiveBuilder):
            return obj
        return obj(state, problem)

    def assign(self, state: PlanningState, problem: AssignmentProblem) -> AssignmentResult:
        """Level 1 with the step's objective (asked once per step), in the dispatcher's mode."""
        objective = self._objective_for(state, problem)
        self._failures = []
        try:
            if self.level1_mode == "rounds":
                solve = lambda sub: self._solve_round(sub, objective)  # noqa: E731
                res = assign_in_rounds(problem, solve)
            else:
                res = self._solve(problem, objective)
            if self.fallbacks == "error_whole_step" and self._failures and all(self._failures):
                raise ObjectiveRefused(str(self._failures[-1]))
        except ObjectiveRefused as e:
            where = getattr(objective, "origin", "") or getattr(objective, "name", "objective")
            raise ObjectiveRefused(
                f"{where}: not usable at decision step {state.step} (t={state.time} s): "
                f"{str(e).rstrip('.')}; no result (level 1 would have fallen back to the default "
                "objective)"
            ) from None
        return res

    def _solve_round(
        self, problem: AssignmentProblem, objective: Objective
    ) -> tuple[AssignmentResult, np.ndarray | None]:
        """One round: the objective compiled once on the round's state, solved, and its linear
        costs (None after a fallback) for the commit rule."""
        try:
            canon = canonical_objective(objective, problem)
        except RouteError:
            raise
        except ModevolveError:
            return self._solve(problem, objective), None
        res = self._solve(problem, _Compiled(getattr(objective, "name", "objective"), canon))
        return res, (None if res.fallback else canon.linear)

    def _solve(self, problem: AssignmentProblem, objective: Objective) -> AssignmentResult:
        """One exact level-1 solve, falling back to the default objective on failure."""
        try:
            res = solve_assignment(problem, objective, self.assignment)
            failed = bool(res.taxi_of.size and res.taxi_of[0] < 0)
            reason = f"{getattr(objective, 'name', 'objective')}: {res.status}"
            message = f"level 1 found no solution ({res.status})"
        except RouteError:
            raise  # an explicitly requested route that cannot run is the user's error
        except ModevolveError as e:  # refused objective code, a term the solver cannot take
            res, failed = None, True
            reason, message = f"{getattr(objective, 'name', 'objective')}: {e}", str(e)
        self._failures.append(message if failed else None)
        if failed and self.fallbacks == "error":
            raise ObjectiveRefused(message)
        if failed:
            fb = solve_assignment(problem, self.fallback, self.assignment)
            spent = (res.build_s, res.solve_s) if res is not None else (0.0, 0.0)
            return AssignmentResult(
                fb.taxi_of,
                fb.status,
                fb.objective,
                spent[0] + fb.build_s,
                spent[1] + fb.solve_s,
                fallback=reason,
                info=fb.info,
            )
        assert res is not None
        return res

    def plan(self, state: PlanningState) -> Plan:
        problem = AssignmentProblem.from_state(state)
        t0 = time.perf_counter()
        a = self.assign(state, problem)
        t1 = time.perf_counter()
        routes, planned_wait, longest = level2_plan(
            problem, a.taxi_of, self.sequencing, self._level2_memo
        )
        t2 = time.perf_counter()
        stats: dict[str, Any] = {
            "level1_s": t1 - t0,
            "level2_s": t2 - t1,
            "level1_status": a.status,
            "level1_objective": a.objective,
            "planned_wait_s": planned_wait,
            "max_route_len": longest,
            "fallbacks": int(a.fallback is not None),
            "level1_route": a.info.get("route", ""),
            "level1_route_reason": a.info.get("route_reason", ""),
            "level1_limited": int(bool(a.info.get("limited", False))),
            "level1_rounds": int(a.info.get("rounds", 1)),
        }
        if a.fallback:
            stats["fallback_reason"] = a.fallback
        return Plan(routes, stats)
