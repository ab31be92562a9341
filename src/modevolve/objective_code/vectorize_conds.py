"""Conditions of the vectorising compiler: truth values, boolean masks over loop dimensions,
`and`/`or`/`not`, comparisons, `in` and `x if c else y`, as a mixin of `vectorize._Vectorizer`."""

from __future__ import annotations

import ast
from typing import Any

import numpy as np

from modevolve.objective_code.vectorize_objects import (
    FORMS,
    NP_CMP,
    NUMS,
    PY_CMP,
    Chunk,
    LocalDict,
    Poison,
    Table,
    refuse,
)
from modevolve.objective_code.vectorize_step import Index
from modevolve.objective_code.vectorize_values import Arr, binop, expand, union


class Conds:
    """Conditions as masks (needs the state and expressions of `_Vectorizer`)."""

    # conditions -----------------------------------------------------------------------------
    def truth(self, v: Any, node: ast.AST) -> bool | Arr:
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

    def and_mask(self, m: Any, c: Any) -> Any:
        if m is True:
            return c
        if c is True:
            return m
        dims = union(m.dims, c.dims)
        return Arr(np.logical_and(expand(m, dims), expand(c, dims)), dims)

    def not_mask(self, c: Arr) -> Arr:
        return Arr(~c.a, c.dims)

    def or_masks(self, ms: list[Any]) -> Any:
        if any(m is True for m in ms):
            return True
        out = ms[0]
        for m in ms[1:]:
            dims = union(out.dims, m.dims)
            out = Arr(np.logical_or(expand(out, dims), expand(m, dims)), dims)
        return out

    def e_BoolOp(self, node: ast.BoolOp) -> Any:
        is_and = isinstance(node.op, ast.And)
        return self._boolop(node.values, is_and, node)

    def _boolop(self, values: list[ast.expr], is_and: bool, node: ast.AST) -> Any:
        first = self.expr(values[0])
        if len(values) == 1:
            return first
        t = self.truth(first, node)
        if type(t) is bool:
            if t is not is_and:
                return first
            return self._boolop(values[1:], is_and, node)
        saved = self.mask
        self.mask = self.and_mask(saved, t if is_and else self.not_mask(t))
        try:
            rest = self._boolop(values[1:], is_and, node)
        finally:
            self.mask = saved
        if type(rest) in FORMS or type(first) in FORMS:
            raise refuse("and/or with expressions", node)
        return self.where(t, rest, first) if is_and else self.where(t, first, rest)

    def e_Compare(self, node: ast.Compare) -> Any:
        left = self.expr(node.left)
        result: Any = True
        saved = self.mask
        try:
            for op, comp in zip(node.ops, node.comparators, strict=True):
                right = self.expr(comp)
                r = self.compare(type(op), left, right, node)
                if type(r) is bool:
                    if not r:
                        return False
                else:
                    result = r if result is True else self.and_mask(result, r)
                    self.mask = self.and_mask(self.mask, r)
                left = right
        finally:
            self.mask = saved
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
            return self.contains(a, b, op is ast.NotIn, node)
        concrete = (*NUMS, str, type(None))
        if ta in concrete and tb in concrete:
            return PY_CMP[op](a, b)
        if ta in (list, tuple) and tb in (list, tuple) and op in (ast.Eq, ast.NotEq):
            if any(type(x) not in concrete for x in (*a, *b)):
                raise refuse("comparing lists of values", node)
            return PY_CMP[op](a, b)
        raise refuse(f"comparing {ta.__name__} and {tb.__name__}", node)

    def contains(self, a: Any, b: Any, negate: bool, node: ast.AST) -> Any:
        found: Any
        if type(b) is Table:
            index = self.taxi_index if b.kind == "taxi" else self.passenger_index
            found = self.found(index, a, node)
        elif type(b) is LocalDict and not b.blocks and type(a) is not Arr:
            found = a in b.items
        elif type(b) is LocalDict and b.blocks:
            found = self.dict_lookup(b, a, node)[1]
        elif type(b) in (list, tuple) and type(a) is not Arr:
            if any(type(x) not in (int, float, bool, str) for x in b):
                raise refuse("`in` a list of values", node)
            found = a in b
        else:
            raise refuse("`in`", node)
        if type(found) is bool:
            return found is not negate
        return self.not_mask(found) if negate else found

    def found(self, index: Index, key: Any, node: ast.AST) -> Any:
        if type(key) in (int, float):
            return bool(index.find(np.array([key]))[1][0])
        if type(key) is not Arr:
            raise refuse("`in` with a non-number", node)
        return Arr(index.find(key.a)[1], key.dims)

    def e_IfExp(self, node: ast.IfExp) -> Any:
        c = self.truth(self.expr(node.test), node)
        if type(c) is bool:
            return self.expr(node.body if c else node.orelse)
        saved = self.mask
        try:
            self.mask = self.and_mask(saved, c)
            a = self.expr(node.body)
            self.mask = self.and_mask(saved, self.not_mask(c))
            b = self.expr(node.orelse)
        finally:
            self.mask = saved
        v = self.where_value(c, a, b, None)
        if type(v) is Poison:
            raise refuse(v.reason, node)
        return v

    def both(self, a: Any, b: Any) -> Any:
        return self._combine(a, b, False)

    def either(self, a: Any, b: Any) -> Any:
        return self._combine(a, b, True)

    def _combine(self, a: Any, b: Any, absorbing: bool) -> Any:
        """`a or b` (absorbing True) or `a and b` (absorbing False) of masks or constants."""
        if a is absorbing or b is absorbing:
            return absorbing
        if a is (not absorbing):
            return b
        if b is (not absorbing):
            return a
        return self.or_masks([a, b]) if absorbing else self.and_mask(a, b)
