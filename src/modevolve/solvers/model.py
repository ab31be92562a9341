"""Backend-neutral MILP model: variables, linear rows, an objective, and exact `compile()`.

The objective is the `set_objective` expression plus every `add_linear_objective` /
`add_convex_square(s)` term (the vectorised fast path for hand-written objectives), all in the
model's sense.  `compile()` lowers it to a pure MILP (`CompiledModel`) that any backend can load
from arrays.  Columns 0..n_vars-1 of the compiled model are the model's own variables, in order;
auxiliary columns follow.
"""

from __future__ import annotations

import bisect
import math
import time
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from modevolve.solvers._lowering import Lowering
from modevolve.solvers._rows import CsrRows, Grow, RowStore, csr_from_coo
from modevolve.solvers.expr import Expr, NonlinearExpressionError, Var, as_number, parts_of
from modevolve.solvers.expr_eval import evaluate

__all__ = ["CompiledModel", "Model"]

_SENSES = {"min": "min", "minimize": "min", "max": "max", "maximize": "max"}
_ROW_SENSES = {"<=": "<=", ">=": ">=", "==": "==", "=": "=="}


@dataclass(frozen=True, eq=False)
class CompiledModel:
    """A pure MILP: minimise col_cost . x + offset s.t. rows, bounds, integrality.

    The arrays always describe a minimisation; for a `max` model they hold the negated objective
    and `maximize` is True, so the original objective value is `objective_sign * solver value`.
    """

    n_orig: int
    col_cost: np.ndarray
    col_lower: np.ndarray
    col_upper: np.ndarray
    integer: np.ndarray
    rows: CsrRows
    offset: float
    maximize: bool
    compile_s: float
    stats: dict[str, int] = field(default_factory=dict)

    @property
    def n_cols(self) -> int:
        return len(self.col_cost)

    @property
    def n_rows(self) -> int:
        return self.rows.n

    @property
    def objective_sign(self) -> float:
        return -1.0 if self.maximize else 1.0


class Model:
    """A MILP under construction (see module docstring for the objective's parts)."""

    max_product_terms: int = 200_000  # cap on pairwise terms when expanding products/squares

    def __init__(self, name: str = "model") -> None:
        self.name = name
        self._lb = Grow(np.float64)
        self._ub = Grow(np.float64)
        self._bin = Grow(np.bool_)
        self._var_cache: dict[int, Var] = {}
        self._names: dict[int, str] = {}
        self._name_starts: list[int] = []
        self._name_blocks: list[tuple[int, int, str]] = []
        self._rows = RowStore()
        self._nl_rows: list[tuple[Expr, float, float]] = []
        self._objective: Any = 0.0
        self._sense = "min"
        self._lin_obj: list[tuple[np.ndarray, np.ndarray]] = []
        self._squares: list[tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]] = []
        self._version = 0
        self._compiled: CompiledModel | None = None
        self._compiled_version = -1

    # ------------------------------------------------------------------ variables

    @property
    def n_vars(self) -> int:
        return self._lb.n

    @property
    def n_rows(self) -> int:
        """Linear rows added so far (rows from nonlinear constraints are added by compile)."""
        return self._rows.n

    @property
    def sense(self) -> str:
        return self._sense

    @property
    def lower_bounds(self) -> np.ndarray:
        return _readonly(self._lb.view())

    @property
    def upper_bounds(self) -> np.ndarray:
        return _readonly(self._ub.view())

    @property
    def is_binary(self) -> np.ndarray:
        return _readonly(self._bin.view())

    def add_var(
        self, lb: float = 0.0, ub: float = math.inf, binary: bool = False, name: str | None = None
    ) -> Var:
        """One variable; a binary one has bounds [max(lb, 0), min(ub, 1)]."""
        if binary:
            lb, ub = max(float(lb), 0.0), min(float(ub), 1.0)
        lb, ub = float(lb), float(ub)
        if math.isnan(lb) or math.isnan(ub) or lb > ub or lb == math.inf or ub == -math.inf:
            raise ValueError(f"invalid bounds [{lb}, {ub}] for variable {name or self.n_vars}")
        i = self.n_vars
        self._lb.append(lb)
        self._ub.append(ub)
        self._bin.append(binary)
        if name is not None:
            self._names[i] = name
        self._touch()
        return self.var(i)

    def add_vars(
        self,
        n: int,
        lb: Any = 0.0,
        ub: Any = math.inf,
        binary: bool = False,
        name_prefix: str = "x",
    ) -> np.ndarray:
        """n variables at once (bounds scalars or length-n arrays); returns their indices."""
        n = int(n)
        if n < 0:
            raise ValueError("n must be >= 0")
        lo = np.broadcast_to(np.asarray(lb, dtype=np.float64), (n,))
        hi = np.broadcast_to(np.asarray(ub, dtype=np.float64), (n,))
        if binary:
            lo, hi = np.maximum(lo, 0.0), np.minimum(hi, 1.0)
        if np.isnan(lo).any() or np.isnan(hi).any() or (lo > hi).any():
            raise ValueError("invalid variable bounds (nan or lb > ub)")
        start = self.n_vars
        self._lb.extend(lo, n)
        self._ub.extend(hi, n)
        self._bin.extend(binary, n)
        if n:
            self._name_starts.append(start)
            self._name_blocks.append((start, start + n, name_prefix))
        self._touch()
        return np.arange(start, start + n, dtype=np.int64)

    def add_binaries(self, n: int, name_prefix: str = "y") -> np.ndarray:
        """n binary variables; returns their indices (use `var(i)` for expression objects)."""
        return self.add_vars(n, 0.0, 1.0, binary=True, name_prefix=name_prefix)

    def var(self, i: Any) -> Var:
        """The (cached) `Var` of index i."""
        v = self._var_cache.get(i)
        if v is None:
            i = int(i)
            if not 0 <= i < self.n_vars:
                raise IndexError(f"variable index {i} out of range (model has {self.n_vars})")
            v = self._var_cache.get(i)
            if v is None:
                v = Var(self, i, bool(self._bin.item(i)))
                self._var_cache[i] = v
        return v

    def vars(self, indices: Any) -> list[Var]:
        """`Var` objects for an iterable/array of indices."""
        return [self.var(int(i)) for i in np.asarray(indices).ravel()]

    def var_name(self, i: int) -> str:
        if i in self._names:
            return self._names[i]
        k = bisect.bisect_right(self._name_starts, i) - 1
        if k >= 0:
            start, stop, prefix = self._name_blocks[k]
            if i < stop:
                return f"{prefix}[{i - start}]"
        return f"x[{i}]"

    # ------------------------------------------------------------------ constraints

    def add_constraint(self, lhs: Any, sense: str, rhs: Any = 0.0) -> None:
        """lhs <sense> rhs with sense in '<=', '>=', '=='; nonlinear terms are lowered exactly."""
        op = _ROW_SENSES.get(sense)
        if op is None:
            raise ValueError(f"constraint sense must be '<=', '>=' or '==', not {sense!r}")
        if isinstance(lhs, Expr) or isinstance(rhs, Expr):
            e = lhs - rhs
        else:
            a, b = as_number(lhs), as_number(rhs)
            if a is None or b is None:
                raise TypeError("constraint sides must be expressions or numbers")
            e = a - b
        self._check_owner(e)
        lo, hi = {"<=": (-math.inf, 0.0), ">=": (0.0, math.inf), "==": (0.0, 0.0)}[op]
        lin, const, nodes = parts_of(e)
        if nodes:
            self._nl_rows.append((e, lo, hi))
        else:
            row = {j: c for j, c in lin.items() if c != 0.0}
            if not all(math.isfinite(c) for c in row.values()) or not math.isfinite(const):
                raise ValueError("constraint has a non-finite coefficient")
            self._rows.add(row, lo - const, hi - const)
        self._touch()

    def add_rows(self, indptr: Any, indices: Any, data: Any, lower: Any, upper: Any) -> np.ndarray:
        """Many linear rows lower <= A x <= upper, A in CSR form; returns their row indices.

        `data`, `lower` and `upper` may be scalars (broadcast); duplicate entries are summed.
        """
        ip = np.asarray(indptr, dtype=np.int64)
        ix = np.asarray(indices, dtype=np.int64)
        dv = np.array(np.broadcast_to(np.asarray(data, dtype=np.float64), ix.shape))
        m = len(ip) - 1
        if m < 0 or ip[0] != 0 or (np.diff(ip) < 0).any() or ip[-1] != len(ix):
            raise ValueError("add_rows: indptr must start at 0, be non-decreasing, end at nnz")
        if len(ix) and (ix.min() < 0 or ix.max() >= self.n_vars):
            raise ValueError("add_rows: variable index out of range")
        if not np.isfinite(dv).all():
            raise ValueError("add_rows: non-finite coefficient")
        lo = np.array(np.broadcast_to(np.asarray(lower, dtype=np.float64), (m,)))
        hi = np.array(np.broadcast_to(np.asarray(upper, dtype=np.float64), (m,)))
        if np.isnan(lo).any() or np.isnan(hi).any() or (lo > hi).any():
            raise ValueError("add_rows: invalid row bounds (nan or lower > upper)")
        rows = np.repeat(np.arange(m), np.diff(ip))
        key = rows * max(self.n_vars, 1) + ix
        if len(key) > 1 and len(np.unique(key)) != len(key):  # merge duplicate entries
            uk, inv = np.unique(key, return_inverse=True)
            dv = np.asarray(np.bincount(inv, weights=dv, minlength=len(uk)), np.float64)
            ip, ix, dv = csr_from_coo(uk // max(self.n_vars, 1), uk % max(self.n_vars, 1), dv, m)
        start = self._rows.n
        self._rows.add_block(CsrRows(ip, ix, dv, lo, hi))
        self._touch()
        return np.arange(start, start + m, dtype=np.int64)

    # ------------------------------------------------------------------ objective

    def set_objective(self, expr: Any, sense: str = "min") -> None:
        """Set the expression part of the objective (fast-path terms are kept) and the sense."""
        s = _SENSES.get(sense)
        if s is None:
            raise ValueError(f"objective sense must be 'min' or 'max', not {sense!r}")
        if as_number(expr) is None:
            if not isinstance(expr, Expr):
                raise TypeError(f"objective must be an expression or number, not {type(expr)}")
            self._check_owner(expr)
        self._objective = expr
        self._sense = s
        self._touch()

    def add_linear_objective(self, indices: Any, coefs: Any) -> None:
        """Objective += sum_k coefs[k] * x[indices[k]] (vectorised)."""
        ix = self._indices(indices)
        cf = np.broadcast_to(np.asarray(coefs, dtype=np.float64), ix.shape).copy()
        if not np.isfinite(cf).all():
            raise NonlinearExpressionError("add_linear_objective: non-finite coefficient")
        self._lin_obj.append((ix, cf))
        self._touch()

    def add_convex_square(
        self, indices: Any, coefs: Any, weight: float = 1.0, constant: float = 0.0
    ) -> None:
        """Objective += weight * (constant + sum_k coefs[k] * x[indices[k]])^2, x binary."""
        ix = self._indices(indices)
        self.add_convex_squares([0, len(ix)], ix, coefs, [weight], [constant])

    def add_convex_squares(
        self, indptr: Any, indices: Any, coefs: Any, weights: Any, constants: Any = None
    ) -> None:
        """Objective += sum_g weights[g] * (constants[g] + sum_{k in g} coefs[k] x[indices[k]])^2.

        Groups are CSR slices indptr[g]:indptr[g+1] (e.g. one group per taxi: its load).  With a
        positive weight (in a min model) and integer-multiple coefficients this compiles to convex
        increments: tight LP relaxation, exact at integer points.  Other cases stay exact.
        """
        ip = np.asarray(indptr, dtype=np.int64)
        ix = self._indices(indices)
        cf = np.broadcast_to(np.asarray(coefs, dtype=np.float64), ix.shape).copy()
        G = len(ip) - 1
        w = np.broadcast_to(np.asarray(weights, dtype=np.float64), (G,)).copy()
        k0 = np.zeros(G) if constants is None else np.asarray(constants, np.float64).reshape(G)
        if G < 0 or ip[0] != 0 or ip[-1] != len(ix) or (np.diff(ip) < 0).any():
            raise ValueError("add_convex_squares: bad indptr")
        if not (np.isfinite(cf).all() and np.isfinite(w).all() and np.isfinite(k0).all()):
            raise NonlinearExpressionError("add_convex_squares: non-finite coefficient")
        if len(ix) and not self.is_binary[ix].all():
            raise NonlinearExpressionError("add_convex_squares needs binary variables")
        grp = np.repeat(np.arange(G), np.diff(ip))
        self._squares.append((grp, ix, cf, k0.copy(), w))
        self._touch()

    def objective_value(self, values: Any) -> float:
        """Value of the full objective (expression + fast-path terms) at `values`."""
        x = np.asarray(values, dtype=np.float64)
        v = evaluate(self._objective, x)
        for ix, cf in self._lin_obj:
            v += float(cf @ x[ix])
        for grp, ix, cf, k0, w in self._squares:
            s = np.bincount(grp, weights=cf * x[ix], minlength=len(k0)) + k0
            v += float(w @ (s * s))
        return v

    # ------------------------------------------------------------------ compile

    def compile(self) -> CompiledModel:
        """Lower to a pure MILP; exact (same optimum); cached until the model changes."""
        if self._compiled is not None and self._compiled_version == self._version:
            return self._compiled
        t0 = time.perf_counter()
        n = self.n_vars
        lb = self._lb.view().copy()
        ub = self._ub.view().copy()
        is_bin = self._bin.view().copy()
        low = Lowering(lb, ub, is_bin, self.max_product_terms)
        sign = 1.0 if self._sense == "min" else -1.0
        low.add_objective(self._objective, sign)
        for ix, cf in self._lin_obj:
            low.cost_blocks.append((ix, sign * cf))
        if self._squares:
            offs = np.cumsum([0] + [len(s[3]) for s in self._squares[:-1]])
            low.add_squares(
                np.concatenate([s[0] + o for s, o in zip(self._squares, offs, strict=True)]),
                np.concatenate([s[1] for s in self._squares]),
                np.concatenate([s[2] for s in self._squares]),
                np.concatenate([s[3] for s in self._squares]),
                sign * np.concatenate([s[4] for s in self._squares]),
            )
        for e, lo, hi in self._nl_rows:
            low.add_constraint(e, lo, hi)
        lower, upper, integer, cost, aux_rows = low.finish()
        rows = CsrRows.concat([self._rows.csr(), aux_rows])
        if not (np.isfinite(cost).all() and math.isfinite(low.offset)):
            raise NonlinearExpressionError(
                "The objective has a non-finite coefficient (nan or inf). Check the data it "
                "multiplies with variables (e.g. distances to unreachable zones) and replace "
                "inf/nan by a large finite penalty."
            )
        if not np.isfinite(rows.data).all():
            raise NonlinearExpressionError("A constraint has a non-finite coefficient.")
        stats = {k: int(v) for k, v in low.stats.items()}
        stats["aux_cols"] = len(cost) - n
        self._compiled = CompiledModel(
            n_orig=n,
            col_cost=cost,
            col_lower=lower,
            col_upper=upper,
            integer=integer,
            rows=rows,
            offset=float(low.offset),
            maximize=self._sense == "max",
            compile_s=time.perf_counter() - t0,
            stats=stats,
        )
        self._compiled_version = self._version
        return self._compiled

    # ------------------------------------------------------------------ helpers

    def _touch(self) -> None:
        self._version += 1

    def _indices(self, indices: Any) -> np.ndarray:
        ix = np.asarray(indices, dtype=np.int64).ravel()
        if len(ix) and (ix.min() < 0 or ix.max() >= self.n_vars):
            raise ValueError("variable index out of range")
        return ix

    def _check_owner(self, e: Any) -> None:
        if isinstance(e, Expr) and e._model is not None and e._model is not self:
            raise NonlinearExpressionError("The expression uses variables of another model.")


def _readonly(a: np.ndarray) -> np.ndarray:
    v = a.view()
    v.flags.writeable = False
    return v
