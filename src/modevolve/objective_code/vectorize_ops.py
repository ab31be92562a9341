"""Operations on the symbolic values of the vectorising compiler, over one step's context:
record fields, id lookups and travel times, re-indexing of values over loop dimensions,
arithmetic (refusing what the scalar interpreter would refuse), reductions, and the lists and
sequences that comprehensions and table views make."""

from __future__ import annotations

import ast
import math
from typing import Any

import numpy as np

from modevolve.objective_code.step_fields import ARRAY_OF
from modevolve.objective_code.vectorize_conds import and_mask, masked_by
from modevolve.objective_code.vectorize_context import VectorizeContext
from modevolve.objective_code.vectorize_objects import (
    FORMS,
    MAX_UNROLL,
    NP_OP,
    NUMS,
    PY_OP,
    Block,
    Chunk,
    Gen,
    LocalDict,
    Once,
    Rec,
    Seq,
    SymRange,
    TableLen,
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
    mul_forms,
    reduce_form,
    reduce_sum,
    relabel_arr,
    relabel_form,
    scale_form,
    union,
)


def relabel(v: Any, mapping: dict[int, int]) -> Any:
    """v with its dimensions renamed by `mapping`."""
    t = type(v)
    if t is Arr:
        return relabel_arr(v, mapping)
    if t is tuple:
        return tuple(relabel(x, mapping) for x in v)
    if t is Rec:
        return Rec(v.kind, relabel_arr(v.pos, mapping))
    if t in FORMS:
        return relabel_form(v, mapping)
    if t in (list, dict, LocalDict, Seq, Chunk, Gen, Once, SymRange):
        raise NotVectorizable("a sequence of collections")
    return v


def py_arith(op: str, a: Any, b: Any, node: ast.AST | None) -> Any:
    """`a op b` of Python numbers, refusing what is too large, complex or raises."""
    if (
        op == "**"
        and type(b) is int
        and type(a) in (int, bool)
        and b > 0
        and abs(a) > 1
        and b * abs(a).bit_length() > 4096
    ):
        raise refuse("a too large integer", node)
    if op == "*" and type(a) is int and type(b) is int and a.bit_length() + b.bit_length() > 4096:
        raise refuse("a too large integer", node)
    try:
        r = PY_OP[op](a, b)
    except (ZeroDivisionError, OverflowError, ValueError) as exc:
        raise refuse(f"{type(exc).__name__} in `{op}`", node) from None
    if type(r) is complex or (type(r) is int and r.bit_length() > 4096):
        raise refuse("a complex or too large number", node)
    return r


class Ops:
    """Value operations that read the step and the current mask of `ctx`."""

    def __init__(self, ctx: VectorizeContext) -> None:
        self.ctx = ctx
        self.frame = ctx.frame
        self.space = ctx.space
        self.x = ctx.arrays

    # records and lookups --------------------------------------------------------------------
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

    def position(self, kind: str, key: Any, node: ast.AST) -> Any:
        index = self.ctx.taxi_index if kind == "taxi" else self.ctx.passenger_index
        return self.find(index, key, node, f"self.{kind} key")

    def zone_pos(self, key: Any, node: ast.AST) -> Any:
        return self.find(self.ctx.zone_index, key, node, "zone id")

    def find(self, index: Index, key: Any, node: ast.AST, what: str) -> Any:
        if type(key) in (int, float) and type(key) is not bool:
            pos, found = index.find(np.array([key]))
            if not found[0]:
                raise refuse(f"unknown {what}", node)
            return int(pos[0])
        if type(key) is not Arr:
            raise refuse(f"{what} of type {type(key).__name__}", node)
        cache = self.ctx.cache
        ck = ("find", id(index), id(key.a))
        hit = cache.get(ck)
        if hit is None:
            hit = index.find(key.a)
            cache[ck] = hit
            self.ctx.keep.append(key.a)
        pos, found = hit
        if not found.all():
            bad = Arr(~found, key.dims)
            mask = self.frame.mask
            if mask is True or np.any(and_mask(mask, bad).a):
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
        cache = self.ctx.cache
        hit = cache.get(pat)
        if hit is None:
            hit = gather(self.space, tt, [a, b])
            if type(hit) is Arr:
                hit = Arr(expand(hit, dims), dims)
            cache[pat] = hit
            self.ctx.keep.extend((a, b))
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
        mask = self.frame.mask
        if bad.any() and (mask is True or np.any(and_mask(mask, Arr(bad, key.dims)).a)):
            raise refuse("index out of range", node)
        k = np.where(bad, 0, k % max(seq.n, 1))
        return self.take(seq.elem, seq.dim, Arr(k, key.dims))

    # re-indexing ----------------------------------------------------------------------------
    def take(self, v: Any, dim: int, idx: Any) -> Any:
        """v with dimension `dim` replaced by the positions `idx` (an int or an Arr)."""
        t = type(v)
        sizes = self.space.sizes
        if t is tuple:
            return tuple(self.take(x, dim, idx) for x in v)
        if t is Rec:
            return Rec(v.kind, self.take(v.pos, dim, idx))
        if t in FORMS:
            if type(idx) is Arr and len(idx.dims) == 1 and is_range(idx.a, sizes[dim]):
                return relabel_form(v, {dim: idx.dims[0]})
            raise NotVectorizable("indexing a collection of expressions")
        same_dim = type(idx) is Arr and idx.dims == (dim,) and is_range(idx.a, sizes[dim])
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
            and is_range(idx.a, sizes[dim])
            and idx.dims[0] not in v.dims
        ):
            return Arr(v.a, tuple(idx.dims[0] if d == dim else d for d in v.dims))
        index = [idx if d == dim else Arr(np.arange(sizes[d]), (d,)) for d in v.dims]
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

    # arithmetic -----------------------------------------------------------------------------
    def arith(self, op: str, a: Any, b: Any, node: ast.AST | None) -> Any:
        ta, tb = type(a), type(b)
        if ta in NUMS and tb in NUMS:
            return py_arith(op, a, b, node)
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
            mask = self.frame.mask
            if mask is True or np.any(and_mask(mask, Arr(bad, r.dims)).a):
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
        """v under the current mask (`zero` where the iteration does not run)."""
        mask = self.frame.mask
        if mask is True:
            return v
        return masked_by(self.space, mask, v, zero)

    # lists and sequences --------------------------------------------------------------------
    def new_list(self, items: list[Any]) -> list[Any]:
        """A list literal or comprehension; inside loops it is one list per iteration."""
        scope = self.frame.scope
        if scope:
            self.ctx.list_owner[id(items)] = tuple(scope)
            self.ctx.keep.append(items)
        return items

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

    def table_seq(self, kind: str, view: str) -> Seq:
        """self.taxi / self.passenger .keys() / .values() / .items()."""
        ids = self.x.taxi_ids if kind == "taxi" else self.x.passenger_ids
        rng = self.space.taxi_range if kind == "taxi" else self.space.passenger_range
        h = self.space.new(len(ids))
        keys = Arr(ids, (h,))
        rec = Rec(kind, Arr(rng, (h,)))
        elem = {"keys": keys, "values": rec, "items": (keys, rec)}[view]
        return Seq(h, elem, TableLen(len(ids)), False)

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
