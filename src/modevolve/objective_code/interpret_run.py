"""One build of the objective interpreter: limits, work counting, truth, iteration and
arithmetic with size checks, the conversion of stray exceptions into verdicts, and what needs
the build besides: a function's `Frame`, keys (`hashable`) and unpacking (`unpack_values`)."""

from __future__ import annotations

import time
from collections.abc import Callable, ItemsView, KeysView, ValuesView
from types import GeneratorType, MappingProxyType
from typing import Any

from modevolve.errors import ModevolveError
from modevolve.objective_code.algebra import OPS, Algebra
from modevolve.objective_code.allowlist import Limits
from modevolve.objective_code.context import ObjectiveContext, ZoneMatrix
from modevolve.objective_code.interpret_values import (
    CONTAINERS,
    MISSING,
    NUM_TYPES,
    SEQ_TYPES,
    ModelProxy,
    SelfView,
    Table,
    YTable,
    describe,
    flat_key,
    refuse,
)
from modevolve.objective_code.verdict import ObjectiveCodeError

Expr = Callable[["Frame"], Any]
Stmt = Callable[["Frame"], Any]
Target = Callable[["Frame", Any], None]

_DICT_VIEWS: tuple[type[Any], ...] = (type({}.keys()), type({}.values()), type({}.items()))
_ITERABLE_TYPES = frozenset(
    {list, tuple, dict, set, frozenset, range, str, zip, enumerate, reversed, GeneratorType}
    | set(_DICT_VIEWS)
    | {type(reversed([])), type(reversed(range(0))), type(iter([]))}
)
_BASE = {op: op.rstrip("=") for op in OPS}


class Run:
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
        self.model = ModelProxy()
        self.self_view = SelfView(context, self.model)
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
            obj, Table | YTable | ZoneMatrix | MappingProxyType | KeysView | ValuesView | ItemsView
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
            f"cannot loop over {describe(obj)}; loop over self.taxi.keys(), "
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
        if ta in NUM_TYPES and tb in NUM_TYPES:
            return self.num_op(op, a, b, line)
        if ta in SEQ_TYPES or tb in SEQ_TYPES:
            return self.seq_op(op, a, b, line)
        if ta in CONTAINERS or tb in CONTAINERS:
            raise refuse(
                "type",
                f"unsupported operation {describe(a)} {op.rstrip('=')} {describe(b)}.",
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
            seq, n = (a, b) if ta in SEQ_TYPES else (b, a)
            if type(n) not in (int, bool):
                raise refuse("type", f"cannot multiply {describe(seq)} by {describe(n)}.", line)
            cap = self.limits.max_str if type(seq) is str else self.limits.max_container
            size = len(seq) * max(int(n), 0)
            if size > cap:
                raise refuse(
                    "too_large",
                    f"`{describe(seq)} * {n!r:.20}` would have {size} elements (limit {cap}).",
                    line,
                )
            self.charge(size, line)
            return OPS[op](a, b)
        if base == "+":
            if ta is not type(b):
                raise refuse("type", f"cannot add {describe(a)} and {describe(b)}.", line)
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
        raise refuse("type", f"unsupported operation {describe(a)} {base} {describe(b)}.", line)

    def expr_op(self, op: str, a: Any, b: Any, line: int | None) -> Any:
        base = _BASE[op]
        alg = self.algebra
        if base in ("+", "-") or (base == "*" and (type(a) in NUM_TYPES or type(b) in NUM_TYPES)):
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


def convert_any_error(exc: Exception, run: Run, line: int | None) -> ObjectiveCodeError:
    if isinstance(exc, RecursionError | MemoryError):
        return refuse("too_large", "the objective is too large to build.", line)
    return convert_error(exc, run, line)


def convert_error(exc: Exception, run: Run, line: int | None) -> ObjectiveCodeError:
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


class Frame:
    """The variables of one running function (or comprehension), its build, its return value."""

    __slots__ = ("ret", "run", "vars")

    def __init__(self, variables: dict[str, Any], run: Run) -> None:
        self.vars = variables
        self.run = run
        self.ret: Any = MISSING


_HASHABLE = frozenset({int, float, str, bool, type(None)})


def hashable(run: Run, key: Any, line: int | None) -> Any:
    if type(key) in _HASHABLE:
        return key
    flat_key(key, line)
    if run.is_expr(key):
        raise refuse(
            "type", "an expression with decision variables cannot be used as an index.", line
        )
    try:
        hash(key)
    except TypeError:
        raise refuse("type", f"{describe(key)} cannot be used as a key.", line) from None
    return key


def unpack_values(run: Run, value: Any, n: int, line: int | None) -> list[Any]:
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
            f"cannot unpack {describe(value)} into {n} names"
            + (f" (it has {len(items)}{'+' if len(items) > n else ''} items)." if items else "."),
            line,
        )
    return items
