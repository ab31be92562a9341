"""Interpreter for checked objective programs, generic over the value domain (the `Algebra`).

The checked syntax tree is translated once into nested Python closures (no `exec`, `eval` or
`compile`); a build runs them against an `ObjectiveContext`. Work is bounded: loop iterations and
elements touched by bulk operations count against `Limits.max_iterations`, sizes of lists,
strings, integers and solver expressions are checked *before* they are allocated, and the wall
clock is checked inside loops (no signals). Attribute access is resolved by explicit tables on
the interpreter's own types, never by `getattr` on arbitrary objects.

This module holds the compiled program and its runs; the rest of the interpreter is split by
concern: `interpret_values` (the objects programs see), `interpret_run` (one build: limits, work,
arithmetic), `interpret_builtins` (builtins, gurobipy, math, methods), `interpret_tables` (what
names and attributes mean), `interpret_exprs` and `interpret_stmts` (the translation to closures).
"""

from __future__ import annotations

import math
import re
import time
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

from modevolve.objective_code.algebra import Algebra
from modevolve.objective_code.allowlist import GRB_MAXIMIZE, GRB_MINIMIZE, Limits
from modevolve.objective_code.check import CheckedProgram
from modevolve.objective_code.context import ObjectiveContext
from modevolve.objective_code.interpret_run import Frame, Run
from modevolve.objective_code.interpret_stmts import Translator
from modevolve.objective_code.interpret_values import MISSING, NUM_TYPES, describe, refuse
from modevolve.objective_code.verdict import ObjectiveCodeError

_COST_NAME = re.compile(r"^(cost|c)_?\d+$")


# ------------------------------------------------------------------------------------------------
# translation of the checked tree into closures


@dataclass(frozen=True, slots=True)
class RunResult:
    """What one build produced: the objective, its sense, notes, and the final local variables.

    For an entry point that `returns` (e.g. a priority function) `expr` and `value` are the
    returned number and `sense` is GRB_MINIMIZE."""

    expr: Any
    sense: int
    notes: tuple[str, ...]
    variables: Mapping[str, Any]
    value: Any = None


class CompiledProgram:
    """A checked program translated to closures; `run` builds it against a context."""

    __slots__ = ("_body", "checked")

    def __init__(self, checked: CheckedProgram) -> None:
        self.checked = checked
        self._body = Translator(checked).block(checked.function.body)

    def run(
        self,
        context: ObjectiveContext,
        algebra: Algebra,
        limits: Limits,
        args: tuple[Any, ...] = (),
    ) -> RunResult:
        """Run against `context`; `args` are the entry point's parameters after `self`."""
        run = Run(context, algebra, limits)
        frame = self._execute(run, args, "the objective is too large to build.")
        if self.checked.entry.returns:
            value = _returned(frame, self.checked)
            return RunResult(value, GRB_MINIMIZE, tuple(run.notes), dict(frame.vars), value)
        calls = run.model.calls
        if not calls:
            raise refuse(
                "forbidden",
                "the function finished without calling self.model.setObjective(objective, "
                "gb.GRB.MINIMIZE); call it unconditionally at the end.",
                None,
            )
        notes = list(run.notes)
        if len(calls) > 1:
            notes.append(
                f"setObjective was called {len(calls)} times; the last call (line "
                f"{calls[-1][2]}) is used"
            )
        expr, sense, _line = calls[-1]
        if sense == GRB_MAXIMIZE:
            notes.append("the objective is maximised (gb.GRB.MAXIMIZE)")
        if not algebra.is_expression(expr) and algebra.name != "numeric":
            notes.append("the objective is a constant: it has no decision variables")
        return RunResult(expr, sense, tuple(dict.fromkeys(notes)), dict(frame.vars))

    def _execute(self, run: Run, args: tuple[Any, ...], too_large: str) -> Frame:
        """The frame after running the body with `args`; `too_large` refuses a stack or memory
        overflow."""
        frame = Frame(self._bind_args(args), run)
        try:
            self._body(frame)
        except ObjectiveCodeError:
            raise
        except (RecursionError, MemoryError):
            raise refuse("too_large", too_large, None) from None
        return frame

    def _bind_args(self, args: tuple[Any, ...]) -> dict[str, Any]:
        names = self.checked.params
        if len(args) != len(names):
            raise ValueError(f"{self.checked.function.name} takes {len(names)} argument(s)")
        return dict(zip(names, args, strict=True))

    def bind(self, context: ObjectiveContext, algebra: Algebra, limits: Limits) -> BoundProgram:
        """The program bound to one context, to be called many times with different arguments
        (a priority function over every pair of a step)."""
        return BoundProgram(self, context, algebra, limits)


class BoundProgram:
    """A compiled program and one context: `call(*args)` runs it with fresh limits per call.

    Building the `self` view once per context makes repeated calls cheap. `work` totals the loop
    iterations of all calls (each call is also capped by `limits.max_iterations` and
    `limits.max_seconds`); `rebind` swaps the context (e.g. after a taxi took a passenger).
    """

    __slots__ = ("_program", "_run", "work")

    def __init__(
        self, program: CompiledProgram, context: ObjectiveContext, algebra: Algebra, limits: Limits
    ) -> None:
        self._program = program
        self._run = Run(context, algebra, limits)
        self.work = 0

    def rebind(self, context: ObjectiveContext) -> None:
        run = self._run
        self._run = Run(context, run.algebra, run.limits)

    def call(self, *args: Any) -> Any:
        """The value the entry point returns for `args` (it must be an entry that `returns`)."""
        program = self._program
        run = self._run
        run.work = 0
        run.next_check = 256
        run.deadline = time.monotonic() + run.limits.max_seconds
        run.notes.clear()  # per-call remarks are not kept (they would pile up over many calls)
        try:
            frame = program._execute(run, args, "the function is too large to run.")
        finally:
            self.work += run.work
        return _returned(frame, program.checked)


def _returned(frame: Frame, checked: CheckedProgram) -> Any:
    """The number a `returns` entry point gave back (refused when missing or not a number)."""
    value = frame.ret
    name = checked.function.name
    if value is MISSING or value is None:
        raise refuse(
            "type",
            f"{name} finished without returning a value; {checked.entry.finish}.",
            None,
        )
    if type(value) not in NUM_TYPES:
        raise refuse("type", f"{name} returned {describe(value)}; return a number.", None)
    if type(value) is float and not math.isfinite(value):
        raise refuse(
            "type", f"{name} returned {value!r}; return a finite number (no inf or nan).", None
        )
    return value


def components(variables: Mapping[str, Any]) -> list[tuple[str, float | None, Any]]:
    """Cost components named by the program: `costs`/`weights` lists, else `cost1`, `c2`, ..."""
    costs: Any = variables.get("costs")
    weights: Any = variables.get("weights")
    names = {id(v): k for k, v in variables.items() if _COST_NAME.match(k)}
    if type(costs) in (list, tuple):
        ws: list[Any] = list(weights) if type(weights) in (list, tuple) else []
        out = []
        for i, c in enumerate(costs):
            w = ws[i] if i < len(ws) and type(ws[i]) in NUM_TYPES else None
            out.append((names.get(id(c), f"costs[{i}]"), w, c))
        return out
    return [(k, None, v) for k, v in variables.items() if _COST_NAME.match(k)]
