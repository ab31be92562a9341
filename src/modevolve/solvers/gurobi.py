"""Optional Gurobi backend with the HiGHS backend's interface; gurobipy is imported lazily here."""

from __future__ import annotations

import functools
import time
from typing import Any

import numpy as np

from modevolve.errors import SolverError
from modevolve.optional import unusable
from modevolve.solvers.model import CompiledModel
from modevolve.solvers.result import (
    Backend,
    Solution,
    SolveOptions,
    SolveResult,
    classify_stop,
    rounded_values,
)

__all__ = ["GurobiBackend", "available"]


INSTALL = "pip install 'modevolve[gurobi]'"


def _gurobipy() -> Any:
    """The `gurobipy` module, or a one-line SolverError (missing, or installed but broken)."""
    why = unusable("gurobipy", "the Gurobi backend needs gurobipy", INSTALL)
    if why is not None:
        raise SolverError(why)
    import gurobipy  # optional extra

    return gurobipy


@functools.cache
def available() -> bool:
    """True when gurobipy imports and a licence lets it solve a tiny model."""
    try:
        gp = _gurobipy()
    except SolverError:
        return False
    try:
        with gp.Env(empty=True) as env:
            env.setParam("OutputFlag", 0)
            env.start()
            with gp.Model(env=env) as m:
                m.addVar(ub=1.0, obj=-1.0, vtype=gp.GRB.BINARY)
                m.optimize()
                return bool(m.Status == gp.GRB.OPTIMAL)
    except Exception:  # no licence, expired licence, broken install: all mean "not available"
        return False


class GurobiBackend(Backend):
    """Solve with Gurobi.  Each solve uses its own environment, disposed afterwards."""

    name = "gurobi"

    @staticmethod
    def available() -> bool:
        return available()

    def _solve(self, cm: CompiledModel, options: SolveOptions, t0: float) -> SolveResult:
        """Load and solve; Gurobi errors raise SolverError."""
        gp = _gurobipy()
        GRB = gp.GRB
        t_load = time.perf_counter()
        try:
            with gp.Env(empty=True) as env:
                env.setParam("OutputFlag", 1 if options.verbose else 0)
                env.start()
                with gp.Model(env=env) as m:
                    if options.time_limit is not None:
                        m.Params.TimeLimit = float(options.time_limit)
                    if options.mip_rel_gap is not None:
                        m.Params.MIPGap = float(options.mip_rel_gap)
                    if options.threads is not None:
                        m.Params.Threads = int(options.threads)
                    if options.seed is not None:
                        m.Params.Seed = int(options.seed)
                    if options.node_limit is not None:
                        m.Params.NodeLimit = float(options.node_limit)
                    x = _load(gp, m, cm)
                    if options.start is not None:
                        vals = np.full(cm.n_cols, GRB.UNDEFINED)
                        vals[: cm.n_orig] = np.asarray(options.start, dtype=np.float64)[: cm.n_orig]
                        x.Start = vals
                    build_s = cm.compile_s + time.perf_counter() - t_load
                    t1 = time.perf_counter()
                    m.optimize()
                    if m.Status == GRB.INF_OR_UNBD:
                        m.Params.DualReductions = 0
                        m.reset()
                        m.optimize()
                    solve_s = time.perf_counter() - t1
                    return _result(gp, m, x, cm, t0, build_s, solve_s)
        except SolverError:
            raise
        except Exception as exc:
            raise SolverError(f"Gurobi failed: {type(exc).__name__}: {exc}") from exc


def _load(gp: Any, m: Any, cm: CompiledModel) -> Any:
    GRB = gp.GRB
    big = GRB.INFINITY
    vtype = np.where(cm.integer, GRB.INTEGER, GRB.CONTINUOUS)
    x = m.addMVar(
        cm.n_cols,
        lb=np.clip(cm.col_lower, -big, big),
        ub=np.clip(cm.col_upper, -big, big),
        obj=cm.col_cost,
        vtype=vtype,
    )
    m.ModelSense = GRB.MINIMIZE
    m.ObjCon = cm.offset
    r = cm.rows
    xs = x.tolist()
    ip = r.indptr.tolist()
    ix = r.indices.tolist()
    dv = r.data.tolist()
    for i in range(r.n):
        s, e = ip[i], ip[i + 1]
        expr = gp.LinExpr(dv[s:e], [xs[j] for j in ix[s:e]])
        lo, hi = float(r.lower[i]), float(r.upper[i])
        if lo == hi:
            m.addLConstr(expr, GRB.EQUAL, lo)
            continue
        if lo > -big:
            m.addLConstr(expr, GRB.GREATER_EQUAL, lo)
        if hi < big:
            m.addLConstr(expr, GRB.LESS_EQUAL, hi)
    m.update()
    return x


def _result(
    gp: Any, m: Any, x: Any, cm: CompiledModel, t0: float, build_s: float, solve_s: float
) -> SolveResult:
    GRB = gp.GRB
    st = m.Status
    has_sol = m.SolCount > 0
    status, msg, has_sol = classify_stop(
        st,
        has_sol,
        optimal=GRB.OPTIMAL,
        infeasible=GRB.INFEASIBLE,
        unbounded=GRB.UNBOUNDED,
        time_limit=GRB.TIME_LIMIT,
        error=lambda: f"Gurobi stopped with status code {st}",
        work_limit=GRB.NODE_LIMIT,
    )
    sign = cm.objective_sign
    is_mip = bool(m.IsMIP)
    sol = None
    if has_sol:
        values = rounded_values(cm, np.asarray(x.X, dtype=np.float64)[: cm.n_orig].copy())
        objective = sign * float(m.ObjVal)
        gap = float(m.MIPGap) if is_mip else 0.0
        sol = Solution(values, objective, gap, sign * float(m.ObjBound) if is_mip else objective)
    nodes = int(m.NodeCount) if is_mip else 0
    return SolveResult.of(cm, "gurobi", status, msg, (t0, build_s, solve_s), sol, nodes)
