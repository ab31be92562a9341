"""The paper's appendix answers (and the default blueprint) as realistic raw LLM output.

Each answer extracts, checks and compiles; numerically it equals a direct Python evaluation at
random assignments; compiled against solver variables it equals the same objective written
directly against the solver layer at every feasible assignment, and both solve to one optimum.
"""

from __future__ import annotations

import itertools
import random

import pytest
from objective_direct import ANSWERS, answer_text, medium_context, tiny_context

from modevolve import solvers
from modevolve.objective_code import (
    NumericAlgebra,
    SolverAlgebra,
    check_answer,
    parse_answer,
    solver_variables,
)


@pytest.mark.parametrize("name", sorted(ANSWERS))
def test_answer_is_accepted(name: str) -> None:
    text = answer_text(name)
    verdict = check_answer(text)
    assert verdict.ok, verdict.message
    program = parse_answer(text)
    assert program.description
    assert "def dynamic_obj_func(self):" in program.code


@pytest.mark.parametrize("name", sorted(ANSWERS))
def test_numeric_value_equals_direct_python(name: str) -> None:
    program = parse_answer(answer_text(name))
    direct = ANSWERS[name]
    rng = random.Random(name)
    ctx = medium_context()
    for _ in range(8):
        y = {pair: float(rng.random() < 0.3) for pair in ctx.pairs}
        got = program.build(ctx.with_y(y), NumericAlgebra()).expr
        want = direct(ctx, y, sum)
        assert got == pytest.approx(want, rel=1e-12, abs=1e-9)


def _feasible(ctx):  # every passenger to exactly one taxi
    taxis = [t.id for t in ctx.taxis]
    for choice in itertools.product(taxis, repeat=len(ctx.passengers)):
        yield {
            (v, p.id): float(choice[k] == v) for k, p in enumerate(ctx.passengers) for v in taxis
        }


def _solve(ctx, model, y, expr) -> float:
    for p in ctx.passengers:
        model.add_constraint(solvers.quicksum(y[t.id, p.id] for t in ctx.taxis), "==", 1)
    model.set_objective(expr, "min")
    result = solvers.get_backend().solve(model, time_limit=20)
    assert result.has_solution, result.message
    return float(model.objective_value(result.values))


@pytest.mark.parametrize("name", sorted(ANSWERS))
def test_compiled_objective_matches_direct_solver_objective(name: str) -> None:
    ctx = tiny_context()
    program = parse_answer(answer_text(name))
    direct = ANSWERS[name]
    model_a, y_a = solver_variables(ctx)
    built = program.build(ctx.with_y(y_a), SolverAlgebra())
    assert built.sense == "minimize"
    assert len(built.components) in (4, 5)
    model_b, y_b = solver_variables(ctx)
    expr_b = direct(ctx, y_b, solvers.quicksum)
    best = float("inf")
    order = [y_a[pair].index for pair in ctx.pairs]
    for assign in _feasible(ctx):
        x = [0.0] * len(order)
        for pair, idx in zip(ctx.pairs, order, strict=True):
            x[idx] = assign[pair]
        a = solvers.evaluate(built.expr, x)
        assert a == pytest.approx(solvers.evaluate(expr_b, x), rel=1e-12, abs=1e-9)
        assert a == pytest.approx(direct(ctx, assign, sum), rel=1e-12, abs=1e-9)
        best = min(best, a)
    opt_a = _solve(ctx, model_a, y_a, built.expr)
    opt_b = _solve(ctx, model_b, y_b, expr_b)
    assert opt_a == pytest.approx(opt_b, rel=1e-6, abs=1e-6)
    assert opt_a == pytest.approx(best, rel=1e-6, abs=1e-6)


def test_paper_answers_compile_on_the_nyc_s2_first_step() -> None:
    from modevolve.cli.objective import default_context

    ctx = default_context()
    assert len(ctx.taxis) == 80 and 0 < len(ctx.passengers) < 65
    for name in ("default_blueprint.json", "busy_taxi_close_think_bad_escapes.txt"):
        _, y = solver_variables(ctx)
        built = parse_answer(answer_text(name)).build(ctx.with_y(y), SolverAlgebra())
        assert built.summary is not None
        assert built.summary["squares"] == len(ctx.taxis)
        assert [c.weight for c in built.components][:1] == [1]
