"""Reading expressions: the value at an assignment, and a count of terms by kind."""

from __future__ import annotations

from dataclasses import asdict, dataclass
from typing import Any

import numpy as np

from modevolve.solvers import expr as ir

__all__ = ["ExprSummary", "describe", "evaluate"]


def evaluate(expr: Any, values: Any) -> float:
    """Value of `expr` at the full assignment `values` (array indexed by variable index)."""
    c = ir.as_number(expr)
    if c is not None:
        return c
    if not isinstance(expr, ir.Expr):
        raise TypeError(f"not an expression: {type(expr).__name__}")
    vals = np.asarray(values, dtype=np.float64)
    return float(_value_of(expr, vals, {}))


def _value_of(e: Any, vals: np.ndarray, memo: dict[int, float]) -> float:
    c = ir.as_number(e)
    if c is not None:
        return c
    t = type(e)
    if t is ir.Var:
        return float(vals[e.index])
    if isinstance(e, ir.SumExpr):
        idx, cf = e._arrays()
        v = float(cf @ vals[idx]) + e._const if len(idx) else e._const
        if type(e) is ir.NonlinearExpr:
            assert e._nodes is not None
            for k, nd in e._nodes:
                if k != 0.0:
                    v += k * _value_of(nd, vals, memo)
        return v
    key = id(e)
    if key in memo:
        return memo[key]
    if t is ir.ProductExpr:
        v = _value_of(e.factors[0], vals, memo) * _value_of(e.factors[1], vals, memo)
    elif t is ir.SquareExpr:
        b = _value_of(e.base, vals, memo)
        v = b * b
    elif t is ir.AbsExpr:
        v = abs(_value_of(e.arg, vals, memo))
    elif t is ir.MaxExpr or t is ir.MinExpr:
        xs = [_value_of(a, vals, memo) for a in e.args]
        if e.constant is not None:
            xs.append(e.constant)
        v = max(xs) if t is ir.MaxExpr else min(xs)
    else:
        raise TypeError(f"not an expression: {t.__name__}")
    memo[key] = v
    return v


@dataclass(frozen=True)
class ExprSummary:
    """Counts of terms by kind in an expression (nested nodes included), for reports."""

    linear_terms: int
    binary_products: int  # products whose factors use only binary variables
    mixed_products: int  # binary expression times a continuous / max / min / abs term
    squares: int
    max_terms: int
    min_terms: int
    abs_terms: int
    constant: float

    def as_dict(self) -> dict[str, float]:
        return asdict(self)


def describe(expr: Any) -> ExprSummary:
    """Summarise an expression: top-level linear terms, each distinct nonlinear node, constant."""
    lin, const, nodes = ir.parts_of(expr)
    counts = dict.fromkeys(("bp", "mp", "sq", "max", "min", "abs"), 0)
    seen: set[int] = set()
    stack: list[Any] = [nd for _, nd in nodes]
    while stack:
        nd = stack.pop()
        if id(nd) in seen:
            continue
        seen.add(id(nd))
        t = type(nd)
        if t is ir.ProductExpr:
            counts["bp" if nd._nb == 0 else "mp"] += 1
            children: tuple[Any, ...] = nd.factors
        elif t is ir.SquareExpr:
            counts["sq"] += 1
            children = (nd.base,)
        elif t is ir.AbsExpr:
            counts["abs"] += 1
            children = (nd.arg,)
        else:
            counts["max" if t is ir.MaxExpr else "min"] += 1
            children = nd.args
        for ch in children:
            if isinstance(ch, ir.NodeExpr):
                stack.append(ch)
            elif isinstance(ch, ir.NonlinearExpr):
                stack.extend(n for _, n in ir.parts_of(ch)[2])
    return ExprSummary(
        linear_terms=sum(1 for c in lin.values() if c != 0.0),
        binary_products=counts["bp"],
        mixed_products=counts["mp"],
        squares=counts["sq"],
        max_terms=counts["max"],
        min_terms=counts["min"],
        abs_terms=counts["abs"],
        constant=float(const),
    )
