"""Containers of the vectorising compiler: subscripts, local dicts written and read with loop
keys, `in`, and what a `for` loop or a reduction iterates over."""

from __future__ import annotations

import ast
from collections.abc import Callable, Iterable
from typing import Any, cast

import numpy as np

from modevolve.objective_code import vectorize_objects as vo
from modevolve.objective_code.vectorize_conds import (
    and_mask,
    both,
    either,
    found,
    not_mask,
    truth,
    where_value,
)
from modevolve.objective_code.vectorize_context import VectorizeContext
from modevolve.objective_code.vectorize_ops import Ops, relabel
from modevolve.objective_code.vectorize_step import Index
from modevolve.objective_code.vectorize_values import Arr, Atom, Lin

#: An element of what a reduction takes: (value, mask, dimensions to reduce over).
Item = tuple[Any, Any, tuple[int, ...]]


class Dicts:
    """Subscripts, dicts and iteration over `ctx`, with the value operations `ops`."""

    def __init__(self, ctx: VectorizeContext, ops: Ops) -> None:
        self.ctx = ctx
        self.frame = ctx.frame
        self.space = ctx.space
        self.ops = ops

    # subscripts -----------------------------------------------------------------------------
    def get_item(self, obj: Any, key: Any, node: ast.AST) -> Any:
        t = type(obj)
        ops = self.ops
        if t is vo.Table:
            return vo.Rec(obj.kind, ops.position(obj.kind, key, node))
        if obj is vo.DIST:
            if type(key) is tuple and len(key) == 2:
                return ops.travel(ops.zone_pos(key[0], node), ops.zone_pos(key[1], node))
            return vo.Row(ops.zone_pos(key, node))
        if t is vo.Row:
            return ops.travel(obj.pos, ops.zone_pos(key, node))
        if obj is vo.YTAB:
            if type(key) is not tuple or len(key) != 2:
                raise vo.refuse("self.y indexed by something other than (v, p)", node)
            tp = ops.position("taxi", key[0], node)
            pp = ops.position("passenger", key[1], node)
            return Lin(0.0, (Atom(1.0, tp, pp),))
        if t in (list, tuple):
            if any(type(v) is vo.Chunk for v in obj):
                raise vo.refuse("indexing a list built in a loop", node)
            if type(key) in (int, bool):
                if not -len(obj) <= key < len(obj):
                    raise vo.refuse("index out of range", node)
                return obj[key]
            raise vo.refuse("a list indexed by a loop value", node)
        if t is vo.Seq:
            return ops.seq_item(obj, key, node)
        if t is vo.LocalDict:
            return self.dict_get(obj, key, node, vo.MISSING)
        raise vo.refuse(f"indexing {t.__name__}", node)

    def set_item(self, obj: Any, key: Any, value: Any, node: ast.AST) -> None:
        frame = self.frame
        if type(obj) is list:
            if type(key) not in (int, bool) or not -len(obj) <= key < len(obj):
                raise vo.refuse("list assignment", node)
            if frame.loops or frame.mask is not True:
                raise vo.refuse("list assignment inside a loop", node)
            obj[key] = value
            return
        if type(obj) is not vo.LocalDict:
            raise vo.refuse(f"assignment into {type(obj).__name__}", node)
        parts = key if type(key) is tuple else (key,)
        symbolic = any(type(k) is Arr for k in parts)
        if not symbolic and not obj.blocks:
            if type(key) not in (int, float, bool, str, type(None), tuple) or any(
                type(k) not in (int, float, bool, str, type(None)) for k in parts
            ):
                raise vo.refuse("a dict key", node)
            if frame.mask is not True or set(vo.dims_in(value)) - set(obj.owner):
                raise vo.refuse("a dict item written with a fixed key inside a loop", node)
            obj.items[key] = value
            return
        if obj.items or not all(type(k) is Arr and len(k.dims) == 1 for k in parts):
            raise vo.refuse("dict keys that are not loop variables", node)
        if not vo.simple(value):
            raise vo.refuse("a dict of collections written in a loop", node)
        kdims = [k.dims[0] for k in parts]
        if len(set(kdims)) != len(kdims) or set(kdims) & set(obj.owner):
            raise vo.refuse("a dict key with repeated loop variables", node)
        m = frame.mask
        free = set(kdims) | set(obj.owner)
        if set(vo.dims_in(value)) - free or (m is not True and set(m.dims) - free):
            raise vo.refuse("a dict item overwritten across loop iterations", node)
        cache = self.ctx.cache
        index = []
        for k in parts:
            idx = cache.get(("index", id(k.a)))
            if idx is None:
                idx = Index(k.a)
                cache[("index", id(k.a))] = idx
                self.ctx.keep.append(k.a)
            if not idx.unique:
                raise vo.refuse("a dict written with repeated keys", node)
            index.append(idx)
        obj.blocks.append(vo.Block(tuple(parts), tuple(index), value, m))

    # dicts ----------------------------------------------------------------------------------
    def dict_lookup(self, obj: vo.LocalDict, key: Any, node: ast.AST) -> tuple[Any, Any]:
        """(value, found) of a lookup in a dict with blocks (a later write wins)."""
        parts = key if type(key) is tuple else (key,)
        take = self.ops.take
        value: Any = None
        found_all: Any = False
        for block in obj.blocks:
            if len(parts) != len(block.keys):
                raise vo.refuse("a dict key of another shape", node)
            v, bm, hit = block.value, block.mask, True
            for k, bk, idx in zip(parts, block.keys, block.index, strict=True):
                pos: Any
                f: Any
                if type(k) is Arr:
                    p, f0 = idx.find(k.a)
                    pos, f = Arr(p, k.dims), Arr(f0, k.dims)
                elif type(k) in (int, float, bool):
                    p, f0 = idx.find(np.array([k]))
                    pos, f = int(p[0]), bool(f0[0])
                else:
                    raise vo.refuse("a dict key", node)
                d = bk.dims[0]
                v = take(v, d, pos)
                if bm is not True:
                    bm = take(bm, d, pos)
                hit = both(hit, f)
            if bm is not True:
                hit = both(hit, truth(bm, node))
            if value is None:
                value, found_all = v, hit
                continue
            if type(hit) is bool:
                value = v if hit else value
            else:
                value = where_value(self.space, hit, v, value, None)
                if type(value) is vo.Poison:
                    raise vo.refuse(value.reason, node)
            found_all = either(found_all, hit)
        return value, found_all

    def dict_get(self, obj: vo.LocalDict, key: Any, node: ast.AST, default: Any) -> Any:
        if not obj.blocks:
            if type(key) is Arr or (type(key) is tuple and any(type(k) is Arr for k in key)):
                raise vo.refuse("a fixed-key dict looked up by a loop value", node)
            try:
                if key in obj.items:
                    return obj.items[key]
            except TypeError:
                raise vo.refuse("an unhashable dict key", node) from None
            if default is vo.MISSING:
                raise vo.refuse("a missing dict key", node)
            return default
        value, hit = self.dict_lookup(obj, key, node)
        if type(hit) is bool:
            if hit:
                return value
            if default is vo.MISSING:
                raise vo.refuse("a missing dict key", node)
            return default
        if default is vo.MISSING:
            mask = self.frame.mask
            missing = and_mask(mask, not_mask(hit)) if mask is not True else not_mask(hit)
            if np.any(missing.a):
                raise vo.refuse("a missing dict key", node)
            return value
        v = where_value(self.space, hit, value, default, None)
        if type(v) is vo.Poison:
            raise vo.refuse(v.reason, node)
        return v

    def dict_view(self, obj: vo.LocalDict, view: str, node: ast.AST) -> list[Any] | vo.Seq:
        if not obj.blocks:
            items = obj.items
            views: dict[str, Callable[[], Iterable[Any]]] = {
                "keys": items.keys,
                "values": items.values,
                "items": items.items,
            }
            return list(views[view]())
        if len(obj.blocks) != 1:
            raise vo.refuse("iterating over a dict written in several loops", node)
        b = obj.blocks[0]
        key = b.keys[0] if len(b.keys) == 1 else tuple(b.keys)
        elem = {"keys": key, "values": b.value, "items": (key, b.value)}[view]
        dims = tuple(sorted(k.dims[0] for k in b.keys))  # creation order = insertion order
        if len(dims) == 1 and b.mask is True:
            d = dims[0]
            h = self.space.new(self.space.sizes[d])
            return vo.Seq(h, relabel(elem, {d: h}), self.space.sizes[d], False)
        seq = self.ops.flatten(elem, b.mask, dims)
        return vo.Seq(seq.dim, seq.elem, seq.n, False)

    def contains(self, a: Any, b: Any, negate: bool, node: ast.AST) -> Any:
        """`a in b` (`a not in b` when negate)."""
        hit: Any
        if type(b) is vo.Table:
            index = self.ctx.taxi_index if b.kind == "taxi" else self.ctx.passenger_index
            hit = found(index, a, node)
        elif type(b) is vo.LocalDict and not b.blocks and type(a) is not Arr:
            hit = a in b.items
        elif type(b) is vo.LocalDict and b.blocks:
            hit = self.dict_lookup(b, a, node)[1]
        elif type(b) in (list, tuple) and type(a) is not Arr:
            if any(type(x) not in (int, float, bool, str) for x in b):
                raise vo.refuse("`in` a list of values", node)
            hit = a in b
        else:
            raise vo.refuse("`in`", node)
        if type(hit) is bool:
            return hit is not negate
        return not_mask(hit) if negate else hit

    # iteration ------------------------------------------------------------------------------
    def iterable(self, obj: Any, node: ast.AST) -> list[Any] | vo.Seq:
        """A concrete list to unroll, or a sequence to make a dimension of."""
        t = type(obj)
        if t is vo.Once:
            return self.iterable(obj.take(node), node)
        if t is vo.Seq:
            if set(vo.dims_in(obj.elem)) - {obj.dim}:
                raise vo.refuse("a loop over a sequence that depends on another loop", node)
            return cast(vo.Seq, obj)
        if t is vo.Table:
            return self.ops.table_seq(obj.kind, "keys")
        if obj is vo.YTAB:
            return self.ops.y_seq("keys")
        if t is vo.SymRange:
            return cast(vo.SymRange, obj).seq(self.space)
        if t is range:
            return list(obj)
        if t in (list, tuple):
            if any(type(v) is vo.Chunk for v in obj):
                raise vo.refuse("iterating over a list built in a loop", node)
            if len(obj) > 10 * vo.MAX_UNROLL:
                raise vo.refuse("a long list", node)
            return list(obj)
        if t is vo.LocalDict:
            return self.dict_view(obj, "keys", node)
        if t is str:
            raise vo.refuse("iterating over a string", node)
        raise vo.refuse(f"iterating over {t.__name__}", node)

    def items_of(self, obj: Any, node: ast.AST) -> list[Item]:
        """The elements of anything `sum`/`max`/`quicksum` may take, as (value, mask, dims)."""
        if type(obj) is vo.Gen:
            return vo.Once.once(obj, self.frame.env, node)
        if type(obj) is vo.Once:
            obj = obj.take(node)
        if type(obj) in (list, tuple):
            out: list[Item] = []
            for v in obj:
                if type(v) is vo.Chunk:
                    if set(v.dims) & set(self.frame.loops):
                        raise vo.refuse("a list built in a loop is used inside that loop", node)
                    out.append((v.value, v.mask, v.dims))
                else:
                    out.append((v, True, ()))
            return out
        it = self.iterable(obj, node)
        if isinstance(it, list):
            return [(v, True, ()) for v in it]
        return [(it.elem, True, (it.dim,))]
