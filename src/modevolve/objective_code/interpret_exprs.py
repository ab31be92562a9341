"""Translation of checked expressions (and assignment targets) into closures over a `Frame`,
as the base of the interpreter's `Translator`."""

from __future__ import annotations

import ast
import operator
from collections.abc import Callable, ItemsView, Iterator, KeysView, ValuesView
from types import MappingProxyType
from typing import Any

from modevolve.objective_code.algebra import OPS
from modevolve.objective_code.allowlist import PASSENGER_FIELDS, TAXI_FIELDS
from modevolve.objective_code.check import CheckedProgram
from modevolve.objective_code.context import PassengerInfo, TaxiInfo, ZoneMatrix
from modevolve.objective_code.interpret_run import Expr, Frame, Target, hashable, unpack_values
from modevolve.objective_code.interpret_tables import (
    SELF_ATTR_SET,
    get_attr,
    get_item,
    global_value,
    set_item,
)
from modevolve.objective_code.interpret_values import (
    CONTAINERS,
    MISSING,
    NUM_TYPES,
    Bound,
    Builtin,
    Table,
    YTable,
    describe,
    flat_key,
    refuse,
)

BINOP_SYMBOL: dict[type, str] = {
    ast.Add: "+",
    ast.Sub: "-",
    ast.Mult: "*",
    ast.Div: "/",
    ast.FloorDiv: "//",
    ast.Mod: "%",
    ast.Pow: "**",
}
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


def bind_each(f: Frame, items: Iterator[Any], name: str | None, target: Target, line: int) -> Any:
    """Yield once per item of a loop, after counting it as work and binding it to the loop's
    target (`name` when that is a plain name)."""
    run = f.run
    variables = f.vars
    for item in items:
        run.work += 1
        if run.work >= run.next_check:
            run.check(line)
        if name is not None:
            variables[name] = item
        else:
            target(f, item)
        yield


class ExprTranslator:
    """Expressions and assignment targets; `Translator` adds the statements."""

    def __init__(self, checked: CheckedProgram) -> None:
        self.globals = checked.globals
        self.assigned = checked.assigned

    def target(self, node: ast.expr) -> Target:
        line = getattr(node, "lineno", None)
        if isinstance(node, ast.Name):
            name = node.id

            def store(f: Frame, v: Any) -> None:
                f.vars[name] = v

            return store
        if isinstance(node, ast.Tuple | ast.List):
            parts = tuple(self.target(e) for e in node.elts)
            n = len(parts)

            def unpack(f: Frame, v: Any) -> None:
                for part, item in zip(parts, unpack_values(f.run, v, n, line), strict=True):
                    part(f, item)

            return unpack
        if isinstance(node, ast.Subscript):
            base = self.expr(node.value)
            key = self.expr(node.slice)

            def store_item(f: Frame, v: Any) -> None:
                set_item(f.run, base(f), key(f), v, line)

            return store_item
        raise refuse("forbidden", "unsupported assignment target.", line)

    # expressions ----------------------------------------------------------------------------
    def expr(self, node: ast.expr) -> Expr:
        method: Callable[[ast.expr], Expr] | None = getattr(self, "e_" + type(node).__name__, None)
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
            value = global_value(kind)
            return lambda f: value
        fallback = MISSING if kind is None or kind == "self" else global_value(kind)

        def load(f: Frame) -> Any:
            try:
                return f.vars[name]
            except KeyError:
                if fallback is not MISSING:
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
            and name in SELF_ATTR_SET
        ):
            return lambda f: getattr(f.run.self_view, name)
        if name in TAXI_FIELDS or name in PASSENGER_FIELDS:
            getter = operator.attrgetter(name)
            record = TaxiInfo if name in TAXI_FIELDS else PassengerInfo
            other = PassengerInfo if name in PASSENGER_FIELDS else record

            def field(f: Frame) -> Any:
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

            def self_subscript(f: Frame) -> Any:
                obj = table(f.run.self_view)
                k = key(f)
                if type(k) is tuple:
                    for item in k:
                        if type(item) is tuple:
                            flat_key(k, line)
                try:
                    return obj._data[k]
                except (KeyError, TypeError):
                    return get_item(f.run, obj, k, line)

            return self_subscript

        def subscript(f: Frame) -> Any:
            obj = value(f)
            k = key(f)
            t = type(obj)
            if type(k) is tuple:
                flat_key(k, line)
            if t is Table or t is YTable or t is ZoneMatrix:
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
        return lambda f: {hashable(f.run, e(f), line) for e in elts}

    def e_Dict(self, node: ast.Dict) -> Expr:
        if None in node.keys:  # the checker refuses these first
            raise refuse(
                "forbidden", "`**` unpacking in dict literals is not allowed.", node.lineno
            )
        pairs = tuple(
            (self.expr(k), self.expr(v))
            for k, v in zip(node.keys, node.values, strict=True)
            if k is not None
        )
        line = node.lineno
        return lambda f: {hashable(f.run, k(f), line): v(f) for k, v in pairs}

    def e_BinOp(self, node: ast.BinOp) -> Expr:
        op = BINOP_SYMBOL[type(node.op)]
        left = self.expr(node.left)
        right = self.expr(node.right)
        line = node.lineno
        fn = OPS[op]
        if op in ("+", "-"):

            def fast_add(f: Frame) -> Any:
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

            def fast_mul(f: Frame) -> Any:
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

        def unary(f: Frame) -> Any:
            v = operand(f)
            run = f.run
            if type(v) in NUM_TYPES:
                return -v if neg else +v
            if not run.is_expr(v):
                raise refuse("type", f"cannot negate {describe(v)}.", line)
            return run.solver_call(lambda: -v if neg else v, line)

        return unary

    def e_BoolOp(self, node: ast.BoolOp) -> Expr:
        values = tuple(self.expr(v) for v in node.values)
        is_and = isinstance(node.op, ast.And)
        word = "and" if is_and else "or"
        line = node.lineno

        def boolop(f: Frame) -> Any:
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

        def compare(f: Frame) -> Any:
            run = f.run
            a = left(f)
            for op_type, fn, right in rest:
                b = right(f)
                if type(a) in NUM_TYPES and type(b) in NUM_TYPES:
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
                    elif type(b) in CONTAINERS or isinstance(b, KeysView | ValuesView | ItemsView):
                        flat_key(a, line)
                    else:
                        raise refuse("type", f"`in` needs a container, not {describe(b)}.", line)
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
        if any(kw.arg is None for kw in node.keywords):  # the checker refuses these first
            raise refuse("forbidden", "`**kwargs` arguments are not allowed.", node.lineno)
        kwargs = tuple((kw.arg, self.expr(kw.value)) for kw in node.keywords if kw.arg is not None)
        if isinstance(func, ast.Attribute) and func.attr == "append" and len(args) == 1:
            owner = self.expr(func.value)
            arg = args[0]

            def append(f: Frame) -> Any:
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

        def call(f: Frame) -> Any:
            fn = callee(f)
            if type(fn) is not Builtin and type(fn) is not Bound:
                raise refuse("type", f"{describe(fn)} is not callable.", line)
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

        def fstring(f: Frame) -> str:
            out: list[str] = []
            for p in parts:
                if type(p) is str:
                    out.append(p)
                    continue
                fn, spec = p
                v = fn(f)
                if type(v) not in NUM_TYPES and type(v) is not str:
                    raise refuse("type", "f-strings may format numbers and strings only.", line)
                out.append(format(v, spec))
            text = "".join(out)
            if len(text) > f.run.limits.max_str:
                raise refuse("too_large", "a string is too long.", line)
            return text

        return fstring

    # comprehensions -------------------------------------------------------------------------
    def _generators(
        self, gens: list[ast.comprehension], line: int
    ) -> Callable[[Frame, int], Iterator[None]]:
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

        def walk(f: Frame, i: int) -> Iterator[None]:
            iterable, target, name, conds = compiled[i]
            run = f.run
            for _ in bind_each(f, run.iterator(iterable(f), line), name, target, line):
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

    def _scope(
        self, node: ast.GeneratorExp | ast.ListComp | ast.SetComp | ast.DictComp
    ) -> Callable[[Frame], tuple[Frame, Iterator[None]]]:
        """A comprehension's loops: for a frame, the comprehension's own frame (a copy of the
        variables) and its iterations (one per element, with the loop variables bound)."""
        walk = self._generators(node.generators, node.lineno)

        def scope(f: Frame) -> tuple[Frame, Iterator[None]]:
            inner = Frame(dict(f.vars), f.run)
            return inner, walk(inner, 0)

        return scope

    def _element_scope(
        self, node: ast.GeneratorExp | ast.ListComp | ast.SetComp
    ) -> tuple[Callable[[Frame], tuple[Frame, Iterator[None]]], Expr, int]:
        """A one-element comprehension's `_scope`, its compiled element and its line."""
        return self._scope(node), self.expr(node.elt), node.lineno

    def e_GeneratorExp(self, node: ast.GeneratorExp) -> Expr:
        scope, elt, _ = self._element_scope(node)

        def genexp(f: Frame) -> Any:
            inner, loops = scope(f)
            return (elt(inner) for _ in loops)

        return genexp

    def e_ListComp(self, node: ast.ListComp) -> Expr:
        scope, elt, line = self._element_scope(node)

        def listcomp(f: Frame) -> Any:
            inner, loops = scope(f)
            cap = f.run.limits.max_container
            out = []
            for _ in loops:
                out.append(elt(inner))
                if len(out) > cap:
                    raise refuse("too_large", f"a list exceeds {cap} elements.", line)
            return out

        return listcomp

    def e_SetComp(self, node: ast.SetComp) -> Expr:
        scope, elt, line = self._element_scope(node)

        def setcomp(f: Frame) -> Any:
            inner, loops = scope(f)
            return {hashable(f.run, elt(inner), line) for _ in loops}

        return setcomp

    def e_DictComp(self, node: ast.DictComp) -> Expr:
        scope = self._scope(node)
        key = self.expr(node.key)
        value = self.expr(node.value)
        line = node.lineno

        def dictcomp(f: Frame) -> Any:
            inner, loops = scope(f)
            out: dict[Any, Any] = {}
            for _ in loops:
                out[hashable(f.run, key(inner), line)] = value(inner)
            return out

        return dictcomp
