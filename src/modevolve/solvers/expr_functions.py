"""gurobipy-like functions on expressions: `quicksum`, `max_`, `min_`, `abs_`."""

from __future__ import annotations

from collections.abc import Callable, Iterable
from typing import TYPE_CHECKING, Any

from modevolve.solvers.expr import (
    AbsExpr,
    Expr,
    LinExpr,
    MaxExpr,
    MinExpr,
    NonlinearExpr,
    Var,
    _Extremum,
    _join_models,
    _materialize,
    _num,
)

if TYPE_CHECKING:
    from modevolve.solvers.model import Model

__all__ = ["abs_", "max_", "min_", "quicksum"]


def quicksum(terms: Iterable[Any]) -> Any:
    """Sum of expressions and/or numbers in one linear-time pass (a number if no variables)."""
    coefs: dict[int, float] = {}
    const: Any = 0
    model: Model | None = None
    nb = 0
    saw_expr = False
    extra: list[tuple[float, Expr]] = []
    for t in terms:
        tt = type(t)
        if tt is Var:
            if t._model is not model:
                model = _join_models(model, t._model)
            i = t.index
            coefs[i] = coefs.get(i, 0.0) + 1.0
            if t._nb:
                nb = 1
            saw_expr = True
        elif tt is LinExpr:
            if t._model is not model and t._model is not None:
                model = _join_models(model, t._model)
            if t._parts is not None:
                _materialize(t)
            for i, c in t._coefs.items():
                coefs[i] = coefs.get(i, 0.0) + c
            const += t._const
            if t._nb:
                nb = 1
            saw_expr = True
        elif tt is float or tt is int:
            const += t
        else:
            c = _num(t)
            if c is not None:
                const += c
            elif isinstance(t, Expr):
                if t._model is not None and t._model is not model:
                    model = _join_models(model, t._model)
                extra.append((1.0, t))
                nb = max(nb, t._nb)
            else:
                raise TypeError(f"quicksum() cannot add a {type(t).__name__}")
    if not saw_expr and not extra:
        return const
    lin = LinExpr._from_dict(coefs, float(const), model, nb)
    if not extra:
        return lin
    return NonlinearExpr._lazy([(1.0, lin), *extra], 1 + len(extra), 0.0, model, nb)


def _collect(args: tuple[Any, ...], constant: Any) -> list[Any]:
    items: list[Any]
    if len(args) == 1 and not isinstance(args[0], Expr) and _num(args[0]) is None:
        items = list(args[0])
    else:
        items = list(args)
    if constant is not None:
        items.append(constant)
    return items


def _extremum(cls: type[_Extremum], items: list[Any], pick: Callable[..., Any]) -> Any:
    if not items:
        raise TypeError(f"{'max_' if cls is MaxExpr else 'min_'}() needs at least one argument")
    exprs: list[Expr] = []
    nums: list[float] = []
    model: Model | None = None
    for it in items:
        c = _num(it)
        if c is None and isinstance(it, Expr):
            c = it._constant_value()
        if c is not None:
            nums.append(c)
            continue
        if not isinstance(it, Expr):
            raise TypeError(f"cannot take max_/min_ of a {type(it).__name__}")
        model = _join_models(model, it._model)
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
    c = _num(x)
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
