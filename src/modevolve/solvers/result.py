"""Solver-neutral solve status, result record and backend protocol."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from enum import Enum
from typing import TYPE_CHECKING, Any, Protocol

import numpy as np

if TYPE_CHECKING:
    from modevolve.solvers.model import CompiledModel, Model

__all__ = ["Backend", "SolveResult", "SolveStatus"]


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
        return self in (
            SolveStatus.OPTIMAL,
            SolveStatus.TIME_LIMIT_FEASIBLE,
            SolveStatus.WORK_LIMIT_FEASIBLE,
        )

    @property
    def limited(self) -> bool:
        """Stopped by a limit (time or work) rather than by proving optimality."""
        return self in (
            SolveStatus.TIME_LIMIT_FEASIBLE,
            SolveStatus.TIME_LIMIT_NO_SOLUTION,
            SolveStatus.WORK_LIMIT_FEASIBLE,
            SolveStatus.WORK_LIMIT_NO_SOLUTION,
        )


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


class Backend(Protocol):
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
        """`node_limit`: a deterministic work limit (branch-and-bound nodes); `start`: a
        feasible value for each original variable, given to the solver as a MIP start."""
        ...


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
