"""Level 1 (the paper's "First-level assignment problem"): min J_1st s.t. sum_v y[v,p] = 1.

The objective is pluggable: a `LinearLoadObjective` (the manual objectives) or anything with
`add_to(model, problem, y)` (compiled LLM code), solved as a MILP by the solver backend.

A linear cost plus w * sum_v (sum_p y[v,p])^2 (w >= 0) is a transportation problem with convex
taxi loads, so `method="auto"` solves it exactly as a rectangular linear assignment of passengers
to (taxi, k-th slot) pairs with cost c[v,p] + w(2k-1) (increasing marginal costs make the optimal
slots contiguous); tests check it against the MILP. With no load term, each passenger goes to a
cheapest taxi, ties spread over the least-loaded. Everything else goes to the MILP.

`--tie-seed` adds a perturbation below the objectives' integer resolution so that a user can see
how much the choice among equal optima moves the result (`paper-semantics.md`, "Ties").
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Any, Protocol

import numpy as np
from scipy.optimize import linear_sum_assignment

from modevolve.dispatch.objectives import LinearLoadObjective
from modevolve.dispatch.problem import AssignmentProblem
from modevolve.solvers import Model, SolveStatus, get_backend


class ObjectiveBuilder(Protocol):
    """Anything that can put its objective on a level-1 model (e.g. a compiled LLM program)."""

    name: str

    def add_to(self, model: Model, problem: AssignmentProblem, y: np.ndarray) -> None: ...


Objective = LinearLoadObjective | ObjectiveBuilder


@dataclass(frozen=True)
class AssignmentSettings:
    """Solver settings of level 1 (the paper: Gurobi, 10 s limit, MIPGap 0.05; exact by default)."""

    backend: str = "highs"
    time_limit: float = 10.0
    mip_gap: float = 1e-9
    tie_seed: int | None = None
    threads: int = 1
    method: str = "auto"

    def __post_init__(self) -> None:
        if self.method not in ("auto", "milp"):
            raise ValueError(f"method must be 'auto' or 'milp', got {self.method!r}")
        if self.time_limit <= 0:
            raise ValueError(f"time_limit must be positive, got {self.time_limit}")
        if not 0 <= self.mip_gap < 1:
            raise ValueError(f"mip_gap must be in [0, 1), got {self.mip_gap}")


@dataclass(frozen=True)
class AssignmentResult:
    """Which taxi serves each passenger (index into `problem.taxi_ids` per passenger column)."""

    taxi_of: np.ndarray
    status: str
    objective: float | None
    build_s: float
    solve_s: float
    fallback: str | None = None
    info: dict[str, Any] = field(default_factory=dict)


def _assignment_rows(n_taxis: int, n_pass: int) -> tuple[np.ndarray, ...]:
    """CSR rows 'sum_v y[v,p] = 1' with y laid out taxi-major: y[v,p] = v * n_pass + p."""
    indices = (np.arange(n_taxis)[None, :] * n_pass + np.arange(n_pass)[:, None]).ravel()
    indptr = np.arange(0, n_pass * n_taxis + 1, n_taxis)
    ones = np.ones(n_pass)
    return indptr, indices, np.ones(n_pass * n_taxis), ones, ones


def build_model(problem: AssignmentProblem, objective: Objective, tie_seed: int | None) -> Model:
    """The level-1 MILP with `objective`; y is taxi-major (`model` var index v * P + p)."""
    nv, npas = problem.n_taxis, problem.n_passengers
    model = Model()
    y = model.add_binaries(nv * npas, "y").reshape(nv, npas)
    model.add_rows(*_assignment_rows(nv, npas))
    if isinstance(objective, LinearLoadObjective):
        cost = objective.cost_matrix(problem)
        model.add_linear_objective(y.ravel(), cost.ravel())
        if objective.load_weight:
            indptr = np.arange(0, nv * npas + 1, npas)
            model.add_convex_squares(indptr, y.ravel(), 1.0, objective.load_weight)
    else:
        objective.add_to(model, problem, y)
    if tie_seed is not None:
        model.add_linear_objective(y.ravel(), tie_perturbation(nv, npas, tie_seed).ravel())
    return model


def tie_perturbation(n_taxis: int, n_pass: int, seed: int) -> np.ndarray:
    """Costs in [0, 0.25/P): any assignment's total perturbation is below 0.25, under the integer
    resolution of the objectives, so it only breaks ties between equal optima."""
    rng = np.random.default_rng(seed)
    return rng.random((n_taxis, n_pass)) * (0.25 / max(n_pass, 1))


def solve_assignment(
    problem: AssignmentProblem, objective: Objective, settings: AssignmentSettings
) -> AssignmentResult:
    """Solve level 1; on timeout use the incumbent; report everything, swallow nothing."""
    if settings.method == "auto" and isinstance(objective, LinearLoadObjective):
        return solve_linear_load(problem, objective, settings.tie_seed)
    t0 = time.perf_counter()
    model = build_model(problem, objective, settings.tie_seed)
    build_s = time.perf_counter() - t0
    backend = get_backend(settings.backend)
    res = backend.solve(
        model,
        time_limit=settings.time_limit,
        mip_rel_gap=settings.mip_gap,
        threads=settings.threads,
    )
    ok = res.status in (SolveStatus.OPTIMAL, SolveStatus.TIME_LIMIT_FEASIBLE)
    if not ok:
        return AssignmentResult(
            np.full(problem.n_passengers, -1),
            res.status.name.lower(),
            None,
            build_s,
            res.wall_s,
            info={"message": res.message},
        )
    nv, npas = problem.n_taxis, problem.n_passengers
    y = np.asarray(res.values[: nv * npas]).reshape(nv, npas)
    taxi_of = np.argmax(y > 0.5, axis=0)
    if not np.all(y[taxi_of, np.arange(npas)] > 0.5):
        raise RuntimeError("solver returned a solution that assigns a passenger to no taxi")
    return AssignmentResult(
        taxi_of,
        res.status.name.lower(),
        res.objective,
        build_s,
        res.wall_s,
        info={"n_vars": res.n_vars, "n_rows": res.n_rows, "mip_gap": res.mip_gap},
    )


def max_useful_load(cost: np.ndarray, weight: float) -> int:
    """An upper bound on any taxi's load at an optimum of cost + weight * sum_v load_v^2.

    Moving a passenger from a taxi of load k to the least-loaded other taxi (load <= P // V) must
    not pay: weight (2k - 1) <= weight (2 L + 1) + range(cost), so k <= P // V + 1 + range / 2w.
    """
    nv, npas = cost.shape
    if weight <= 0 or npas == 0:
        return npas
    spread = float(cost.max() - cost.min())
    return int(min(npas, npas // nv + 2 + int(np.ceil(spread / (2 * weight)))))


def solve_linear_load(
    problem: AssignmentProblem, objective: LinearLoadObjective, tie_seed: int | None = None
) -> AssignmentResult:
    """Exact level 1 for linear + convex-load objectives as a linear assignment (see module doc)."""
    t0 = time.perf_counter()
    nv, npas = problem.n_taxis, problem.n_passengers
    cost = objective.cost_matrix(problem)
    if tie_seed is not None:
        cost = cost + tie_perturbation(nv, npas, tie_seed)
    w = float(objective.load_weight)
    if npas == 0:
        return AssignmentResult(np.zeros(0, dtype=np.int64), "optimal", 0.0, 0.0, 0.0)
    t1 = time.perf_counter()
    if w <= 0:
        taxi_of = spread_argmin(cost)
    else:
        k = max_useful_load(cost, w)
        marginal = w * (2 * np.arange(1, k + 1) - 1)  # slot k of a taxi costs w(2k-1)
        big = (cost.T[:, :, None] + marginal[None, None, :]).reshape(npas, nv * k)
        rows, cols = linear_sum_assignment(big)
        taxi_of = np.empty(npas, dtype=np.int64)
        taxi_of[rows] = cols // k
    load = np.bincount(taxi_of, minlength=nv)
    value = float(cost[taxi_of, np.arange(npas)].sum() + w * (load.astype(float) ** 2).sum())
    t2 = time.perf_counter()
    return AssignmentResult(
        taxi_of, "optimal", value, t1 - t0, t2 - t1, info={"method": "linear-assignment"}
    )


def spread_argmin(cost: np.ndarray) -> np.ndarray:
    """Each passenger (column) to a cheapest taxi (row); among equally cheap taxis the one with the
    fewest passengers so far, then the smallest index. Every choice is optimal for a purely linear
    objective; spreading ties avoids stacking a whole batch on the first of many identical taxis
    (which a MILP solver's vertex choice rarely does either)."""
    nv, npas = cost.shape
    best = cost.min(axis=0)
    load = np.zeros(nv, dtype=np.int64)
    taxi_of = np.empty(npas, dtype=np.int64)
    for p in range(npas):
        tied = np.flatnonzero(cost[:, p] <= best[p] + 1e-9)
        v = int(tied[np.argmin(load[tied])])
        taxi_of[p] = v
        load[v] += 1
    return taxi_of
