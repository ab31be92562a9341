"""Interpreter for checked objective programs, generic over the value domain (the `Algebra`).

The checked syntax tree is translated once into nested Python closures (no `exec`, `eval` or
`compile`); a build runs them against an `ObjectiveContext`. Work is bounded: loop iterations and
elements touched by bulk operations count against `Limits.max_iterations`, sizes of lists,
strings, integers and solver expressions are checked *before* they are allocated, and the wall
clock is checked inside loops (no signals). Attribute access is resolved by explicit tables on
the interpreter's own types, never by `getattr` on arbitrary objects.
"""

from __future__ import annotations

import ast
import math
import operator
import re
import time
from collections.abc import Callable, ItemsView, KeysView, Mapping, ValuesView
from dataclasses import dataclass
from types import GeneratorType, MappingProxyType
from typing import Any

from modevolve.errors import ModevolveError
from modevolve.objective_code.algebra import OPS, Algebra
from modevolve.objective_code.allowlist import (
    BUILTINS,
    GRB_VALUES,
    GUROBI_ATTRS,
    MATH_CONSTS,
    MATH_FUNCS,
    METHODS,
    MODEL_METHODS,
    PASSENGER_FIELDS,
    SELF_ATTRS,
    TAXI_FIELDS,
)
from modevolve.objective_code.check import CheckedProgram, Limits
from modevolve.objective_code.context import ObjectiveContext, PassengerInfo, TaxiInfo, ZoneMatrix
from modevolve.objective_code.verdict import ObjectiveCodeError

Expr = Callable[["_Frame"], Any]
Stmt = Callable[["_Frame"], Any]
Target = Callable[["_Frame", Any], None]

_MISSING = object()
_BREAK = object()
_CONTINUE = object()
_RETURN = object()
GRB_MINIMIZE = 1
GRB_MAXIMIZE = -1
_NUM_TYPES = frozenset({int, float, bool})
_SEQ_TYPES = frozenset({list, tuple, str})
_DICT_VIEWS = (type({}.keys()), type({}.values()), type({}.items()))
_ITERABLE_TYPES = frozenset(
    {list, tuple, dict, set, frozenset, range, str, zip, enumerate, reversed, GeneratorType}
    | set(_DICT_VIEWS)
    | {type(reversed([])), type(reversed(range(0))), type(iter([]))}
)
_BINOP_SYMBOL: dict[type, str] = {
    ast.Add: "+",
    ast.Sub: "-",
    ast.Mult: "*",
    ast.Div: "/",
    ast.FloorDiv: "//",
    ast.Mod: "%",
    ast.Pow: "**",
}
_BASE = {op: op.rstrip("=") for op in OPS}
_CMP: dict[type, Callable[[Any, Any], Any]] = {
    ast.Eq: operator.eq,
    ast.NotEq: operator.ne,
    ast.Lt: operator.lt,
    ast.LtE: operator.le,
    ast.Gt: operator.gt,
    ast.GtE: operator.ge,
    ast.Is: operator.is_,
    ast.IsNot: operator.is_not,
    ast.In: lambda a, b: a in b,
    ast.NotIn: lambda a, b: a not in b,
}
_CMP_SYMBOL = {
    ast.Eq: "==",
    ast.NotEq: "!=",
    ast.Lt: "<",
    ast.LtE: "<=",
    ast.Gt: ">",
    ast.GtE: ">=",
    ast.Is: "is",
    ast.IsNot: "is not",
    ast.In: "in",
    ast.NotIn: "not in",
}
_COST_NAME = re.compile(r"^(cost|c)_?\d+$")


def refuse(kind: str, message: str, line: int | None) -> ObjectiveCodeError:
    return ObjectiveCodeError.of(kind, message, line)


# ------------------------------------------------------------------------------------------------
# runtime objects seen by programs


class _Table(Mapping[Any, Any]):
    """Read-only `self.taxi` / `self.passenger`: id -> record, with helpful missing-key errors."""

    __slots__ = ("_data", "_label", "_records")

    def __init__(self, label: str, records: Mapping[Any, Any]) -> None:
        self._label = label
        self._records = MappingProxyType(dict(records))
        self._data = self._records

    def __getitem__(self, key: Any) -> Any:
        try:
            return self._records[key]
        except (KeyError, TypeError):
            ids = list(self._records)[:8]
            raise refuse(
                "type",
                f"self.{self._label} has no key {key!r:.40}; its keys are {self._label} ids "
                f"such as {ids} (iterate self.{self._label}.keys()).",
                None,
            ) from None

    def __iter__(self) -> Any:
        return iter(self._records)

    def __len__(self) -> int:
        return len(self._records)

    def __contains__(self, key: object) -> bool:
        try:
            return key in self._records
        except TypeError:
            return False


class YTable(Mapping[tuple[Any, Any], Any]):
    """Read-only `self.y`: (taxi id, passenger id) -> variable or value."""

    __slots__ = ("_data", "_y")

    def __init__(self, y: Mapping[tuple[Any, Any], Any]) -> None:
        self._y = y
        self._data = y

    def __getitem__(self, key: Any) -> Any:
        try:
            return self._y[key]
        except (KeyError, TypeError):
            pass
        if not (isinstance(key, tuple) and len(key) == 2):
            raise refuse(
                "type",
                f"self.y[{key!r:.40}] is not a variable: index the assignment variables as "
                "self.y[v, p] with a taxi id v and a passenger id p (not self.y[v][p]).",
                None,
            )
        raise refuse(
            "type",
            f"self.y has no variable for (v, p) = {key!r:.60}: v must be a taxi id from "
            "self.taxi.keys() and p a passenger id from self.passenger.keys().",
            None,
        )

    def __iter__(self) -> Any:
        return iter(self._y)

    def __len__(self) -> int:
        return len(self._y)

    def __contains__(self, key: object) -> bool:
        try:
            return key in self._y
        except TypeError:
            return False


class _SelfView:
    __slots__ = ("M", "distMatrix", "model", "passenger", "taxi", "y")

    def __init__(self, context: ObjectiveContext, model: _ModelProxy) -> None:
        self.y = YTable(context.y)
        self.distMatrix = context.distMatrix
        self.taxi = _Table("taxi", {t.id: t for t in context.taxis})
        self.passenger = _Table("passenger", {p.id: p for p in context.passengers})
        self.M = context.M
        self.model = model


class _ModelProxy:
    """`self.model`: records setObjective calls; nothing else."""

    __slots__ = ("calls",)

    def __init__(self) -> None:
        self.calls: list[tuple[Any, int, int | None]] = []


@dataclass(frozen=True, slots=True)
class _Namespace:
    label: str
    members: Mapping[str, Any]


class _Builtin:
    """A function a program may call: `fn(run, args, kwargs, line)`."""

    __slots__ = ("fn", "name")

    def __init__(self, name: str, fn: Callable[..., Any]) -> None:
        self.name = name
        self.fn = fn

    def call(self, run: _Run, args: list[Any], kwargs: dict[str, Any], line: int) -> Any:
        return self.fn(run, args, kwargs, line)


class _Bound:
    """A method bound to one of the interpreter's objects: `fn(run, obj, args, kwargs, line)`."""

    __slots__ = ("fn", "name", "obj")

    def __init__(self, name: str, obj: Any, fn: Callable[..., Any]) -> None:
        self.name = name
        self.obj = obj
        self.fn = fn

    def call(self, run: _Run, args: list[Any], kwargs: dict[str, Any], line: int) -> Any:
        return self.fn(run, self.obj, args, kwargs, line)


# ------------------------------------------------------------------------------------------------
# one build


class _Run:
    """State of one build: algebra, limits, work counter, deadline, the model proxy, notes."""

    __slots__ = (
        "algebra",
        "deadline",
        "direct",
        "is_expr",
        "leaf",
        "limits",
        "model",
        "next_check",
        "notes",
        "self_view",
        "work",
    )

    def __init__(self, context: ObjectiveContext, algebra: Algebra, limits: Limits) -> None:
        self.algebra = algebra
        self.is_expr = algebra.is_expression
        self.direct = algebra.direct_types
        self.leaf = algebra.leaf_types
        self.limits = limits
        self.model = _ModelProxy()
        self.self_view = _SelfView(context, self.model)
        self.work = 0
        self.next_check = 256
        self.deadline = time.monotonic() + limits.max_seconds
        self.notes: list[str] = []

    def charge(self, n: int, line: int | None) -> None:
        self.work += n
        if self.work >= self.next_check:
            self.check(line)

    def check(self, line: int | None) -> None:
        if self.work > self.limits.max_iterations:
            raise refuse(
                "too_large",
                f"the objective needs more than {self.limits.max_iterations} loop iterations; "
                "loop over taxis and passengers at most two or three levels deep.",
                line,
            )
        if time.monotonic() > self.deadline:
            raise refuse(
                "timeout",
                f"building the objective took more than {self.limits.max_seconds:g} s; "
                "simplify it.",
                line,
            )
        self.next_check = self.work + 256

    def int_cap(self, value: Any, line: int | None) -> Any:
        if type(value) is int and value.bit_length() > self.limits.max_int_bits:
            raise refuse("too_large", f"an integer exceeds {self.limits.max_int_bits} bits.", line)
        return value

    def truth(self, value: Any, line: int | None, what: str) -> bool:
        if type(value) is bool:
            return value
        if self.is_expr(value):
            raise refuse(
                "nonlinear",
                f"Python `{what}` on an expression with decision variables: Gurobi cannot branch "
                "on variables. Conditions may use parameters only (taxi/passenger data, "
                "distMatrix, M); to penalise an assignment, multiply self.y[v, p] by a "
                "parameter cost instead.",
                line,
            )
        return bool(value)

    def param(self, value: Any, line: int | None, what: str, instead: str) -> Any:
        if self.is_expr(value):
            raise refuse(
                "nonlinear",
                f"{what} applied to an expression with decision variables; {instead}",
                line,
            )
        return value

    # iteration ------------------------------------------------------------------------------
    def iterator(self, obj: Any, line: int | None) -> Any:
        t = type(obj)
        if t in _ITERABLE_TYPES or isinstance(
            obj, _Table | YTable | ZoneMatrix | MappingProxyType | KeysView | ValuesView | ItemsView
        ):
            return iter(obj)
        if self.is_expr(obj):
            raise refuse(
                "type",
                "cannot loop over an expression with decision variables; loop over "
                "self.taxi.keys(), self.passenger.keys(), range(...) or a list.",
                line,
            )
        raise refuse(
            "type",
            f"cannot loop over {_describe(obj)}; loop over self.taxi.keys(), "
            "self.passenger.keys(), range(...), zip(...), enumerate(...) or a list.",
            line,
        )

    def items(self, obj: Any, line: int | None) -> list[Any]:
        """Materialise an iterable, counting work and capping its length."""
        if type(obj) in (list, tuple) and len(obj) <= self.limits.max_container:
            self.charge(len(obj), line)
            return list(obj)
        out: list[Any] = []
        cap = self.limits.max_container
        for item in self.iterator(obj, line):
            self.work += 1
            if self.work >= self.next_check:
                self.check(line)
            out.append(item)
            if len(out) > cap:
                raise refuse("too_large", f"a sequence has more than {cap} elements.", line)
        return out

    # arithmetic -----------------------------------------------------------------------------
    def arith(self, op: str, a: Any, b: Any, line: int | None) -> Any:
        ta = type(a)
        tb = type(b)
        if ta in _NUM_TYPES and tb in _NUM_TYPES:
            return self.num_op(op, a, b, line)
        if ta in _SEQ_TYPES or tb in _SEQ_TYPES:
            return self.seq_op(op, a, b, line)
        if ta in _CONTAINERS or tb in _CONTAINERS:
            raise refuse(
                "type",
                f"unsupported operation {_describe(a)} {op.rstrip('=')} {_describe(b)}.",
                line,
            )
        return self.expr_op(op, a, b, line)

    def num_op(self, op: str, a: Any, b: Any, line: int | None) -> Any:
        base = _BASE[op]
        cap = self.limits.max_int_bits
        if base == "**":
            if (
                type(b) is int
                and type(a) in (int, bool)
                and b > 0
                and abs(a) > 1
                and b * abs(a).bit_length() > cap
            ):
                raise refuse(
                    "too_large",
                    f"{a!r:.20} ** {b!r:.20} is too large (more than {cap} bits).",
                    line,
                )
        elif (
            base == "*"
            and type(a) is int
            and type(b) is int
            and a.bit_length() + b.bit_length() > cap
        ):
            raise refuse("too_large", f"an integer product exceeds {cap} bits.", line)
        try:
            result = OPS[base](a, b)
        except ZeroDivisionError:
            raise refuse(
                "type", f"division by zero in `{a!r:.20} {base} {b!r:.20}`.", line
            ) from None
        except OverflowError:
            raise refuse(
                "too_large", f"`{a!r:.20} {base} {b!r:.20}` overflows a float.", line
            ) from None
        if type(result) is complex:
            raise refuse(
                "type", f"`{a!r:.20} ** {b!r:.20}` is a complex number; use real values.", line
            )
        if type(result) is int and result.bit_length() > cap:
            raise refuse("too_large", f"an integer exceeds {cap} bits.", line)
        return result

    def seq_op(self, op: str, a: Any, b: Any, line: int | None) -> Any:
        base = _BASE[op]
        ta = type(a)
        if base == "*":
            seq, n = (a, b) if ta in _SEQ_TYPES else (b, a)
            if type(n) not in (int, bool):
                raise refuse("type", f"cannot multiply {_describe(seq)} by {_describe(n)}.", line)
            cap = self.limits.max_str if type(seq) is str else self.limits.max_container
            size = len(seq) * max(int(n), 0)
            if size > cap:
                raise refuse(
                    "too_large",
                    f"`{_describe(seq)} * {n!r:.20}` would have {size} elements (limit {cap}).",
                    line,
                )
            self.charge(size, line)
            return OPS[op](a, b)
        if base == "+":
            if ta is not type(b):
                raise refuse("type", f"cannot add {_describe(a)} and {_describe(b)}.", line)
            cap = self.limits.max_str if ta is str else self.limits.max_container
            size = len(a) + len(b)
            if size > cap:
                raise refuse(
                    "too_large", f"a {ta.__name__} would have {size} elements (limit {cap}).", line
                )
            self.charge(size, line)
            return OPS[op](a, b)
        if base == "%" and ta is str:
            raise refuse("forbidden", "string formatting with `%` is not allowed.", line)
        raise refuse("type", f"unsupported operation {_describe(a)} {base} {_describe(b)}.", line)

    def expr_op(self, op: str, a: Any, b: Any, line: int | None) -> Any:
        base = _BASE[op]
        alg = self.algebra
        if base in ("+", "-") or (base == "*" and (type(a) in _NUM_TYPES or type(b) in _NUM_TYPES)):
            try:
                return alg.binop(op, a, b)
            except ObjectiveCodeError:
                raise
            except alg.nonlinear_errors() as exc:
                raise refuse("nonlinear", str(exc), line) from None
        if base == "*" and self.is_expr(a) and self.is_expr(b):
            # A product is one node here: a load square (sum_p y[v,p]) * (sum_p y[v,p]) stays
            # one term of the canonical form, which caps other pairwise expansions itself.
            self.charge(alg.size(a) + alg.size(b), line)
        elif base == "**" and self.is_expr(a) and type(b) in (int, float) and b == 2:
            # A square costs O(size) here: the solver layer lowers a load square with convex
            # increments and caps the pairwise expansion of other squares itself.
            self.charge(alg.size(a), line)
        elif base == "/" and self.is_expr(b):
            raise refuse(
                "nonlinear",
                "division by an expression with decision variables is not allowed in a Gurobi "
                "objective; divide by parameters only (or multiply by a weight).",
                line,
            )
        return self.solver_call(lambda: alg.binop(op, a, b), line)

    def solver_call(self, fn: Callable[[], Any], line: int | None) -> Any:
        try:
            return fn()
        except ObjectiveCodeError:
            raise
        except self.algebra.nonlinear_errors() as exc:
            raise refuse("nonlinear", str(exc), line) from None
        except ModevolveError as exc:
            raise refuse("solver", str(exc), line) from None

    def quicksum(self, terms: list[Any], line: int | None) -> Any:
        self.charge(len(terms), line)
        return self.solver_call(lambda: self.algebra.quicksum(terms), line)


_CONTAINERS = frozenset({dict, set, frozenset, range, MappingProxyType, _Table, YTable, ZoneMatrix})


class _Frame:
    __slots__ = ("ret", "run", "vars")

    def __init__(self, variables: dict[str, Any], run: _Run) -> None:
        self.vars = variables
        self.run = run
        self.ret: Any = _MISSING


def _describe(value: Any) -> str:
    t = type(value)
    if t in _NUM_TYPES:
        return f"the number {value!r:.20}"
    if t is TaxiInfo:
        return "a taxi record (self.taxi[v])"
    if t is PassengerInfo:
        return "a passenger record (self.passenger[p])"
    if t in (list, tuple, dict, str, set):
        return f"a {t.__name__} of length {len(value)}"
    if t is _Table:
        return "a table (self.taxi / self.passenger)"
    if t is YTable:
        return "self.y"
    if t is ZoneMatrix:
        return "self.distMatrix"
    if t is _Namespace:
        return f"the module {value.label}"
    if t is _Builtin or t is _Bound:
        return f"the function {value.name}"
    return f"a value of type {t.__name__}"


# ------------------------------------------------------------------------------------------------
# builtins


def _nargs(name: str, args: list[Any], lo: int, hi: int, line: int) -> None:
    if not lo <= len(args) <= hi:
        want = str(lo) if lo == hi else f"{lo} to {hi}"
        raise refuse("type", f"{name}() takes {want} arguments, got {len(args)}.", line)


def _b_sum(run: _Run, args: list[Any], kw: dict[str, Any], line: int) -> Any:
    _nargs("sum", args, 1, 2, line)
    items = run.items(args[0], line)
    start = args[1] if len(args) == 2 else kw.get("start", 0)
    if run.is_expr(start) or any(run.is_expr(x) for x in items):
        total = run.quicksum(items, line)
        return (
            total
            if type(start) in _NUM_TYPES and start == 0
            else run.arith("+", start, total, line)
        )
    if all(type(x) in _NUM_TYPES for x in items) and type(start) in _NUM_TYPES:
        return run.int_cap(sum(items, start), line)
    total = start
    for x in items:
        total = run.arith("+", total, x, line)
    return total


def _b_minmax(name: str, pick: Callable[..., Any], gurobi: str) -> Callable[..., Any]:
    def fn(run: _Run, args: list[Any], kw: dict[str, Any], line: int) -> Any:
        if not args:
            raise refuse("type", f"{name}() needs arguments.", line)
        items = run.items(args[0], line) if len(args) == 1 else list(args)
        for x in items:
            run.param(
                x,
                line,
                f"Python's {name}()",
                f"write {gurobi}(expr, 0) (or {gurobi}([e1, e2], constant=c)) for expressions "
                f"with variables; {name}() is for parameters only.",
            )
        if not items and "default" in kw:
            return kw["default"]
        if not items:
            raise refuse("type", f"{name}() of an empty sequence.", line)
        return pick(items)

    return fn


def _b_abs(run: _Run, args: list[Any], kw: dict[str, Any], line: int) -> Any:
    _nargs("abs", args, 1, 1, line)
    x = run.param(
        args[0],
        line,
        "Python's abs()",
        "write gb.abs_(expr) for an expression with variables; abs() is for parameters only.",
    )
    return abs(x)


def _b_len(run: _Run, args: list[Any], kw: dict[str, Any], line: int) -> Any:
    _nargs("len", args, 1, 1, line)
    obj = args[0]
    if (
        type(obj) in _CONTAINERS
        or type(obj) in _SEQ_TYPES
        or isinstance(obj, KeysView | ValuesView | ItemsView)
    ):
        try:
            return len(obj)
        except OverflowError:
            raise refuse("too_large", "the range is too long.", line) from None
    raise refuse("type", f"len() of {_describe(obj)} is not defined.", line)


def _b_range(run: _Run, args: list[Any], kw: dict[str, Any], line: int) -> Any:
    _nargs("range", args, 1, 3, line)
    for a in args:
        if type(a) not in (int, bool):
            raise refuse(
                "type", f"range() needs integers, got {_describe(a)}; wrap it with int(...).", line
            )
    return range(*args)


def _b_zip(run: _Run, args: list[Any], kw: dict[str, Any], line: int) -> Any:
    iters = [run.iterator(a, line) for a in args]
    return zip(*iters, strict=bool(kw.get("strict", False)))


def _b_enumerate(run: _Run, args: list[Any], kw: dict[str, Any], line: int) -> Any:
    _nargs("enumerate", args, 1, 2, line)
    start = args[1] if len(args) == 2 else kw.get("start", 0)
    if type(start) not in (int, bool):
        raise refuse("type", "enumerate(start=...) needs an integer.", line)
    return enumerate(run.iterator(args[0], line), start)


def _b_reversed(run: _Run, args: list[Any], kw: dict[str, Any], line: int) -> Any:
    _nargs("reversed", args, 1, 1, line)
    obj = args[0]
    if type(obj) not in (list, tuple, range, str):
        obj = run.items(obj, line)
    return reversed(obj)


def _b_convert(name: str, conv: Callable[[Any], Any]) -> Callable[..., Any]:
    def fn(run: _Run, args: list[Any], kw: dict[str, Any], line: int) -> Any:
        _nargs(name, args, 0, 1, line)
        if not args:
            return conv(0)
        x = run.param(
            args[0],
            line,
            f"{name}()",
            f"{name}() needs a parameter; Gurobi expressions cannot be converted to numbers.",
        )
        if type(x) not in _NUM_TYPES and type(x) is not str:
            raise refuse("type", f"{name}() of {_describe(x)} is not allowed.", line)
        try:
            return run.int_cap(conv(x), line)
        except (ValueError, OverflowError) as exc:
            raise refuse("type", f"{name}({x!r:.30}) failed: {exc}.", line) from None

    return fn


def _b_round(run: _Run, args: list[Any], kw: dict[str, Any], line: int) -> Any:
    _nargs("round", args, 1, 2, line)
    x = run.param(args[0], line, "round()", "round() needs a parameter.")
    nd = args[1] if len(args) == 2 else kw.get("ndigits")
    if nd is not None and (type(nd) not in (int, bool) or abs(nd) > 30):
        raise refuse("type", "round(x, ndigits) needs an integer ndigits between -30 and 30.", line)
    if type(x) not in _NUM_TYPES:
        raise refuse("type", f"round() of {_describe(x)} is not allowed.", line)
    try:
        return run.int_cap(round(x) if nd is None else round(x, nd), line)
    except (ValueError, OverflowError) as exc:
        raise refuse("type", f"round({x!r:.30}) failed: {exc}.", line) from None


def _b_sorted(run: _Run, args: list[Any], kw: dict[str, Any], line: int) -> Any:
    _nargs("sorted", args, 1, 1, line)
    items = run.items(args[0], line)
    for x in items:
        run.param(x, line, "sorted()", "only parameters can be sorted.")
    run.charge(len(items), line)
    return sorted(items, reverse=bool(kw.get("reverse", False)))


def _b_collect(name: str, conv: Callable[[list[Any]], Any]) -> Callable[..., Any]:
    def fn(run: _Run, args: list[Any], kw: dict[str, Any], line: int) -> Any:
        _nargs(name, args, 0, 1, line)
        return conv(run.items(args[0], line)) if args else conv([])

    return fn


def _b_set(run: _Run, args: list[Any], kw: dict[str, Any], line: int) -> Any:
    _nargs("set", args, 0, 1, line)
    return {_hashable(run, x, line) for x in run.items(args[0], line)} if args else set()


def _b_dict(run: _Run, args: list[Any], kw: dict[str, Any], line: int) -> Any:
    _nargs("dict", args, 0, 1, line)
    if not args:
        return {}
    obj = args[0]
    if isinstance(obj, Mapping):
        obj = list(obj.items()) if len(obj) <= run.limits.max_container else obj
    pairs = run.items(obj, line)
    out: dict[Any, Any] = {}
    for pair in pairs:
        k, v = _unpack(run, pair, 2, line)
        out[_hashable(run, k, line)] = v
    return out


def _b_anyall(name: str, short: bool) -> Callable[..., Any]:
    def fn(run: _Run, args: list[Any], kw: dict[str, Any], line: int) -> Any:
        _nargs(name, args, 1, 1, line)
        for x in run.iterator(args[0], line):
            run.charge(1, line)
            if run.truth(x, line, f"{name}()") is short:
                return short
        return not short

    return fn


def _b_pow(run: _Run, args: list[Any], kw: dict[str, Any], line: int) -> Any:
    _nargs("pow", args, 2, 2, line)
    return run.arith("**", args[0], args[1], line)


def _b_bool(run: _Run, args: list[Any], kw: dict[str, Any], line: int) -> Any:
    _nargs("bool", args, 0, 1, line)
    return run.truth(args[0], line, "bool()") if args else False


def _b_print(run: _Run, args: list[Any], kw: dict[str, Any], line: int) -> Any:
    return None


# gurobipy ---------------------------------------------------------------------------------------


def _g_quicksum(run: _Run, args: list[Any], kw: dict[str, Any], line: int) -> Any:
    _nargs("gb.quicksum", args, 1, 1, line)
    return run.quicksum(run.items(args[0], line), line)


def _flatten(run: _Run, args: list[Any], line: int) -> list[Any]:
    out: list[Any] = []
    for a in args:
        if type(a) in (list, tuple) or type(a) is GeneratorType:
            out.extend(run.items(a, line))
        else:
            out.append(a)
    return out


def _g_maxmin(name: str, numeric: Callable[..., Any], method: str) -> Callable[..., Any]:
    def fn(run: _Run, args: list[Any], kw: dict[str, Any], line: int) -> Any:
        items = _flatten(run, args, line)
        constant = kw.get("constant")
        if constant is not None:
            run.param(constant, line, f"the constant of {name}", "it must be a number.")
        if not items and constant is None:
            raise refuse("type", f"{name}() needs arguments.", line)
        if not any(run.is_expr(x) for x in items):
            vals = [*items, *(() if constant is None else (constant,))]
            if not all(type(v) in _NUM_TYPES for v in vals):
                raise refuse("type", f"{name}() takes numbers or expressions.", line)
            if run.algebra.name != "numeric":
                run.notes.append(f"line {line}: {name} of parameters only; use {name[3:-1]}()")
            return numeric(vals)
        impl = getattr(run.algebra, method)
        return run.solver_call(lambda: impl(items, constant), line)

    return fn


def _g_abs(run: _Run, args: list[Any], kw: dict[str, Any], line: int) -> Any:
    _nargs("gb.abs_", args, 1, 1, line)
    x = args[0]
    if not run.is_expr(x):
        if type(x) not in _NUM_TYPES:
            raise refuse("type", f"gb.abs_() of {_describe(x)} is not allowed.", line)
        return abs(x)
    return run.solver_call(lambda: run.algebra.abs_(x), line)


def _g_linexpr(run: _Run, args: list[Any], kw: dict[str, Any], line: int) -> Any:
    _nargs("gb.LinExpr", args, 0, 1, line)
    zero = run.algebra.zero()
    if not args:
        return zero
    if type(args[0]) not in _NUM_TYPES:
        raise refuse(
            "type",
            "build expressions with arithmetic (gb.LinExpr() then +=), not LinExpr(coeffs, vars).",
            line,
        )
    return run.arith("+", zero, args[0], line)


# math -------------------------------------------------------------------------------------------


def _math(name: str) -> Callable[..., Any]:
    impl = {n: vars(math)[n] for n in MATH_FUNCS}[name]

    def fn(run: _Run, args: list[Any], kw: dict[str, Any], line: int) -> Any:
        for a in args:
            run.param(
                a,
                line,
                f"math.{name}()",
                "math functions work on parameters only; Gurobi objectives are linear or "
                "quadratic in the variables.",
            )
            if type(a) not in _NUM_TYPES:
                raise refuse("type", f"math.{name}() of {_describe(a)} is not allowed.", line)
        try:
            return run.int_cap(impl(*args), line)
        except OverflowError:
            raise refuse("too_large", f"math.{name}{tuple(args)!r:.40} overflows.", line) from None
        except (ValueError, TypeError) as exc:
            raise refuse("type", f"math.{name}{tuple(args)!r:.40} failed: {exc}.", line) from None

    return fn


# methods ----------------------------------------------------------------------------------------


def _m_view(kind: str) -> Callable[..., Any]:
    def fn(run: _Run, obj: Any, args: list[Any], kw: dict[str, Any], line: int) -> Any:
        _nargs(f".{kind}", args, 0, 0, line)
        return getattr(obj, kind)()

    return fn


def _m_get(run: _Run, obj: Any, args: list[Any], kw: dict[str, Any], line: int) -> Any:
    _nargs(".get", args, 1, 2, line)
    key = _hashable(run, args[0], line)
    default = args[1] if len(args) == 2 else None
    if isinstance(obj, _Table | YTable):
        return (
            obj._records.get(key, default) if isinstance(obj, _Table) else obj._y.get(key, default)
        )
    return obj.get(key, default)


def _m_append(run: _Run, obj: list[Any], args: list[Any], kw: dict[str, Any], line: int) -> Any:
    _nargs(".append", args, 1, 1, line)
    if len(obj) >= run.limits.max_container:
        raise refuse("too_large", f"a list exceeds {run.limits.max_container} elements.", line)
    run.charge(1, line)
    obj.append(args[0])


def _m_extend(run: _Run, obj: list[Any], args: list[Any], kw: dict[str, Any], line: int) -> Any:
    _nargs(".extend", args, 1, 1, line)
    items = args[0] if args[0] is not obj else list(obj)
    items = run.items(items, line)
    if len(obj) + len(items) > run.limits.max_container:
        raise refuse("too_large", f"a list exceeds {run.limits.max_container} elements.", line)
    obj.extend(items)


def _m_ysum(run: _Run, obj: YTable, args: list[Any], kw: dict[str, Any], line: int) -> Any:
    _nargs("self.y.sum", args, 0, 2, line)
    pattern = list(args) + ["*"] * (2 - len(args))
    run.charge(len(obj), line)
    terms = [
        var
        for key, var in obj._y.items()
        if all(pat == "*" or pat == k for pat, k in zip(pattern, key, strict=True))
    ]
    return run.quicksum(terms, line)


def _m_set_objective(
    run: _Run, obj: _ModelProxy, args: list[Any], kw: dict[str, Any], line: int
) -> Any:
    _nargs("self.model.setObjective", args, 0, 2, line)
    if "expr" in kw:
        args = [kw["expr"], *args]
    if not args:
        raise refuse("type", "setObjective(objective, gb.GRB.MINIMIZE) needs the objective.", line)
    expr = args[0]
    sense = args[1] if len(args) == 2 else kw.get("sense", _MISSING)
    if sense is _MISSING:
        run.notes.append(
            f"line {line}: no sense given to setObjective; minimising (Gurobi's default)"
        )
        sense = GRB_MINIMIZE
    if type(sense) is not int or sense not in (GRB_MINIMIZE, GRB_MAXIMIZE):
        raise refuse("type", "the second argument of setObjective must be gb.GRB.MINIMIZE.", line)
    if not run.is_expr(expr) and type(expr) not in _NUM_TYPES:
        hint = ""
        if type(expr) in (list, tuple):
            hint = " Combine the list first: sum(w * c for w, c in zip(weights, costs))."
        raise refuse(
            "type",
            f"setObjective got {_describe(expr)}; it needs a number or an expression.{hint}",
            line,
        )
    obj.calls.append((expr, sense, line))


def _m_update(run: _Run, obj: _ModelProxy, args: list[Any], kw: dict[str, Any], line: int) -> Any:
    return None


_HASHABLE = frozenset({int, float, str, bool, type(None)})
#: Tuples nested deeper than this are refused as keys: CPython hashes tuples recursively
#: without a recursion guard, so hashing a tuple nested ~10**5 deep crashes the process.
MAX_KEY_NESTING = 16


def _flat_key(key: Any, line: int | None) -> Any:
    """`key`, after checking that it is not a deeply nested tuple (before anything hashes it)."""
    if type(key) is tuple:
        stack = [(key, 1)]
        while stack:
            obj, depth = stack.pop()
            for item in obj:
                if type(item) is tuple:
                    if depth >= MAX_KEY_NESTING:
                        raise refuse(
                            "too_large",
                            f"a tuple nested more than {MAX_KEY_NESTING} deep cannot be a key.",
                            line,
                        )
                    stack.append((item, depth + 1))
    return key


def _hashable(run: _Run, key: Any, line: int | None) -> Any:
    if type(key) in _HASHABLE:
        return key
    _flat_key(key, line)
    if run.is_expr(key):
        raise refuse(
            "type", "an expression with decision variables cannot be used as an index.", line
        )
    try:
        hash(key)
    except TypeError:
        raise refuse("type", f"{_describe(key)} cannot be used as a key.", line) from None
    return key


def _unpack(run: _Run, value: Any, n: int, line: int | None) -> list[Any]:
    if type(value) in (list, tuple) and len(value) == n:
        return list(value)
    items: list[Any] = []
    for item in run.iterator(value, line):
        items.append(item)
        run.charge(1, line)
        if len(items) > n:
            break
    if len(items) != n:
        raise refuse(
            "type",
            f"cannot unpack {_describe(value)} into {n} names"
            + (f" (it has {len(items)}{'+' if len(items) > n else ''} items)." if items else "."),
            line,
        )
    return items


# ------------------------------------------------------------------------------------------------
# tables of what names and attributes mean

# Every table below is built from the allow-list (`allowlist.py`), and `_verify_tables` refuses
# to import if an implementation is missing or one exists for a name the allow-list does not
# declare: the checker, this interpreter and the prompt cannot disagree.
_GRB = _Namespace("GRB", dict(GRB_VALUES))
_GUROBI_IMPL: dict[str, Any] = {
    "quicksum": _Builtin("gb.quicksum", _g_quicksum),
    "max_": _Builtin("gb.max_", _g_maxmin("gb.max_", max, "max_")),
    "min_": _Builtin("gb.min_", _g_maxmin("gb.min_", min, "min_")),
    "abs_": _Builtin("gb.abs_", _g_abs),
    "LinExpr": _Builtin("gb.LinExpr", _g_linexpr),
    "QuadExpr": _Builtin("gb.QuadExpr", _g_linexpr),
    "GRB": _GRB,
}
_GUROBI = _Namespace("gurobipy", {name: _GUROBI_IMPL[name] for name in GUROBI_ATTRS})
_MATH = _Namespace(
    "math",
    {
        **{n: _Builtin(f"math.{n}", _math(n)) for n in MATH_FUNCS},
        **{n: float(vars(math)[n]) for n in MATH_CONSTS},
    },
)
_BUILTIN_IMPL: dict[str, Callable[..., Any]] = {
    "sum": _b_sum,
    "max": _b_minmax("max", max, "gb.max_"),
    "min": _b_minmax("min", min, "gb.min_"),
    "abs": _b_abs,
    "len": _b_len,
    "range": _b_range,
    "zip": _b_zip,
    "enumerate": _b_enumerate,
    "float": _b_convert("float", float),
    "int": _b_convert("int", int),
    "round": _b_round,
    "sorted": _b_sorted,
    "list": _b_collect("list", list),
    "tuple": _b_collect("tuple", tuple),
    "set": _b_set,
    "dict": _b_dict,
    "any": _b_anyall("any", True),
    "all": _b_anyall("all", False),
    "pow": _b_pow,
    "reversed": _b_reversed,
    "bool": _b_bool,
    "print": _b_print,
}
BUILTIN_FUNCTIONS: dict[str, _Builtin] = {
    name: _Builtin(name, _BUILTIN_IMPL[name]) for name in BUILTINS
}
_SELF_ATTRS = frozenset(SELF_ATTRS)
_MODEL_METHODS: dict[str, Callable[..., Any]] = {
    "setObjective": _m_set_objective,
    "update": _m_update,
}
_MAPPING_METHODS = {
    "keys": _m_view("keys"),
    "values": _m_view("values"),
    "items": _m_view("items"),
    "get": _m_get,
}
#: Methods of other objects: `self.y.sum`, and `.append`/`.extend` of local lists.
_OTHER_METHODS = ("sum", "append", "extend")


def _verify_tables() -> None:
    """Raise if these tables and the allow-list disagree (a programming error)."""
    pairs = {
        "builtins": (set(_BUILTIN_IMPL), set(BUILTINS)),
        "gurobipy": (set(_GUROBI_IMPL), set(GUROBI_ATTRS)),
        "self": (set(_SelfView.__slots__), set(SELF_ATTRS)),
        "self.model": (set(_MODEL_METHODS), set(MODEL_METHODS)),
        "methods": ({*_MAPPING_METHODS, *_OTHER_METHODS}, set(METHODS)),
    }
    for what, (implemented, declared) in pairs.items():
        if implemented != declared:
            raise RuntimeError(
                f"interpreter and allow-list disagree on {what}: {sorted(implemented ^ declared)}"
            )
    if (GRB_VALUES["MINIMIZE"], GRB_VALUES["MAXIMIZE"]) != (GRB_MINIMIZE, GRB_MAXIMIZE):
        raise RuntimeError("GRB.MINIMIZE/MAXIMIZE differ between interpreter and allow-list")


_verify_tables()


def _global_value(kind: str) -> Any:
    if kind == "gurobi":
        return _GUROBI
    if kind == "GRB":
        return _GRB
    if kind == "math":
        return _MATH
    space, _, member = kind.partition(".")
    if space == "builtin":
        return BUILTIN_FUNCTIONS[member]
    if space == "gurobi":
        return _GUROBI.members[member]
    return _MATH.members[member]


def get_attr(run: _Run, obj: Any, name: str, line: int | None) -> Any:
    """The attribute `name` of one of the interpreter's own objects (explicit tables only)."""
    t = type(obj)
    if t is TaxiInfo and name in TAXI_FIELDS:
        return getattr(obj, name)
    if t is PassengerInfo and name in PASSENGER_FIELDS:
        return getattr(obj, name)
    if t is _SelfView and name in _SELF_ATTRS:
        return getattr(obj, name)
    if t is _Namespace and name in obj.members:
        return obj.members[name]
    if t is _ModelProxy and name in _MODEL_METHODS:
        return _Bound(f"self.model.{name}", obj, _MODEL_METHODS[name])
    if (
        t in (dict, _Table, ZoneMatrix, MappingProxyType) or t is YTable
    ) and name in _MAPPING_METHODS:
        return _Bound(f".{name}", obj, _MAPPING_METHODS[name])
    if t is YTable and name == "sum":
        return _Bound("self.y.sum", obj, _m_ysum)
    if t is list and name == "append":
        return _Bound(".append", obj, _m_append)
    if t is list and name == "extend":
        return _Bound(".extend", obj, _m_extend)
    hint = ""
    if name in TAXI_FIELDS + PASSENGER_FIELDS and t in (int, str):
        hint = (
            f" (write self.taxi[v].{name} or self.passenger[p].{name}: loop variables are ids, "
            "not records)"
        )
    raise refuse("type", f"{_describe(obj)} has no attribute `.{name}`{hint}.", line)


def get_item(run: _Run, obj: Any, key: Any, line: int | None) -> Any:
    t = type(obj)
    if t is YTable or t is ZoneMatrix or t is _Table or t in (dict, MappingProxyType):
        _flat_key(key, line)
        if run.is_expr(key):
            _hashable(run, key, line)
        try:
            return obj[key]
        except ObjectiveCodeError as exc:
            raise ObjectiveCodeError.of("type", exc.verdict.message_llm, line) from None
        except KeyError:
            where = "self.distMatrix" if t is ZoneMatrix else "the dict"
            hint = ""
            if t is ZoneMatrix:
                hint = (
                    "; index it by zone ids such as self.taxi[v].start_pos and "
                    "self.passenger[p].origin"
                )
            raise refuse("type", f"{where} has no key {key!r:.40}{hint}.", line) from None
        except TypeError:
            raise refuse("type", f"{_describe(key)} cannot be used as a key.", line) from None
    if t in (list, tuple, str, range):
        if type(key) is slice:
            for part in (key.start, key.stop, key.step):
                if part is not None and type(part) not in (int, bool):
                    raise refuse("type", "slice bounds must be integers.", line)
            result = obj[key]
            run.charge(len(result), line)
            return result
        if type(key) not in (int, bool):
            raise refuse(
                "type", f"{_describe(obj)} must be indexed by an integer, not {_describe(key)}.",
                line,
            )  # fmt: skip
        try:
            return obj[key]
        except IndexError:
            raise refuse(
                "type", f"index {key} is out of range for {_describe(obj)}.", line
            ) from None
    if t in (TaxiInfo, PassengerInfo) and key in TAXI_FIELDS + PASSENGER_FIELDS:
        raise refuse(
            "type", f"records are not dicts: write .{key} (e.g. self.taxi[v].{key}).", line
        )
    raise refuse("type", f"{_describe(obj)} cannot be indexed.", line)


def set_item(run: _Run, obj: Any, key: Any, value: Any, line: int | None) -> None:
    t = type(obj)
    if t is dict:
        _flat_key(key, line)
        if key not in obj and len(obj) >= run.limits.max_container:
            raise refuse("too_large", f"a dict exceeds {run.limits.max_container} keys.", line)
        obj[_hashable(run, key, line)] = value
        return
    if t is list:
        if type(key) not in (int, bool):
            raise refuse("type", "list indices must be integers.", line)
        try:
            obj[key] = value
        except IndexError:
            raise refuse(
                "type", f"index {key} is out of range for {_describe(obj)}.", line
            ) from None
        return
    raise refuse(
        "forbidden",
        f"cannot write into {_describe(obj)}: only local lists and dicts can be modified "
        "(self.* data is read-only).",
        line,
    )


# ------------------------------------------------------------------------------------------------
# translation of the checked tree into closures


@dataclass(frozen=True, slots=True)
class RunResult:
    """What one build produced: the objective, its sense, notes, and the final local variables.

    For an entry point that `returns` (e.g. a priority function) `expr` and `value` are the
    returned number and `sense` is GRB_MINIMIZE."""

    expr: Any
    sense: int
    notes: tuple[str, ...]
    variables: Mapping[str, Any]
    value: Any = None


class CompiledProgram:
    """A checked program translated to closures; `run` builds it against a context."""

    __slots__ = ("_body", "checked")

    def __init__(self, checked: CheckedProgram) -> None:
        self.checked = checked
        self._body = _Translator(checked).block(checked.function.body)

    def run(
        self,
        context: ObjectiveContext,
        algebra: Algebra,
        limits: Limits,
        args: tuple[Any, ...] = (),
    ) -> RunResult:
        """Run against `context`; `args` are the entry point's parameters after `self`."""
        run = _Run(context, algebra, limits)
        frame = _Frame(self._bind_args(args), run)
        try:
            self._body(frame)
        except ObjectiveCodeError:
            raise
        except (RecursionError, MemoryError):
            raise refuse("too_large", "the objective is too large to build.", None) from None
        if self.checked.entry.returns:
            value = _returned(frame, self.checked)
            return RunResult(value, GRB_MINIMIZE, tuple(run.notes), dict(frame.vars), value)
        calls = run.model.calls
        if not calls:
            raise refuse(
                "forbidden",
                "the function finished without calling self.model.setObjective(objective, "
                "gb.GRB.MINIMIZE); call it unconditionally at the end.",
                None,
            )
        notes = list(run.notes)
        if len(calls) > 1:
            notes.append(
                f"setObjective was called {len(calls)} times; the last call (line "
                f"{calls[-1][2]}) is used"
            )
        expr, sense, _line = calls[-1]
        if sense == GRB_MAXIMIZE:
            notes.append("the objective is maximised (gb.GRB.MAXIMIZE)")
        if not algebra.is_expression(expr) and algebra.name != "numeric":
            notes.append("the objective is a constant: it has no decision variables")
        return RunResult(expr, sense, tuple(dict.fromkeys(notes)), dict(frame.vars))

    def _bind_args(self, args: tuple[Any, ...]) -> dict[str, Any]:
        names = self.checked.params
        if len(args) != len(names):
            raise ValueError(f"{self.checked.function.name} takes {len(names)} argument(s)")
        return dict(zip(names, args, strict=True))

    def bind(self, context: ObjectiveContext, algebra: Algebra, limits: Limits) -> BoundProgram:
        """The program bound to one context, to be called many times with different arguments
        (a priority function over every pair of a step)."""
        return BoundProgram(self, context, algebra, limits)


class BoundProgram:
    """A compiled program and one context: `call(*args)` runs it with fresh limits per call.

    Building the `self` view once per context makes repeated calls cheap. `work` totals the loop
    iterations of all calls (each call is also capped by `limits.max_iterations` and
    `limits.max_seconds`); `rebind` swaps the context (e.g. after a taxi took a passenger).
    """

    __slots__ = ("_program", "_run", "work")

    def __init__(
        self, program: CompiledProgram, context: ObjectiveContext, algebra: Algebra, limits: Limits
    ) -> None:
        self._program = program
        self._run = _Run(context, algebra, limits)
        self.work = 0

    def rebind(self, context: ObjectiveContext) -> None:
        run = self._run
        self._run = _Run(context, run.algebra, run.limits)

    def call(self, *args: Any) -> Any:
        """The value the entry point returns for `args` (it must be an entry that `returns`)."""
        program = self._program
        run = self._run
        run.work = 0
        run.next_check = 256
        run.deadline = time.monotonic() + run.limits.max_seconds
        run.notes.clear()  # per-call remarks are not kept (they would pile up over many calls)
        frame = _Frame(program._bind_args(args), run)
        try:
            program._body(frame)
        except ObjectiveCodeError:
            raise
        except (RecursionError, MemoryError):
            raise refuse("too_large", "the function is too large to run.", None) from None
        finally:
            self.work += run.work
        return _returned(frame, program.checked)


def _returned(frame: _Frame, checked: CheckedProgram) -> Any:
    """The number a `returns` entry point gave back (refused when missing or not a number)."""
    value = frame.ret
    name = checked.function.name
    if value is _MISSING or value is None:
        raise refuse(
            "type",
            f"{name} finished without returning a value; {checked.entry.finish}.",
            None,
        )
    if type(value) not in _NUM_TYPES:
        raise refuse("type", f"{name} returned {_describe(value)}; return a number.", None)
    if type(value) is float and not math.isfinite(value):
        raise refuse(
            "type", f"{name} returned {value!r}; return a finite number (no inf or nan).", None
        )
    return value


class _Translator:
    def __init__(self, checked: CheckedProgram) -> None:
        self.globals = checked.globals
        self.assigned = checked.assigned

    # statements -----------------------------------------------------------------------------
    def block(self, nodes: list[ast.stmt]) -> Stmt:
        stmts = tuple(self.stmt(n) for n in nodes)
        if len(stmts) == 1:
            return stmts[0]

        def block(f: _Frame) -> Any:
            for s in stmts:
                sig = s(f)
                if sig is not None:
                    return sig
            return None

        return block

    def stmt(self, node: ast.stmt) -> Stmt:
        inner = self._stmt(node)
        if isinstance(node, ast.For | ast.If | ast.AugAssign) or (
            isinstance(node, ast.Assign)
            and len(node.targets) == 1
            and isinstance(node.targets[0], ast.Name)
        ):
            return inner  # these convert exceptions themselves
        line = node.lineno

        def guarded(f: _Frame) -> Any:
            try:
                return inner(f)
            except ObjectiveCodeError:
                raise
            except (RecursionError, MemoryError):
                raise refuse("too_large", "the objective is too large to build.", line) from None
            except Exception as exc:
                raise _convert(exc, f.run, line) from None

        return guarded

    def _stmt(self, node: ast.stmt) -> Stmt:
        line = node.lineno
        if isinstance(node, ast.Assign):
            value = self.expr(node.value)
            targets = tuple(self.target(t) for t in node.targets)
            if len(targets) == 1 and isinstance(node.targets[0], ast.Name):
                name = node.targets[0].id

                def assign_name(f: _Frame) -> None:
                    try:
                        f.vars[name] = value(f)
                    except ObjectiveCodeError:
                        raise
                    except Exception as exc:
                        raise _convert_any(exc, f.run, line) from None

                return assign_name
            if len(targets) == 1:
                target = targets[0]

                def assign1(f: _Frame) -> None:
                    target(f, value(f))

                return assign1

            def assign(f: _Frame) -> None:
                v = value(f)
                for t in targets:
                    t(f, v)

            return assign
        if isinstance(node, ast.AnnAssign):
            assert node.value is not None
            value = self.expr(node.value)
            target = self.target(node.target)
            return lambda f: target(f, value(f))
        if isinstance(node, ast.AugAssign):
            return self.augassign(node)
        if isinstance(node, ast.For):
            return self.for_(node)
        if isinstance(node, ast.If):
            test = self.expr(node.test)
            body = self.block(node.body)
            orelse = self.block(node.orelse) if node.orelse else None

            def if_(f: _Frame) -> Any:
                try:
                    cond = f.run.truth(test(f), line, "if")
                except ObjectiveCodeError:
                    raise
                except Exception as exc:
                    raise _convert(exc, f.run, line) from None
                if cond:
                    return body(f)
                return orelse(f) if orelse is not None else None

            return if_
        if isinstance(node, ast.Expr):
            value = self.expr(node.value)

            def expr_stmt(f: _Frame) -> None:
                value(f)

            return expr_stmt
        if isinstance(node, ast.Return):
            value = self.expr(node.value) if node.value is not None else None

            def return_(f: _Frame) -> Any:
                f.ret = value(f) if value is not None else None
                return _RETURN

            return return_
        if isinstance(node, ast.Break):
            return lambda f: _BREAK
        if isinstance(node, ast.Continue):
            return lambda f: _CONTINUE
        if isinstance(node, ast.Pass):
            return lambda f: None
        raise refuse("forbidden", f"unsupported statement {type(node).__name__}.", line)

    def augassign(self, node: ast.AugAssign) -> Stmt:
        op = _BINOP_SYMBOL[type(node.op)] + "="
        line = node.lineno
        value = self.expr(node.value)
        target = node.target
        if isinstance(target, ast.Name):
            load = self.name_load(target.id, line)
            name = target.id

            fn = OPS[op[:-1]]
            simple = op in ("+=", "-=", "*=")

            def aug_name(f: _Frame) -> None:
                try:
                    cur = load(f)
                    v = value(f)
                    tc = type(cur)
                    tv = type(v)
                    if simple:
                        if (tc is float and (tv is float or tv is int)) or (
                            tv is float and tc is int
                        ):
                            f.vars[name] = fn(cur, v)
                            return
                        if tc is int and tv is int and op != "*=":
                            r = fn(cur, v)
                            if r.bit_length() <= f.run.limits.max_int_bits:
                                f.vars[name] = r
                                return
                        direct = f.run.direct
                        if op != "*=" and tc in direct and (tv in direct or tv in _NUM_TYPES):
                            f.vars[name] = fn(cur, v)
                            return
                    f.vars[name] = f.run.arith(op, cur, v, line)
                except ObjectiveCodeError:
                    raise
                except Exception as exc:
                    raise _convert_any(exc, f.run, line) from None

            return aug_name
        assert isinstance(target, ast.Subscript)
        base = self.expr(target.value)
        key = self.expr(target.slice)

        def aug_item(f: _Frame) -> None:
            try:
                aug_item_(f)
            except ObjectiveCodeError:
                raise
            except Exception as exc:
                raise _convert_any(exc, f.run, line) from None

        def aug_item_(f: _Frame) -> None:
            run = f.run
            obj = base(f)
            k = key(f)
            current = get_item(run, obj, k, line)
            set_item(run, obj, k, run.arith(op, current, value(f), line), line)

        return aug_item

    def for_(self, node: ast.For) -> Stmt:
        line = node.lineno
        iterable = self.expr(node.iter)
        target = self.target(node.target)
        name = node.target.id if isinstance(node.target, ast.Name) else None
        body = self.block(node.body)
        orelse = self.block(node.orelse) if node.orelse else None

        def for_(f: _Frame) -> Any:
            run = f.run
            try:
                it = run.iterator(iterable(f), line)
            except ObjectiveCodeError:
                raise
            except Exception as exc:
                raise _convert(exc, run, line) from None
            variables = f.vars
            for item in it:
                run.work += 1
                if run.work >= run.next_check:
                    run.check(line)
                if name is not None:
                    variables[name] = item
                else:
                    target(f, item)
                sig = body(f)
                if sig is not None:
                    if sig is _BREAK:
                        return None
                    if sig is _RETURN:
                        return _RETURN
            if orelse is not None:
                return orelse(f)
            return None

        return for_

    def target(self, node: ast.expr) -> Target:
        line = getattr(node, "lineno", None)
        if isinstance(node, ast.Name):
            name = node.id

            def store(f: _Frame, v: Any) -> None:
                f.vars[name] = v

            return store
        if isinstance(node, ast.Tuple | ast.List):
            parts = tuple(self.target(e) for e in node.elts)
            n = len(parts)

            def unpack(f: _Frame, v: Any) -> None:
                for part, item in zip(parts, _unpack(f.run, v, n, line), strict=True):
                    part(f, item)

            return unpack
        if isinstance(node, ast.Subscript):
            base = self.expr(node.value)
            key = self.expr(node.slice)

            def store_item(f: _Frame, v: Any) -> None:
                set_item(f.run, base(f), key(f), v, line)

            return store_item
        raise refuse("forbidden", "unsupported assignment target.", line)

    # expressions ----------------------------------------------------------------------------
    def expr(self, node: ast.expr) -> Expr:
        method = getattr(self, "e_" + type(node).__name__, None)
        if method is None:
            raise refuse("forbidden", f"unsupported expression {type(node).__name__}.", node.lineno)
        return method(node)

    def e_Constant(self, node: ast.Constant) -> Expr:
        value = node.value
        if type(value) is int and value.bit_length() > 4096:
            raise refuse("too_large", "an integer literal is too large.", node.lineno)
        return lambda f: value

    def e_Name(self, node: ast.Name) -> Expr:
        return self.name_load(node.id, node.lineno)

    def name_load(self, name: str, line: int) -> Expr:
        kind = self.globals.get(name)
        if name not in self.assigned:
            if kind == "self":
                return lambda f: f.run.self_view
            if kind is None:
                raise refuse("unknown_name", f"the name `{name}` is not defined.", line)
            value = _global_value(kind)
            return lambda f: value
        fallback = _MISSING if kind is None or kind == "self" else _global_value(kind)

        def load(f: _Frame) -> Any:
            try:
                return f.vars[name]
            except KeyError:
                if fallback is not _MISSING:
                    return fallback
                raise refuse(
                    "unknown_name", f"the variable `{name}` is used before it is assigned.", line
                ) from None

        return load

    def e_Attribute(self, node: ast.Attribute) -> Expr:
        line = node.lineno
        name = node.attr
        value = self.expr(node.value)
        root = node.value
        if (
            isinstance(root, ast.Name)
            and self.globals.get(root.id) == "self"
            and root.id not in self.assigned
            and name in _SELF_ATTRS
        ):
            return lambda f: getattr(f.run.self_view, name)
        if name in TAXI_FIELDS or name in PASSENGER_FIELDS:
            getter = operator.attrgetter(name)
            record = TaxiInfo if name in TAXI_FIELDS else PassengerInfo
            other = PassengerInfo if name in PASSENGER_FIELDS else record

            def field(f: _Frame) -> Any:
                obj = value(f)
                t = type(obj)
                if t is record or t is other:
                    return getter(obj)
                return get_attr(f.run, obj, name, line)

            return field
        return lambda f: get_attr(f.run, value(f), name, line)

    def e_Subscript(self, node: ast.Subscript) -> Expr:
        line = node.lineno
        value = self.expr(node.value)
        key = self.expr(node.slice)
        root = node.value
        if (
            isinstance(root, ast.Attribute)
            and isinstance(root.value, ast.Name)
            and self.globals.get(root.value.id) == "self"
            and root.value.id not in self.assigned
            and root.attr in ("y", "taxi", "passenger", "distMatrix")
        ):
            table = operator.attrgetter(root.attr)

            def self_subscript(f: _Frame) -> Any:
                obj = table(f.run.self_view)
                k = key(f)
                if type(k) is tuple:
                    for item in k:
                        if type(item) is tuple:
                            _flat_key(k, line)
                try:
                    return obj._data[k]
                except (KeyError, TypeError):
                    return get_item(f.run, obj, k, line)

            return self_subscript

        def subscript(f: _Frame) -> Any:
            obj = value(f)
            k = key(f)
            t = type(obj)
            if type(k) is tuple:
                _flat_key(k, line)
            if t is _Table or t is YTable or t is ZoneMatrix:
                try:
                    return obj._data[k]
                except (KeyError, TypeError):
                    pass
            elif t is MappingProxyType or t is dict:
                try:
                    return obj[k]
                except (KeyError, TypeError):
                    pass
            return get_item(f.run, obj, k, line)

        return subscript

    def e_Slice(self, node: ast.Slice) -> Expr:
        parts = tuple(
            self.expr(p) if p is not None else None for p in (node.lower, node.upper, node.step)
        )
        return lambda f: slice(*(p(f) if p is not None else None for p in parts))

    def e_Tuple(self, node: ast.Tuple) -> Expr:
        elts = tuple(self.expr(e) for e in node.elts)
        if len(elts) == 1:
            (a,) = elts
            return lambda f: (a(f),)
        if len(elts) == 2:
            a, b = elts
            return lambda f: (a(f), b(f))
        return lambda f: tuple([e(f) for e in elts])

    def e_List(self, node: ast.List) -> Expr:
        elts = tuple(self.expr(e) for e in node.elts)
        return lambda f: [e(f) for e in elts]  # bounded by the syntax-tree size

    def e_Set(self, node: ast.Set) -> Expr:
        elts = tuple(self.expr(e) for e in node.elts)
        line = node.lineno
        return lambda f: {_hashable(f.run, e(f), line) for e in elts}

    def e_Dict(self, node: ast.Dict) -> Expr:
        pairs = tuple(
            (self.expr(k), self.expr(v)) for k, v in zip(node.keys, node.values, strict=True)
        )  # type: ignore[arg-type]
        line = node.lineno
        return lambda f: {_hashable(f.run, k(f), line): v(f) for k, v in pairs}

    def e_BinOp(self, node: ast.BinOp) -> Expr:
        op = _BINOP_SYMBOL[type(node.op)]
        left = self.expr(node.left)
        right = self.expr(node.right)
        line = node.lineno
        fn = OPS[op]
        if op in ("+", "-"):

            def fast_add(f: _Frame) -> Any:
                a = left(f)
                b = right(f)
                ta = type(a)
                tb = type(b)
                if (ta is float and (tb is float or tb is int)) or (tb is float and ta is int):
                    return fn(a, b)
                direct = f.run.direct
                if (ta in direct or ta is float or ta is int) and (
                    tb in direct or tb is float or tb is int
                ):
                    return fn(a, b)
                return f.run.arith(op, a, b, line)

            return fast_add
        if op == "*":

            def fast_mul(f: _Frame) -> Any:
                a = left(f)
                b = right(f)
                ta = type(a)
                tb = type(b)
                if ta is float or ta is int:
                    if tb is float or (tb is int and ta is float) or tb in f.run.direct:
                        return fn(a, b)
                elif tb is float or tb is int:
                    if ta in f.run.direct:
                        return fn(a, b)
                elif ta in f.run.leaf and tb in f.run.leaf:
                    return fn(a, b)
                return f.run.arith(op, a, b, line)

            return fast_mul
        return lambda f: f.run.arith(op, left(f), right(f), line)

    def e_UnaryOp(self, node: ast.UnaryOp) -> Expr:
        operand = self.expr(node.operand)
        line = node.lineno
        if isinstance(node.op, ast.Not):
            return lambda f: not f.run.truth(operand(f), line, "not")

        neg = isinstance(node.op, ast.USub)

        def unary(f: _Frame) -> Any:
            v = operand(f)
            run = f.run
            if type(v) in _NUM_TYPES:
                return -v if neg else +v
            if not run.is_expr(v):
                raise refuse("type", f"cannot negate {_describe(v)}.", line)
            return run.solver_call(lambda: -v if neg else v, line)

        return unary

    def e_BoolOp(self, node: ast.BoolOp) -> Expr:
        values = tuple(self.expr(v) for v in node.values)
        is_and = isinstance(node.op, ast.And)
        word = "and" if is_and else "or"
        line = node.lineno

        def boolop(f: _Frame) -> Any:
            result: Any = None
            for v in values:
                result = v(f)
                t = f.run.truth(result, line, word)
                if t is not is_and:
                    return result
            return result

        return boolop

    def e_Compare(self, node: ast.Compare) -> Expr:
        left = self.expr(node.left)
        rest = tuple(
            (type(op), _CMP[type(op)], self.expr(c))
            for op, c in zip(node.ops, node.comparators, strict=True)
        )
        line = node.lineno

        def compare(f: _Frame) -> Any:
            run = f.run
            a = left(f)
            for op_type, fn, right in rest:
                b = right(f)
                if type(a) in _NUM_TYPES and type(b) in _NUM_TYPES:
                    if not fn(a, b):
                        return False
                    a = b
                    continue
                if run.is_expr(a) or run.is_expr(b):
                    raise refuse(
                        "nonlinear",
                        f"the comparison `{_CMP_SYMBOL[op_type]}` involves decision variables; "
                        "comparisons (and Python if/else) may use parameters only. Model a "
                        "penalty as y[v, p] * parameter, or gb.max_(expr, 0) for a positive part.",
                        line,
                    )
                if op_type in (ast.In, ast.NotIn):
                    if type(b) in (list, tuple, str):
                        run.charge(len(b), line)
                    elif type(b) in _CONTAINERS or isinstance(b, KeysView | ValuesView | ItemsView):
                        _flat_key(a, line)
                    else:
                        raise refuse("type", f"`in` needs a container, not {_describe(b)}.", line)
                elif type(a) in (list, tuple, str) and type(b) in (list, tuple, str):
                    run.charge(min(len(a), len(b)), line)
                if not fn(a, b):
                    return False
                a = b
            return True

        return compare

    def e_IfExp(self, node: ast.IfExp) -> Expr:
        test = self.expr(node.test)
        body = self.expr(node.body)
        orelse = self.expr(node.orelse)
        line = node.lineno
        return lambda f: body(f) if f.run.truth(test(f), line, "... if ... else ...") else orelse(f)

    def e_Call(self, node: ast.Call) -> Expr:
        line = node.lineno
        func = node.func
        if (
            isinstance(func, ast.Name)
            and func.id not in self.assigned
            and self.globals.get(func.id) == "builtin.print"
        ):
            return lambda f: None
        callee = self.expr(func)
        args = tuple(self.expr(a) for a in node.args)
        kwargs = tuple((kw.arg, self.expr(kw.value)) for kw in node.keywords)
        if isinstance(func, ast.Attribute) and func.attr == "append" and len(args) == 1:
            owner = self.expr(func.value)
            arg = args[0]

            def append(f: _Frame) -> Any:
                obj = owner(f)
                if type(obj) is not list:
                    return get_attr(f.run, obj, "append", line).call(f.run, [arg(f)], {}, line)
                run = f.run
                if len(obj) >= run.limits.max_container:
                    raise refuse(
                        "too_large", f"a list exceeds {run.limits.max_container} elements.", line
                    )
                run.work += 1
                if run.work >= run.next_check:
                    run.check(line)
                obj.append(arg(f))
                return None

            return append

        def call(f: _Frame) -> Any:
            fn = callee(f)
            if type(fn) is not _Builtin and type(fn) is not _Bound:
                raise refuse("type", f"{_describe(fn)} is not callable.", line)
            return fn.call(f.run, [a(f) for a in args], {k: v(f) for k, v in kwargs}, line)

        return call

    def e_JoinedStr(self, node: ast.JoinedStr) -> Expr:
        parts: list[Any] = []
        for part in node.values:
            if isinstance(part, ast.Constant):
                parts.append(str(part.value))
            else:
                assert isinstance(part, ast.FormattedValue)
                spec_node = part.format_spec
                spec = (
                    "".join(str(v.value) for v in spec_node.values)  # type: ignore[attr-defined]
                    if isinstance(spec_node, ast.JoinedStr)
                    else ""
                )
                parts.append((self.expr(part.value), spec))
        line = node.lineno

        def fstring(f: _Frame) -> str:
            out: list[str] = []
            for p in parts:
                if type(p) is str:
                    out.append(p)
                    continue
                fn, spec = p
                v = fn(f)
                if type(v) not in _NUM_TYPES and type(v) is not str:
                    raise refuse("type", "f-strings may format numbers and strings only.", line)
                out.append(format(v, spec))
            text = "".join(out)
            if len(text) > f.run.limits.max_str:
                raise refuse("too_large", "a string is too long.", line)
            return text

        return fstring

    # comprehensions -------------------------------------------------------------------------
    def _generators(self, gens: list[ast.comprehension], line: int) -> Callable[[_Frame], Any]:
        compiled = tuple(
            (
                self.expr(g.iter),
                self.target(g.target),
                g.target.id if isinstance(g.target, ast.Name) else None,
                tuple(self.expr(c) for c in g.ifs),
            )
            for g in gens
        )
        n = len(compiled)

        def walk(f: _Frame, i: int) -> Any:
            iterable, target, name, conds = compiled[i]
            run = f.run
            variables = f.vars
            for item in run.iterator(iterable(f), line):
                run.work += 1
                if run.work >= run.next_check:
                    run.check(line)
                if name is not None:
                    variables[name] = item
                else:
                    target(f, item)
                if conds:
                    keep = True
                    for c in conds:
                        value = c(f)
                        if not (value if type(value) is bool else run.truth(value, line, "if")):
                            keep = False
                            break
                    if not keep:
                        continue
                if i + 1 == n:
                    yield None
                else:
                    yield from walk(f, i + 1)

        return walk

    def e_GeneratorExp(self, node: ast.GeneratorExp) -> Expr:
        walk = self._generators(node.generators, node.lineno)
        elt = self.expr(node.elt)

        def genexp(f: _Frame) -> Any:
            inner = _Frame(dict(f.vars), f.run)
            return (elt(inner) for _ in walk(inner, 0))

        return genexp

    def e_ListComp(self, node: ast.ListComp) -> Expr:
        walk = self._generators(node.generators, node.lineno)
        elt = self.expr(node.elt)
        line = node.lineno

        def listcomp(f: _Frame) -> Any:
            inner = _Frame(dict(f.vars), f.run)
            cap = f.run.limits.max_container
            out = []
            for _ in walk(inner, 0):
                out.append(elt(inner))
                if len(out) > cap:
                    raise refuse("too_large", f"a list exceeds {cap} elements.", line)
            return out

        return listcomp

    def e_SetComp(self, node: ast.SetComp) -> Expr:
        walk = self._generators(node.generators, node.lineno)
        elt = self.expr(node.elt)
        line = node.lineno

        def setcomp(f: _Frame) -> Any:
            inner = _Frame(dict(f.vars), f.run)
            return {_hashable(f.run, elt(inner), line) for _ in walk(inner, 0)}

        return setcomp

    def e_DictComp(self, node: ast.DictComp) -> Expr:
        walk = self._generators(node.generators, node.lineno)
        key = self.expr(node.key)
        value = self.expr(node.value)
        line = node.lineno

        def dictcomp(f: _Frame) -> Any:
            inner = _Frame(dict(f.vars), f.run)
            out: dict[Any, Any] = {}
            for _ in walk(inner, 0):
                out[_hashable(f.run, key(inner), line)] = value(inner)
            return out

        return dictcomp


def _convert_any(exc: Exception, run: _Run, line: int | None) -> ObjectiveCodeError:
    if isinstance(exc, RecursionError | MemoryError):
        return refuse("too_large", "the objective is too large to build.", line)
    return _convert(exc, run, line)


def _convert(exc: Exception, run: _Run, line: int | None) -> ObjectiveCodeError:
    """Turn an unexpected Python exception raised by an operation into a verdict."""
    if isinstance(exc, run.algebra.nonlinear_errors()):
        return refuse("nonlinear", str(exc), line)
    if isinstance(exc, ModevolveError):
        return refuse("solver", str(exc), line)
    if isinstance(exc, OverflowError):
        return refuse("too_large", f"numeric overflow: {exc}.", line)
    if isinstance(exc, ZeroDivisionError):
        return refuse("type", "division by zero.", line)
    text = str(exc)[:200]
    return refuse("type", f"{type(exc).__name__}: {text}", line)


def components(variables: Mapping[str, Any]) -> list[tuple[str, float | None, Any]]:
    """Cost components named by the program: `costs`/`weights` lists, else `cost1`, `c2`, ..."""
    costs = variables.get("costs")
    weights = variables.get("weights")
    names = {id(v): k for k, v in variables.items() if _COST_NAME.match(k)}
    if type(costs) in (list, tuple):
        ws: list[Any] = list(weights) if type(weights) in (list, tuple) else []
        out = []
        for i, c in enumerate(costs):
            w = ws[i] if i < len(ws) and type(ws[i]) in _NUM_TYPES else None
            out.append((names.get(id(c), f"costs[{i}]"), w, c))
        return out
    return [(k, None, v) for k, v in variables.items() if _COST_NAME.match(k)]
