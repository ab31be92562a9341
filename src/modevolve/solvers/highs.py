"""HiGHS backend (default): loads a compiled MILP in bulk through one `HighsLp` and solves it."""

from __future__ import annotations

import math
import os
import sys
import threading
import time
from typing import Any

import highspy
import numpy as np

from modevolve.errors import SolverError
from modevolve.solvers.model import CompiledModel
from modevolve.solvers.result import (
    Backend,
    Solution,
    SolveOptions,
    SolveResult,
    SolveStatus,
    classify_stop,
    rounded_values,
)

__all__ = ["HighsBackend"]

_LOCK = threading.Lock()
_state: dict[str, Any] = {"banner_done": False, "threads": None}


def _new_highs(highspy: Any) -> Any:
    """A Highs instance.  The first one per process prints a banner to fd 1 before any option
    can be set; we point fd 1 at /dev/null for that one constructor call (output of other threads
    during that millisecond is lost too)."""
    if _state["banner_done"]:
        return highspy.Highs()
    with _LOCK:
        if _state["banner_done"]:
            return highspy.Highs()
        _state["banner_done"] = True
        try:
            sys.stdout.flush()
            saved = os.dup(1)
        except (OSError, ValueError, AttributeError):
            return highspy.Highs()
        devnull = os.open(os.devnull, os.O_WRONLY)
        try:
            os.dup2(devnull, 1)
            h = highspy.Highs()
        finally:
            os.dup2(saved, 1)
            os.close(saved)
            os.close(devnull)
        return h


def _set(h: Any, highspy: Any, name: str, value: Any) -> None:
    if h.setOptionValue(name, value) != highspy.HighsStatus.kOk:
        raise SolverError(f"HiGHS rejected option {name}={value!r}")


class HighsBackend(Backend):
    """Solve with HiGHS (highspy).  Stateless between solves; safe to reuse.

    lp_first: for a MIP, first solve the LP relaxation with the simplex method (no presolve);
    if its vertex is integral it is the MIP optimum and is returned at once.  Level-1
    assignments with convex load increments have a totally unimodular matrix, so this skips
    HiGHS' MIP presolve/heuristics (most of the time on such models).  Otherwise the MIP is
    solved as usual with the remaining time.
    """

    name = "highs"

    def __init__(self, lp_first: bool = True) -> None:
        self.lp_first = lp_first

    @staticmethod
    def available() -> bool:
        return True  # highspy is a dependency, imported with this module

    def _solve(self, cm: CompiledModel, options: SolveOptions, t0: float) -> SolveResult:
        """Load and solve; failures are a status + message, a HiGHS failure (bad option, model
        rejected, exception) a SolverError."""
        time_limit, threads = options.time_limit, options.threads
        if cm.n_cols == 0:
            return _empty_result(cm, t0, self.name)
        t_load = time.perf_counter()
        try:
            h = _new_highs(highspy)
            _set(h, highspy, "output_flag", bool(options.verbose))
            if time_limit is not None:
                _set(h, highspy, "time_limit", float(time_limit))
            if options.mip_rel_gap is not None:
                _set(h, highspy, "mip_rel_gap", float(options.mip_rel_gap))
            if options.seed is not None:
                _set(h, highspy, "random_seed", int(options.seed))
            if threads is not None:
                _set(h, highspy, "threads", int(threads))
            if options.node_limit is not None:
                _set(h, highspy, "mip_max_nodes", int(options.node_limit))
            int_idx = np.flatnonzero(cm.integer).astype(np.int32)
            is_mip = len(int_idx) > 0
            st = h.passModel(_highs_lp(cm, highspy))
            if st == highspy.HighsStatus.kError:
                raise SolverError("HiGHS rejected the model (passModel returned kError)")
            build_s = cm.compile_s + time.perf_counter() - t_load
            t1 = time.perf_counter()
            if is_mip and self.lp_first:
                _set(h, highspy, "presolve", "off")
                _set(h, highspy, "solver", "simplex")
                _run(h, highspy, threads)
                ms = h.getModelStatus()
                if ms == highspy.HighsModelStatus.kOptimal and _integral(_col_values(h), int_idx):
                    solve_s = time.perf_counter() - t1
                    return _result(h, highspy, cm, ms, False, t0, build_s, solve_s, self.name)
                if ms == highspy.HighsModelStatus.kInfeasible:  # relaxation infeasible
                    solve_s = time.perf_counter() - t1
                    return _result(h, highspy, cm, ms, True, t0, build_s, solve_s, self.name)
                h.clearSolver()  # HiGHS would take the fractional LP point as a (buggy) MIP start
                _set(h, highspy, "presolve", "choose")
                _set(h, highspy, "solver", "choose")
                if time_limit is not None:
                    left = float(time_limit) - (time.perf_counter() - t1)
                    _set(h, highspy, "time_limit", max(left, 1e-3))
            if is_mip:
                kint = np.full(len(int_idx), int(highspy.HighsVarType.kInteger), dtype=np.uint8)
                if h.changeColsIntegrality(len(int_idx), int_idx, kint) != highspy.HighsStatus.kOk:
                    raise SolverError("HiGHS rejected the integrality of the model")
                if options.start is not None:  # a partial start: HiGHS completes the auxiliaries
                    vals = np.asarray(options.start, dtype=np.float64)[: cm.n_orig]
                    idx = np.arange(len(vals), dtype=np.int32)
                    h.setSolution(len(vals), idx, vals)
            _run(h, highspy, threads)
            ms = h.getModelStatus()
            if ms == highspy.HighsModelStatus.kUnboundedOrInfeasible:
                _set(h, highspy, "presolve", "off")  # the simplex without presolve can tell
                _run(h, highspy, threads)
                ms = h.getModelStatus()
            solve_s = time.perf_counter() - t1
            return _result(h, highspy, cm, ms, is_mip, t0, build_s, solve_s, self.name)
        except SolverError:
            raise
        except Exception as exc:  # a highspy exception is a backend failure, never a status
            raise SolverError(f"HiGHS failed: {type(exc).__name__}: {exc}") from exc


def _run(h: Any, highspy: Any, threads: int | None) -> None:
    """h.run(); a new `threads` value rebuilds HiGHS' process-wide scheduler, so do not change
    it while another thread of this process is inside a HiGHS solve."""
    with _LOCK:
        if threads is not None and _state["threads"] not in (None, threads):
            highspy.Highs.resetGlobalScheduler(True)
        if threads is not None or _state["threads"] is None:
            _state["threads"] = threads if threads is not None else "auto"
    h.run()


def _col_values(h: Any) -> np.ndarray:
    col = h.getSolution().col_value
    return np.fromiter(col, dtype=np.float64, count=len(col))


def _integral(x: np.ndarray, int_idx: np.ndarray, tol: float = 1e-7) -> bool:
    xi = x[int_idx]
    return bool(np.all(np.abs(xi - np.rint(xi)) <= tol))


def _highs_lp(cm: CompiledModel, highspy: Any) -> Any:
    """The continuous part of the model as a HighsLp (integrality is set afterwards in bulk)."""
    lp = highspy.HighsLp()
    lp.num_col_ = cm.n_cols
    lp.num_row_ = cm.n_rows
    lp.col_cost_ = cm.col_cost
    lp.col_lower_ = cm.col_lower
    lp.col_upper_ = cm.col_upper
    lp.row_lower_ = cm.rows.lower
    lp.row_upper_ = cm.rows.upper
    lp.offset_ = cm.offset
    a = lp.a_matrix_
    a.format_ = highspy.MatrixFormat.kRowwise
    a.num_col_ = cm.n_cols
    a.num_row_ = cm.n_rows
    a.start_ = cm.rows.indptr.astype(np.int32)
    a.index_ = cm.rows.indices.astype(np.int32)
    a.value_ = cm.rows.data
    lp.a_matrix_ = a
    return lp


def _result(
    h: Any,
    highspy: Any,
    cm: CompiledModel,
    ms: Any,
    is_mip: bool,
    t0: float,
    build_s: float,
    solve_s: float,
    backend: str,
) -> SolveResult:
    M = highspy.HighsModelStatus
    info = h.getInfo()
    has_sol = info.primal_solution_status == highspy.SolutionStatus.kSolutionStatusFeasible
    sign = cm.objective_sign
    if ms == M.kModelEmpty:
        status, msg, has_sol = SolveStatus.OPTIMAL, "optimal (empty model)", True
    else:
        status, msg, has_sol = classify_stop(
            ms,
            has_sol,
            optimal=M.kOptimal,
            infeasible=M.kInfeasible,
            unbounded=M.kUnbounded,
            time_limit=M.kTimeLimit,
            work_limit=M.kSolutionLimit,
            error=lambda: f"HiGHS stopped with model status {h.modelStatusToString(ms)}",
        )
    if status is SolveStatus.OPTIMAL and not is_mip and cm.integer.any():
        msg = "optimal (integral LP relaxation)"
    sol = None
    if has_sol:
        x = _col_values(h)
        # the objective of exactly the point returned (HiGHS' own value can lag after presolve)
        objective = sign * (float(cm.col_cost @ x) + cm.offset)
        values = rounded_values(cm, x)
        gap = float(info.mip_gap) if is_mip else 0.0
        bound = sign * float(info.mip_dual_bound) if is_mip else objective
        sol = Solution(values, objective, gap, bound)
        if status is SolveStatus.TIME_LIMIT_FEASIBLE and math.isfinite(gap):
            msg += f" (gap {100 * gap:.3g}%)"
    nodes = max(0, int(info.mip_node_count)) if is_mip else 0
    return SolveResult.of(cm, backend, status, msg, (t0, build_s, solve_s), sol, nodes)


def _empty_result(cm: CompiledModel, t0: float, backend: str) -> SolveResult:
    """A model without columns: feasible iff every (empty) row admits 0."""
    ok = bool(np.all(cm.rows.lower <= 0.0) and np.all(cm.rows.upper >= 0.0))
    times = (t0, cm.compile_s, 0.0)
    if not ok:
        msg = "infeasible (constant rows violated)"
        return SolveResult.of(cm, backend, SolveStatus.INFEASIBLE, msg, times)
    obj = cm.objective_sign * cm.offset
    sol = Solution(np.zeros(0), obj, 0.0, obj)
    return SolveResult.of(cm, backend, SolveStatus.OPTIMAL, "optimal (no variables)", times, sol)
