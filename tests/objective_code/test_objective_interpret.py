"""Interpreter semantics, runtime verdicts (with lines and hints) and work limits."""

from __future__ import annotations

import pytest
from objective_direct import tiny_context

from modevolve.objective_code import (
    Limits,
    NumericAlgebra,
    ObjectiveCodeError,
    ObjectiveContext,
    SolverAlgebra,
    check_answer,
    parse_code,
    probe_assignment,
    solver_variables,
)

HEAD = "def dynamic_obj_func(self):\n"


def prog(*lines: str, tail: str = "self.model.setObjective(obj, gb.GRB.MINIMIZE)") -> str:
    return HEAD + "".join(f"    {ln}\n" for ln in (*lines, tail))


def numeric(code: str, ctx: ObjectiveContext | None = None, limits: Limits | None = None):
    ctx = tiny_context() if ctx is None else ctx
    ctx = ctx if ctx.y else ctx.with_y(probe_assignment(ctx))
    program = parse_code(code) if limits is None else parse_code(code, limits=limits)
    return program.build(ctx, NumericAlgebra())


def solver(code: str):
    ctx = tiny_context()
    _, y = solver_variables(ctx)
    return parse_code(code).build(ctx.with_y(y), SolverAlgebra())


def refused_at(code: str, algebra: str = "solver", limits: Limits | None = None):
    with pytest.raises(ObjectiveCodeError) as info:
        if algebra == "solver":
            solver(code)
        else:
            numeric(code, limits=limits)
    return info.value.verdict


@pytest.mark.parametrize(
    ("lines", "value"),
    [
        (["obj = 7 // 2 + 7 % 4 + 2 ** 3 - 1 / 4"], 13.75),
        (["a, (b, c) = [1, (2, 3)]", "obj = a * 100 + b * 10 + c"], 123),
        (["xs = [i * i for i in range(5) if i % 2 == 0]", "obj = sum(xs)"], 20),
        (["d = {k: v for k, v in zip('ab', [3, 4])}", "d['c'] = 5", "obj = sum(d.values())"], 12),
        (["x = 1", "s = sum(x for x in range(4))", "obj = s * 10 + x"], 61),  # comp scope
        (
            [
                "obj = 0",
                "for i in range(10):",
                "    if i == 3:",
                "        continue",
                "    if i == 6:",
                "        break",
                "    obj += i",
            ],
            0 + 1 + 2 + 4 + 5,
        ),
        (["obj = 0", "for i in []:", "    obj = 5", "else:", "    obj = 9"], 9),
        (
            ["xs = []", "xs.append(2)", "xs.extend([3, 4])", "xs[0] = 10", "obj = xs[-1] + xs[0]"],
            14,
        ),
        (["obj = len(self.taxi) * 10 + len(self.passenger)"], 33),
        (["obj = sorted(self.taxi.keys(), reverse=True)[0]"], 3),
        (["obj = max(t.arrival_time for t in self.taxi.values())"], 200),
        (["obj = self.distMatrix[11][12] + self.distMatrix[11, 13]"], 370),
        (["obj = self.M if any(t.arrival_time > 100 for t in self.taxi.values()) else 0"], 1e5),
        (["obj = round(math.sqrt(2), 3) + math.floor(2.7) + abs(-1) + min([4, 2])"], 6.414),
        (["obj = gb.max_(1, 5, constant=3) + gb.min_([4, 2]) + gb.abs_(-2)"], 9),
        (["e = gb.LinExpr()", "e += 4", "obj = e"], 4),
        (["print('never evaluated', 1 / 0)", "obj = 1"], 1),
        (["t = f'{3:>4}'", "obj = len(t) + (1 if t == '   3' else 0)"], 5),
        (["obj = 1", "self.model.setObjective(obj)", "return obj"], 1),
        (["obj = 2", "self.model.setObjective(obj + 1)"], 2),  # the last call wins
    ],
)
def test_numeric_semantics(lines: list[str], value: float) -> None:
    built = numeric(prog(*lines))
    assert built.expr == pytest.approx(value)


def test_y_values_and_wildcard_sum() -> None:
    ctx = tiny_context()
    y = {pair: float(pair[0] == 2) for pair in ctx.pairs}
    code = prog("obj = self.y.sum(2, '*') * 10 + self.y.sum('*', 7) + self.y[2, 8]")
    assert numeric(code, ctx.with_y(y)).expr == 30 + 1 + 1


def test_components_and_notes() -> None:
    code = prog(
        "cost1 = gb.quicksum(self.y[v, p] for v in self.taxi for p in self.passenger)",
        "cost2 = gb.quicksum(self.y[v, p] * 2 for v in self.taxi for p in self.passenger)",
        "costs = [cost1, cost2]",
        "weights = [1, 50]",
        "obj = sum(w * c for w, c in zip(weights, costs))",
        tail="self.model.setObjective(obj)",
    )
    built = solver(code)
    assert [(c.name, c.weight) for c in built.components] == [("cost1", 1), ("cost2", 50)]
    assert any("no sense given" in n for n in built.notes)
    assert built.summary is not None and built.summary["linear_terms"] == 9


def test_maximize_is_reported() -> None:
    built = numeric(prog("obj = 1", tail="self.model.setObjective(obj, GRB.MAXIMIZE)"))
    assert built.sense == "maximize"


def test_binary_times_max_of_expression_is_accepted_with_a_note() -> None:
    code = prog(
        "obj = gb.quicksum(self.y[v, p] * gb.max_(self.y[v, p] * 5 - 2, 0)"
        " for v in self.taxi for p in self.passenger)"
    )
    built = solver(code)
    assert any("Gurobi would refuse" in n for n in built.notes)
    assert check_answer(code).ok


@pytest.mark.parametrize(
    ("lines", "kind", "line", "text"),
    [
        (["obj = 0", "if self.y[1, 7] > 0:", "    obj = 1"], "nonlinear", 3, "comparison"),
        (["obj = 1 if self.y[1, 7] else 0"], "nonlinear", 2, "Python `... if ... else ...`"),
        (["obj = self.y[1, 7] and 1"], "nonlinear", 2, "`and`"),
        (["obj = max(self.y[1, 7], 0)"], "nonlinear", 2, "gb.max_"),
        (["obj = min([self.y[1, 7], 1])"], "nonlinear", 2, "gb.min_"),
        (["obj = abs(self.y[1, 7] - 1)"], "nonlinear", 2, "gb.abs_"),
        (["obj = float(self.y[1, 7])"], "nonlinear", 2, "float()"),
        (["obj = math.exp(self.y[1, 7])"], "nonlinear", 2, "math.exp"),
        (["obj = 1 / self.y[1, 7]"], "nonlinear", 2, "division"),
        (["obj = (self.y[1, 7] + self.y[2, 7]) ** 3"], "nonlinear", 2, "powers"),
        (["m = gb.max_(self.y[1, 7], self.y[2, 7])", "obj = m * m"], "nonlinear", 3, "square"),
        (["obj = sorted([self.y[1, 7], 1])"], "nonlinear", 2, "sorted()"),
        (["obj = self.y[1][7]"], "type", 2, "self.y[v, p]"),
        (["obj = self.y[1, 99]"], "type", 2, "passenger id"),
        (["obj = self.taxi[99].start_pos"], "type", 2, "taxi ids"),
        (["obj = self.distMatrix[1][2]"], "type", 2, "zone ids"),
        (["obj = self.taxi[1]['start_pos']"], "type", 2, "self.taxi[v].start_pos"),
        (["obj = 0", "for v in self.taxi:", "    obj += v.start_pos"], "type", 4, "self.taxi[v]"),
        (["obj = [1, 2]"], "type", 3, "zip(weights, costs)"),
        (["obj = 1 / 0"], "type", 2, "division by zero"),
        (["obj = [1][5]"], "type", 2, "out of range"),
        (["obj = range(2.5)"], "type", 2, "int(...)"),
        (["a, b = [1, 2, 3]", "obj = 0"], "type", 2, "unpack"),
        (["obj = x", "x = 1"], "unknown_name", 2, "before it is assigned"),
        (["obj = 0", "for i in 5:", "    pass"], "type", 3, "cannot loop"),
        (["obj = 'a' % 3"], "forbidden", 2, "`%`"),
        (["t = self.taxi", "t[1] = 0", "obj = 0"], "forbidden", 3, "read-only"),
        (
            ["obj = 0", "if False:", "    self.model.setObjective(obj)"],
            "forbidden",
            None,
            "without calling",
        ),
    ],
)
def test_runtime_refusals(lines: list[str], kind: str, line: int | None, text: str) -> None:
    code = (
        prog(*lines)
        if "setObjective" not in lines[-1]
        else HEAD + "".join(f"    {ln}\n" for ln in lines)
    )
    v = refused_at(code)
    assert (v.error_kind, v.line) == (kind, line), v.message
    assert text in v.message_llm, v.message_llm


@pytest.mark.parametrize(
    ("lines", "text"),
    [
        (["obj = [0] * 10 ** 9"], "elements"),
        (["obj = 'a' * 10 ** 9"], "elements"),
        (["obj = 10 ** 10 ** 10"], "bits"),
        (["obj = 2 ** 5000"], "bits"),
        (["x = 3", "for i in range(40):", "    x = x * x", "obj = 0"], "bits"),
        (["s = 'ab'", "for i in range(40):", "    s = s + s", "obj = 0"], "elements"),
        (["obj = sum(range(10 ** 12))"], "iterations"),
        (["obj = list(range(10 ** 9))"], "iterations"),
        (["obj = 0", "for i in range(10 ** 12):", "    pass"], "iterations"),
        (["xs = [1]", "for x in xs:", "    xs.append(x)", "obj = 0"], "iterations"),
        (["obj = float(10 ** 400)"], "failed"),
        (["obj = math.exp(10000)"], "overflows"),
        (["obj = round(1.5, 10 ** 6)"], "ndigits"),
    ],
)
def test_work_and_size_limits(lines: list[str], text: str) -> None:
    limits = Limits(max_iterations=200_000)
    v = refused_at(prog(*lines), "numeric", limits)
    assert v.error_kind in ("too_large", "type"), v.message
    assert text in v.message_llm, v.message_llm


@pytest.mark.parametrize(
    "use",
    [
        "obj = self.y[x]",
        "obj = self.taxi[x]",
        "obj = self.distMatrix[x]",
        "obj = {x: 1}",
        "obj = {x}",
        "obj = len(set([x]))",
        "obj = dict([(x, 1)])",
        "d = {}\n    d[x] = 1\n    obj = 0",
        "obj = 1 if x in self.passenger else 0",
        "obj = 1 if x in {1: 2}.keys() else 0",
        "obj = {1: 2}.get(x)",
        "obj = {k: 1 for k in [x]}",
    ],
)
def test_deeply_nested_tuples_are_never_hashed(use: str) -> None:
    v = refused_at(prog("x = ()", "for i in range(20):", "    x = (x,)", use), "numeric")
    assert v.error_kind == "too_large" and "nested" in v.message_llm, v.message


def test_wall_clock_limit_gives_timeout() -> None:
    limits = Limits(max_iterations=10**12, max_seconds=0.05)
    v = refused_at(prog("obj = 0", "for i in range(10 ** 12):", "    pass"), "numeric", limits)
    assert v.error_kind == "timeout"


def test_product_of_large_expressions_is_capped_by_the_canonical_form() -> None:
    """A product is one lazy node while interpreting; its expansion into pairs of assignment
    variables is capped when the canonical form is built (never allocated first)."""
    from modevolve.objective_code.canonical import CanonicalTooLarge, from_expression

    ctx = tiny_context()
    _, y = solver_variables(ctx)
    code = prog(
        "s = gb.quicksum(self.y[v, p] for v in self.taxi for p in self.passenger)",
        "obj = s * s",
    )
    built = parse_code(code).build(ctx.with_y(y), SolverAlgebra())
    nv, npas = len(ctx.taxis), len(ctx.passengers)
    with pytest.raises(CanonicalTooLarge, match="pairs of assignment variables"):
        from_expression(built.expr, nv, npas, max_pairs=5)
    assert from_expression(built.expr, nv, npas).n_pairs > 5


def test_context_tables_are_read_only_mappings() -> None:
    ctx = tiny_context()
    assert ctx.distMatrix[11][12] == 120
    with pytest.raises(TypeError):
        ctx.distMatrix[11][12] = 0  # type: ignore[index]
    with pytest.raises(ValueError):
        ObjectiveContext(ctx.taxis + ctx.taxis[:1], ctx.passengers, ctx.distMatrix)


def test_context_from_problem_uses_zone_ids() -> None:
    import numpy as np

    class Problem:  # duck-typed AssignmentProblem
        taxi_ids = np.array([5, 6])
        start = np.array([0, 2])
        available = np.array([0, 30])
        passenger_ids = np.array([9])
        origin = np.array([1])
        destination = np.array([2])
        request = np.array([10])
        tt = np.array([[0.0, 5.5, 9.0], [5.0, 0.0, 3.0], [8.0, 2.0, 0.0]])
        zone_ids = (101, 102, 103)

    ctx = ObjectiveContext.from_problem(Problem())
    assert [t.start_pos for t in ctx.taxis] == [101, 103]
    assert ctx.passengers[0].origin == 102
    assert ctx.distMatrix[101][102] == 5.5
