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

Each file builds on the ones before it: `vectorize_values` (arrays and y-forms),
`vectorize_objects` (what `self` and local collections are), `vectorize_context` (the shared
state), `vectorize_conds` (masks), `vectorize_ops` (value operations), `vectorize_dicts`
(subscripts, dicts, iteration), `vectorize_calls` (calls), `vectorize_exprs` (expressions),
and here the statements; `vectorize_canonical` turns the result into the canonical form.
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
from modevolve.objective_code.vectorize_conds import (
    and_mask,
    not_mask,
    or_masks,
    truth,
    where_value,
)
from modevolve.objective_code.vectorize_context import VectorizeContext
from modevolve.objective_code.vectorize_dicts import Dicts
from modevolve.objective_code.vectorize_exprs import Exprs
from modevolve.objective_code.vectorize_objects import (
    ARITH,
    FORMS,
    NUMS,
    Acc,
    Poison,
    assigned_names,
    dims_in,
    refuse,
)
from modevolve.objective_code.vectorize_ops import Ops, relabel
from modevolve.objective_code.vectorize_step import StepArrays, StepProblem
from modevolve.objective_code.vectorize_values import Arr, NotVectorizable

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
            return Statements(VectorizeContext.build(checked, arrays)).run(tuple(program.notes))
        except (NotVectorizable, CanonicalTooLarge):
            raise  # too many pairwise products: refused, not interpreted term by term
        except (RecursionError, MemoryError):
            raise NotVectorizable("the program is too large to vectorise") from None
        except Exception as exc:  # a construct this compiler mishandles: the scalar path decides
            raise NotVectorizable(f"internal {type(exc).__name__}: {str(exc)[:120]}") from None


# ------------------------------------------------------------------------------------------------
# the evaluator


class Statements:
    """One evaluation of a checked program over one step: statements and loops here, the
    translators below (`Exprs`, `Calls`, `Dicts`, `Ops`) built over the same context."""

    def __init__(self, ctx: VectorizeContext) -> None:
        self.ctx = ctx
        self.frame = ctx.frame
        self.space = ctx.space
        self.ops = Ops(ctx)
        self.dicts = Dicts(ctx, self.ops)
        self.exprs = Exprs(ctx, self.ops, self.dicts, Calls(ctx, self.ops, self.dicts))

    # driver ---------------------------------------------------------------------------------
    def run(self, program_notes: tuple[str, ...]) -> CanonicalObjective:
        sig = self.block(self.ctx.checked.function.body)
        if sig in ("break", "continue"):
            raise NotVectorizable("break/continue outside a loop")
        calls, notes = self.ctx.objectives, self.ctx.notes
        if not calls:
            raise NotVectorizable("no setObjective call")
        if len(calls) > 1:
            notes.append(
                f"setObjective was called {len(calls)} times; the last call (line "
                f"{calls[-1][2]}) is used"
            )
        expr, sense, _ = calls[-1]
        if sense == GRB_MAXIMIZE:
            notes.append("the objective is maximised (gb.GRB.MAXIMIZE)")
        if type(expr) is Arr or dims_in(expr):
            raise NotVectorizable("the objective depends on a loop variable")
        if type(expr) not in FORMS and type(expr) not in NUMS:
            raise NotVectorizable("setObjective of something that is not an expression")
        sign = -1.0 if sense == GRB_MAXIMIZE else 1.0
        return to_canonical(self.space, expr, sign, tuple(dict.fromkeys((*program_notes, *notes))))

    # statements -----------------------------------------------------------------------------
    def block(self, stmts: list[ast.stmt]) -> str | None:
        for s in stmts:
            if self.frame.mask is not True and not np.any(self.frame.mask.a):
                return None  # every iteration has continued: the rest never runs
            sig = self.stmt(s)
            if sig is not None:
                return sig
        return None

    def stmt(self, node: ast.stmt) -> str | None:
        if isinstance(node, ast.Assign):
            if len(node.targets) == 1 and self.accumulate(node.targets[0], node.value):
                return None
            value = self.exprs.expr(node.value)
            for t in node.targets:
                self.exprs.store(t, value)
            return None
        if isinstance(node, ast.AnnAssign):
            if node.value is not None:
                self.exprs.store(node.target, self.exprs.expr(node.value))
            return None
        if isinstance(node, ast.AugAssign):
            self.augassign(node)
            return None
        if isinstance(node, ast.Expr):
            if isinstance(node.value, ast.Constant):
                return None
            self.exprs.expr(node.value)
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
            if self.frame.loops:
                raise refuse("break in a loop over taxis or passengers", node)
            return "break"
        if isinstance(node, ast.Return):
            if self.frame.loops or self.frame.mask is not True:
                raise refuse("return inside a loop", node)
            if node.value is not None:
                self.exprs.expr(node.value)
            return "return"
        raise refuse(f"statement {type(node).__name__}", node)

    def accumulate(self, target: ast.expr, value: ast.expr) -> bool:
        """`acc = acc + e` / `acc = e + acc` / `acc = acc - e` on a loop accumulator."""
        if not isinstance(target, ast.Name) or not isinstance(value, ast.BinOp):
            return False
        cur = self.frame.env.get(target.id)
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
        self.frame.env[target.id] = self.acc_add(cur, self.exprs.expr(other), sign)
        return True

    def acc_add(self, acc: Acc, inc: Any, sign: float) -> Acc:
        inc = self.ops.masked(inc, 0.0)
        if sign < 0:
            inc = self.ops.neg(inc)
        return Acc(acc.base, (*acc.incs, inc), acc.dim)

    def augassign(self, node: ast.AugAssign) -> None:
        op = ARITH[type(node.op)]
        target = node.target
        if isinstance(target, ast.Name):
            cur = self.frame.env.get(target.id)
            if type(cur) is Acc:
                if op not in ("+", "-"):
                    raise refuse(f"`{op}=` on a loop accumulator", node)
                self.frame.env[target.id] = self.acc_add(
                    cur, self.exprs.expr(node.value), 1.0 if op == "+" else -1.0
                )
                return
            cur = self.exprs.load(target.id, node)
            value = self.exprs.expr(node.value)
            if type(cur) is list and op == "+" and type(value) in (list, tuple):
                if self.frame.loops or self.frame.mask is not True:
                    raise refuse("extending a list inside a loop", node)
                cur.extend(value)  # in place, as Python's += on a list
                return
            self.frame.env[target.id] = self.ops.arith(op, cur, value, node)
            return
        if isinstance(target, ast.Subscript):
            obj = self.exprs.expr(target.value)
            key = self.exprs.expr(target.slice)
            cur = self.dicts.get_item(obj, key, node)
            self.dicts.set_item(
                obj, key, self.ops.arith(op, cur, self.exprs.expr(node.value), node), node
            )
            return
        raise refuse("augmented assignment target", node)

    def if_(self, node: ast.If) -> str | None:
        c = truth(self.exprs.expr(node.test), node)
        if type(c) is bool:
            return self.block(node.body if c else node.orelse)
        prior, env0 = self.frame.mask, self.frame.env
        masks: list[Any] = []
        envs: list[dict[str, Any] | None] = []
        for m, body in ((and_mask(prior, c), node.body),
                        (and_mask(prior, not_mask(c)), node.orelse)):  # fmt: skip
            if not np.any(m.a):  # no iteration takes this branch
                masks.append(None)
                envs.append(None)
                continue
            self.frame.env, self.frame.mask = dict(env0), m
            sig = self.block(body) if body else None
            if sig in ("break", "return"):
                raise refuse(f"{sig} under a condition on taxis or passengers", node)
            masks.append(None if sig == "continue" else self.frame.mask)
            envs.append(self.frame.env)
        live = [m for m in masks if m is not None]
        if live:
            self.frame.mask = or_masks(live)
        else:
            self.frame.mask = and_mask(prior, Arr(np.zeros_like(c.a), c.dims))
        eb, ee = envs
        if eb is None or ee is None:
            picked = eb if ee is None else ee
            self.frame.env = env0 if picked is None else picked
        else:
            self.frame.env = self.merge(c, eb, ee, env0)
        return None

    def merge(
        self, c: Arr, eb: dict[str, Any], ee: dict[str, Any], e0: dict[str, Any]
    ) -> dict[str, Any]:
        out: dict[str, Any] = {}
        for name in eb.keys() | ee.keys():
            vb, ve = eb.get(name, Poison), ee.get(name, Poison)
            if vb is ve:
                out[name] = vb
            elif vb is Poison or ve is Poison:
                out[name] = Poison(f"`{name}` is assigned under a condition only")
            else:
                out[name] = where_value(self.space, c, vb, ve, e0.get(name))
        return out

    def for_(self, node: ast.For) -> str | None:
        if node.orelse:
            raise refuse("for ... else", node)
        seq = self.dicts.iterable(self.exprs.expr(node.iter), node)
        if isinstance(seq, list):
            prior = self.frame.mask  # a `continue` under a condition narrows it for one iteration
            for item in seq:
                self.frame.mask = prior
                self.exprs.store(node.target, item)
                sig = self.block(node.body)
                if sig == "break":
                    break
                if sig == "return":
                    return sig
            self.frame.mask = prior
            return None
        if seq.n == 0:
            return None
        d = self.space.new(seq.n)
        item = relabel(seq.elem, {seq.dim: d})
        key = id(node)
        if key not in self.ctx.assigned_in:
            self.ctx.assigned_in[key] = assigned_names(node.body) | assigned_names(
                [ast.Expr(node.target)]
            )
        env0 = self.frame.env
        env = dict(env0)
        for name in self.ctx.assigned_in[key]:
            if name in env0:
                env[name] = Acc(env0[name], (), d)
        self.frame.env, prior = env, self.frame.mask
        self.frame.loops.append(d)
        self.frame.scope.append(d)
        self.exprs.store(node.target, item)
        sig = self.block(node.body)
        if sig in ("break", "return"):
            raise refuse(f"{sig} in a loop over taxis or passengers", node)
        self.frame.loops.pop()
        self.frame.scope.pop()
        self.frame.mask = prior
        out: dict[str, Any] = {}
        for name, v in self.frame.env.items():
            if type(v) is Acc and v.dim == d:
                total: Any = 0.0
                for inc in v.incs:
                    total = self.ops.add(total, inc)
                total = self.ops.reduce(total, (d,))
                base = v.base
                out[name] = (
                    Acc(base.base, (*base.incs, total), base.dim)
                    if type(base) is Acc
                    else (self.ops.add(base, total) if v.incs else base)
                )
            elif d in dims_in(v) or (type(v) is list and d in self.ctx.list_owner.get(id(v), ())):
                out[name] = Poison(f"`{name}` holds a loop variable's value after the loop")
            else:
                out[name] = v
        self.frame.env = out
        return None
