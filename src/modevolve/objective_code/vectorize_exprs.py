"""Expressions of the vectorising compiler: names, attributes, subscripts, arithmetic,
conditions (masks), literals and comprehensions, as a mixin of `vectorize._Vectorizer`."""

from __future__ import annotations

import ast
import math
from typing import Any

import numpy as np

from modevolve.objective_code.allowlist import (
    GRB_VALUES,
    MATH_CONST_VALUES,
    MODEL_METHODS,
    resolve_kind,
)
from modevolve.objective_code.step_fields import ARRAY_OF
from modevolve.objective_code.vectorize_objects import (
    ARITH,
    DIST,
    FORMS,
    GB,
    GB_FUNCS,
    GRB,
    MATH,
    MAX_UNROLL,
    MISSING,
    MODEL,
    NP_OP,
    NUMS,
    PY_OP,
    SELF,
    YTAB,
    Acc,
    Block,
    Chunk,
    Fn,
    Gen,
    LocalDict,
    Method,
    Once,
    Poison,
    Rec,
    Row,
    Seq,
    SymRange,
    Table,
    dims_in,
    is_range,
    py_number,
    refuse,
)
from modevolve.objective_code.vectorize_step import Index
from modevolve.objective_code.vectorize_values import (
    Arr,
    Atom,
    Lin,
    NotVectorizable,
    Quad,
    add_forms,
    as_float,
    binop,
    dims_of,
    expand,
    gather,
    mask_form,
    mul_forms,
    reduce_form,
    reduce_sum,
    relabel_arr,
    relabel_form,
    scale_form,
    union,
    where,
)

_NAMESPACES = {"self": SELF, "gurobi": GB, "GRB": GRB, "math": MATH}


def _member(space: str, name: str) -> Any:
    if space == "math" and name in MATH_CONST_VALUES:
        return MATH_CONST_VALUES[name]
    return Fn(f"{space}.{name}")


class Exprs:
    """Expression evaluation (needs the state and statements of `_Vectorizer`)."""

    # expressions ----------------------------------------------------------------------------
    def expr(self, node: ast.expr) -> Any:
        fn = getattr(self, "e_" + type(node).__name__, None)
        if fn is None:
            raise refuse(f"expression {type(node).__name__}", node)
        return fn(node)

    def e_Constant(self, node: ast.Constant) -> Any:
        if type(node.value) not in (int, float, bool, str, type(None)):
            raise refuse("constant", node)
        return node.value

    def e_Name(self, node: ast.Name) -> Any:
        return self.load(node.id, node)

    def load(self, name: str, node: ast.AST) -> Any:
        if name in self.env:
            v = self.env[name]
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
                return self.x.M
            if name == "model":
                return MODEL
        elif t is Rec:
            return self.field(obj, name, node)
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

    def field(self, rec: Rec, name: str, node: ast.AST) -> Any:
        rng = self.space.taxi_range if rec.kind == "taxi" else self.space.passenger_range
        if name == "index":
            return rec.pos
        array = ARRAY_OF.get((rec.kind, name))
        if array is None:
            raise refuse(f"the record has no field .{name}", node)
        arr = getattr(self.x, array)
        pos = rec.pos
        if type(pos) is not Arr:
            return py_number(arr[pos])
        if pos.a is rng:
            return Arr(arr, pos.dims)
        return Arr(arr[pos.a], pos.dims)

    def e_Subscript(self, node: ast.Subscript) -> Any:
        obj = self.expr(node.value)
        if isinstance(node.slice, ast.Slice):
            if type(obj) in (list, tuple) and not any(type(v) is Chunk for v in obj):
                bounds = (node.slice.lower, node.slice.upper, node.slice.step)
                parts = [self.expr(p) if p is not None else None for p in bounds]
                if all(p is None or type(p) in (int, bool) for p in parts):
                    return obj[slice(*parts)]
            raise refuse("slicing", node)
        return self.get_item(obj, self.expr(node.slice), node)

    def get_item(self, obj: Any, key: Any, node: ast.AST) -> Any:
        t = type(obj)
        if t is Table:
            return Rec(obj.kind, self.position(obj.kind, key, node))
        if obj is DIST:
            if type(key) is tuple and len(key) == 2:
                return self.travel(self.zone_pos(key[0], node), self.zone_pos(key[1], node))
            return Row(self.zone_pos(key, node))
        if t is Row:
            return self.travel(obj.pos, self.zone_pos(key, node))
        if obj is YTAB:
            if type(key) is not tuple or len(key) != 2:
                raise refuse("self.y indexed by something other than (v, p)", node)
            tp = self.position("taxi", key[0], node)
            pp = self.position("passenger", key[1], node)
            return Lin(0.0, (Atom(1.0, tp, pp),))
        if t in (list, tuple):
            if any(type(v) is Chunk for v in obj):
                raise refuse("indexing a list built in a loop", node)
            if type(key) in (int, bool):
                if not -len(obj) <= key < len(obj):
                    raise refuse("index out of range", node)
                return obj[key]
            raise refuse("a list indexed by a loop value", node)
        if t is Seq:
            return self.seq_item(obj, key, node)
        if t is LocalDict:
            return self.dict_get(obj, key, node, MISSING)
        raise refuse(f"indexing {t.__name__}", node)

    def position(self, kind: str, key: Any, node: ast.AST) -> Any:
        index = self.taxi_index if kind == "taxi" else self.passenger_index
        return self.find(index, key, node, f"self.{kind} key")

    def zone_pos(self, key: Any, node: ast.AST) -> Any:
        return self.find(self.zone_index, key, node, "zone id")

    def find(self, index: Index, key: Any, node: ast.AST, what: str) -> Any:
        if type(key) in (int, float) and type(key) is not bool:
            pos, found = index.find(np.array([key]))
            if not found[0]:
                raise refuse(f"unknown {what}", node)
            return int(pos[0])
        if type(key) is not Arr:
            raise refuse(f"{what} of type {type(key).__name__}", node)
        ck = ("find", id(index), id(key.a))
        hit = self.cache.get(ck)
        if hit is None:
            hit = index.find(key.a)
            self.cache[ck] = hit
            self.keep.append(key.a)
        pos, found = hit
        if not found.all():
            bad = Arr(~found, key.dims)
            if self.mask is True or np.any(self.and_mask(self.mask, bad).a):
                raise refuse(f"unknown {what}", node)
        return Arr(pos, key.dims)

    def travel(self, a: Any, b: Any) -> Any:
        tt = self.x.tt
        if type(a) is not Arr and type(b) is not Arr:
            return py_number(tt[a, b])
        dims = union(dims_of(a), dims_of(b))
        pat = (
            id(a.a) if type(a) is Arr else a, tuple(dims.index(d) for d in dims_of(a)),
            id(b.a) if type(b) is Arr else b, tuple(dims.index(d) for d in dims_of(b)), len(dims),
        )  # fmt: skip
        hit = self.cache.get(pat)
        if hit is None:
            hit = gather(self.space, tt, [a, b])
            if type(hit) is Arr:
                hit = Arr(expand(hit, dims), dims)
            self.cache[pat] = hit
            self.keep.extend((a, b))
            return hit
        return Arr(hit.a, dims) if type(hit) is Arr else hit

    def seq_item(self, seq: Seq, key: Any, node: ast.AST) -> Any:
        if not seq.indexable:
            raise refuse("indexing a dict view", node)
        if type(key) in (int, bool):
            if not -seq.n <= key < seq.n:
                raise refuse("index out of range", node)
            return self.take(seq.elem, seq.dim, int(key) % seq.n)
        if type(key) is not Arr:
            raise refuse("a sequence indexed by a non-integer", node)
        k = key.a
        if k.dtype.kind == "f":
            if not np.all(k == np.round(k)):
                raise refuse("a sequence indexed by a non-integer", node)
            k = k.astype(np.int64)
        bad = (k < -seq.n) | (k >= seq.n)
        if bad.any() and (
            self.mask is True or np.any(self.and_mask(self.mask, Arr(bad, key.dims)).a)
        ):
            raise refuse("index out of range", node)
        k = np.where(bad, 0, k % max(seq.n, 1))
        return self.take(seq.elem, seq.dim, Arr(k, key.dims))

    def take(self, v: Any, dim: int, idx: Any) -> Any:
        """v with dimension `dim` replaced by the positions `idx` (an int or an Arr)."""
        t = type(v)
        if t is tuple:
            return tuple(self.take(x, dim, idx) for x in v)
        if t is Rec:
            return Rec(v.kind, self.take(v.pos, dim, idx))
        if t in FORMS:
            if type(idx) is Arr and len(idx.dims) == 1 and is_range(idx.a, self.space.sizes[dim]):
                return relabel_form(v, {dim: idx.dims[0]})
            raise NotVectorizable("indexing a collection of expressions")
        same_dim = (
            type(idx) is Arr and idx.dims == (dim,) and is_range(idx.a, self.space.sizes[dim])
        )
        if t is LocalDict:
            if dim not in v.owner or same_dim:
                return v
            return self.take_dict(v, dim, idx)
        if t in (list, dict, Seq, Chunk, Gen, Once, SymRange):
            raise NotVectorizable("a collection indexed by a loop value")
        if t is not Arr or dim not in v.dims or same_dim:
            return v
        if (
            type(idx) is Arr
            and len(idx.dims) == 1
            and is_range(idx.a, self.space.sizes[dim])
            and idx.dims[0] not in v.dims
        ):
            return Arr(v.a, tuple(idx.dims[0] if d == dim else d for d in v.dims))
        index = [idx if d == dim else Arr(np.arange(self.space.sizes[d]), (d,)) for d in v.dims]
        out = gather(self.space, v.a, index)
        return out if type(out) is Arr else py_number(out)

    def take_dict(self, v: LocalDict, dim: int, idx: Any) -> LocalDict:
        """The per-iteration dicts `v` (owned by loop `dim`) picked at positions `idx`."""
        owner = union(tuple(d for d in v.owner if d != dim), dims_of(idx))
        out = LocalDict({k: self.take(x, dim, idx) for k, x in v.items.items()}, owner)
        for b in v.blocks:
            mask = b.mask if b.mask is True else self.take(b.mask, dim, idx)
            out.blocks.append(Block(b.keys, b.index, self.take(b.value, dim, idx), mask))
        return out

    def relabel(self, v: Any, mapping: dict[int, int]) -> Any:
        t = type(v)
        if t is Arr:
            return relabel_arr(v, mapping)
        if t is tuple:
            return tuple(self.relabel(x, mapping) for x in v)
        if t is Rec:
            return Rec(v.kind, relabel_arr(v.pos, mapping))
        if t in FORMS:
            return relabel_form(v, mapping)
        if t in (list, dict, LocalDict, Seq, Chunk, Gen, Once, SymRange):
            raise NotVectorizable("a sequence of collections")
        return v

    # arithmetic -----------------------------------------------------------------------------
    def e_BinOp(self, node: ast.BinOp) -> Any:
        return self.arith(ARITH[type(node.op)], self.expr(node.left), self.expr(node.right), node)

    def arith(self, op: str, a: Any, b: Any, node: ast.AST | None) -> Any:
        ta, tb = type(a), type(b)
        if ta in NUMS and tb in NUMS:
            return self.py_arith(op, a, b, node)
        if ta in FORMS or tb in FORMS:
            return self.form_arith(op, a, b, node)
        if (ta is Arr or ta in NUMS) and (tb is Arr or tb in NUMS):
            for s in (a, b):
                if type(s) is float and not math.isfinite(s):
                    raise refuse("a non-finite number", node)
            r = binop(self.space, NP_OP[op], a, b)
            return self.finite(r, node) if op in ("/", "//", "%", "**") else r
        if ta in (list, tuple) and tb is ta and op == "+":
            return a + b
        if (
            ta in (list, tuple)
            and tb in (int, bool)
            and op == "*"
            and len(a) * b <= 10 * MAX_UNROLL
        ):
            return a * b
        raise refuse(f"`{op}` on {ta.__name__} and {tb.__name__}", node)

    def py_arith(self, op: str, a: Any, b: Any, node: ast.AST | None) -> Any:
        if (
            op == "**"
            and type(b) is int
            and type(a) in (int, bool)
            and b > 0
            and abs(a) > 1
            and b * abs(a).bit_length() > 4096
        ):
            raise refuse("a too large integer", node)
        if (
            op == "*"
            and type(a) is int
            and type(b) is int
            and a.bit_length() + b.bit_length() > 4096
        ):
            raise refuse("a too large integer", node)
        try:
            r = PY_OP[op](a, b)
        except (ZeroDivisionError, OverflowError, ValueError) as exc:
            raise refuse(f"{type(exc).__name__} in `{op}`", node) from None
        if type(r) is complex or (type(r) is int and r.bit_length() > 4096):
            raise refuse("a complex or too large number", node)
        return r

    def form_arith(self, op: str, a: Any, b: Any, node: ast.AST | None) -> Any:
        ok = (Arr, int, float, bool, Lin, Quad)
        if type(a) not in ok or type(b) not in ok:
            raise refuse(
                f"`{op}` of an expression and a {type(b if type(a) in ok else a).__name__}", node
            )
        sp = self.space
        if op == "+":
            return add_forms(sp, a, b)
        if op == "-":
            return add_forms(sp, a, b, -1.0)
        if op == "*":
            return mul_forms(sp, a, b)
        if op == "/" and type(b) not in FORMS:
            inv = self.arith("/", 1.0, b, node)
            return scale_form(sp, a, inv)
        if op == "**" and type(a) in FORMS and type(b) in (int, float) and b == 2:
            return mul_forms(sp, a, a)
        raise refuse(f"`{op}` with an expression in y", node)

    def finite(self, r: Any, node: ast.AST | None) -> Any:
        """Refuse non-finite results where the program would compute them (the scalar
        interpreter raises there); zero them where it would not."""
        if type(r) is not Arr:
            if not math.isfinite(r):
                raise refuse("division by zero or a non-finite result", node)
            return r
        bad = ~np.isfinite(r.a)
        if bad.any():
            if self.mask is True or np.any(self.and_mask(self.mask, Arr(bad, r.dims)).a):
                raise refuse("division by zero or a non-finite result", node)
            return Arr(np.where(bad, 0.0, r.a), r.dims)
        return r

    def add(self, a: Any, b: Any) -> Any:
        if type(a) in (int, float) and a == 0 and type(b) in FORMS:
            return b
        return self.arith("+", a, b, None)

    def neg(self, v: Any) -> Any:
        if type(v) in FORMS:
            return scale_form(self.space, v, -1.0)
        if type(v) is Arr:
            return Arr(-as_float(v.a), v.dims)
        if type(v) in NUMS:
            return -v
        raise NotVectorizable(f"negating a {type(v).__name__}")

    def reduce(self, v: Any, dims: tuple[int, ...]) -> Any:
        if not dims:
            return v
        if type(v) in FORMS:
            return reduce_form(self.space, v, dims)
        if type(v) is Arr or type(v) in NUMS:
            return reduce_sum(self.space, v, dims)
        raise NotVectorizable(f"summing {type(v).__name__} values")

    def masked(self, v: Any, zero: float) -> Any:
        if self.mask is True:
            return v
        return self.masked_by(self.mask, v, zero)

    def masked_by(self, m: Any, v: Any, zero: float) -> Any:
        if m is True:
            return v
        if type(v) in FORMS:
            return mask_form(self.space, v, m)
        if type(v) is Arr or type(v) in NUMS:
            return self.where(m, v, zero)
        raise NotVectorizable(f"a {type(v).__name__} under a condition")

    def where(self, c: Any, a: Any, b: Any) -> Any:
        return where(self.space, c, a, b)

    def e_UnaryOp(self, node: ast.UnaryOp) -> Any:
        v = self.expr(node.operand)
        if isinstance(node.op, ast.Not):
            t = self.truth(v, node)
            return (not t) if type(t) is bool else self.not_mask(t)
        if isinstance(node.op, ast.UAdd):
            if type(v) in NUMS or type(v) in FORMS or type(v) is Arr:
                return +v if type(v) in NUMS else v
            raise refuse("unary +", node)
        if type(v) not in NUMS and type(v) not in FORMS and type(v) is not Arr:
            raise refuse("negating a non-number", node)
        return self.neg(v)

    # literals and comprehensions ------------------------------------------------------------
    def e_Tuple(self, node: ast.Tuple) -> Any:
        return tuple(self.expr(e) for e in node.elts)

    def e_List(self, node: ast.List) -> Any:
        return self.new_list([self.expr(e) for e in node.elts])

    def e_Dict(self, node: ast.Dict) -> Any:
        items = {}
        for k, v in zip(node.keys, node.values, strict=True):
            if k is None:
                raise refuse("dict unpacking", node)
            key = self.expr(k)
            if type(key) not in (int, float, bool, str, type(None)):
                raise refuse("a dict literal with computed keys", node)
            items[key] = self.expr(v)
        return LocalDict(items, tuple(self.scope))

    def e_GeneratorExp(self, node: ast.GeneratorExp) -> Any:
        bound = {
            n.id for g in node.generators for n in ast.walk(g.target) if isinstance(n, ast.Name)
        }
        names = {
            n.id
            for n in ast.walk(node)
            if isinstance(n, ast.Name) and isinstance(n.ctx, ast.Load) and n.id not in bound
        }
        free = {k: self.env[k] for k in names if k in self.env}
        return Gen(self.each(node), free)

    def e_ListComp(self, node: ast.ListComp) -> Any:
        return self.collect(self.each(node), node)

    def collect(self, items: list[tuple[Any, Any, tuple[int, ...]]], node: ast.AST) -> Any:
        """A list of comprehension elements: concrete values, a sequence, or chunks."""
        if all(not dims for _, m, dims in items) and all(m is True for _, m, _ in items):
            return self.new_list([v for v, _, _ in items])
        if len(items) == 1:
            v, m, dims = items[0]
            if (
                dims
                and not set(dims_in(v)) - set(dims)
                and (m is True or not set(m.dims) - set(dims))
            ):
                if len(dims) == 1 and m is True:
                    return Seq(dims[0], v, self.space.sizes[dims[0]])
                try:
                    return self.flatten(v, m, dims)
                except NotVectorizable:
                    pass
        return self.new_list(
            [Chunk(v, dims, m) if dims or m is not True else v for v, m, dims in items]
        )

    def flatten(self, v: Any, m: Any, dims: tuple[int, ...]) -> Seq:
        """The elements of v over dims (row-major, where m) as a sequence."""
        shape = self.space.shape(dims)
        if m is True:
            keep = np.arange(self.space.size(dims))
        else:
            keep = np.flatnonzero(np.broadcast_to(expand(m, dims), shape))
        h = self.space.new(len(keep))
        for d, pos in zip(dims, np.unravel_index(keep, shape), strict=True):
            v = self.take(v, d, Arr(pos, (h,)))
        return Seq(h, v, len(keep))

    def y_seq(self, view: str) -> Seq:
        """self.y.keys() / .values() / .items(): every (taxi id, passenger id) pair."""
        nv, npas = self.space.n_taxis, self.space.n_passengers
        h = self.space.new(nv * npas)
        flat = np.arange(nv * npas)
        tp, pp = Arr(flat // max(npas, 1), (h,)), Arr(flat % max(npas, 1), (h,))
        keys = (Arr(self.x.taxi_ids[tp.a], (h,)), Arr(self.x.passenger_ids[pp.a], (h,)))
        var = Lin(0.0, (Atom(1.0, tp, pp),))
        elem = {"keys": keys, "values": var, "items": (keys, var)}[view]
        return Seq(h, elem, nv * npas, False)

    def e_DictComp(self, node: ast.DictComp) -> Any:
        base = tuple(self.scope)
        out = LocalDict(owner=base)
        for env, mask, dims in self.generators(node.generators, 0, self.env, self.mask, ()):
            saved = self.env, self.mask, self.scope
            self.env, self.mask, self.scope = env, mask, [*base, *dims]
            try:
                key, value = self.expr(node.key), self.expr(node.value)
                self.set_item(out, key, value, node)
            finally:
                self.env, self.mask, self.scope = saved
        return out
