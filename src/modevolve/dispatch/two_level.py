"""The two-level dispatcher: level-1 assignment (pluggable objective), level-2 sequencing per taxi.

At each decision step: solve level 1; if it fails (no incumbent, infeasible, error) re-solve with
the fallback objective (the paper's default) and record it; then order each taxi's passengers
with the exact sequencer (local search above its size limit), taxis in parallel when it pays.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from modevolve.dispatch.assignment import (
    AssignmentResult,
    AssignmentSettings,
    Objective,
    solve_assignment,
)
from modevolve.dispatch.objectives import manual_objective
from modevolve.dispatch.problem import AssignmentProblem
from modevolve.dispatch.sequencing import DEFAULT_EXACT_LIMIT, SequenceJob, sequence_many
from modevolve.errors import ModevolveError
from modevolve.sim.state import Plan, PlanningState

ObjectiveSource = Objective | Callable[[PlanningState, AssignmentProblem], Objective]


@dataclass(frozen=True)
class SequencingSettings:
    """Level 2: exact up to `exact_limit` passengers per taxi, local search above; `workers`."""

    exact_limit: int = DEFAULT_EXACT_LIMIT
    workers: int = 1


class TwoLevelDispatcher:
    """Planner of the paper's hierarchical framework (Methodology, Sec. 3.1).

    `objective` is a fixed objective or a callable returning the objective for a step (the LLM
    loop: one proposal per step in closed loop). Step diagnostics land in `Plan.stats`.
    """

    def __init__(
        self,
        objective: ObjectiveSource | None = None,
        *,
        assignment: AssignmentSettings | None = None,
        sequencing: SequencingSettings | None = None,
        fallback: Objective | None = None,
        name: str | None = None,
    ) -> None:
        self.objective = objective if objective is not None else manual_objective("default")
        self.assignment = assignment or AssignmentSettings()
        self.sequencing = sequencing or SequencingSettings()
        self.fallback = fallback if fallback is not None else manual_objective("default")
        self.name = name or f"two-level[{getattr(self.objective, 'name', 'dynamic')}]"

    def _objective_for(self, state: PlanningState, problem: AssignmentProblem) -> Objective:
        obj = self.objective
        if callable(obj) and not hasattr(obj, "cost_matrix") and not hasattr(obj, "add_to"):
            return obj(state, problem)
        return obj  # type: ignore[return-value]

    def assign(self, state: PlanningState, problem: AssignmentProblem) -> AssignmentResult:
        """Level 1 with the step's objective, falling back to the default one on failure."""
        objective = self._objective_for(state, problem)
        try:
            res = solve_assignment(problem, objective, self.assignment)
            failed = bool(res.taxi_of.size and res.taxi_of[0] < 0)
            reason = f"{getattr(objective, 'name', 'objective')}: {res.status}"
        except ModevolveError as e:  # refused objective code, a term the solver cannot take
            res, failed = None, True
            reason = f"{getattr(objective, 'name', 'objective')}: {e}"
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
        jobs, taxis = [], []
        for v in np.unique(a.taxi_of):
            cols = np.flatnonzero(a.taxi_of == v)
            jobs.append(
                SequenceJob(
                    int(problem.start[v]),
                    int(problem.available[v]),
                    tuple(int(x) for x in problem.origin[cols]),
                    tuple(int(x) for x in problem.destination[cols]),
                    tuple(int(x) for x in problem.request[cols]),
                )
            )
            taxis.append((int(problem.taxi_ids[v]), cols))
        seqs = sequence_many(
            jobs,
            problem.tt,
            workers=self.sequencing.workers,
            exact_limit=self.sequencing.exact_limit,
        )
        routes = {
            vid: tuple(int(problem.passenger_ids[cols[k]]) for k in s.order)
            for (vid, cols), s in zip(taxis, seqs, strict=True)
        }
        t2 = time.perf_counter()
        stats: dict[str, Any] = {
            "level1_s": t1 - t0,
            "level2_s": t2 - t1,
            "level1_status": a.status,
            "level1_objective": a.objective,
            "planned_wait_s": sum(s.total_wait for s in seqs),
            "max_route_len": max((len(s.order) for s in seqs), default=0),
            "fallbacks": int(a.fallback is not None),
        }
        if a.fallback:
            stats["fallback_reason"] = a.fallback
        return Plan(routes, stats)
