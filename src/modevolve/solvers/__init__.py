"""Backend-neutral MILP layer: expression IR, exact compile to MILP, HiGHS / Gurobi backends.

Typical use::

    m = Model()
    idx = m.add_binaries(n_taxis * n_pass)              # y[v, p] at v * n_pass + p
    m.add_rows(indptr, idx_by_passenger, 1.0, 1.0, 1.0)  # each passenger exactly one taxi
    m.set_objective(quicksum(...), "min")               # or the add_* fast path
    res = get_backend().solve(m, time_limit=1.0)
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from modevolve.errors import SolverError
from modevolve.lazy import lazy_exports
from modevolve.optional import unusable

#: Public name -> the module that defines it (imported on first access: `modevolve.lazy`).
_EXPORTS = {
    **dict.fromkeys(
        ("Expr", "LinExpr", "NonlinearExpr", "NonlinearExpressionError", "Var"), "expr"
    ),
    **dict.fromkeys(("ExprSummary", "describe", "evaluate"), "expr_eval"),
    **dict.fromkeys(("abs_", "max_", "min_", "quicksum"), "expr_functions"),
    **dict.fromkeys(("CompiledModel", "Model"), "model"),
    **dict.fromkeys(("Backend", "SolveResult", "SolveStatus"), "result"),
}

__getattr__, __dir__ = lazy_exports(__name__, _EXPORTS)

if TYPE_CHECKING:
    from modevolve.solvers.expr import Expr, LinExpr, NonlinearExpr, NonlinearExpressionError, Var
    from modevolve.solvers.expr_eval import ExprSummary, describe, evaluate
    from modevolve.solvers.expr_functions import abs_, max_, min_, quicksum
    from modevolve.solvers.model import CompiledModel, Model
    from modevolve.solvers.result import Backend, SolveResult, SolveStatus

__all__ = [
    "Backend",
    "CompiledModel",
    "Expr",
    "ExprSummary",
    "LinExpr",
    "Model",
    "NonlinearExpr",
    "NonlinearExpressionError",
    "SolveResult",
    "SolveStatus",
    "Var",
    "abs_",
    "available_backends",
    "describe",
    "evaluate",
    "get_backend",
    "max_",
    "min_",
    "quicksum",
    "require_backend",
    "solve",
]

_NAMES = ("highs", "gurobi")


def get_backend(name: str = "highs") -> Backend:
    """The backend called `name` ('highs' or 'gurobi'); SolverError if it cannot be used."""
    from modevolve.solvers import gurobi, highs  # highspy loads with its module

    key = name.strip().lower()
    if key == "highs":
        return highs.HighsBackend()
    if key == "gurobi":
        if not gurobi.available():
            raise SolverError(
                "Gurobi backend unavailable: gurobipy is not installed or has no working licence"
            )
        return gurobi.GurobiBackend()
    raise SolverError(f"unknown solver backend {name!r}; choose one of {', '.join(_NAMES)}")


def require_backend(name: str) -> None:
    """Check before any work that backend `name` can solve; a one-line SolverError if not."""
    key = name.strip().lower()
    if key == "highs":
        return
    if key == "gurobi":
        from modevolve.solvers import gurobi

        if gurobi.available():
            return
        why = unusable("gurobipy", "--backend gurobi needs gurobipy", gurobi.INSTALL)
        if why is not None:
            raise SolverError(f"{why}; or use --backend highs (no licence needed)")
        raise SolverError(
            "--backend gurobi: gurobipy is installed but cannot solve (no valid licence?); "
            "use --backend highs (no licence needed)"
        )
    raise SolverError(f"unknown solver backend {name!r}; choose one of {', '.join(_NAMES)}")


def available_backends() -> list[str]:
    """Names of the backends usable in this environment."""
    from modevolve.solvers import gurobi, highs  # highspy loads with its module

    out = ["highs"] if highs.HighsBackend.available() else []
    if gurobi.available():
        out.append("gurobi")
    return out


def solve(model: Model | CompiledModel, backend: str = "highs", **options: object) -> SolveResult:
    """Shorthand for `get_backend(backend).solve(model, **options)`."""
    return get_backend(backend).solve(model, **options)  # type: ignore[arg-type]
