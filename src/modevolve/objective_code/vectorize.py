"""A vectorising compiler for checked objective programs: arrays instead of loops.

`vectorize(program, context)` evaluates the function body once, symbolically: a loop (or a
generator) over `self.taxi` / `self.passenger` / `range(len(...))` / lists of their keys makes a
new array dimension instead of iterating; attribute access, `self.distMatrix[a][b]`, arithmetic,
`max/min/abs`, conditions (masks) and reductions are numpy operations over those dimensions;
`self.y[v, p]` is an indicator form. Accumulation in loops (`acc += e`), appends, dicts keyed by
loop variables and the paper's `weights`/`costs` lists are followed. The result is the step's
`CanonicalObjective` (loads such as `(sum_p y[v, p]) ** 2` become one `LoadTerm`).

It never executes anything and never decides a verdict: whatever it does not cover exactly
(while loops, conditions on y, a division by zero that the scalar interpreter would refuse, ...)
raises `NotVectorizable`, and the caller falls back to the scalar interpreter.
"""

from __future__ import annotations

import ast
from typing import Any

import numpy as np

from modevolve.objective_code.allowlist import GRB_MAXIMIZE
from modevolve.objective_code.canonical import CanonicalObjective, CanonicalTooLarge
from modevolve.objective_code.context import ObjectiveContext
from modevolve.objective_code.vectorize_calls import Calls
from modevolve.objective_code.vectorize_canonical import to_canonical
from modevolve.objective_code.vectorize_conds import Conds
from modevolve.objective_code.vectorize_exprs import Exprs
from modevolve.objective_code.vectorize_objects import (
    ARITH,
    FORMS,
    MAX_UNROLL,
    NUMS,
    YTAB,
    Acc,
    Chunk,
    Gen,
    LocalDict,
    Once,
    Poison,
    Rec,
    Seq,
    SymRange,
    Table,
    TableLen,
    assigned_names,
    dims_in,
    refuse,
)
from modevolve.objective_code.vectorize_step import Index, StepArrays, StepProblem
from modevolve.objective_code.vectorize_values import (
    Arr,
    NotVectorizable,
    Space,
    add_forms,
    mask_form,
)

__all__ = ["NotVectorizable", "StepArrays", "vectorize"]


def vectorize(program: Any, context: Any) -> CanonicalObjective:
    """The step's canonical objective (minimised); NotVectorizable when not covered.

    `context` is an `ObjectiveContext` (its y is not used), a `StepArrays`, or an
    `AssignmentProblem` (the cheapest: no per-zone Python objects are built)."""
    if isinstance(context, StepArrays):
        arrays = context
    elif isinstance(context, ObjectiveContext):
        arrays = StepArrays.from_context(context)
    elif isinstance(context, StepProblem):
        arrays = StepArrays.from_problem(context)
    else:
        raise TypeError(f"vectorize needs a step, not {type(context).__name__}")
    checked = program.compiled.checked
    if checked.entry.returns or checked.params:
        raise NotVectorizable("not a dynamic_obj_func objective")
    with np.errstate(all="ignore"):
        try:
            run = _Vectorizer(checked, arrays)
            return run.run(tuple(program.notes))
        except (NotVectorizable, CanonicalTooLarge):
            raise  # too many pairwise products: refused, not interpreted term by term
        except (RecursionError, MemoryError):
            raise NotVectorizable("the program is too large to vectorise") from None
        except Exception as exc:  # a construct this compiler mishandles: the scalar path decides
            raise NotVectorizable(f"internal {type(exc).__name__}: {str(exc)[:120]}") from None


# ------------------------------------------------------------------------------------------------
# the evaluator


class _Vectorizer(Exprs, Conds, Calls):
    """One evaluation of a checked program over one step: statements and loops here,
    expressions in `Exprs`, conditions in `Conds`, dicts and calls in `Calls`."""

    def __init__(self, checked: Any, arrays: StepArrays) -> None:
        self.checked = checked
        self.globals: dict[str, str] = checked.globals
        self.assigned = checked.assigned
        self.x = arrays
        self.space = Space(arrays.n_taxis, arrays.n_passengers)
        self.env: dict[str, Any] = {}
        self.mask: Any = True
        self.loops: list[int] = []
        self.scope: list[int] = []  # dimensions of the loops and generators being evaluated
        self.list_owner: dict[int, tuple[int, ...]] = {}  # lists created inside loops
        self.calls: list[tuple[Any, int, int]] = []
        self.notes: list[str] = []
        self.cache: dict[Any, Any] = {}
        self.keep: list[Any] = []
        self.taxi_index = Index(arrays.taxi_ids, self.space.taxi_range)
        self.passenger_index = Index(arrays.passenger_ids, self.space.passenger_range)
        self.zone_index = arrays.index("zone")
        self.assigned_in: dict[int, set[str]] = {}

    # driver ---------------------------------------------------------------------------------
    def run(self, program_notes: tuple[str, ...]) -> CanonicalObjective:
        sig = self.block(self.checked.function.body)
        if sig in ("break", "continue"):
            raise NotVectorizable("break/continue outside a loop")
        if not self.calls:
            raise NotVectorizable("no setObjective call")
        if len(self.calls) > 1:
            self.notes.append(
                f"setObjective was called {len(self.calls)} times; the last call (line "
                f"{self.calls[-1][2]}) is used"
            )
        expr, sense, _ = self.calls[-1]
        if sense == GRB_MAXIMIZE:
            self.notes.append("the objective is maximised (gb.GRB.MAXIMIZE)")
        if type(expr) is Arr or dims_in(expr):
            raise NotVectorizable("the objective depends on a loop variable")
        if type(expr) not in FORMS and type(expr) not in NUMS:
            raise NotVectorizable("setObjective of something that is not an expression")
        notes = tuple(dict.fromkeys((*program_notes, *self.notes)))
        sign = -1.0 if sense == GRB_MAXIMIZE else 1.0
        return to_canonical(self.space, expr, sign, notes)

    # statements -----------------------------------------------------------------------------
    def block(self, stmts: list[ast.stmt]) -> str | None:
        for s in stmts:
            if self.mask is not True and not np.any(self.mask.a):
                return None  # every iteration has continued: the rest never runs
            sig = self.stmt(s)
            if sig is not None:
                return sig
        return None

    def stmt(self, node: ast.stmt) -> str | None:
        if isinstance(node, ast.Assign):
            if len(node.targets) == 1 and self._accumulate(node.targets[0], node.value):
                return None
            value = self.expr(node.value)
            for t in node.targets:
                self.store(t, value)
            return None
        if isinstance(node, ast.AnnAssign):
            if node.value is not None:
                self.store(node.target, self.expr(node.value))
            return None
        if isinstance(node, ast.AugAssign):
            self.augassign(node)
            return None
        if isinstance(node, ast.Expr):
            if isinstance(node.value, ast.Constant):
                return None
            self.expr(node.value)
            return None
        if isinstance(node, ast.For):
            return self.for_(node)
        if isinstance(node, ast.If):
            return self.if_(node)
        if isinstance(node, ast.Pass):
            return None
        if isinstance(node, ast.Continue):
            return "continue"
        if isinstance(node, ast.Break):
            if self.loops:
                raise refuse("break in a loop over taxis or passengers", node)
            return "break"
        if isinstance(node, ast.Return):
            if self.loops or self.mask is not True:
                raise refuse("return inside a loop", node)
            if node.value is not None:
                self.expr(node.value)
            return "return"
        raise refuse(f"statement {type(node).__name__}", node)

    def store(self, target: ast.expr, value: Any) -> None:
        if isinstance(target, ast.Name):
            self.env[target.id] = value
        elif isinstance(target, ast.Tuple | ast.List):
            parts = self.unpack(value, len(target.elts), target)
            for t, v in zip(target.elts, parts, strict=True):
                self.store(t, v)
        elif isinstance(target, ast.Subscript):
            self.set_item(self.expr(target.value), self.expr(target.slice), value, target)
        else:
            raise refuse("assignment target", target)

    def unpack(self, value: Any, n: int, node: ast.AST) -> list[Any]:
        if type(value) in (tuple, list) and len(value) == n:
            if any(type(v) is Chunk for v in value):
                raise refuse("unpacking a list built in a loop", node)
            return list(value)
        raise refuse("unpacking", node)

    def _accumulate(self, target: ast.expr, value: ast.expr) -> bool:
        """`acc = acc + e` / `acc = e + acc` / `acc = acc - e` on a loop accumulator."""
        if not isinstance(target, ast.Name) or not isinstance(value, ast.BinOp):
            return False
        cur = self.env.get(target.id)
        if type(cur) is not Acc or not isinstance(value.op, ast.Add | ast.Sub):
            return False
        left, right = value.left, value.right
        if isinstance(left, ast.Name) and left.id == target.id:
            other, sign = right, 1.0 if isinstance(value.op, ast.Add) else -1.0
        elif (
            isinstance(right, ast.Name) and right.id == target.id and isinstance(value.op, ast.Add)
        ):
            other, sign = left, 1.0
        else:
            return False
        self.env[target.id] = self.acc_add(cur, self.expr(other), sign)
        return True

    def acc_add(self, acc: Acc, inc: Any, sign: float) -> Acc:
        inc = self.masked(inc, 0.0)
        if sign < 0:
            inc = self.neg(inc)
        return Acc(acc.base, (*acc.incs, inc), acc.dim)

    def augassign(self, node: ast.AugAssign) -> None:
        op = ARITH[type(node.op)]
        target = node.target
        if isinstance(target, ast.Name):
            cur = self.env.get(target.id)
            if type(cur) is Acc:
                if op not in ("+", "-"):
                    raise refuse(f"`{op}=` on a loop accumulator", node)
                self.env[target.id] = self.acc_add(
                    cur, self.expr(node.value), 1.0 if op == "+" else -1.0
                )
                return
            cur = self.load(target.id, node)
            value = self.expr(node.value)
            if type(cur) is list and op == "+" and type(value) in (list, tuple):
                if self.loops or self.mask is not True:
                    raise refuse("extending a list inside a loop", node)
                cur.extend(value)  # in place, as Python's += on a list
                return
            self.env[target.id] = self.arith(op, cur, value, node)
            return
        if isinstance(target, ast.Subscript):
            obj = self.expr(target.value)
            key = self.expr(target.slice)
            cur = self.get_item(obj, key, node)
            self.set_item(obj, key, self.arith(op, cur, self.expr(node.value), node), node)
            return
        raise refuse("augmented assignment target", node)

    def if_(self, node: ast.If) -> str | None:
        c = self.truth(self.expr(node.test), node)
        if type(c) is bool:
            return self.block(node.body if c else node.orelse)
        prior, env0 = self.mask, self.env
        masks: list[Any] = []
        envs: list[dict[str, Any] | None] = []
        for m, body in ((self.and_mask(prior, c), node.body),
                        (self.and_mask(prior, self.not_mask(c)), node.orelse)):  # fmt: skip
            if not np.any(m.a):  # no iteration takes this branch
                masks.append(None)
                envs.append(None)
                continue
            self.env, self.mask = dict(env0), m
            sig = self.block(body) if body else None
            if sig in ("break", "return"):
                raise refuse(f"{sig} under a condition on taxis or passengers", node)
            masks.append(None if sig == "continue" else self.mask)
            envs.append(self.env)
        live = [m for m in masks if m is not None]
        if live:
            self.mask = self.or_masks(live)
        else:
            self.mask = self.and_mask(prior, Arr(np.zeros_like(c.a), c.dims))
        eb, ee = envs
        if eb is None or ee is None:
            self.env = eb if ee is None else ee
            if self.env is None:
                self.env = env0
        else:
            self.env = self.merge(c, eb, ee, env0)
        return None

    def merge(self, c: Arr, eb: dict, ee: dict, e0: dict) -> dict:
        out: dict[str, Any] = {}
        for name in eb.keys() | ee.keys():
            vb, ve = eb.get(name, Poison), ee.get(name, Poison)
            if vb is ve:
                out[name] = vb
            elif vb is Poison or ve is Poison:
                out[name] = Poison(f"`{name}` is assigned under a condition only")
            else:
                out[name] = self.where_value(c, vb, ve, e0.get(name))
        return out

    def where_value(self, c: Arr, a: Any, b: Any, old: Any) -> Any:
        ta, tb = type(a), type(b)
        if ta is Acc or tb is Acc:
            if ta is Acc and tb is Acc and type(old) is Acc and a.base is b.base is old.base:
                n = len(old.incs)
                return Acc(old.base, (*old.incs, *a.incs[n:], *b.incs[n:]), old.dim)
            return Poison("an accumulator is reassigned under a condition")
        if ta in FORMS or tb in FORMS:
            fa = mask_form(self.space, a, c) if ta in FORMS else self.where(c, a, 0.0)
            fb = self.masked_form(self.not_mask(c), b)
            return add_forms(self.space, fa, fb)
        if (ta is Arr or ta in NUMS) and (tb is Arr or tb in NUMS):
            return self.where(c, a, b)
        if ta is Rec and tb is Rec and a.kind == b.kind:
            return Rec(a.kind, self.where(c, a.pos, b.pos))
        if ta is tuple and tb is tuple and len(a) == len(b):
            return tuple(self.where_value(c, x, y, None) for x, y in zip(a, b, strict=True))
        return Poison("a value assigned differently under a condition")

    def masked_form(self, m: Arr, v: Any) -> Any:
        if type(v) in FORMS:
            return mask_form(self.space, v, m)
        return self.where(m, v, 0.0)

    def for_(self, node: ast.For) -> str | None:
        if node.orelse:
            raise refuse("for ... else", node)
        it = self.iterable(self.expr(node.iter), node)
        if type(it) is list:
            prior = self.mask  # a `continue` under a condition narrows it for one iteration
            for item in it:
                self.mask = prior
                self.store(node.target, item)
                sig = self.block(node.body)
                if sig == "break":
                    break
                if sig == "return":
                    return sig
            self.mask = prior
            return None
        seq: Seq = it
        if seq.n == 0:
            return None
        d = self.space.new(seq.n)
        item = self.relabel(seq.elem, {seq.dim: d})
        key = id(node)
        if key not in self.assigned_in:
            self.assigned_in[key] = assigned_names(node.body) | assigned_names(
                [ast.Expr(node.target)]
            )
        env0 = self.env
        env = dict(env0)
        for name in self.assigned_in[key]:
            if name in env0:
                env[name] = Acc(env0[name], (), d)
        self.env, prior = env, self.mask
        self.loops.append(d)
        self.scope.append(d)
        self.store(node.target, item)
        sig = self.block(node.body)
        if sig in ("break", "return"):
            raise refuse(f"{sig} in a loop over taxis or passengers", node)
        self.loops.pop()
        self.scope.pop()
        self.mask = prior
        out = {}
        for name, v in self.env.items():
            if type(v) is Acc and v.dim == d:
                total: Any = 0.0
                for inc in v.incs:
                    total = self.add(total, inc)
                total = self.reduce(total, (d,))
                base = v.base
                out[name] = (
                    Acc(base.base, (*base.incs, total), base.dim)
                    if type(base) is Acc
                    else (self.add(base, total) if v.incs else base)
                )
            elif d in dims_in(v) or (type(v) is list and d in self.list_owner.get(id(v), ())):
                out[name] = Poison(f"`{name}` holds a loop variable's value after the loop")
            else:
                out[name] = v
        self.env = out
        return None

    # iteration ------------------------------------------------------------------------------
    def iterable(self, obj: Any, node: ast.AST) -> list[Any] | Seq:
        """A concrete list to unroll, or a sequence to make a dimension of."""
        t = type(obj)
        if t is Once:
            return self.iterable(obj.take(node), node)
        if t is Seq:
            if set(dims_in(obj.elem)) - {obj.dim}:
                raise refuse("a loop over a sequence that depends on another loop", node)
            return obj
        if t is Table:
            return self.table_seq(obj.kind, "keys")
        if obj is YTAB:
            return self.y_seq("keys")
        if t is SymRange:
            return obj.seq(self)
        if t is range:
            return list(obj)
        if t in (list, tuple):
            if any(type(v) is Chunk for v in obj):
                raise refuse("iterating over a list built in a loop", node)
            if len(obj) > 10 * MAX_UNROLL:
                raise refuse("a long list", node)
            return list(obj)
        if t is LocalDict:
            return self.dict_view(obj, "keys", node)
        if t is str:
            raise refuse("iterating over a string", node)
        raise refuse(f"iterating over {t.__name__}", node)

    def table_seq(self, kind: str, view: str) -> Seq:
        ids = self.x.taxi_ids if kind == "taxi" else self.x.passenger_ids
        rng = self.space.taxi_range if kind == "taxi" else self.space.passenger_range
        h = self.space.new(len(ids))
        keys = Arr(ids, (h,))
        rec = Rec(kind, Arr(rng, (h,)))
        elem = {"keys": keys, "values": rec, "items": (keys, rec)}[view]
        return Seq(h, elem, TableLen(len(ids)), False)

    def new_list(self, items: list[Any]) -> list[Any]:
        """A list literal or comprehension; inside loops it is one list per iteration."""
        if self.scope:
            self.list_owner[id(items)] = tuple(self.scope)
            self.keep.append(items)
        return items

    def generators(
        self,
        gens: list[ast.comprehension],
        i: int,
        env: dict,
        mask: Any,
        dims: tuple[int, ...],
        base: tuple[int, ...] | None = None,
    ) -> list[tuple[dict, Any, tuple[int, ...]]]:
        """Branches (env, mask, new dimensions) of nested generators."""
        if i == len(gens):
            return [(env, mask, dims)]
        base = tuple(self.scope) if base is None else base
        g = gens[i]
        saved = self.env, self.mask, self.scope
        self.env, self.mask, self.scope = env, mask, [*base, *dims]
        try:
            it = self.iterable(self.expr(g.iter), g.iter)
            out = []
            if type(it) is list:
                items = [(item, ()) for item in it]
            else:
                d = self.space.new(it.n)
                items = [(self.relabel(it.elem, {it.dim: d}), (d,))] if it.n else []
            for item, new in items:
                self.env, self.mask = dict(env), mask
                self.scope = [*base, *dims, *new]
                self.store(g.target, item)
                keep = True
                for cond in g.ifs:
                    c = self.truth(self.expr(cond), cond)
                    if type(c) is bool:
                        if not c:
                            keep = False
                            break
                    else:
                        self.mask = self.and_mask(self.mask, c)
                if keep:
                    out.extend(self.generators(gens, i + 1, self.env, self.mask, dims + new, base))
            return out
        finally:
            self.env, self.mask, self.scope = saved

    def each(self, node: ast.AST) -> list[tuple[Any, Any, tuple[int, ...]]]:
        """(value, mask, dims) of a generator expression / comprehension's element."""
        elt = node.elt  # type: ignore[attr-defined]
        gens = node.generators  # type: ignore[attr-defined]
        out = []
        base = tuple(self.scope)
        for env, mask, dims in self.generators(gens, 0, self.env, self.mask, ()):
            saved = self.env, self.mask, self.scope
            self.env, self.mask, self.scope = env, mask, [*base, *dims]
            try:
                out.append((self.expr(elt), mask, dims))
            finally:
                self.env, self.mask, self.scope = saved
        return out

    def items_of(self, obj: Any, node: ast.AST) -> list[tuple[Any, Any, tuple[int, ...]]]:
        """The elements of anything `sum`/`max`/`quicksum` may take, as (value, mask, dims)."""
        if type(obj) is Gen:
            return Once.once(obj, self.env, node)
        if type(obj) is Once:
            obj = obj.take(node)
        if type(obj) in (list, tuple):
            out = []
            for v in obj:
                if type(v) is Chunk:
                    if set(v.dims) & set(self.loops):
                        raise refuse("a list built in a loop is used inside that loop", node)
                    out.append((v.value, v.mask, v.dims))
                else:
                    out.append((v, True, ()))
            return out
        it = self.iterable(obj, node)
        if type(it) is list:
            return [(v, True, ()) for v in it]
        return [(it.elem, True, (it.dim,))]
