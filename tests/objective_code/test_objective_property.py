"""Random valid objective programs: text and an independent Python closure drawn together.

The grammar covers parameter expressions (distances, times, M, constants, + - * /, max/min/abs,
if-expressions, math.sqrt, round), cost forms (quicksum generators with and without conditions,
nested for loops with if/else, squared loads, pairwise y*y products, y.sum wildcards, gb.max_
positive parts) and the paper's weighted sum. The interpreted objective, numerically and compiled
to the solver IR, must equal the closure's value at random 0/1 assignments.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from modevolve import solvers
from modevolve.objective_code import (
    NumericAlgebra,
    ObjectiveContext,
    SolverAlgebra,
    parse_code,
    solver_variables,
)

# A parameter expression: (code using v and p, f(T, P, D, M, v, p) -> number).
Param = tuple[str, Callable[..., Any]]
# A cost: (code lines assigning `name`, f(ctx, y) -> number).
Cost = tuple[list[str], Callable[[ObjectiveContext, Any], Any]]

ATOMS: list[Param] = [
    (
        "self.distMatrix[self.taxi[v].start_pos][self.passenger[p].origin]",
        lambda T, P, D, M, v, p: D[T[v].start_pos][P[p].origin],
    ),
    (
        "self.distMatrix[self.passenger[p].origin][self.passenger[p].destination]",
        lambda T, P, D, M, v, p: D[P[p].origin][P[p].destination],
    ),
    ("self.taxi[v].arrival_time", lambda T, P, D, M, v, p: T[v].arrival_time),
    ("self.passenger[p].arrTime", lambda T, P, D, M, v, p: P[p].arrTime),
    ("self.M", lambda T, P, D, M, v, p: M),
    ("self.taxi[v].index", lambda T, P, D, M, v, p: T[v].index),
]


def _const(c: float) -> Param:
    return repr(c), lambda T, P, D, M, v, p: c


CONSTS = st.one_of(st.integers(0, 9), st.sampled_from([0.5, 2.25, 1e-3, 7.0])).map(_const)


def _combine(kind: str, a: Param, b: Param) -> Param:
    (sa, fa), (sb, fb) = a, b
    if kind == "+":
        return f"({sa} + {sb})", lambda *e: fa(*e) + fb(*e)
    if kind == "-":
        return f"({sa} - {sb})", lambda *e: fa(*e) - fb(*e)
    if kind == "*":
        return f"({sa} * {sb})", lambda *e: fa(*e) * fb(*e)
    if kind == "/":
        return f"({sa} / (abs({sb}) + 1))", lambda *e: fa(*e) / (abs(fb(*e)) + 1)
    if kind == "max":
        return f"max({sa}, {sb})", lambda *e: max(fa(*e), fb(*e))
    if kind == "min":
        return f"min({sa}, {sb})", lambda *e: min(fa(*e), fb(*e))
    if kind == "ifexp":
        return (
            f"({sa} if {sa} > {sb} else {sb} - 1)",
            lambda *e: fa(*e) if fa(*e) > fb(*e) else fb(*e) - 1,
        )
    if kind == "sqrt":
        return f"math.sqrt(abs({sa}))", lambda *e: math.sqrt(abs(fa(*e)))
    return f"round({sa}, 2)", lambda *e: round(fa(*e), 2)


def params(depth: int) -> st.SearchStrategy[Param]:
    leaf = st.one_of(st.sampled_from(ATOMS), CONSTS)
    if depth == 0:
        return leaf
    sub = params(depth - 1)
    kinds = st.sampled_from(["+", "-", "*", "/", "max", "min", "ifexp", "sqrt", "round"])
    return st.one_of(leaf, st.builds(_combine, kinds, sub, sub))


PARAM = params(2)


def _tables(ctx: ObjectiveContext) -> tuple[dict[int, Any], dict[int, Any], Any, float]:
    return {t.id: t for t in ctx.taxis}, {p.id: p for p in ctx.passengers}, ctx.distMatrix, ctx.M


@st.composite
def costs(draw: st.DrawFn, name: str) -> Cost:
    form = draw(st.integers(0, 6))
    a_src, a = draw(PARAM)
    b_src, b = draw(PARAM)
    k = draw(st.integers(0, 3))
    loops = "for v in self.taxi.keys() for p in self.passenger.keys()"
    if form == 0:
        lines = [f"{name} = gb.quicksum(self.y[v, p] * {a_src} {loops})"]

        def f(ctx: ObjectiveContext, y: Any) -> Any:
            T, P, D, M = _tables(ctx)
            return sum(y[v, p] * a(T, P, D, M, v, p) for v in T for p in P)

    elif form == 1:
        lines = [f"{name} = gb.quicksum(self.y[v, p] * {k} {loops} if {a_src} <= {b_src})"]

        def f(ctx: ObjectiveContext, y: Any) -> Any:
            T, P, D, M = _tables(ctx)
            return sum(
                y[v, p] * k for v in T for p in P if a(T, P, D, M, v, p) <= b(T, P, D, M, v, p)
            )

    elif form == 2:
        lines = [
            f"{name} = 0",
            "for v, taxi in self.taxi.items():",
            "    for p in self.passenger.keys():",
            f"        if {a_src} > {b_src}:",
            f"            {name} += self.y[v, p] * {a_src}",
            "        else:",
            f"            {name} += self.y[v, p] * {k}",
        ]

        def f(ctx: ObjectiveContext, y: Any) -> Any:
            T, P, D, M = _tables(ctx)
            total: Any = 0
            for v in T:
                for p in P:
                    x, z = a(T, P, D, M, v, p), b(T, P, D, M, v, p)
                    total += y[v, p] * (x if x > z else k)
            return total

    elif form == 3:
        lines = [
            f"{name} = gb.quicksum((gb.quicksum(self.y[v, p] for p in self.passenger.keys())"
            f" - {k}) ** 2 for v in self.taxi.keys())"
        ]

        def f(ctx: ObjectiveContext, y: Any) -> Any:
            T, P, _, _ = _tables(ctx)
            return sum((sum(y[v, p] for p in P) - k) ** 2 for v in T)

    elif form == 4:
        lines = [
            f"{name} = gb.quicksum(self.y[v, p] * self.y[v, q] * {a_src} {loops}"
            " for q in self.passenger.keys() if p != q)"
        ]

        def f(ctx: ObjectiveContext, y: Any) -> Any:
            T, P, D, M = _tables(ctx)
            return sum(
                y[v, p] * y[v, q] * a(T, P, D, M, v, p) for v in T for p in P for q in P if p != q
            )

    elif form == 5:
        lines = [f"{name} = gb.quicksum(self.y.sum('*', p) * {k + 1} for p in self.passenger)"]

        def f(ctx: ObjectiveContext, y: Any) -> Any:
            T, P, _, _ = _tables(ctx)
            return sum(sum(y[v, p] for v in T) * (k + 1) for p in P)

    else:
        lines = [f"{name} = gb.quicksum(gb.max_(self.y[v, p] * {a_src} - {k}, 0) {loops})"]

        def f(ctx: ObjectiveContext, y: Any) -> Any:
            T, P, D, M = _tables(ctx)
            return sum(max(y[v, p] * a(T, P, D, M, v, p) - k, 0) for v in T for p in P)

    return lines, f


@st.composite
def programs(draw: st.DrawFn) -> tuple[str, Callable[[ObjectiveContext, Any], Any]]:
    n = draw(st.integers(1, 4))
    drawn = [draw(costs(f"cost{i + 1}")) for i in range(n)]
    weights = draw(st.lists(st.sampled_from([1, 2, 0.5, 10, 100]), min_size=n, max_size=n))
    body: list[str] = [ln for lines, _ in drawn for ln in lines]
    body += [
        "costs = [" + ", ".join(f"cost{i + 1}" for i in range(n)) + "]",
        f"weights = {weights!r}",
        "objective = sum(w * c for w, c in zip(weights, costs))",
        "self.model.setObjective(objective, gb.GRB.MINIMIZE)",
    ]
    code = "def dynamic_obj_func(self):\n" + "".join(f"    {ln}\n" for ln in body)

    def direct(ctx: ObjectiveContext, y: Any) -> Any:
        return sum(w * f(ctx, y) for w, (_, f) in zip(weights, drawn, strict=True))

    return code, direct


@st.composite
def contexts(draw: st.DrawFn) -> ObjectiveContext:
    zones = [3, 5, 8]
    matrix = draw(
        st.lists(st.lists(st.integers(0, 400), min_size=3, max_size=3), min_size=3, max_size=3)
    )
    nt = draw(st.integers(1, 3))
    np_ = draw(st.integers(1, 3))
    times = st.one_of(st.integers(0, 600), st.floats(0, 600, allow_nan=False).map(float))
    taxis = [(10 + i, draw(st.sampled_from(zones)), draw(times)) for i in range(nt)]
    passengers = [
        (20 + i, draw(st.sampled_from(zones)), draw(st.sampled_from(zones)), draw(times))
        for i in range(np_)
    ]
    return ObjectiveContext.build(taxis, passengers, matrix, zones)


@settings(
    max_examples=60,
    deadline=None,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large],
)
@given(programs(), contexts(), st.randoms(use_true_random=False))
def test_random_programs_match_direct_evaluation(program, ctx, rnd) -> None:
    code, direct = program
    prog = parse_code(code)
    _, yvars = solver_variables(ctx)
    built = prog.build(ctx.with_y(yvars), SolverAlgebra())
    for _ in range(3):
        y = {pair: float(rnd.random() < 0.5) for pair in ctx.pairs}
        want = direct(ctx, y)
        got = prog.build(ctx.with_y(y), NumericAlgebra()).expr
        assert got == pytest.approx(want, rel=1e-9, abs=1e-6), code
        x = [0.0] * len(yvars)
        for pair, var in yvars.items():
            x[var.index] = y[pair]
        compiled = solvers.evaluate(built.expr, x)
        assert compiled == pytest.approx(want, rel=1e-9, abs=1e-6), code
