"""Level 1 in rounds: the step's objective re-solved on updated taxi states, so chains are priced.

The paper's level 1 (Sec. 3.1, "First-level assignment problem") prices every (taxi, passenger)
pair from the taxi's state before the batch; only a load term stands in for what a taxi's second
and third passengers will wait. In rounds, level 1 is the same exact problem solved repeatedly:

1. solve the objective exactly (`solve_assignment`, any route) on the passengers not yet
   committed, every taxi at its current state (start zone, available time);
2. for every taxi that received passengers, commit one of them: the one with the lowest linear
   cost C[v, p] of the objective's canonical form (so the objective, not a fixed rule, decides
   which passenger a taxi takes first), ties to the one it reaches first
   (max(available + TR[start][origin], request)), then the earlier request, then the column;
3. a committed passenger moves its taxi: start = the passenger's destination, available = its
   planned drop-off (the simulator's command update); repeat until every passenger is committed.

Each round commits at least one passenger (at most P rounds; in practice about the largest
load of a solve); when the first solve gives each taxi at most one passenger, the result is that
solve (the batch level 1).
Level 2 then orders each taxi's committed passengers exactly, as usual. Every constraint of
level 1 (each passenger exactly one taxi) holds in every round; the objective is the proposer's,
evaluated in every round by the same compiler on the round's state.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import replace
from typing import Any

import numpy as np

from modevolve.dispatch.assignment import AssignmentResult
from modevolve.dispatch.problem import AssignmentProblem

#: Level-1 modes of the two-level dispatcher.
LEVEL1_MODES = ("batch", "rounds")


def round_problem(
    problem: AssignmentProblem, cols: np.ndarray, start: np.ndarray, available: np.ndarray
) -> AssignmentProblem:
    """The step's problem restricted to passenger columns `cols`, taxis at `start`/`available`."""
    return replace(
        problem,
        start=start,
        available=available,
        passenger_ids=problem.passenger_ids[cols],
        origin=problem.origin[cols],
        destination=problem.destination[cols],
        request=problem.request[cols],
        previous_zone=None if problem.previous_zone is None else problem.previous_zone[cols],
        previous_taxi=None if problem.previous_taxi is None else problem.previous_taxi[cols],
    )


def assign_in_rounds(
    problem: AssignmentProblem,
    solve: Callable[[AssignmentProblem], tuple[AssignmentResult, np.ndarray | None]],
) -> AssignmentResult:
    """Level 1 in rounds (see the module docstring). `solve` is one exact level-1 solve (with
    the dispatcher's fallback) returning the round's linear costs C[v, p] (None after a
    fallback: then the reach time orders the commits). `info["rounds"]` counts the rounds."""
    npas = problem.n_passengers
    tt = problem.tt
    start = problem.start.astype(np.int64).copy()
    avail = problem.available.astype(np.int64).copy()
    taxi_of = np.full(npas, -1, dtype=np.int64)
    left = np.arange(npas)
    build_s = solve_s = 0.0
    rounds = 0
    fallback: str | None = None
    first: AssignmentResult | None = None
    while left.size:
        sub = round_problem(problem, left, start.copy(), avail.copy())
        res, linear = solve(sub)
        rounds += 1
        build_s += res.build_s
        solve_s += res.solve_s
        fallback = fallback or res.fallback
        if first is None:
            first = res
        if res.taxi_of.size and res.taxi_of[0] < 0:
            return replace(res, build_s=build_s, solve_s=solve_s)
        v_of = res.taxi_of
        if rounds == 1 and np.unique(v_of).size == v_of.size:
            return res  # at most one passenger per taxi: the batch solution itself
        o, r = problem.origin[left], problem.request[left]
        reach = np.maximum(avail[v_of] + tt[start[v_of], o], r)
        key = reach if linear is None else linear[v_of, np.arange(left.size)]
        order = np.lexsort((np.arange(left.size), r, reach, key, v_of))
        keep = np.ones(left.size, dtype=bool)
        firsts = order[np.concatenate(([True], v_of[order][1:] != v_of[order][:-1]))]
        for k in firsts:
            v = int(v_of[k])
            col = int(left[k])
            taxi_of[col] = v
            avail[v] = int(reach[k]) + int(tt[o[k], problem.destination[col]])
            start[v] = int(problem.destination[col])
            keep[k] = False
        left = left[keep]
    assert first is not None
    info: dict[str, Any] = {**first.info, "rounds": rounds}
    return AssignmentResult(
        taxi_of, first.status, first.objective, build_s, solve_s, fallback=fallback, info=info
    )
