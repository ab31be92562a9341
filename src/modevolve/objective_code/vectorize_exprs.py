"""Expressions of the vectorising compiler: each syntax node of an expression (names,
attributes, subscripts, arithmetic, conditions, comparisons, literals, comprehensions, calls)
evaluated to a symbolic value, and the binding of values to assignment targets."""

from __future__ import annotations

import ast
from typing import Any
from weakref import WeakKeyDictionary

from modevolve.objective_code.allowlist import (
    GRB_VALUES,
    MATH_CONST_VALUES,
    MODEL_METHODS,
    resolve_kind,
)
from modevolve.objective_code.vectorize_calls import Calls
from modevolve.objective_code.vectorize_conds import and_mask, not_mask, truth, where_value
from modevolve.objective_code.vectorize_context import VectorizeContext
from modevolve.objective_code.vectorize_dicts import Dicts, Item
from modevolve.objective_code.vectorize_objects import (
    ARITH,
    DIST,
    FORMS,
    GB,
    GB_FUNCS,
    GRB,
    MATH,
    MODEL,
    NP_CMP,
    NUMS,
    PY_CMP,
    SELF,
    YTAB,
    Acc,
    Chunk,
    Fn,
    Gen,
    LocalDict,
    Method,
    Poison,
    Rec,
    Table,
    refuse,
)
from modevolve.objective_code.vectorize_ops import Ops, relabel
from modevolve.objective_code.vectorize_values import Arr, binop, where

_NAMESPACES = {"self": SELF, "gurobi": GB, "GRB": GRB, "math": MATH}

#: Branches of nested generators: (names bound, mask, new dimensions).
Branch = tuple[dict[str, Any], Any, tuple[int, ...]]


#: The names a generator expression reads that its own loops do not bind, by node (a program is
#: vectorised at every decision step: walking its generators each time was a fifth of the time).
_FREE_NAMES: WeakKeyDictionary[ast.GeneratorExp, frozenset[str]] = WeakKeyDictionary()


def free_names(node: ast.GeneratorExp) -> frozenset[str]:
    """The names `node` reads that its own `for` targets do not bind."""
    names = _FREE_NAMES.get(node)
    if names is None:
        bound = {
            n.id for g in node.generators for n in ast.walk(g.target) if isinstance(n, ast.Name)
        }
        names = frozenset(
            n.id
            for n in ast.walk(node)
            if isinstance(n, ast.Name) and isinstance(n.ctx, ast.Load) and n.id not in bound
        )
        _FREE_NAMES[node] = names
    return names


def _member(space: str, name: str) -> Any:
    if space == "math" and name in MATH_CONST_VALUES:
        return MATH_CONST_VALUES[name]
    return Fn(f"{space}.{name}")


class Exprs:
    """Expression evaluation over `ctx`, with the value operations, containers and calls."""

    def __init__(self, ctx: VectorizeContext, ops: Ops, dicts: Dicts, calls: Calls) -> None:
        self.ctx = ctx
        self.frame = ctx.frame
        self.space = ctx.space
        self.globals = ctx.checked.globals
        self.assigned = ctx.checked.assigned
        self.ops = ops
        self.dicts = dicts
        self.calls = calls

    def expr(self, node: ast.expr) -> Any:
        fn = getattr(self, "e_" + type(node).__name__, None)
        if fn is None:
            raise refuse(f"expression {type(node).__name__}", node)
        return fn(node)

    # names and attributes -------------------------------------------------------------------
    def e_Constant(self, node: ast.Constant) -> Any:
        if type(node.value) not in (int, float, bool, str, type(None)):
            raise refuse("constant", node)
        return node.value

    def e_Name(self, node: ast.Name) -> Any:
        return self.load(node.id, node)

    def load(self, name: str, node: ast.AST) -> Any:
        env = self.frame.env
        if name in env:
            v = env[name]
            if type(v) is Acc:
                raise refuse(f"`{name}` is read inside the loop that accumulates it", node)
            if type(v) is Poison:
                raise refuse(v.reason, node)
            return v
        kind = self.globals.get(name)
        if kind is None or (kind == "self" and name in self.assigned):
            raise refuse(f"`{name}` is not defined", node)
        return resolve_kind(kind, _NAMESPACES, _member)

    def e_Attribute(self, node: ast.Attribute) -> Any:
        obj = self.expr(node.value)
        name = node.attr
        t = type(obj)
        if obj is SELF:
            if name == "taxi" or name == "passenger":
                return Table(name)
            if name == "distMatrix":
                return DIST
            if name == "y":
                return YTAB
            if name == "M":
                return self.ctx.arrays.M
            if name == "model":
                return MODEL
        elif t is Rec:
            return self.ops.field(obj, name, node)
        elif obj is GB:
            if name in GB_FUNCS:
                return Fn(f"gurobi.{name}")
            if name == "GRB":
                return GRB
        elif obj is GRB and name in GRB_VALUES:
            return GRB_VALUES[name]
        elif obj is MATH:
            if name in MATH_CONST_VALUES:
                return MATH_CONST_VALUES[name]
            return Fn(f"math.{name}")
        elif (
            (obj is MODEL and name in MODEL_METHODS)
            or (
                (t in (Table, LocalDict) or obj is DIST)
                and name in ("keys", "values", "items", "get")
            )
            or (obj is YTAB and name in ("sum", "keys", "values", "items", "get"))
            or (t is list and name in ("append", "extend"))
        ):
            return Method(name, obj)
        raise refuse(f"attribute .{name}", node)

    def e_Subscript(self, node: ast.Subscript) -> Any:
        obj = self.expr(node.value)
        if isinstance(node.slice, ast.Slice):
            if type(obj) in (list, tuple) and not any(type(v) is Chunk for v in obj):
                bounds = (node.slice.lower, node.slice.upper, node.slice.step)
                parts = [self.expr(p) if p is not None else None for p in bounds]
                if all(p is None or type(p) in (int, bool) for p in parts):
                    return obj[slice(*parts)]
            raise refuse("slicing", node)
        return self.dicts.get_item(obj, self.expr(node.slice), node)

    # arithmetic -----------------------------------------------------------------------------
    def e_BinOp(self, node: ast.BinOp) -> Any:
        return self.ops.arith(
            ARITH[type(node.op)], self.expr(node.left), self.expr(node.right), node
        )

    def e_UnaryOp(self, node: ast.UnaryOp) -> Any:
        v = self.expr(node.operand)
        if isinstance(node.op, ast.Not):
            t = truth(v, node)
            return (not t) if type(t) is bool else not_mask(t)
        if isinstance(node.op, ast.UAdd):
            if type(v) in NUMS or type(v) in FORMS or type(v) is Arr:
                return +v if type(v) in NUMS else v
            raise refuse("unary +", node)
        if type(v) not in NUMS and type(v) not in FORMS and type(v) is not Arr:
            raise refuse("negating a non-number", node)
        return self.ops.neg(v)

    # conditions -----------------------------------------------------------------------------
    def e_BoolOp(self, node: ast.BoolOp) -> Any:
        is_and = isinstance(node.op, ast.And)
        return self.boolop(node.values, is_and, node)

    def boolop(self, values: list[ast.expr], is_and: bool, node: ast.AST) -> Any:
        first = self.expr(values[0])
        if len(values) == 1:
            return first
        t = truth(first, node)
        if type(t) is bool:
            if t is not is_and:
                return first
            return self.boolop(values[1:], is_and, node)
        frame = self.frame
        saved = frame.mask
        frame.mask = and_mask(saved, t if is_and else not_mask(t))
        try:
            rest = self.boolop(values[1:], is_and, node)
        finally:
            frame.mask = saved
        if type(rest) in FORMS or type(first) in FORMS:
            raise refuse("and/or with expressions", node)
        sp = self.space
        return where(sp, t, rest, first) if is_and else where(sp, t, first, rest)

    def e_Compare(self, node: ast.Compare) -> Any:
        left = self.expr(node.left)
        result: Any = True
        frame = self.frame
        saved = frame.mask
        try:
            for op, comp in zip(node.ops, node.comparators, strict=True):
                right = self.expr(comp)
                r = self.compare(type(op), left, right, node)
                if type(r) is bool:
                    if not r:
                        return False
                else:
                    result = r if result is True else and_mask(result, r)
                    frame.mask = and_mask(frame.mask, r)
                left = right
        finally:
            frame.mask = saved
        return result

    def compare(self, op: type, a: Any, b: Any, node: ast.AST) -> Any:
        ta, tb = type(a), type(b)
        if ta in FORMS or tb in FORMS:
            raise refuse("a comparison involving decision variables", node)
        if (ta is Arr or ta in NUMS) and (tb is Arr or tb in NUMS) and (ta is Arr or tb is Arr):
            if op not in NP_CMP:
                raise refuse("is/in on arrays", node)
            r = binop(self.space, NP_CMP[op], a, b)
            return Arr(r.a, r.dims) if type(r) is Arr else bool(r)
        if op in (ast.In, ast.NotIn):
            return self.dicts.contains(a, b, op is ast.NotIn, node)
        concrete = (*NUMS, str, type(None))
        if ta in concrete and tb in concrete:
            return PY_CMP[op](a, b)
        if ta in (list, tuple) and tb in (list, tuple) and op in (ast.Eq, ast.NotEq):
            if any(type(x) not in concrete for x in (*a, *b)):
                raise refuse("comparing lists of values", node)
            return PY_CMP[op](a, b)
        raise refuse(f"comparing {ta.__name__} and {tb.__name__}", node)

    def e_IfExp(self, node: ast.IfExp) -> Any:
        c = truth(self.expr(node.test), node)
        if type(c) is bool:
            return self.expr(node.body if c else node.orelse)
        frame = self.frame
        saved = frame.mask
        try:
            frame.mask = and_mask(saved, c)
            a = self.expr(node.body)
            frame.mask = and_mask(saved, not_mask(c))
            b = self.expr(node.orelse)
        finally:
            frame.mask = saved
        v = where_value(self.space, c, a, b, None)
        if type(v) is Poison:
            raise refuse(v.reason, node)
        return v

    # literals and comprehensions ------------------------------------------------------------
    def e_Tuple(self, node: ast.Tuple) -> Any:
        return tuple(self.expr(e) for e in node.elts)

    def e_List(self, node: ast.List) -> Any:
        return self.ops.new_list([self.expr(e) for e in node.elts])

    def e_Dict(self, node: ast.Dict) -> Any:
        items = {}
        for k, v in zip(node.keys, node.values, strict=True):
            if k is None:
                raise refuse("dict unpacking", node)
            key = self.expr(k)
            if type(key) not in (int, float, bool, str, type(None)):
                raise refuse("a dict literal with computed keys", node)
            items[key] = self.expr(v)
        return LocalDict(items, tuple(self.frame.scope))

    def e_GeneratorExp(self, node: ast.GeneratorExp) -> Any:
        names = free_names(node)
        env = self.frame.env
        free = {k: env[k] for k in names if k in env}
        return Gen(self.each(node), free)

    def e_ListComp(self, node: ast.ListComp) -> Any:
        return self.ops.collect(self.each(node), node)

    def e_DictComp(self, node: ast.DictComp) -> Any:
        frame = self.frame
        base = tuple(frame.scope)
        out = LocalDict(owner=base)
        for env, mask, dims in self.generators(node.generators, 0, frame.env, frame.mask, ()):
            saved = frame.env, frame.mask, frame.scope
            frame.env, frame.mask, frame.scope = env, mask, [*base, *dims]
            try:
                key, value = self.expr(node.key), self.expr(node.value)
                self.dicts.set_item(out, key, value, node)
            finally:
                frame.env, frame.mask, frame.scope = saved
        return out

    def generators(
        self,
        gens: list[ast.comprehension],
        i: int,
        env: dict[str, Any],
        mask: Any,
        dims: tuple[int, ...],
        base: tuple[int, ...] | None = None,
    ) -> list[Branch]:
        """Branches (env, mask, new dimensions) of nested generators."""
        if i == len(gens):
            return [(env, mask, dims)]
        frame = self.frame
        base = tuple(frame.scope) if base is None else base
        g = gens[i]
        saved = frame.env, frame.mask, frame.scope
        frame.env, frame.mask, frame.scope = env, mask, [*base, *dims]
        try:
            it = self.dicts.iterable(self.expr(g.iter), g.iter)
            out = []
            items: list[tuple[Any, tuple[int, ...]]]
            if isinstance(it, list):
                items = [(item, ()) for item in it]
            else:
                d = self.space.new(it.n)
                items = [(relabel(it.elem, {it.dim: d}), (d,))] if it.n else []
            for item, new in items:
                frame.env, frame.mask = dict(env), mask
                frame.scope = [*base, *dims, *new]
                self.store(g.target, item)
                keep = True
                for cond in g.ifs:
                    c = truth(self.expr(cond), cond)
                    if type(c) is bool:
                        if not c:
                            keep = False
                            break
                    else:
                        frame.mask = and_mask(frame.mask, c)
                if keep:
                    out.extend(
                        self.generators(gens, i + 1, frame.env, frame.mask, dims + new, base)
                    )
            return out
        finally:
            frame.env, frame.mask, frame.scope = saved

    def each(self, node: ast.GeneratorExp | ast.ListComp) -> list[Item]:
        """(value, mask, dims) of a generator expression / comprehension's element."""
        frame = self.frame
        out: list[Item] = []
        base = tuple(frame.scope)
        for env, mask, dims in self.generators(node.generators, 0, frame.env, frame.mask, ()):
            saved = frame.env, frame.mask, frame.scope
            frame.env, frame.mask, frame.scope = env, mask, [*base, *dims]
            try:
                out.append((self.expr(node.elt), mask, dims))
            finally:
                frame.env, frame.mask, frame.scope = saved
        return out

    # calls ----------------------------------------------------------------------------------
    def e_Call(self, node: ast.Call) -> Any:
        func = node.func
        if (
            isinstance(func, ast.Name)
            and func.id not in self.assigned
            and self.globals.get(func.id) == "builtin.print"
        ):
            return None
        fn = self.expr(func)
        if any(isinstance(a, ast.Starred) for a in node.args):
            raise refuse("starred arguments", node)
        args = [self.expr(a) for a in node.args]
        kwargs = {kw.arg: self.expr(kw.value) for kw in node.keywords if kw.arg is not None}
        if type(fn) is Method:
            return self.calls.method(fn, args, kwargs, node)
        if type(fn) is not Fn:
            raise refuse(f"calling a {type(fn).__name__}", node)
        return self.calls.call(fn.name, args, kwargs, node)

    # assignment targets ---------------------------------------------------------------------
    def store(self, target: ast.expr, value: Any) -> None:
        if isinstance(target, ast.Name):
            self.frame.env[target.id] = value
        elif isinstance(target, ast.Tuple | ast.List):
            parts = self.unpack(value, len(target.elts), target)
            for t, v in zip(target.elts, parts, strict=True):
                self.store(t, v)
        elif isinstance(target, ast.Subscript):
            self.dicts.set_item(self.expr(target.value), self.expr(target.slice), value, target)
        else:
            raise refuse("assignment target", target)

    def unpack(self, value: Any, n: int, node: ast.AST) -> list[Any]:
        if type(value) in (tuple, list) and len(value) == n:
            if any(type(v) is Chunk for v in value):
                raise refuse("unpacking a list built in a loop", node)
            return list(value)
        raise refuse("unpacking", node)
