"""gurobipy-like functions on expressions: `quicksum`, `max_`, `min_`, `abs_` (`quicksum` is
defined in `expr.py`, whose `LinExpr(...)` constructor uses it)."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from modevolve.solvers.expr import (
    AbsExpr,
    Expr,
    ExtremumExpr,
    MaxExpr,
    MinExpr,
    ModelRef,
    as_number,
    join_models,
    quicksum,
)

__all__ = ["abs_", "max_", "min_", "quicksum"]


def _collect(args: tuple[Any, ...], constant: Any) -> list[Any]:
    items: list[Any]
    if len(args) == 1 and not isinstance(args[0], Expr) and as_number(args[0]) is None:
        items = list(args[0])
    else:
        items = list(args)
    if constant is not None:
        items.append(constant)
    return items


def _extremum(cls: type[ExtremumExpr], items: list[Any], pick: Callable[..., Any]) -> Any:
    if not items:
        raise TypeError(f"{'max_' if cls is MaxExpr else 'min_'}() needs at least one argument")
    exprs: list[Expr] = []
    nums: list[float] = []
    model: ModelRef | None = None
    for it in items:
        c = as_number(it)
        if c is None and isinstance(it, Expr):
            c = it._constant_value()
        if c is not None:
            nums.append(c)
            continue
        if not isinstance(it, Expr):
            raise TypeError(f"cannot take max_/min_ of a {type(it).__name__}")
        model = join_models(model, it._model)
        if type(it) is cls:
            exprs.extend(it.args)
            if it.constant is not None:
                nums.append(it.constant)
        else:
            exprs.append(it)
    if not exprs:
        return pick(nums)
    const = pick(nums) if nums else None
    if len(exprs) == 1 and const is None:
        return exprs[0]
    return cls(tuple(exprs), const, model)


def max_(*args: Any, constant: Any = None) -> Any:
    """Maximum of expressions/numbers: `max_(a, b)`, `max_([a, b])`, `max_(a, constant=0)`."""
    return _extremum(MaxExpr, _collect(args, constant), max)


def min_(*args: Any, constant: Any = None) -> Any:
    """Minimum of expressions/numbers, same call forms as `max_`."""
    return _extremum(MinExpr, _collect(args, constant), min)


def abs_(x: Any) -> Any:
    """|x| for an expression or a number."""
    c = as_number(x)
    if c is not None:
        return abs(x)
    if not isinstance(x, Expr):
        raise TypeError(f"cannot take abs_ of a {type(x).__name__}")
    c = x._constant_value()
    if c is not None:
        return abs(c)
    if type(x) is AbsExpr:
        return x
    return AbsExpr(x)
