"""The canonical form of a level-1 objective: what any objective code means, algebraically.

Every objective over the assignment binaries y[v, p] (taxi v, passenger p of one decision step)
that our compiler accepts is brought to

    constant + sum_{v,p} C[v, p] y[v, p]                      (linear; y * y = y for binaries)
             + sum_v f_v(load_v),  load_v = sum_p y[v, p]     (separable functions of loads)
             + sum_k q_k y[i_k] y[j_k]                        (pairwise products, i < j)
             + residual                                       (max/min/abs of y, other nodes)

(minimised; a maximised objective is negated). The load functions are `LoadTerm`s: a weight per
taxi times a square, a product, a max/min or an abs of affine functions of the load, so that
`(sum_p y[v,p]) ** 2`, `(sum_p y[v,p]) * (sum_p y[v,p])`, `sum_p sum_q y[v,p] y[v,q]` and
`gb.max_(sum_p y[v,p] - 3, 0)` are all one term each, never passengers^2 products. Level 1 routes
by the structure (`dispatch/assignment.py`): linear -> cheapest taxi; linear + convex loads ->
an exact linear assignment with marginal slot costs; anything else -> the MILP.

Flat y indices are taxi-major: y[v, p] is index v * n_passengers + p.
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from modevolve.solvers import evaluate, quicksum
from modevolve.solvers import expr as ir

#: Products of two assignment variables an objective may have: the MILP route linearises each
#: one exactly, but beyond this the quadratic assignment problem is out of reach of exact
#: solvers in the time of a decision step.
MAX_PAIRS = 20_000

#: Load-term operators: f(k) = weight * op(a_i * k + c_i, ...), with `constant` for max/min.
LOAD_OPS = ("square", "product", "max", "min", "abs")


@dataclass(frozen=True, eq=False)
class LoadTerm:
    """weight[v] * op(a_i[v] * load_v + c_i[v] for each affine argument i [, constant]).

    `affine` holds (a, c) pairs of arrays of shape (n_taxis,) (numbers broadcast); "square" and
    "abs" take one pair, "product" two, "max"/"min" one or more (with `constant` as a further
    argument when not None).
    """

    op: str
    weight: np.ndarray
    affine: tuple[tuple[np.ndarray, np.ndarray], ...]
    constant: float | None = None

    def __post_init__(self) -> None:
        if self.op not in LOAD_OPS:
            raise ValueError(f"unknown load-term operator {self.op!r}")
        need = {"square": 1, "abs": 1, "product": 2}.get(self.op)
        if need is not None and len(self.affine) != need:
            raise ValueError(f"a {self.op} load term takes {need} affine argument(s)")
        if self.op in ("max", "min") and not self.affine:
            raise ValueError("a max/min load term needs at least one affine argument")

    def values(self, ks: np.ndarray) -> np.ndarray:
        """f_v(k) for every taxi (rows) and every load in `ks` (columns)."""
        k = np.asarray(ks, dtype=np.float64)[None, :]
        args = [
            np.asarray(a, np.float64).reshape(-1, 1) * k + np.asarray(c, np.float64).reshape(-1, 1)
            for a, c in self.affine
        ]
        if self.op == "square":
            out = args[0] * args[0]
        elif self.op == "product":
            out = args[0] * args[1]
        elif self.op == "abs":
            out = np.abs(args[0])
        else:
            if self.constant is not None:
                args.append(np.full_like(args[0], float(self.constant)))
            stack = np.broadcast_arrays(*args)
            out = np.max(stack, axis=0) if self.op == "max" else np.min(stack, axis=0)
        return np.asarray(self.weight, np.float64).reshape(-1, 1) * out

    def scaled(self, factor: float) -> LoadTerm:
        return LoadTerm(self.op, np.asarray(self.weight) * factor, self.affine, self.constant)


@dataclass(frozen=True, eq=False)
class CanonicalObjective:
    """One step's level-1 objective in canonical form (see the module docstring); minimised."""

    n_taxis: int
    n_passengers: int
    constant: float
    linear: np.ndarray
    loads: tuple[LoadTerm, ...] = ()
    pairs: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None
    residual: Any = None
    notes: tuple[str, ...] = field(default=())

    def __post_init__(self) -> None:
        if self.linear.shape != (self.n_taxis, self.n_passengers):
            raise ValueError(
                f"linear part has shape {self.linear.shape}, "
                f"expected {(self.n_taxis, self.n_passengers)}"
            )

    # ------------------------------------------------------------------ structure

    @property
    def n_pairs(self) -> int:
        return 0 if self.pairs is None else len(self.pairs[2])

    @property
    def has_loads(self) -> bool:
        return bool(self.loads)

    @property
    def is_linear(self) -> bool:
        return not self.loads and not self.n_pairs and self.residual is None

    @property
    def is_separable(self) -> bool:
        """Linear + functions of per-taxi loads only."""
        return not self.n_pairs and self.residual is None

    def load_table(self, k_max: int | None = None) -> np.ndarray:
        """sum of the load terms at loads 0..k_max: shape (n_taxis, k_max + 1)."""
        k_max = self.n_passengers if k_max is None else k_max
        table = np.zeros((self.n_taxis, k_max + 1))
        ks = np.arange(k_max + 1)
        for term in self.loads:
            table += term.values(ks)
        return table

    def is_convex_in_loads(self, k_max: int | None = None) -> bool:
        """Every taxi's total load function has non-decreasing increments on 0..k_max."""
        if not self.loads:
            return True
        w = self.is_uniform_square
        if w is not None and w >= 0:  # w * k^2: increments w (2k - 1), non-decreasing
            return True
        table = self.load_table(k_max)
        if table.shape[1] < 3:
            return True
        second = np.diff(table, n=2, axis=1)
        scale = max(1.0, float(np.abs(table).max()))
        return bool((second >= -1e-9 * scale).all())

    @property
    def is_uniform_square(self) -> float | None:
        """w when the load part is exactly w * sum_v load_v^2 (one weight for every taxi)."""
        if len(self.loads) != 1:
            return None
        t = self.loads[0]
        if t.op != "square":
            return None
        a, c = t.affine[0]
        w = np.asarray(t.weight, np.float64) * np.asarray(a, np.float64) ** 2
        if np.any(np.asarray(c) != 0) or w.size == 0:
            return None
        w = np.broadcast_to(w, (self.n_taxis,))
        return float(w[0]) if np.all(w == w[0]) else None

    def size(self) -> dict[str, int]:
        """Terms of each kind (for caps and records)."""
        return {
            "linear": int(np.count_nonzero(self.linear)),
            "load_terms": len(self.loads),
            "pairs": self.n_pairs,
            "residual": 0 if self.residual is None else 1,
        }

    # ------------------------------------------------------------------ values

    def value(self, assign: np.ndarray) -> float:
        """The objective at a 0/1 taxis x passengers matrix (residual evaluated by the IR)."""
        x = np.asarray(assign, dtype=np.float64)
        v = self.constant + float((self.linear * x).sum())
        if self.loads:
            load = x.sum(axis=1)
            table = self.load_table(int(load.max()) if load.size else 0)
            v += float(table[np.arange(self.n_taxis), load.astype(np.int64)].sum())
        if self.n_pairs:
            assert self.pairs is not None
            flat = x.ravel()
            i, j, q = self.pairs
            v += float((q * flat[i] * flat[j]).sum())
        if self.residual is not None:
            n = self.n_taxis * self.n_passengers
            values = np.zeros(max(n, _max_index(self.residual) + 1))
            values[:n] = x.ravel()
            v += float(evaluate(self.residual, values))
        return v

    def with_linear(self, extra: np.ndarray) -> CanonicalObjective:
        """The same objective plus a linear cost matrix (e.g. the tie perturbation)."""
        return CanonicalObjective(
            self.n_taxis,
            self.n_passengers,
            self.constant,
            self.linear + extra,
            self.loads,
            self.pairs,
            self.residual,
            self.notes,
        )

    def separable_part(self) -> CanonicalObjective:
        """Linear + load terms only (the warm-start relaxation of the MILP route)."""
        return CanonicalObjective(
            self.n_taxis, self.n_passengers, self.constant, self.linear, self.loads
        )


def linear_load(
    linear: np.ndarray, load_weight: float = 0.0, constant: float = 0.0
) -> CanonicalObjective:
    """C . y + load_weight * sum_v load_v^2 (the manual objectives' form)."""
    nv, npas = linear.shape
    loads: tuple[LoadTerm, ...] = ()
    if load_weight:
        loads = (
            LoadTerm(
                "square",
                np.full(nv, float(load_weight)),
                ((np.ones(nv), np.zeros(nv)),),
            ),
        )
    return CanonicalObjective(nv, npas, float(constant), np.asarray(linear, np.float64), loads)


def merge_pairs(
    rows: Iterable[np.ndarray], cols: Iterable[np.ndarray], coefs: Iterable[np.ndarray]
) -> tuple[np.ndarray, np.ndarray, np.ndarray] | None:
    """Concatenate pair arrays, order each pair (i < j), sum duplicates, drop zeros."""
    i = np.concatenate([np.asarray(r, np.int64) for r in rows] or [np.zeros(0, np.int64)])
    j = np.concatenate([np.asarray(c, np.int64) for c in cols] or [np.zeros(0, np.int64)])
    q = np.concatenate([np.asarray(c, np.float64) for c in coefs] or [np.zeros(0)])
    if not len(q):
        return None
    lo, hi = np.minimum(i, j), np.maximum(i, j)
    key = np.stack([lo, hi], axis=1)
    uniq, inv = np.unique(key, axis=0, return_inverse=True)
    total = np.bincount(inv.ravel(), weights=q, minlength=len(uniq))
    keep = total != 0
    if not keep.any():
        return None
    return uniq[keep, 0], uniq[keep, 1], total[keep]


def _max_index(expr: Any) -> int:
    """The largest variable index an IR expression refers to (for sizing value vectors)."""
    model = getattr(expr, "_model", None)
    return -1 if model is None else int(model.n_vars) - 1


# ---------------------------------------------------------------------- from the solver IR


#: A linear form (indices into y, their coefficients, the constant).
_Form = tuple[np.ndarray, np.ndarray, float]


class _Acc:
    """Accumulates the canonical parts while walking a solver expression."""

    def __init__(self, nv: int, npas: int, max_pairs: int) -> None:
        self.nv, self.np = nv, npas
        self.constant = 0.0
        self.linear = np.zeros(nv * npas)
        self.sq = np.zeros(nv)  # sum of w * k^2 per taxi
        self.groups: dict[tuple[str, int, float | None], list[dict[int, tuple[Any, ...]]]] = {}
        self.pair_parts: list[tuple[np.ndarray, np.ndarray, np.ndarray]] = []
        self.n_pairs = 0
        self.max_pairs = max_pairs
        self.residual: list[tuple[float, Any]] = []

    def lin(self, idx: np.ndarray, cf: np.ndarray, scale: float) -> None:
        np.add.at(self.linear, idx, scale * cf)

    def load_of(self, idx: np.ndarray, cf: np.ndarray) -> tuple[int, float] | None:
        """(taxi, alpha) when the linear form is alpha * load_v (one taxi's full row)."""
        npas = self.np
        if npas == 0 or len(idx) != npas:
            return None
        v = int(idx[0]) // npas
        if not (v * npas <= idx.min() and idx.max() < (v + 1) * npas):
            return None
        if len(np.unique(idx)) != npas or not np.all(cf == cf[0]) or cf[0] == 0:
            return None
        return v, float(cf[0])

    def add_pairs(self, i: np.ndarray, j: np.ndarray, q: np.ndarray) -> None:
        self.n_pairs += len(q)
        if self.n_pairs > self.max_pairs:
            raise CanonicalTooLarge(too_many_pairs(self.n_pairs))
        self.pair_parts.append((i, j, q))

    def product(self, a: _Form, b: _Form, w: float) -> None:
        """w * (a_lin)(b_lin), each (idx, cf, const), expanded exactly."""
        ia, ca, ka = a
        ib, cb, kb = b
        la, lb = self.load_of(ia, ca), self.load_of(ib, cb)
        if la is not None and lb is not None and la[0] == lb[0]:
            v, al, be = la[0], la[1], lb[1]
            self.sq[v] += w * al * be
            row = slice(v * self.np, (v + 1) * self.np)
            self.linear[row] += w * (al * kb + be * ka)
            self.constant += w * ka * kb
            return
        self.constant += w * ka * kb
        if kb:
            self.lin(ia, ca, w * kb)
        if ka:
            self.lin(ib, cb, w * ka)
        if len(ia) and len(ib):
            ii = np.repeat(ia, len(ib))
            jj = np.tile(ib, len(ia))
            qq = w * np.repeat(ca, len(ib)) * np.tile(cb, len(ia))
            same = ii == jj
            if same.any():
                np.add.at(self.linear, ii[same], qq[same])
            self.add_pairs(ii[~same], jj[~same], qq[~same])

    def extremum(
        self, op: str, args: list[_Form], constant: float | None, w: float, node: Any
    ) -> None:
        """max/min/abs of linear forms: a load function, a function of one binary, or residual."""
        loads = [self.load_of(i, c) for i, c, _ in args]
        taxis = {x[0] for x in loads if x is not None}
        if all(x is not None for x in loads) and len(taxis) == 1:
            v = taxis.pop()
            key = (op, len(args), constant)
            entry = {
                v: tuple(
                    (x[1], k) for x, (_, _, k) in zip(loads, args, strict=True) if x is not None
                )
            }
            for group in self.groups.setdefault(key, []):
                if v not in group:
                    group[v] = (*entry[v], w)
                    return
            self.groups[key].append({v: (*entry[v], w)})
            return
        support = np.unique(np.concatenate([i for i, _, _ in args]))
        if len(support) == 1:  # a function of one binary: f(0) + (f(1) - f(0)) x
            f = [_extremum_at(op, args, constant, float(x)) for x in (0.0, 1.0)]
            self.constant += w * f[0]
            self.linear[int(support[0])] += w * (f[1] - f[0])
            return
        self.residual.append((w, node))

    def _loads_from_pairs(
        self, pairs: tuple[np.ndarray, np.ndarray, np.ndarray] | None
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray] | None:
        """Every pair of one taxi's row with one coefficient q is q/2 (load^2 - load): a load
        square (`sum_p sum_q y[v,p] y[v,q]` written out), not P^2 products."""
        npas = self.np
        if pairs is None or npas < 2:
            return pairs
        i, j, q = pairs
        row = i // npas
        same = row == j // npas
        full = npas * (npas - 1) // 2
        drop = np.zeros(len(q), dtype=bool)
        counts = np.bincount(row[same], minlength=self.nv)
        for v in np.flatnonzero(counts == full):
            mask = same & (row == v)
            qs = q[mask]
            if not np.all(qs == qs[0]):
                continue
            half = float(qs[0]) / 2
            self.sq[v] += half
            self.linear[v * npas : (v + 1) * npas] -= half
            drop |= mask
        if not drop.any():
            return pairs
        keep = ~drop
        return (i[keep], j[keep], q[keep]) if keep.any() else None

    def finish(self, notes: tuple[str, ...]) -> CanonicalObjective:
        nv, npas = self.nv, self.np
        pairs = None
        if self.pair_parts:
            pairs = self._loads_from_pairs(merge_pairs(*zip(*self.pair_parts, strict=True)))
        loads: list[LoadTerm] = []
        ones, zeros = np.ones(nv), np.zeros(nv)
        if np.any(self.sq):
            loads.append(LoadTerm("square", self.sq.copy(), ((ones, zeros),)))
        for (op, nargs, constant), groups in self.groups.items():
            for group in groups:
                weight = np.zeros(nv)
                a = [np.zeros(nv) for _ in range(nargs)]
                c = [np.zeros(nv) for _ in range(nargs)]
                for v, entry in group.items():
                    *args, w = entry
                    weight[v] = w
                    for k, (al, kk) in enumerate(args):
                        a[k][v], c[k][v] = al, kk
                affine = tuple(zip(a, c, strict=True))
                loads.append(LoadTerm(op, weight, affine, constant))
        residual = None
        if self.residual:
            residual = quicksum(w * node for w, node in self.residual)
        return CanonicalObjective(
            nv,
            npas,
            float(self.constant),
            self.linear.reshape(nv, npas),
            tuple(loads),
            pairs,
            residual,
            notes,
        )


class CanonicalTooLarge(ValueError):
    """The canonical form would exceed its size caps; the message says what to simplify."""


def too_many_pairs(n: int) -> str:
    """The refusal of an objective with more than MAX_PAIRS products (for the LLM and people)."""
    return (
        f"the objective multiplies about {n} pairs of assignment variables (limit {MAX_PAIRS}): "
        "products such as y[v, p] * y[v, q] for every pair of passengers make a quadratic "
        "assignment problem that no exact solver finishes in a decision step. Price what a "
        "taxi's later passengers wait with linear terms (its available time plus the travel "
        "to the pickup) and the load square gb.quicksum(self.y[v, p] for p in ...) ** 2 instead."
    )


def _extremum_at(op: str, args: list[_Form], constant: float | None, x: float) -> float:
    vals = [float(k + (c.sum() * x if len(c) else 0.0)) for _, c, k in args]
    if op == "abs":
        return abs(vals[0])
    if constant is not None:
        vals.append(float(constant))
    return max(vals) if op == "max" else min(vals)


def _linear_parts(e: Any) -> tuple[np.ndarray, np.ndarray, float]:
    if isinstance(e, ir.Var):
        return np.array([e.index], np.int64), np.array([1.0]), 0.0
    if isinstance(e, ir.LinExpr):
        return e.to_arrays()
    num = _number(e)
    if num is not None:
        return np.zeros(0, np.int64), np.zeros(0), num
    raise TypeError(type(e).__name__)


def _number(e: Any) -> float | None:
    if isinstance(e, bool | int | float | np.integer | np.floating):
        return float(e)
    return None


def from_expression(
    expr: Any,
    n_taxis: int,
    n_passengers: int,
    maximize: bool = False,
    notes: tuple[str, ...] = (),
    max_pairs: int = 5_000_000,
) -> CanonicalObjective:
    """The canonical form of a solver-IR objective over y (flat taxi-major variables 0..V*P-1).

    Exact: for every 0/1 assignment the canonical value equals the expression's value (tested).
    Raises `CanonicalTooLarge` when pairwise products would exceed `max_pairs`.
    """
    acc = _Acc(n_taxis, n_passengers, max_pairs)
    sign = -1.0 if maximize else 1.0
    terms: list[tuple[float, Any]]
    num = _number(expr)
    if num is not None:
        acc.constant += sign * num
        terms = []
    elif isinstance(expr, ir.Var | ir.LinExpr):
        idx, cf, k = _linear_parts(expr)
        acc.lin(idx, cf, sign)
        acc.constant += sign * k
        terms = []
    elif isinstance(expr, ir.NonlinearExpr):
        idx, cf, k = expr.linear_part.to_arrays()
        acc.lin(idx, cf, sign)
        acc.constant += sign * k
        terms = [(sign * c, n) for c, n in expr.nonlinear_terms]
    elif isinstance(expr, ir.NodeExpr):
        terms = [(sign, expr)]
    else:
        raise TypeError(f"not an objective expression: {type(expr).__name__}")
    for w, node in terms:
        if w == 0:
            continue
        try:
            if isinstance(node, ir.SquareExpr):
                base = _linear_parts(node.base)
                acc.product(base, base, w)
            elif isinstance(node, ir.ProductExpr):
                acc.product(_linear_parts(node.factors[0]), _linear_parts(node.factors[1]), w)
            elif isinstance(node, ir.MaxExpr | ir.MinExpr):
                op = "max" if isinstance(node, ir.MaxExpr) else "min"
                args = [_linear_parts(a) for a in node.args]
                acc.extremum(op, args, node.constant, w, node)
            elif isinstance(node, ir.AbsExpr):
                acc.extremum("abs", [_linear_parts(node.arg)], None, w, node)
            else:
                acc.residual.append((w, node))
        except TypeError:  # a factor or argument that is itself nonlinear: keep it whole
            acc.residual.append((w, node))
    return acc.finish(notes)
