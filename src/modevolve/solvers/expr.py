"""Expression IR for objectives: Python arithmetic on variables builds terms a MILP can represent.

Objective code (hand-written, or LLM-written and run by our interpreter) uses gurobipy-like calls
(`quicksum`, `max_`, `min_`, `abs_` in `expr_functions`, `*`, `**2`) on these objects.
Expressions are immutable values: `a + b` and `c * a` are O(1) lazy nodes, flattened
(iteratively, DAG-aware) the first time the result is inspected.  A chain `((a + b) + c) + ...`
appends to one list shared by the chain's nodes, each node seeing only its own prefix, so builtin
`sum`, `+=` loops and `quicksum` are all O(n) and no operation changes the value of an expression
another one refers to. Values and summaries of expressions are in `expr_eval`.

Operations that have no exact MILP form raise `NonlinearExpressionError` at the line that wrote
them, with a message (`expr_messages`) that tells the author (often an LLM) what to write instead.
"""

from __future__ import annotations

import numbers
from collections.abc import Callable, Iterable
from itertools import islice
from typing import Any, ClassVar, Protocol

import numpy as np

from modevolve.solvers.expr_messages import (
    MSG_BOOL,
    MSG_CMP,
    MSG_DIV,
    MSG_FLOAT,
    MSG_POW,
    MSG_PRODUCT,
    MSG_SQUARE,
    NonlinearExpressionError,
)

__all__ = [
    "AbsExpr",
    "Expr",
    "LinExpr",
    "MaxExpr",
    "MinExpr",
    "NonlinearExpr",
    "NonlinearExpressionError",
    "ProductExpr",
    "SquareExpr",
    "Var",
]


class ModelRef(Protocol):
    """The `Model` an expression's variables belong to, as expressions see it (compared by
    identity, asked for bounds and names; model.py builds on this module, so it is not named)."""

    @property
    def lower_bounds(self) -> np.ndarray: ...

    @property
    def upper_bounds(self) -> np.ndarray: ...

    def var_name(self, i: int) -> str: ...


def as_number(x: Any) -> float | None:
    """`x` as a float if it is a real number (Python or NumPy), else None."""
    t = type(x)
    if t is float or t is int or t is bool:
        return float(x)
    if isinstance(x, Expr):
        return None
    if isinstance(x, (np.floating, np.integer, np.bool_)):
        return float(x)
    if isinstance(x, numbers.Real):
        return float(x)
    if isinstance(x, np.ndarray) and x.ndim == 0 and np.issubdtype(x.dtype, np.number):
        return float(x)
    return None


_new = object.__new__


def sign_of(c: float) -> int:
    return 1 if c > 0 else (-1 if c < 0 else 0)


def join_models(ma: ModelRef | None, mb: ModelRef | None) -> ModelRef | None:
    if ma is None:
        return mb
    if mb is None or mb is ma:
        return ma
    raise NonlinearExpressionError("An expression mixes variables of two different models.")


def _join_model(a: Expr, b: Expr) -> ModelRef | None:
    return join_models(a._model, b._model)


class Expr:
    """Base of all expression nodes: the operator overloads live here."""

    __slots__ = ()
    __array_ufunc__ = None  # numpy scalars/arrays defer to our reflected operators
    _is_linear = False
    _model: ModelRef | None
    _nb: int  # 0: polynomial in binaries only; 1: contains a continuous var or max/min/abs atom

    def __add__(self, other: Any) -> Any:
        return _add(self, other, 1.0)

    def __radd__(self, other: Any) -> Any:
        return _add(self, other, 1.0)

    def __sub__(self, other: Any) -> Any:
        return _add(self, other, -1.0)

    def __rsub__(self, other: Any) -> Any:
        return _add(_scale(self, -1.0), other, 1.0)

    def __neg__(self) -> Expr:
        return _scale(self, -1.0)

    def __pos__(self) -> Expr:
        return self

    def __mul__(self, other: Any) -> Any:
        return _mul(self, other)

    def __rmul__(self, other: Any) -> Any:
        return _mul(self, other)

    def __truediv__(self, other: Any) -> Expr:
        c = as_number(other)
        if c is None:
            c = other._constant_value() if isinstance(other, Expr) else None
            if c is None:
                raise NonlinearExpressionError(MSG_DIV)
        if c == 0.0:
            raise ZeroDivisionError("division of an expression by zero")
        return _scale(self, 1.0 / c)

    def __rtruediv__(self, other: Any) -> Any:
        raise NonlinearExpressionError(MSG_DIV)

    def __floordiv__(self, other: Any) -> Any:
        raise NonlinearExpressionError(MSG_DIV)

    __rfloordiv__ = __floordiv__
    __mod__ = __floordiv__
    __rmod__ = __floordiv__
    __divmod__ = __floordiv__
    __rdivmod__ = __floordiv__

    def __pow__(self, exponent: Any, modulo: Any = None) -> Any:
        if modulo is not None:
            raise NonlinearExpressionError(MSG_POW)
        return _pow(self, exponent)

    def __rpow__(self, base: Any) -> Any:
        raise NonlinearExpressionError(MSG_POW)

    def __abs__(self) -> Any:
        c = self._constant_value()
        if c is not None:
            return abs(c)
        return self if type(self) is AbsExpr else AbsExpr(self)

    def __bool__(self) -> bool:
        c = self._constant_value()
        if c is None:
            raise NonlinearExpressionError(MSG_BOOL)
        return c != 0.0

    def __float__(self) -> float:
        c = self._constant_value()
        if c is None:
            raise NonlinearExpressionError(MSG_FLOAT)
        return c

    def __int__(self) -> int:
        return int(self.__float__())

    def __round__(self, ndigits: int | None = None) -> float:
        return round(self.__float__(), ndigits)

    def _compare(self, other: Any, op: Callable[[float, float], bool]) -> Any:
        o = as_number(other)
        if o is None:
            if not isinstance(other, Expr):
                return NotImplemented
            o = other._constant_value()
        c = self._constant_value()
        if c is None or o is None:
            raise NonlinearExpressionError(MSG_CMP)
        return op(c, o)

    def __lt__(self, other: Any) -> Any:
        return self._compare(other, lambda a, b: a < b)

    def __le__(self, other: Any) -> Any:
        return self._compare(other, lambda a, b: a <= b)

    def __gt__(self, other: Any) -> Any:
        return self._compare(other, lambda a, b: a > b)

    def __ge__(self, other: Any) -> Any:
        return self._compare(other, lambda a, b: a >= b)

    def __eq__(self, other: Any) -> Any:
        if other is self:
            return True
        return self._compare(other, lambda a, b: a == b)

    def __ne__(self, other: Any) -> Any:
        if other is self:
            return False
        return self._compare(other, lambda a, b: a != b)

    __hash__ = object.__hash__  # identity: expressions can be dict keys / set members

    def _constant_value(self) -> float | None:
        """The value if the expression has no variables (e.g. an empty sum), else None."""
        return None


class Var(Expr):
    """A decision variable of a `Model` (create via `Model.add_var` or `add_binaries` + `var`)."""

    __slots__ = ("_model", "_nb", "index")
    _is_linear = True

    def __init__(self, model: ModelRef, index: int, binary: bool) -> None:
        self._model = model
        self.index = index
        self._nb = 0 if binary else 1

    @property
    def model(self) -> ModelRef:
        assert self._model is not None
        return self._model

    @property
    def binary(self) -> bool:
        return self._nb == 0

    @property
    def lb(self) -> float:
        return float(self.model.lower_bounds[self.index])

    @property
    def ub(self) -> float:
        return float(self.model.upper_bounds[self.index])

    @property
    def name(self) -> str:
        return self.model.var_name(self.index)

    def __repr__(self) -> str:
        return f"<Var {self.name}>"

    def __mul__(self, other: Any) -> Any:  # hot path of `y[v, p] * cost`
        t = type(other)
        if t is float or t is int:
            e = _new(LinExpr)
            e._coefs, e._const, e._model = {self.index: float(other)}, 0.0, self._model
            e._nb, e._parts, e._n, e._arr = self._nb, None, 0, None
            return e
        return _mul(self, other)

    __rmul__ = __mul__


class SumExpr(Expr):
    """A weighted sum: lazy (the first `_n` (scale, Expr) items of the shared list `_parts`,
    plus `_const`) or flat (`_coefs` + `_const`)."""

    __slots__ = ("_arr", "_coefs", "_const", "_model", "_n", "_nb", "_parts")

    _arr: tuple[np.ndarray, np.ndarray] | None
    _coefs: dict[int, float] | None
    _const: float
    _n: int
    _parts: list[tuple[float, Expr]] | None

    @classmethod
    def _lazy(
        cls, parts: list[tuple[float, Expr]], n: int, const: float, model: ModelRef | None, nb: int
    ) -> Any:
        e = _new(cls)
        e._parts, e._n, e._coefs, e._const, e._model, e._nb = parts, n, None, const, model, nb
        e._arr = None
        if isinstance(e, NonlinearExpr):
            e._nodes = None
        return e

    def _flat(self) -> None:
        if self._parts is not None:
            materialize(self)

    def _arrays(self) -> tuple[np.ndarray, np.ndarray]:
        """Linear part as (var indices, coefficients) arrays, cached."""
        if self._arr is None:
            self._flat()
            assert self._coefs is not None
            n = len(self._coefs)
            idx = np.fromiter(self._coefs.keys(), dtype=np.int64, count=n)
            cf = np.fromiter(self._coefs.values(), dtype=np.float64, count=n)
            self._arr = (idx, cf)
        return self._arr

    @property
    def constant(self) -> float:
        self._flat()
        return self._const

    def size(self) -> int:
        """Number of linear terms (after merging duplicates)."""
        self._flat()
        assert self._coefs is not None
        return len(self._coefs)


class LinExpr(SumExpr):
    """Linear expression sum_i c_i x_i + constant.

    Constructors mirror gurobipy: `LinExpr()`, `LinExpr(3.0)`, `LinExpr(x)`, `LinExpr(expr)`,
    `LinExpr(coeffs, vars)` and `LinExpr([(c, x), ...])`.
    """

    __slots__ = ()
    _is_linear = True

    def __init__(self, arg1: Any = None, arg2: Any = None) -> None:
        if arg2 is not None:
            items: Any = [c * v for c, v in zip(arg1, arg2, strict=True)]
        elif arg1 is None:
            items = []
        elif as_number(arg1) is not None or isinstance(arg1, Expr):
            items = [arg1]
        else:
            items = [c * v for c, v in arg1]
        s = quicksum(items)
        if isinstance(s, Expr) and not s._is_linear:
            raise TypeError("LinExpr() accepts only linear terms")
        if isinstance(s, LinExpr):
            s._flat()
            self._coefs, self._const, self._model, self._nb = s._coefs, s._const, s._model, s._nb
        elif isinstance(s, Var):
            self._coefs, self._const, self._model, self._nb = {s.index: 1.0}, 0.0, s._model, s._nb
        else:
            self._coefs, self._const, self._model, self._nb = {}, float(s), None, 0
        self._parts, self._n, self._arr = None, 0, None

    @classmethod
    def _from_dict(
        cls, coefs: dict[int, float], const: float, model: ModelRef | None, nb: int
    ) -> LinExpr:
        e = _new(cls)
        e._coefs, e._const, e._model, e._nb, e._parts, e._arr = coefs, const, model, nb, None, None
        e._n = 0
        return e

    def _constant_value(self) -> float | None:
        self._flat()
        assert self._coefs is not None
        if any(c != 0.0 for c in self._coefs.values()):
            return None
        return self._const

    def to_arrays(self) -> tuple[np.ndarray, np.ndarray, float]:
        """(var indices, coefficients, constant) with duplicates merged."""
        idx, cf = self._arrays()
        return idx.copy(), cf.copy(), self._const

    def __repr__(self) -> str:
        self._flat()
        return f"<LinExpr {self.size()} terms + {self._const:g}>"


class NonlinearExpr(SumExpr):
    """A sum of a linear part and weighted nonlinear nodes (products, squares, max/min/abs)."""

    __slots__ = ("_nodes",)
    _nodes: tuple[tuple[float, NodeExpr], ...] | None

    @property
    def linear_part(self) -> LinExpr:
        self._flat()
        assert self._coefs is not None
        return LinExpr._from_dict(dict(self._coefs), self._const, self._model, self._nb)

    @property
    def nonlinear_terms(self) -> tuple[tuple[float, NodeExpr], ...]:
        """(coefficient, node) pairs, one per distinct node."""
        self._flat()
        assert self._nodes is not None
        return self._nodes

    def __repr__(self) -> str:
        self._flat()
        return f"<NonlinearExpr {self.size()} linear + {len(self.nonlinear_terms)} nonlinear terms>"


class NodeExpr(Expr):
    """A nonlinear node; combined with numbers and other expressions through `NonlinearExpr`."""

    __slots__ = ("_model", "_nb")


class ProductExpr(NodeExpr):
    """a * b where at most one factor involves continuous variables or max/min/abs atoms."""

    __slots__ = ("factors",)

    def __init__(self, a: Expr, b: Expr, model: ModelRef | None) -> None:
        self.factors = (a, b)
        self._model = model
        self._nb = a._nb + b._nb

    def __repr__(self) -> str:
        return f"<ProductExpr {self.factors[0]!r} * {self.factors[1]!r}>"


class _Unary(NodeExpr):
    """A node of one operand, `arg`; `_NB` is its `_nb`, `_SHOW` how its repr shows `arg`."""

    __slots__ = ("arg",)
    _NB: ClassVar[int]
    _SHOW: ClassVar[str]

    def __init__(self, arg: Expr) -> None:
        self.arg = arg
        self._model = arg._model
        self._nb = self._NB

    def __repr__(self) -> str:
        return f"<{type(self).__name__} {self._SHOW.format(self.arg)}>"


class SquareExpr(_Unary):
    """base ** 2 for an expression of binary variables."""

    __slots__ = ()
    _NB, _SHOW = 0, "({!r}) ** 2"

    @property
    def base(self) -> Expr:
        return self.arg


class ExtremumExpr(NodeExpr):
    __slots__ = ("args", "constant")

    def __init__(self, args: tuple[Expr, ...], constant: float | None, model: ModelRef | None):
        self.args = args
        self.constant = constant
        self._model = model
        self._nb = 1

    def __repr__(self) -> str:
        extra = "" if self.constant is None else f", constant={self.constant:g}"
        return f"<{type(self).__name__} of {len(self.args)} expressions{extra}>"


class MaxExpr(ExtremumExpr):
    """max(args..., constant)."""

    __slots__ = ()


class MinExpr(ExtremumExpr):
    """min(args..., constant)."""

    __slots__ = ()


class AbsExpr(_Unary):
    """|arg|."""

    __slots__ = ()
    _NB, _SHOW = 1, "|{!r}|"


# ----------------------------------------------------------------------------- operations


def _scale(a: Expr, c: float) -> Expr:
    if c == 1.0:
        return a
    cls = LinExpr if a._is_linear else NonlinearExpr
    scaled: Expr = cls._lazy([(c, a)], 1, 0.0, a._model, a._nb)
    return scaled


def _add(a: Expr, b: Any, sb: float) -> Any:
    """a + sb * b in O(1): extends a's part list when a is the newest node using it."""
    if isinstance(b, Expr):
        ma, mb = a._model, b._model
        model = ma if (mb is None or mb is ma) else join_models(ma, mb)
        cls = LinExpr if (a._is_linear and b._is_linear) else NonlinearExpr
        nb = a._nb if a._nb >= b._nb else b._nb
        e = _new(cls)
        if isinstance(a, SumExpr) and a._parts is not None and len(a._parts) == a._n:
            a._parts.append((sb, b))  # invisible to a and to older nodes: they read a prefix
            e._parts, e._n, e._const = a._parts, a._n + 1, a._const
        else:
            e._parts, e._n, e._const = [(1.0, a), (sb, b)], 2, 0.0
        e._coefs, e._model, e._nb, e._arr = None, model, nb, None
        if isinstance(e, NonlinearExpr):
            e._nodes = None
        return e
    c = as_number(b)
    if c is None:
        return NotImplemented
    if c == 0.0:
        return a
    cls = LinExpr if a._is_linear else NonlinearExpr
    if isinstance(a, SumExpr) and a._parts is not None:
        return cls._lazy(a._parts, a._n, a._const + sb * c, a._model, a._nb)
    return cls._lazy([(1.0, a)], 1, sb * c, a._model, a._nb)


def _mul(a: Expr, b: Any) -> Any:
    c = as_number(b)
    if c is not None:
        return _scale(a, c)
    if not isinstance(b, Expr):
        return NotImplemented
    cb = b._constant_value()
    if cb is not None:
        return _scale(a, cb)
    ca = a._constant_value()
    if ca is not None:
        return _scale(b, ca)
    model = _join_model(a, b)
    if a is b or (type(a) is Var and type(b) is Var and a.index == b.index):
        return _square(a)
    if a._nb + b._nb > 1:
        raise NonlinearExpressionError(MSG_PRODUCT)
    return ProductExpr(a, b, model)


def _square(a: Expr) -> Any:
    c = a._constant_value()
    if c is not None:
        return c * c
    if type(a) is Var and a._nb == 0:
        return a  # x * x == x for binary x
    if a._nb > 0:
        raise NonlinearExpressionError(MSG_SQUARE)
    return SquareExpr(a)


def _pow(a: Expr, exponent: Any) -> Any:
    n = as_number(exponent)
    if n is None:
        raise NonlinearExpressionError(MSG_POW)
    if n == 0.0:
        return 1.0
    if n == 1.0:
        return a
    if n == 2.0:
        return _square(a)
    if type(a) is Var and a._nb == 0 and n > 0 and n == int(n):
        return a  # x ** k == x for binary x
    c = a._constant_value()
    if c is not None:
        return c**n
    raise NonlinearExpressionError(MSG_POW)


def materialize(root: SumExpr) -> None:
    """Flatten a lazy sum in place (value unchanged); O(nodes + edges) even for shared DAGs."""
    order: list[SumExpr] = []
    visited: set[int] = set()
    stack: list[tuple[SumExpr, bool]] = [(root, False)]
    while stack:
        node, done = stack.pop()
        if done:
            order.append(node)
            continue
        key = id(node)
        if key in visited:
            continue
        visited.add(key)
        stack.append((node, True))
        assert node._parts is not None
        for _, ch in islice(node._parts, node._n):
            if isinstance(ch, SumExpr) and ch._parts is not None and id(ch) not in visited:
                stack.append((ch, False))
    mult: dict[int, float] = {id(root): 1.0}
    coefs: dict[int, float] = {}
    nodes: dict[int, list[Any]] = {}
    const = 0.0
    for node in reversed(order):  # parents before children
        m = mult.pop(id(node))
        const += m * node._const
        assert node._parts is not None
        for t, ch in islice(node._parts, node._n):
            f = m * t
            if type(ch) is Var:
                i = ch.index
                coefs[i] = coefs.get(i, 0.0) + f
            elif isinstance(ch, SumExpr):
                if ch._parts is not None:
                    k = id(ch)
                    mult[k] = mult.get(k, 0.0) + f
                    continue
                assert ch._coefs is not None
                for i, c in ch._coefs.items():  # a flat sum: merge it here
                    coefs[i] = coefs.get(i, 0.0) + f * c
                const += f * ch._const
                if type(ch) is NonlinearExpr:
                    assert ch._nodes is not None
                    for c, nd in ch._nodes:
                        k = id(nd)
                        if k in nodes:
                            nodes[k][1] += f * c
                        else:
                            nodes[k] = [nd, f * c]
            else:
                k = id(ch)
                if k in nodes:
                    nodes[k][1] += f
                else:
                    nodes[k] = [ch, f]
    root._coefs, root._const, root._parts, root._n = coefs, const, None, 0
    if type(root) is NonlinearExpr:
        root._nodes = tuple((f, nd) for nd, f in nodes.values())


def parts_of(e: Any) -> tuple[dict[int, float], float, tuple[tuple[float, NodeExpr], ...]]:
    """(linear coefficients, constant, nonlinear (coef, node) terms) of any expression or number.

    The returned dict may be shared with the expression: treat it as read-only.
    """
    c = as_number(e)
    if c is not None:
        return {}, c, ()
    if type(e) is Var:
        return {e.index: 1.0}, 0.0, ()
    if isinstance(e, SumExpr):
        e._flat()
        assert e._coefs is not None
        nodes = e._nodes if type(e) is NonlinearExpr else ()
        assert nodes is not None
        return e._coefs, e._const, nodes
    if isinstance(e, NodeExpr):
        return {}, 0.0, ((1.0, e),)
    raise TypeError(f"not an expression: {type(e).__name__}")


def quicksum(terms: Iterable[Any]) -> Any:
    """Sum of expressions and/or numbers in one linear-time pass (a number if no variables)."""
    coefs: dict[int, float] = {}
    const: Any = 0
    model: ModelRef | None = None
    nb = 0
    saw_expr = False
    extra: list[tuple[float, Expr]] = []
    for t in terms:
        tt = type(t)
        if tt is Var:
            if t._model is not model:
                model = join_models(model, t._model)
            i = t.index
            coefs[i] = coefs.get(i, 0.0) + 1.0
            if t._nb:
                nb = 1
            saw_expr = True
        elif tt is LinExpr:
            if t._model is not model and t._model is not None:
                model = join_models(model, t._model)
            if t._parts is not None:
                materialize(t)
            for i, c in t._coefs.items():
                coefs[i] = coefs.get(i, 0.0) + c
            const += t._const
            if t._nb:
                nb = 1
            saw_expr = True
        elif tt is float or tt is int:
            const += t
        else:
            c = as_number(t)
            if c is not None:
                const += c
            elif isinstance(t, Expr):
                if t._model is not None and t._model is not model:
                    model = join_models(model, t._model)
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
