"""Implementations of the builtins, gurobipy and math functions and the methods a program may
call: `fn(run, args, kwargs, line)` (methods also get their object)."""

from __future__ import annotations

import math
from collections.abc import Callable, ItemsView, KeysView, Mapping, ValuesView
from types import GeneratorType
from typing import Any

from modevolve.objective_code.allowlist import MATH_FUNCS, objective_sense
from modevolve.objective_code.interpret_run import Run, hashable, unpack_values
from modevolve.objective_code.interpret_values import (
    CONTAINERS,
    NUM_TYPES,
    SEQ_TYPES,
    ModelProxy,
    Table,
    YTable,
    describe,
    refuse,
)


def _nargs(name: str, args: list[Any], lo: int, hi: int, line: int) -> None:
    if not lo <= len(args) <= hi:
        want = str(lo) if lo == hi else f"{lo} to {hi}"
        raise refuse("type", f"{name}() takes {want} arguments, got {len(args)}.", line)


def _b_sum(run: Run, args: list[Any], kw: dict[str, Any], line: int) -> Any:
    _nargs("sum", args, 1, 2, line)
    items = run.items(args[0], line)
    start = args[1] if len(args) == 2 else kw.get("start", 0)
    if run.is_expr(start) or any(run.is_expr(x) for x in items):
        total = run.quicksum(items, line)
        return (
            total if type(start) in NUM_TYPES and start == 0 else run.arith("+", start, total, line)
        )
    if all(type(x) in NUM_TYPES for x in items) and type(start) in NUM_TYPES:
        return run.int_cap(sum(items, start), line)
    total = start
    for x in items:
        total = run.arith("+", total, x, line)
    return total


def _b_minmax(name: str, pick: Callable[..., Any], gurobi: str) -> Callable[..., Any]:
    def fn(run: Run, args: list[Any], kw: dict[str, Any], line: int) -> Any:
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


def _b_abs(run: Run, args: list[Any], kw: dict[str, Any], line: int) -> Any:
    _nargs("abs", args, 1, 1, line)
    x = run.param(
        args[0],
        line,
        "Python's abs()",
        "write gb.abs_(expr) for an expression with variables; abs() is for parameters only.",
    )
    return abs(x)


def _b_len(run: Run, args: list[Any], kw: dict[str, Any], line: int) -> Any:
    _nargs("len", args, 1, 1, line)
    obj = args[0]
    if (
        type(obj) in CONTAINERS
        or type(obj) in SEQ_TYPES
        or isinstance(obj, KeysView | ValuesView | ItemsView)
    ):
        try:
            return len(obj)
        except OverflowError:
            raise refuse("too_large", "the range is too long.", line) from None
    raise refuse("type", f"len() of {describe(obj)} is not defined.", line)


def _b_range(run: Run, args: list[Any], kw: dict[str, Any], line: int) -> Any:
    _nargs("range", args, 1, 3, line)
    for a in args:
        if type(a) not in (int, bool):
            raise refuse(
                "type", f"range() needs integers, got {describe(a)}; wrap it with int(...).", line
            )
    return range(*args)


def _b_zip(run: Run, args: list[Any], kw: dict[str, Any], line: int) -> Any:
    iters = [run.iterator(a, line) for a in args]
    return zip(*iters, strict=bool(kw.get("strict", False)))


def _b_enumerate(run: Run, args: list[Any], kw: dict[str, Any], line: int) -> Any:
    _nargs("enumerate", args, 1, 2, line)
    start = args[1] if len(args) == 2 else kw.get("start", 0)
    if type(start) not in (int, bool):
        raise refuse("type", "enumerate(start=...) needs an integer.", line)
    return enumerate(run.iterator(args[0], line), start)


def _b_reversed(run: Run, args: list[Any], kw: dict[str, Any], line: int) -> Any:
    _nargs("reversed", args, 1, 1, line)
    obj = args[0]
    if type(obj) not in (list, tuple, range, str):
        obj = run.items(obj, line)
    return reversed(obj)


def _b_convert(name: str, conv: Callable[[Any], Any]) -> Callable[..., Any]:
    def fn(run: Run, args: list[Any], kw: dict[str, Any], line: int) -> Any:
        _nargs(name, args, 0, 1, line)
        if not args:
            return conv(0)
        x = run.param(
            args[0],
            line,
            f"{name}()",
            f"{name}() needs a parameter; Gurobi expressions cannot be converted to numbers.",
        )
        if type(x) not in NUM_TYPES and type(x) is not str:
            raise refuse("type", f"{name}() of {describe(x)} is not allowed.", line)
        try:
            return run.int_cap(conv(x), line)
        except (ValueError, OverflowError) as exc:
            raise refuse("type", f"{name}({x!r:.30}) failed: {exc}.", line) from None

    return fn


def _b_round(run: Run, args: list[Any], kw: dict[str, Any], line: int) -> Any:
    _nargs("round", args, 1, 2, line)
    x = run.param(args[0], line, "round()", "round() needs a parameter.")
    nd = args[1] if len(args) == 2 else kw.get("ndigits")
    if nd is not None and (type(nd) not in (int, bool) or abs(nd) > 30):
        raise refuse("type", "round(x, ndigits) needs an integer ndigits between -30 and 30.", line)
    if type(x) not in NUM_TYPES:
        raise refuse("type", f"round() of {describe(x)} is not allowed.", line)
    try:
        return run.int_cap(round(x) if nd is None else round(x, nd), line)
    except (ValueError, OverflowError) as exc:
        raise refuse("type", f"round({x!r:.30}) failed: {exc}.", line) from None


def _b_sorted(run: Run, args: list[Any], kw: dict[str, Any], line: int) -> Any:
    _nargs("sorted", args, 1, 1, line)
    items = run.items(args[0], line)
    for x in items:
        run.param(x, line, "sorted()", "only parameters can be sorted.")
    run.charge(len(items), line)
    return sorted(items, reverse=bool(kw.get("reverse", False)))


def _b_collect(name: str, conv: Callable[[list[Any]], Any]) -> Callable[..., Any]:
    def fn(run: Run, args: list[Any], kw: dict[str, Any], line: int) -> Any:
        _nargs(name, args, 0, 1, line)
        return conv(run.items(args[0], line)) if args else conv([])

    return fn


def _b_set(run: Run, args: list[Any], kw: dict[str, Any], line: int) -> Any:
    _nargs("set", args, 0, 1, line)
    return {hashable(run, x, line) for x in run.items(args[0], line)} if args else set()


def _b_dict(run: Run, args: list[Any], kw: dict[str, Any], line: int) -> Any:
    _nargs("dict", args, 0, 1, line)
    if not args:
        return {}
    obj = args[0]
    if isinstance(obj, Mapping):
        obj = list(obj.items()) if len(obj) <= run.limits.max_container else obj
    pairs = run.items(obj, line)
    out: dict[Any, Any] = {}
    for pair in pairs:
        k, v = unpack_values(run, pair, 2, line)
        out[hashable(run, k, line)] = v
    return out


def _b_anyall(name: str, short: bool) -> Callable[..., Any]:
    def fn(run: Run, args: list[Any], kw: dict[str, Any], line: int) -> Any:
        _nargs(name, args, 1, 1, line)
        for x in run.iterator(args[0], line):
            run.charge(1, line)
            if run.truth(x, line, f"{name}()") is short:
                return short
        return not short

    return fn


def _b_pow(run: Run, args: list[Any], kw: dict[str, Any], line: int) -> Any:
    _nargs("pow", args, 2, 2, line)
    return run.arith("**", args[0], args[1], line)


def _b_bool(run: Run, args: list[Any], kw: dict[str, Any], line: int) -> Any:
    _nargs("bool", args, 0, 1, line)
    return run.truth(args[0], line, "bool()") if args else False


def _b_print(run: Run, args: list[Any], kw: dict[str, Any], line: int) -> Any:
    return None


# gurobipy ---------------------------------------------------------------------------------------


def _g_quicksum(run: Run, args: list[Any], kw: dict[str, Any], line: int) -> Any:
    _nargs("gb.quicksum", args, 1, 1, line)
    return run.quicksum(run.items(args[0], line), line)


def _flatten(run: Run, args: list[Any], line: int) -> list[Any]:
    out: list[Any] = []
    for a in args:
        if type(a) in (list, tuple) or type(a) is GeneratorType:
            out.extend(run.items(a, line))
        else:
            out.append(a)
    return out


def _g_maxmin(name: str, numeric: Callable[..., Any], method: str) -> Callable[..., Any]:
    def fn(run: Run, args: list[Any], kw: dict[str, Any], line: int) -> Any:
        items = _flatten(run, args, line)
        constant = kw.get("constant")
        if constant is not None:
            run.param(constant, line, f"the constant of {name}", "it must be a number.")
        if not items and constant is None:
            raise refuse("type", f"{name}() needs arguments.", line)
        if not any(run.is_expr(x) for x in items):
            vals = [*items, *(() if constant is None else (constant,))]
            if not all(type(v) in NUM_TYPES for v in vals):
                raise refuse("type", f"{name}() takes numbers or expressions.", line)
            if run.algebra.name != "numeric":
                run.notes.append(f"line {line}: {name} of parameters only; use {name[3:-1]}()")
            return numeric(vals)
        impl = getattr(run.algebra, method)
        return run.solver_call(lambda: impl(items, constant), line)

    return fn


def _g_abs(run: Run, args: list[Any], kw: dict[str, Any], line: int) -> Any:
    _nargs("gb.abs_", args, 1, 1, line)
    x = args[0]
    if not run.is_expr(x):
        if type(x) not in NUM_TYPES:
            raise refuse("type", f"gb.abs_() of {describe(x)} is not allowed.", line)
        return abs(x)
    return run.solver_call(lambda: run.algebra.abs_(x), line)


def _g_linexpr(run: Run, args: list[Any], kw: dict[str, Any], line: int) -> Any:
    _nargs("gb.LinExpr", args, 0, 1, line)
    zero = run.algebra.zero()
    if not args:
        return zero
    if type(args[0]) not in NUM_TYPES:
        raise refuse(
            "type",
            "build expressions with arithmetic (gb.LinExpr() then +=), not LinExpr(coeffs, vars).",
            line,
        )
    return run.arith("+", zero, args[0], line)


# math -------------------------------------------------------------------------------------------


def _math(name: str) -> Callable[..., Any]:
    impl = {n: vars(math)[n] for n in MATH_FUNCS}[name]

    def fn(run: Run, args: list[Any], kw: dict[str, Any], line: int) -> Any:
        for a in args:
            run.param(
                a,
                line,
                f"math.{name}()",
                "math functions work on parameters only; Gurobi objectives are linear or "
                "quadratic in the variables.",
            )
            if type(a) not in NUM_TYPES:
                raise refuse("type", f"math.{name}() of {describe(a)} is not allowed.", line)
        try:
            return run.int_cap(impl(*args), line)
        except OverflowError:
            raise refuse("too_large", f"math.{name}{tuple(args)!r:.40} overflows.", line) from None
        except (ValueError, TypeError) as exc:
            raise refuse("type", f"math.{name}{tuple(args)!r:.40} failed: {exc}.", line) from None

    return fn


# methods ----------------------------------------------------------------------------------------


def _m_view(kind: str) -> Callable[..., Any]:
    def fn(run: Run, obj: Any, args: list[Any], kw: dict[str, Any], line: int) -> Any:
        _nargs(f".{kind}", args, 0, 0, line)
        return getattr(obj, kind)()

    return fn


def _m_get(run: Run, obj: Any, args: list[Any], kw: dict[str, Any], line: int) -> Any:
    _nargs(".get", args, 1, 2, line)
    key = hashable(run, args[0], line)
    default = args[1] if len(args) == 2 else None
    if isinstance(obj, Table | YTable):
        return (
            obj._records.get(key, default) if isinstance(obj, Table) else obj._y.get(key, default)
        )
    return obj.get(key, default)


def _m_append(run: Run, obj: list[Any], args: list[Any], kw: dict[str, Any], line: int) -> Any:
    _nargs(".append", args, 1, 1, line)
    if len(obj) >= run.limits.max_container:
        raise refuse("too_large", f"a list exceeds {run.limits.max_container} elements.", line)
    run.charge(1, line)
    obj.append(args[0])


def _m_extend(run: Run, obj: list[Any], args: list[Any], kw: dict[str, Any], line: int) -> Any:
    _nargs(".extend", args, 1, 1, line)
    items = args[0] if args[0] is not obj else list(obj)
    items = run.items(items, line)
    if len(obj) + len(items) > run.limits.max_container:
        raise refuse("too_large", f"a list exceeds {run.limits.max_container} elements.", line)
    obj.extend(items)


def _m_ysum(run: Run, obj: YTable, args: list[Any], kw: dict[str, Any], line: int) -> Any:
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
    run: Run, obj: ModelProxy, args: list[Any], kw: dict[str, Any], line: int
) -> Any:
    _nargs("self.model.setObjective", args, 0, 2, line)
    if "expr" in kw:
        args = [kw["expr"], *args]
    if not args:
        raise refuse("type", "setObjective(objective, gb.GRB.MINIMIZE) needs the objective.", line)
    expr = args[0]
    sense = objective_sense(args, kw, line, run.notes)
    if sense is None:
        raise refuse("type", "the second argument of setObjective must be gb.GRB.MINIMIZE.", line)
    if not run.is_expr(expr) and type(expr) not in NUM_TYPES:
        hint = ""
        if type(expr) in (list, tuple):
            hint = " Combine the list first: sum(w * c for w, c in zip(weights, costs))."
        raise refuse(
            "type",
            f"setObjective got {describe(expr)}; it needs a number or an expression.{hint}",
            line,
        )
    obj.calls.append((expr, sense, line))


def _m_update(run: Run, obj: ModelProxy, args: list[Any], kw: dict[str, Any], line: int) -> Any:
    return None


# tables by name (interpret_tables wraps them and checks the names against the allow-list) ------

BUILTIN_IMPL: dict[str, Callable[..., Any]] = {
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
#: `gb.<name>` functions.
GUROBI_FUNCTIONS: dict[str, Callable[..., Any]] = {
    "quicksum": _g_quicksum,
    "max_": _g_maxmin("gb.max_", max, "max_"),
    "min_": _g_maxmin("gb.min_", min, "min_"),
    "abs_": _g_abs,
    "LinExpr": _g_linexpr,
    "QuadExpr": _g_linexpr,
}
MATH_IMPL: dict[str, Callable[..., Any]] = {n: _math(n) for n in MATH_FUNCS}
MODEL_IMPL: dict[str, Callable[..., Any]] = {
    "setObjective": _m_set_objective,
    "update": _m_update,
}
#: Methods of every mapping (dicts, tables, self.distMatrix, self.y).
MAPPING_METHODS: dict[str, Callable[..., Any]] = {
    "keys": _m_view("keys"),
    "values": _m_view("values"),
    "items": _m_view("items"),
    "get": _m_get,
}
#: Methods of other objects: `self.y.sum`, and `.append`/`.extend` of local lists.
OTHER_METHODS: dict[str, Callable[..., Any]] = {
    "sum": _m_ysum,
    "append": _m_append,
    "extend": _m_extend,
}
