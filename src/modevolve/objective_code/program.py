"""Entry points: parse an answer into an `ObjectiveProgram`, build it against a context."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

from modevolve.errors import ModevolveError
from modevolve.objective_code.algebra import Algebra, NumericAlgebra, SolverAlgebra
from modevolve.objective_code.allowlist import DEFAULT_LIMITS, GRB_MAXIMIZE, Limits
from modevolve.objective_code.check import check_code
from modevolve.objective_code.context import ObjectiveContext, probe_context
from modevolve.objective_code.extract import extract_answer
from modevolve.objective_code.interpret import CompiledProgram, components
from modevolve.objective_code.verdict import ObjectiveCodeError, Verdict
from modevolve.solvers import Model, NonlinearExpressionError


@dataclass(frozen=True, slots=True)
class Component:
    """One named cost of the objective and its weight (None where no `weights` list names it)."""

    name: str
    weight: float | None
    expr: Any


@dataclass(frozen=True)
class BuiltObjective:
    """An objective built against a context: the expression (number or solver expression),
    `sense` ("minimize" or "maximize"), notes, the answer's description, named components and
    (for solver expressions) term counts by kind."""

    expr: Any
    sense: str
    notes: tuple[str, ...]
    description: str
    components: tuple[Component, ...] = ()
    summary: Mapping[str, float] | None = None


@dataclass(frozen=True, eq=False)
class ObjectiveProgram:
    """A checked objective answer, ready to build against any number of contexts."""

    code: str
    description: str
    format: str
    notes: tuple[str, ...]
    compiled: CompiledProgram = field(repr=False)
    limits: Limits = DEFAULT_LIMITS

    def build(self, context: ObjectiveContext, algebra: Algebra | None = None) -> BuiltObjective:
        """Run the program against `context` (numbers by default); raise ObjectiveCodeError."""
        algebra = NumericAlgebra() if algebra is None else algebra
        try:
            result = self.compiled.run(context, algebra, self.limits)
            summary = algebra.describe(result.expr) if algebra.is_expression(result.expr) else None
        except ObjectiveCodeError as exc:
            raise ObjectiveCodeError(exc.verdict.with_notes(self.notes)) from None
        notes = [*self.notes, *result.notes, *algebra.notes()]
        if summary is not None:
            terms = sum(v for k, v in summary.items() if k != "constant")
            if terms > self.limits.max_terms:
                raise ObjectiveCodeError(
                    Verdict.failure(
                        "too_large",
                        f"the objective has {int(terms)} terms (limit {self.limits.max_terms}).",
                        notes=notes,
                    )
                )
            mixed = int(summary.get("mixed_products", 0))
            if mixed:
                notes.append(
                    f"{mixed} product(s) of binary variables with a max_/min_/abs_ term accepted: "
                    "Gurobi would refuse them, the solver layer linearises them exactly"
                )
        comps = tuple(Component(n, w, e) for n, w, e in components(result.variables))
        return BuiltObjective(
            result.expr,
            "maximize" if result.sense == GRB_MAXIMIZE else "minimize",
            tuple(dict.fromkeys(notes)),
            self.description,
            comps,
            summary,
        )

    def value(self, context: ObjectiveContext) -> float:
        """The objective's value at the numbers held in `context.y`."""
        return float(self.build(context, NumericAlgebra()).expr)

    def verdict(
        self, context: ObjectiveContext | None = None, algebra: Algebra | None = None
    ) -> Verdict:
        """Build against `context` (default: a small probe step) and report, never raising.

        With solver variables of a fresh model (the default when `context.y` is empty) the
        objective is also lowered to a MILP, so lowering failures are reported as `solver`.
        """
        return self.verdict_and_build(context, algebra)[0]

    def verdict_and_build(
        self, context: ObjectiveContext | None = None, algebra: Algebra | None = None
    ) -> tuple[Verdict, BuiltObjective | None]:
        """`verdict` and the objective it built (None when refused)."""
        try:
            built, model = _build_default(self, context, algebra)
            if model is not None:
                _lower(model, built)
        except ObjectiveCodeError as exc:
            return exc.verdict, None
        return Verdict.success(built.notes), built


def parse_code(
    code: str, description: str = "", limits: Limits = DEFAULT_LIMITS, fmt: str = "code"
) -> ObjectiveProgram:
    """Check already extracted objective code; raise ObjectiveCodeError if it is refused."""
    checked = check_code(code, limits)
    compiled = CompiledProgram(checked)
    return ObjectiveProgram(checked.source, description, fmt, checked.notes, compiled, limits)


def parse_answer(text: str, limits: Limits = DEFAULT_LIMITS) -> ObjectiveProgram:
    """Extract and check a raw LLM answer; raise ObjectiveCodeError (with a Verdict) if refused."""
    extracted = extract_answer(text)
    try:
        program = parse_code(extracted.code, extracted.description, limits, extracted.format)
    except ObjectiveCodeError as exc:
        raise ObjectiveCodeError(exc.verdict.with_notes(extracted.notes)) from None
    notes = tuple(dict.fromkeys((*extracted.notes, *program.notes)))
    return ObjectiveProgram(
        program.code, program.description, program.format, notes, program.compiled, limits
    )


def check_answer(
    text: str,
    context: ObjectiveContext | None = None,
    algebra: Algebra | None = None,
    limits: Limits = DEFAULT_LIMITS,
) -> Verdict:
    """Extract, check and build `text`; the verdict never raises.

    Without a context the program is built against `probe_context()` with solver variables (the
    solver algebra enforces Gurobi's rules); with a context whose y is empty, likewise.
    """
    try:
        program = parse_answer(text, limits)
    except ObjectiveCodeError as exc:
        return exc.verdict
    return program.verdict(context, algebra)


def solver_variables(context: ObjectiveContext) -> tuple[Any, dict[tuple[int, int], Any]]:
    """A fresh solver `Model` with one binary per (taxi, passenger) pair, and the y mapping."""
    model = Model("objective_check")
    pairs = context.pairs
    indices = model.add_binaries(len(pairs), name_prefix="y")
    y = {pair: model.var(int(i)) for pair, i in zip(pairs, indices, strict=True)}
    return model, y


def _build_default(
    program: ObjectiveProgram, context: ObjectiveContext | None, algebra: Algebra | None
) -> tuple[BuiltObjective, Any]:
    """Build with solver variables of a fresh model where possible: (objective, model|None)."""
    context = probe_context() if context is None else context
    model = None
    if algebra is None:
        try:
            algebra = SolverAlgebra()
            if not context.y:
                model, y = solver_variables(context)
                context = context.with_y(y)
        except ImportError:
            algebra = NumericAlgebra()
    if not context.y:
        context = context.with_y(probe_assignment(context))
    return program.build(context, algebra), model


def _lower(model: Any, built: BuiltObjective) -> None:
    """Lower the objective to a MILP (no solve): errors become `solver` / `nonlinear` verdicts."""
    try:
        model.set_objective(built.expr, "max" if built.sense == "maximize" else "min")
        model.compile()
    except ModevolveError as exc:
        kind = "nonlinear" if isinstance(exc, NonlinearExpressionError) else "solver"
        raise ObjectiveCodeError(Verdict.failure(kind, str(exc), notes=built.notes)) from None
    except (ValueError, TypeError, MemoryError) as exc:
        raise ObjectiveCodeError(
            Verdict.failure("solver", f"the objective cannot be lowered: {exc}", notes=built.notes)
        ) from None


def probe_assignment(context: ObjectiveContext) -> dict[tuple[int, int], int]:
    """A feasible 0/1 assignment: passenger k to taxi k mod n."""
    n = max(len(context.taxis), 1)
    return {
        (t.id, p.id): int(p.index % n == t.index) for t in context.taxis for p in context.passengers
    }
