"""Algebras: what `gb.quicksum/max_/min_/abs_` and arithmetic mean for the interpreter's values.

`NumericAlgebra` evaluates with numbers (y holds 0/1 or fractional values). `SolverAlgebra`
delegates to `modevolve.solvers` (y holds solver variables) and so compiles the objective into the
solver's expression IR; Gurobi's rules (no `if` on variables, no products beyond quadratic, ...)
are enforced by the interpreter and by that IR.
"""

from __future__ import annotations

import operator
from collections.abc import Callable, Sequence
from typing import Any, Protocol, runtime_checkable

import modevolve.solvers as solvers
from modevolve.solvers import expr as expr_module

#: Binary and augmented-assignment operators by their source symbol.
OPS: dict[str, Callable[[Any, Any], Any]] = {
    "+": operator.add,
    "-": operator.sub,
    "*": operator.mul,
    "/": operator.truediv,
    "//": operator.floordiv,
    "%": operator.mod,
    "**": operator.pow,
    "+=": operator.iadd,
    "-=": operator.isub,
    "*=": operator.imul,
    "/=": operator.itruediv,
    "//=": operator.ifloordiv,
    "%=": operator.imod,
    "**=": operator.ipow,
}


@runtime_checkable
class Algebra(Protocol):
    """The value domain of one build. `is_expression` is True for values holding variables.

    `direct_types`: expression types on which `+`, `-` and `*` by a number are cheap and checked
    by the algebra itself (the interpreter applies them without its own checks); `leaf_types`:
    those whose pairwise product is a single term (Var * Var).
    """

    name: str
    direct_types: frozenset[type]
    leaf_types: frozenset[type]

    def is_expression(self, value: object) -> bool: ...

    def binop(self, op: str, a: Any, b: Any) -> Any: ...

    def quicksum(self, terms: Sequence[Any]) -> Any: ...

    def max_(self, args: Sequence[Any], constant: float | None) -> Any: ...

    def min_(self, args: Sequence[Any], constant: float | None) -> Any: ...

    def abs_(self, arg: Any) -> Any: ...

    def zero(self) -> Any: ...

    def size(self, value: Any) -> int: ...

    def nonlinear_errors(self) -> tuple[type[BaseException], ...]: ...

    def notes(self) -> tuple[str, ...]: ...

    def describe(self, value: Any) -> dict[str, float] | None: ...


class NumericAlgebra:
    """Plain numbers: the objective's value at the assignment held in `context.y`."""

    name = "numeric"
    direct_types: frozenset[type] = frozenset()
    leaf_types: frozenset[type] = frozenset()

    def is_expression(self, value: object) -> bool:
        return False

    def binop(self, op: str, a: Any, b: Any) -> Any:
        return OPS[op](a, b)

    def quicksum(self, terms: Sequence[Any]) -> Any:
        total: Any = 0
        for t in terms:
            total = total + t
        return total

    def max_(self, args: Sequence[Any], constant: float | None) -> Any:
        vals = [*args, *(() if constant is None else (constant,))]
        if not vals:
            raise ValueError("gb.max_() needs at least one argument")
        return max(vals)

    def min_(self, args: Sequence[Any], constant: float | None) -> Any:
        vals = [*args, *(() if constant is None else (constant,))]
        if not vals:
            raise ValueError("gb.min_() needs at least one argument")
        return min(vals)

    def abs_(self, arg: Any) -> Any:
        return abs(arg)

    def zero(self) -> Any:
        return 0

    def size(self, value: Any) -> int:
        return 1

    def nonlinear_errors(self) -> tuple[type[BaseException], ...]:
        return ()

    def notes(self) -> tuple[str, ...]:
        return ()

    def describe(self, value: Any) -> dict[str, float] | None:
        return None


class SolverAlgebra:
    """Solver expressions from `modevolve.solvers`: y holds its binary variables."""

    name = "solver"

    def __init__(self) -> None:
        self._s = solvers
        self._expr_type: type = solvers.Expr
        self._var_type: type = solvers.Var
        self._nonlinear: tuple[type[BaseException], ...] = (solvers.NonlinearExpressionError,)
        self.direct_types: frozenset[type] = frozenset(
            t
            for t in vars(expr_module).values()
            if isinstance(t, type) and issubclass(t, solvers.Expr)
        )
        self.leaf_types: frozenset[type] = frozenset({solvers.Var})

    def is_expression(self, value: object) -> bool:
        return isinstance(value, self._expr_type)

    def binop(self, op: str, a: Any, b: Any) -> Any:
        return OPS[op](a, b)

    def quicksum(self, terms: Sequence[Any]) -> Any:
        return self._s.quicksum(terms)

    def max_(self, args: Sequence[Any], constant: float | None) -> Any:
        return self._s.max_(*args, constant=constant)

    def min_(self, args: Sequence[Any], constant: float | None) -> Any:
        return self._s.min_(*args, constant=constant)

    def abs_(self, arg: Any) -> Any:
        return self._s.abs_(arg)

    def zero(self) -> Any:
        return self._s.LinExpr()

    def size(self, value: Any) -> int:
        """Linear terms plus nonlinear nodes (flattens a lazy sum once; the IR caches it)."""
        if isinstance(value, self._var_type):
            return 1
        size = getattr(value, "size", None)
        n = size() if callable(size) else 1
        return n + len(getattr(value, "nonlinear_terms", ()))

    def nonlinear_errors(self) -> tuple[type[BaseException], ...]:
        return self._nonlinear

    def notes(self) -> tuple[str, ...]:
        return ()

    def describe(self, value: Any) -> dict[str, float] | None:
        """Term counts by kind (`modevolve.solvers.describe`)."""
        return dict(self._s.describe(value).as_dict())
