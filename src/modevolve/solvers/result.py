"""Solver-neutral solve status, result record and backend protocol."""

from __future__ import annotations

import time
from abc import ABC, abstractmethod
from collections.abc import Callable
from dataclasses import dataclass
from enum import Enum
from typing import Any

import numpy as np

from modevolve.solvers.model import CompiledModel, Model

__all__ = ["Backend", "Solution", "SolveOptions", "SolveResult", "SolveStatus"]


class SolveStatus(Enum):
    """Outcome of a solve; only OPTIMAL and TIME_LIMIT_FEASIBLE carry a solution."""

    OPTIMAL = "optimal"
    TIME_LIMIT_FEASIBLE = "time_limit_feasible"  # stopped by the time limit with an incumbent
    TIME_LIMIT_NO_SOLUTION = "time_limit_no_solution"
    WORK_LIMIT_FEASIBLE = "work_limit_feasible"  # stopped by a node limit with an incumbent
    WORK_LIMIT_NO_SOLUTION = "work_limit_no_solution"
    INFEASIBLE = "infeasible"
    UNBOUNDED = "unbounded"
    ERROR = "error"

    @property
    def has_solution(self) -> bool:
        return self is SolveStatus.OPTIMAL or self.value.endswith("_limit_feasible")

    @property
    def limited(self) -> bool:
        """Stopped by a limit (time or work) rather than by proving optimality."""
        return self.value.startswith(("time_limit_", "work_limit_"))


@dataclass(frozen=True, eq=False)
class SolveResult:
    """What a backend returns.

    `values` covers the original model's variables only (auxiliary columns are dropped), with
    integer variables rounded to exact integers; None when there is no solution.  `objective` is
    the solver's value of the compiled objective (equal to the model objective at `values` up to
    tolerances); `bound` the best proven bound.  Times in seconds: `build_s` = compile + loading
    the backend, `solve_s` = the backend's solve, `wall_s` = the whole call.  `n_vars`/`n_rows`
    are the compiled MILP's sizes (auxiliaries included).
    """

    status: SolveStatus
    objective: float | None
    values: np.ndarray | None
    mip_gap: float | None
    bound: float | None
    wall_s: float
    build_s: float
    solve_s: float
    nodes: int
    n_vars: int
    n_rows: int
    backend: str
    message: str

    @property
    def has_solution(self) -> bool:
        return self.status.has_solution

    @classmethod
    def of(
        cls,
        cm: CompiledModel,
        backend: str,
        status: SolveStatus,
        message: str,
        times: tuple[float, float, float],
        solution: Solution | None = None,
        nodes: int = 0,
    ) -> SolveResult:
        """A result of the compiled model `cm` (its sizes); `times`: (t0 of the call, build_s,
        solve_s), `wall_s` is measured from t0."""
        t0, build_s, solve_s = times
        return cls(
            status=status,
            objective=solution.objective if solution else None,
            values=solution.values if solution else None,
            mip_gap=solution.mip_gap if solution else None,
            bound=solution.bound if solution else None,
            wall_s=time.perf_counter() - t0,
            build_s=build_s,
            solve_s=solve_s,
            nodes=nodes,
            n_vars=cm.n_cols,
            n_rows=cm.n_rows,
            backend=backend,
            message=message,
        )


@dataclass(frozen=True, slots=True)
class Solution:
    """What a backend read of its solution: original variables' values, objective, gap, bound."""

    values: np.ndarray
    objective: float
    mip_gap: float
    bound: float


@dataclass(frozen=True, slots=True)
class SolveOptions:
    """The options of `Backend.solve`, handed to a backend's `_solve`."""

    time_limit: float | None = None
    mip_rel_gap: float | None = None
    threads: int | None = None
    seed: int | None = None
    verbose: bool = False
    node_limit: int | None = None
    start: np.ndarray | None = None


class Backend(ABC):
    """A MILP backend: solves a `Model` (compiled on the fly) or a `CompiledModel`."""

    name: str

    def solve(
        self,
        model: Model | CompiledModel,
        *,
        time_limit: float | None = None,
        mip_rel_gap: float | None = None,
        threads: int | None = None,
        seed: int | None = None,
        verbose: bool = False,
        node_limit: int | None = None,
        start: np.ndarray | None = None,
    ) -> SolveResult:
        """Compile (if given a Model), load, solve. `node_limit`: a deterministic work limit
        (branch-and-bound nodes); `start`: a feasible value for each original variable, given to
        the solver as a MIP start. A failure of the solver itself raises SolverError."""
        t0 = time.perf_counter()
        cm = model.compile() if isinstance(model, Model) else model
        options = SolveOptions(time_limit, mip_rel_gap, threads, seed, verbose, node_limit, start)
        return self._solve(cm, options, t0)

    @abstractmethod
    def _solve(self, cm: CompiledModel, options: SolveOptions, t0: float) -> SolveResult:
        """Solve the compiled model; `t0` is when `solve` was called (for `wall_s`)."""


def classify_stop(
    code: Any,
    has_sol: bool,
    *,
    optimal: Any,
    infeasible: Any,
    unbounded: Any,
    time_limit: Any,
    error: Callable[[], str],
    work_limit: Any = None,
) -> tuple[SolveStatus, str, bool]:
    """Status, message and whether a solution is to be read, for a backend's stop `code`
    compared (==) with the backend's own codes; any other code is an ERROR worded by `error`."""
    if code == optimal:
        return SolveStatus.OPTIMAL, "optimal", has_sol
    if code == infeasible:
        return SolveStatus.INFEASIBLE, "infeasible", False
    if code == unbounded:
        return SolveStatus.UNBOUNDED, "unbounded", False
    if code == time_limit:
        if has_sol:
            return SolveStatus.TIME_LIMIT_FEASIBLE, "time limit reached with incumbent", has_sol
        return SolveStatus.TIME_LIMIT_NO_SOLUTION, "time limit reached, no solution", has_sol
    if work_limit is not None and code == work_limit:
        if has_sol:
            return SolveStatus.WORK_LIMIT_FEASIBLE, "node limit reached with incumbent", has_sol
        return SolveStatus.WORK_LIMIT_NO_SOLUTION, "node limit reached, no solution", has_sol
    return SolveStatus.ERROR, error(), False


def rounded_values(cm: CompiledModel, x: np.ndarray) -> np.ndarray:
    """The original variables' values of `x` (a view), integer ones rounded in place."""
    values = x[: cm.n_orig]
    ints = cm.integer[: cm.n_orig]
    values[ints] = np.rint(values[ints]) + 0.0  # + 0.0 turns -0.0 into 0.0
    return values
