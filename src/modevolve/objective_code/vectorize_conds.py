"""Conditions of the vectorising compiler: truth values, boolean masks over loop dimensions,
their `and`/`or`/`not`, and values chosen or zeroed by a mask (`x if c else y`, a name assigned
in both branches of an `if`). Functions of their arguments (and the step's `Space`)."""

from __future__ import annotations

import ast
from typing import Any

import numpy as np

from modevolve.objective_code.vectorize_objects import (
    FORMS,
    NUMS,
    Acc,
    Chunk,
    Poison,
    Rec,
    refuse,
)
from modevolve.objective_code.vectorize_step import Index
from modevolve.objective_code.vectorize_values import (
    Arr,
    NotVectorizable,
    Space,
    add_forms,
    expand,
    mask_form,
    union,
    where,
)


def truth(v: Any, node: ast.AST) -> bool | Arr:
    """A Python truth value, or the boolean `Arr` of where v is true."""
    t = type(v)
    if t in NUMS:
        return bool(v)
    if t is Arr:
        return Arr(v.a if v.a.dtype == bool else v.a != 0, v.dims)
    if t in FORMS:
        raise refuse("a condition on an expression with decision variables", node)
    if t in (list, tuple, str) and not any(type(x) is Chunk for x in v):
        return bool(v)
    if v is None:
        return False
    raise refuse(f"the truth of a {t.__name__}", node)


def and_mask(m: Any, c: Any) -> Any:
    if m is True:
        return c
    if c is True:
        return m
    dims = union(m.dims, c.dims)
    return Arr(np.logical_and(expand(m, dims), expand(c, dims)), dims)


def not_mask(c: Arr) -> Arr:
    return Arr(~c.a, c.dims)


def or_masks(ms: list[Any]) -> Any:
    if any(m is True for m in ms):
        return True
    out = ms[0]
    for m in ms[1:]:
        dims = union(out.dims, m.dims)
        out = Arr(np.logical_or(expand(out, dims), expand(m, dims)), dims)
    return out


def both(a: Any, b: Any) -> Any:
    """`a and b` of masks or constants."""
    return combine(a, b, False)


def either(a: Any, b: Any) -> Any:
    """`a or b` of masks or constants."""
    return combine(a, b, True)


def combine(a: Any, b: Any, absorbing: bool) -> Any:
    """`a or b` (absorbing True) or `a and b` (absorbing False) of masks or constants."""
    if a is absorbing or b is absorbing:
        return absorbing
    if a is (not absorbing):
        return b
    if b is (not absorbing):
        return a
    return or_masks([a, b]) if absorbing else and_mask(a, b)


def found(index: Index, key: Any, node: ast.AST) -> Any:
    """Whether `key` (a number or an Arr) is among the keys of `index`."""
    if type(key) in (int, float):
        return bool(index.find(np.array([key]))[1][0])
    if type(key) is not Arr:
        raise refuse("`in` with a non-number", node)
    return Arr(index.find(key.a)[1], key.dims)


def masked_by(space: Space, m: Any, v: Any, zero: float) -> Any:
    """v where m, `zero` (0 for forms) elsewhere."""
    if m is True:
        return v
    if type(v) in FORMS:
        return mask_form(space, v, m)
    if type(v) is Arr or type(v) in NUMS:
        return where(space, m, v, zero)
    raise NotVectorizable(f"a {type(v).__name__} under a condition")


def masked_form(space: Space, m: Arr, v: Any) -> Any:
    if type(v) in FORMS:
        return mask_form(space, v, m)
    return where(space, m, v, 0.0)


def where_value(space: Space, c: Arr, a: Any, b: Any, old: Any) -> Any:
    """a where c, b elsewhere (`old`: the value before the branches, for accumulators); a
    `Poison` where the two cannot be merged."""
    ta, tb = type(a), type(b)
    if ta is Acc or tb is Acc:
        if ta is Acc and tb is Acc and type(old) is Acc and a.base is b.base is old.base:
            n = len(old.incs)
            return Acc(old.base, (*old.incs, *a.incs[n:], *b.incs[n:]), old.dim)
        return Poison("an accumulator is reassigned under a condition")
    if ta in FORMS or tb in FORMS:
        fa = mask_form(space, a, c) if ta in FORMS else where(space, c, a, 0.0)
        fb = masked_form(space, not_mask(c), b)
        return add_forms(space, fa, fb)
    if (ta is Arr or ta in NUMS) and (tb is Arr or tb in NUMS):
        return where(space, c, a, b)
    if ta is Rec and tb is Rec and a.kind == b.kind:
        return Rec(a.kind, where(space, c, a.pos, b.pos))
    if ta is tuple and tb is tuple and len(a) == len(b):
        return tuple(where_value(space, c, x, y, None) for x, y in zip(a, b, strict=True))
    return Poison("a value assigned differently under a condition")
