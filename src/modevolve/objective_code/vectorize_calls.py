"""Calls of the vectorising compiler: methods of the objects `self` gives (self.model, tables,
self.y, local dicts and lists), builtins, gurobipy functions and math."""

from __future__ import annotations

import ast
import math
from collections.abc import Callable
from typing import Any

import numpy as np

from modevolve.objective_code import vectorize_objects as vo
from modevolve.objective_code.allowlist import objective_sense
from modevolve.objective_code.vectorize_conds import and_mask, both, either, masked_by, truth
from modevolve.objective_code.vectorize_context import VectorizeContext
from modevolve.objective_code.vectorize_dicts import Dicts, Item
from modevolve.objective_code.vectorize_ops import Ops, py_arith, relabel
from modevolve.objective_code.vectorize_values import (
    Arr,
    Atom,
    Lin,
    as_float,
    binop,
    dims_of,
    expand,
    load_lin,
    load_op,
    make,
    reduce_sum,
    unop,
    where,
)

#: The conversions of Python numbers.
CONVERSIONS: dict[str, Callable[[Any], Any]] = {"float": float, "int": int, "round": round}


class Calls:
    """Calls with evaluated arguments, over `ctx`, the value operations and the containers."""

    def __init__(self, ctx: VectorizeContext, ops: Ops, dicts: Dicts) -> None:
        self.ctx = ctx
        self.frame = ctx.frame
        self.space = ctx.space
        self.ops = ops
        self.dicts = dicts

    # calls ----------------------------------------------------------------------------------
    def method(self, fn: vo.Method, args: list[Any], kwargs: dict[str, Any], node: ast.Call) -> Any:
        obj, name = fn.obj, fn.name
        if obj is vo.MODEL:
            if name == "update":
                return None
            return self.set_objective(args, kwargs, node)
        if type(obj) is vo.Table:
            if name == "get":
                raise vo.refuse("self.taxi.get", node)
            return self.ops.table_seq(obj.kind, name)
        if type(obj) is vo.LocalDict:
            if name == "get":
                return self.dicts.dict_get(obj, args[0], node, args[1] if len(args) > 1 else None)
            return self.dicts.dict_view(obj, name, node)
        if obj is vo.YTAB and name == "sum":
            return self.y_sum(args, node)
        if obj is vo.YTAB and name in ("keys", "values", "items") and not args:
            return self.ops.y_seq(name)
        if type(obj) is list and name == "append" and len(args) == 1:
            owner = self.ctx.list_owner.get(id(obj), ())
            dims = tuple(d for d in self.frame.loops if d not in owner)
            if dims or self.frame.mask is not True:
                obj.append(vo.Chunk(args[0], dims, self.frame.mask))
            else:
                obj.append(args[0])
            return None
        if (
            type(obj) is list
            and name == "extend"
            and not self.frame.loops
            and self.frame.mask is True
        ):
            items = self.dicts.items_of(args[0], node)
            for v, m, dims in items:
                obj.append(vo.Chunk(v, dims, m) if dims or m is not True else v)
            return None
        raise vo.refuse(f"method .{name}", node)

    def set_objective(self, args: list[Any], kwargs: dict[str, Any], node: ast.Call) -> None:
        if self.frame.loops or self.frame.mask is not True:
            raise vo.refuse("setObjective inside a loop or a condition", node)
        if "expr" in kwargs:
            args = [kwargs["expr"], *args]
        if not args or len(args) > 2:
            raise vo.refuse("setObjective arguments", node)
        sense = objective_sense(args, kwargs, node.lineno, self.ctx.notes)
        if sense is None:
            raise vo.refuse("setObjective sense", node)
        self.ctx.objectives.append((args[0], sense, node.lineno))

    def y_sum(self, args: list[Any], node: ast.AST) -> Any:
        pattern = list(args) + ["*"] * (2 - len(args))
        if len(pattern) != 2:
            raise vo.refuse("self.y.sum arguments", node)
        sp = self.space
        tv, pv = pattern
        if pv == "*" and tv != "*":
            return Lin(0.0, (load_lin(sp, self.ops.position("taxi", tv, node), 1.0),))
        if tv == "*" and pv != "*":
            q = sp.new(sp.n_taxis)
            pp = self.ops.position("passenger", pv, node)
            return Lin(0.0, (Atom(1.0, Arr(sp.taxi_range, (q,)), pp, (q,)),))
        if tv == "*" and pv == "*":
            a, b = sp.new(sp.n_taxis), sp.new(sp.n_passengers)
            return Lin(
                0.0, (Atom(1.0, Arr(sp.taxi_range, (a,)), Arr(sp.passenger_range, (b,)), (a, b)),)
            )
        return self.dicts.get_item(vo.YTAB, (tv, pv), node)

    def call(self, name: str, args: list[Any], kwargs: dict[str, Any], node: ast.AST) -> Any:
        space, _, f = name.partition(".")
        if space == "math":
            return self.math_call(f, args, node)
        if space == "gurobi":
            return self.gurobi_call(f, args, kwargs, node)
        return self.builtin(f, args, kwargs, node)

    def gurobi_call(self, f: str, args: list[Any], kwargs: dict[str, Any], node: ast.AST) -> Any:
        if f == "quicksum":
            if len(args) != 1:
                raise vo.refuse("quicksum arguments", node)
            return self.sum_items(self.dicts.items_of(args[0], node), 0, node)
        if f in ("LinExpr", "QuadExpr"):
            if not args:
                return Lin(0.0)
            if len(args) == 1 and type(args[0]) in vo.NUMS:
                return Lin(float(args[0]))
            raise vo.refuse("LinExpr arguments", node)
        items: list[Any] = []
        for a in args:
            if type(a) in (list, tuple) or type(a) is vo.Gen:
                for v, m, dims in self.dicts.items_of(a, node):
                    if dims or m is not True:
                        raise vo.refuse(f"gb.{f} over a generator with loop dimensions", node)
                    items.append(v)
            else:
                items.append(a)
        if f == "abs_":
            if len(items) != 1:
                raise vo.refuse("gb.abs_ arguments", node)
            x = items[0]
            if type(x) in vo.FORMS:
                return load_op(self.space, "abs", [x], None)
            return self.builtin("abs", [x], {}, node)
        constant = kwargs.get("constant")
        if constant is not None and type(constant) not in vo.NUMS:
            raise vo.refuse("a max_/min_ constant that is not a number", node)
        op = "max" if f == "max_" else "min"
        if not any(type(x) in vo.FORMS for x in items):
            vals = [*items, *(() if constant is None else (constant,))]
            if not vals:
                raise vo.refuse(f"gb.{f}() of nothing", node)
            return self.builtin(op, vals, {}, node) if len(vals) > 1 else vals[0]
        for x in items:
            if type(x) not in vo.FORMS and type(x) is not Arr and type(x) not in vo.NUMS:
                raise vo.refuse(f"gb.{f} of a {type(x).__name__}", node)
        return load_op(self.space, op, items, None if constant is None else float(constant))

    def sum_items(self, items: list[Item], start: Any, node: ast.AST) -> Any:
        total: Any = start
        for v, m, dims in items:
            if type(v) not in vo.FORMS and type(v) is not Arr and type(v) not in vo.NUMS:
                raise vo.refuse(f"summing a {type(v).__name__}", node)
            v = self.ops.reduce(masked_by(self.space, m, v, 0.0), dims)
            total = self.ops.add(total, v)
        return total

    def builtin(self, f: str, args: list[Any], kwargs: dict[str, Any], node: ast.AST) -> Any:
        x: Any  # the first argument, and what is iterated over
        it: Any
        t: Any
        if f == "sum":
            if not 1 <= len(args) <= 2:
                raise vo.refuse("sum arguments", node)
            start = args[1] if len(args) == 2 else kwargs.get("start", 0)
            items = self.dicts.items_of(args[0], node)
            if (
                all(type(v) in vo.NUMS and m is True and not d for v, m, d in items)
                and type(start) in vo.NUMS
            ):
                return self.py_sum([v for v, _, _ in items], start, node)
            return self.sum_items(items, start, node)
        if f in ("max", "min"):
            return self.minmax(f, args, kwargs, node)
        if f == "abs":
            if len(args) != 1:
                raise vo.refuse("abs arguments", node)
            x = args[0]
            if type(x) in vo.NUMS:
                return abs(x)
            if type(x) is Arr:
                return Arr(np.abs(as_float(x.a)), x.dims)
            raise vo.refuse(f"abs of a {type(x).__name__}", node)
        if f == "len":
            return self.length(args, node)
        if f == "range":
            if not 1 <= len(args) <= 3 or any(
                type(a) not in (int, bool) and not isinstance(a, int) for a in args
            ):
                raise vo.refuse("range arguments", node)
            r = range(*[int(a) for a in args])
            if any(isinstance(a, vo.TableLen) for a in args) or len(r) > vo.MAX_UNROLL:
                return vo.SymRange(r)
            return r
        if f in ("list", "tuple"):
            if not args:
                return [] if f == "list" else ()
            x = args[0]
            if type(x) is vo.Seq:
                return vo.Seq(x.dim, x.elem, x.n, True)
            if type(x) is vo.Table:
                t = self.ops.table_seq(x.kind, "keys")
                return vo.Seq(t.dim, t.elem, t.n, True)
            if type(x) is vo.SymRange:
                return x.seq(self.space)
            if type(x) is vo.Gen:
                return self.ops.collect(vo.Once.once(x, self.frame.env, node), node)
            it = self.dicts.iterable(x, node)
            if type(it) is vo.Seq:
                return vo.Seq(it.dim, it.elem, it.n, True)
            return list(it) if f == "list" else tuple(it)
        if f == "enumerate":
            start = args[1] if len(args) > 1 else kwargs.get("start", 0)
            x = args[0] if args else None
            x = x.seq(self.space) if type(x) is vo.SymRange else x
            it = self.dicts.iterable(x, node)
            if type(it) is list:
                return vo.Once(list(enumerate(it, start)))
            return vo.Once(vo.Seq(it.dim, (Arr(np.arange(it.n) + start, (it.dim,)), it.elem), it.n))
        if f == "zip":
            its: list[Any] = [
                self.dicts.iterable(a.seq(self.space) if type(a) is vo.SymRange else a, node)
                for a in args
            ]
            if all(type(i) is list for i in its):
                return vo.Once(list(zip(*its, strict=False)))
            if not all(type(i) is vo.Seq for i in its) or len({i.n for i in its}) != 1:
                raise vo.refuse("zip of sequences of different kinds or lengths", node)
            h = self.space.new(its[0].n)
            return vo.Once(vo.Seq(h, tuple(relabel(i.elem, {i.dim: h}) for i in its), its[0].n))
        if f in ("float", "int", "round", "bool"):
            return self.convert(f, args, kwargs, node)
        if f == "pow":
            if len(args) != 2:
                raise vo.refuse("pow arguments", node)
            return self.ops.arith("**", args[0], args[1], node)
        if f in ("any", "all"):
            if len(args) != 1:
                raise vo.refuse(f"{f} arguments", node)
            is_all = f == "all"
            acc: Any = is_all
            for v, m, dims in self.dicts.items_of(args[0], node):
                t = truth(v, node)
                if m is not True:
                    t = truth(where(self.space, m, t, is_all), node)
                if dims:
                    t = self.reduce_bool(t, dims, is_all)
                acc = both(acc, t) if is_all else either(acc, t)
            return acc
        if f == "sorted":
            x = args[0] if args else None
            if type(x) in (list, tuple) and all(type(v) in (int, float, bool) for v in x):
                return sorted(x, reverse=bool(kwargs.get("reverse", False)))
            it = self.dicts.iterable(
                x.seq(self.space)
                if type(x) is vo.SymRange
                else (self.ops.table_seq(x.kind, "keys") if type(x) is vo.Table else x),
                node,
            )
            if type(it) is vo.Seq and type(it.elem) is Arr and it.elem.dims == (it.dim,):
                a = np.sort(it.elem.a, kind="stable")
                return vo.Seq(it.dim, Arr(a[::-1] if kwargs.get("reverse") else a, (it.dim,)), it.n)
            raise vo.refuse("sorted", node)
        if f == "reversed":
            x = args[0]
            if type(x) in (list, tuple) and not any(type(v) is vo.Chunk for v in x):
                return vo.Once(list(reversed(x)))
            raise vo.refuse("reversed", node)
        if f == "dict" and not args:
            return vo.LocalDict(owner=tuple(self.frame.scope))
        raise vo.refuse(f"{f}()", node)

    def py_sum(self, items: list[Any], start: Any, node: ast.AST) -> Any:
        total = start
        for v in items:
            total = py_arith("+", total, v, node)
        return total

    def length(self, args: list[Any], node: ast.AST) -> Any:
        x: Any = args[0] if len(args) == 1 else None
        t = type(x)
        if t is vo.Table:
            return vo.TableLen(self.space.n_taxis if x.kind == "taxi" else self.space.n_passengers)
        if t is vo.Seq:
            return x.n
        if x is vo.YTAB:
            return self.space.n_taxis * self.space.n_passengers
        if t is vo.SymRange:
            return len(x.r)
        if t in (list, tuple, str, range):
            n = 0
            for v in x:
                if type(v) is vo.Chunk:
                    if set(v.dims) & set(self.frame.loops) or (
                        v.mask is not True and set(v.mask.dims) - set(v.dims)
                    ):
                        raise vo.refuse("len of a list inside the loop that builds it", node)
                    n += (
                        self.space.size(v.dims)
                        if v.mask is True
                        else int(
                            np.broadcast_to(expand(v.mask, v.dims), self.space.shape(v.dims)).sum()
                        )
                    )
                else:
                    n += 1
            return n
        if t is vo.LocalDict:
            if not x.blocks:
                return len(x.items)
            if len(x.blocks) == 1:
                b = x.blocks[0]
                dims = tuple(k.dims[0] for k in b.keys)
                if b.mask is True:
                    return self.space.size(dims)
                return int(np.broadcast_to(expand(b.mask, dims), self.space.shape(dims)).sum())
        raise vo.refuse("len", node)

    def minmax(self, f: str, args: list[Any], kwargs: dict[str, Any], node: ast.AST) -> Any:
        if not args:
            raise vo.refuse(f"{f}()", node)
        items: list[Item] = (
            self.dicts.items_of(args[0], node) if len(args) == 1 else [(a, True, ()) for a in args]
        )
        for v, _, _ in items:
            if type(v) not in vo.NUMS and type(v) is not Arr:
                raise vo.refuse(f"Python {f}() of a {type(v).__name__}", node)
        if all(type(v) in vo.NUMS and m is True and not d for v, m, d in items):
            if not items:
                if "default" in kwargs:
                    return kwargs["default"]
                raise vo.refuse(f"{f}() of an empty sequence", node)
            return (max if f == "max" else min)(v for v, _, _ in items)
        fill = -np.inf if f == "max" else np.inf
        pair = np.maximum if f == "max" else np.minimum
        result: Any = None
        count: Any = 0.0
        for v, m, dims in items:
            if m is not True:
                v = where(self.space, m, v, fill)
            if dims:
                v = self.reduce_ext(v, dims, f, fill)
            cnt = 1.0 if m is True else Arr(m.a.astype(np.float64), m.dims)
            count = binop(self.space, np.add, count, reduce_sum(self.space, cnt, dims))
            result = v if result is None else binop(self.space, pair, result, v)
        if result is None:
            raise vo.refuse(f"{f}() of nothing", node)
        empty: Any = (count == 0) if type(count) is not Arr else Arr(count.a == 0, count.dims)
        if empty is not False:
            live = (
                empty
                if self.frame.mask is True or type(empty) is bool
                else and_mask(self.frame.mask, empty)
            )
            hit = live is True or (type(live) is Arr and np.any(live.a))
            if hit and "default" not in kwargs:
                raise vo.refuse(f"{f}() of an empty sequence", node)
            default = kwargs.get("default", 0.0)
            if type(default) not in vo.NUMS and type(default) is not Arr:
                raise vo.refuse(f"a {f}() default that is not a number", node)
            result = where(self.space, empty, default, result) if type(empty) is Arr else default
        if type(result) is Arr and np.isnan(result.a).any():
            raise vo.refuse(f"{f}() of nan", node)
        return result

    def reduce_ext(self, v: Any, dims: tuple[int, ...], f: str, fill: float) -> Any:
        """max/min of v over dims (fill where a dimension is empty)."""
        vd = dims_of(v)
        if any(self.space.sizes[d] == 0 for d in dims):
            rest = tuple(d for d in vd if d not in dims)
            return make(np.full(self.space.shape(rest), fill), rest)
        axes = tuple(i for i, d in enumerate(vd) if d in dims)
        if not axes:
            return v
        red = np.max if f == "max" else np.min
        return make(red(v.a, axis=axes), tuple(d for d in vd if d not in dims))

    def reduce_bool(self, t: Any, dims: tuple[int, ...], is_all: bool) -> Any:
        if any(self.space.sizes[d] == 0 for d in dims):
            return is_all
        if type(t) is bool:
            return t
        axes = tuple(i for i, d in enumerate(t.dims) if d in dims)
        if not axes:
            return t
        r = t.a.all(axis=axes) if is_all else t.a.any(axis=axes)
        rest = tuple(d for d in t.dims if d not in dims)
        return Arr(r, rest) if rest else bool(r)

    def convert(self, f: str, args: list[Any], kwargs: dict[str, Any], node: ast.AST) -> Any:
        if not args:
            return {"float": 0.0, "int": 0, "round": None, "bool": False}[f]
        x = args[0]
        if f == "bool":
            t = truth(x, node)
            return t
        if f == "round" and (len(args) > 1 or kwargs.get("ndigits") is not None):
            if type(x) in vo.NUMS and len(args) <= 2:
                nd: Any = args[1] if len(args) > 1 else kwargs.get("ndigits")
                if type(nd) in (int, bool) and abs(nd) <= 30:
                    return round(x, nd)
            raise vo.refuse("round(x, ndigits)", node)
        if type(x) in vo.NUMS:
            try:
                return CONVERSIONS[f](x)
            except (ValueError, OverflowError):
                raise vo.refuse(f"{f}() of a non-finite number", node) from None
        if type(x) is str and f in ("float", "int"):
            raise vo.refuse(f"{f}() of a string", node)
        if type(x) is not Arr:
            raise vo.refuse(f"{f}() of a {type(x).__name__}", node)
        a = as_float(x.a)
        if f == "float":
            return Arr(a, x.dims)
        return Arr(np.trunc(a) if f == "int" else np.rint(a), x.dims)

    def math_call(self, f: str, args: list[Any], node: ast.AST) -> Any:
        for a in args:
            if type(a) not in vo.NUMS and type(a) is not Arr:
                raise vo.refuse(f"math.{f} of a {type(a).__name__}", node)
        if all(type(a) in vo.NUMS for a in args):
            try:
                r = getattr(math, f)(*args)
            except (ValueError, TypeError, OverflowError) as exc:
                raise vo.refuse(f"math.{f}: {exc}", node) from None
            if type(r) is float and not math.isfinite(r):
                raise vo.refuse(f"math.{f} is not finite", node)
            return r
        if f == "log":
            if len(args) == 1:
                r = unop(np.log, args[0])
            else:
                r = binop(self.space, lambda a, b: np.log(a) / np.log(b), args[0], args[1])
        elif f in vo.NP_MATH and len(args) in (1, 2):
            fn = vo.NP_MATH[f]
            r = unop(fn, args[0]) if len(args) == 1 else binop(self.space, fn, args[0], args[1])
        else:
            raise vo.refuse(f"math.{f} over arrays", node)
        return self.ops.finite(r, node)
