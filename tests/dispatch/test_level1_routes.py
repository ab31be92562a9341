"""Level 1 by structure: the canonical form is exact, every route gives the same optimum."""

from __future__ import annotations

import itertools

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from modevolve.dispatch.assignment import (
    AssignmentSettings,
    RouteError,
    assignment_matrix,
    canonical_objective,
    choose_route,
    solve_assignment,
)
from modevolve.dispatch.code_objective import CodeObjective, scalar_canonical
from modevolve.dispatch.objectives import (
    MANUAL_OBJECTIVE_CODE,
    MANUAL_OBJECTIVES,
    manual_objective,
)
from modevolve.dispatch.two_level import TwoLevelDispatcher
from modevolve.objective_code import parse_answer
from modevolve.objective_code.canonical import from_expression
from modevolve.prompts import DEFAULT_OBJECTIVE_CODE
from modevolve.scenarios import suite_scenario
from modevolve.sim import simulate
from modevolve.solvers import Model, abs_, evaluate, max_, min_, quicksum
from tests.dispatch.test_assignment import random_problem

HEAD = "def dynamic_obj_func(self):\n"
PICKUP = "self.distMatrix[self.taxi[v].start_pos][self.passenger[p].origin]"
WAIT = f"max(self.taxi[v].arrival_time + {PICKUP} - self.passenger[p].arrTime, 0)"
LIN = f"gb.quicksum(self.y[v, p] * {WAIT} for v in self.taxi for p in self.passenger)"

SQUARE_SPELLINGS = {
    "power": (
        "gb.quicksum(gb.quicksum(self.y[v, p] for p in self.passenger) ** 2 for v in self.taxi)"
    ),
    "product": (
        "gb.quicksum((gb.quicksum(self.y[v, p] for p in self.passenger.keys()))"
        " * (gb.quicksum(self.y[v, p] for p in self.passenger.keys())) for v in self.taxi.keys())"
    ),
    "double_sum": (
        "gb.quicksum(self.y[v, p] * self.y[v, q] for v in self.taxi"
        " for p in self.passenger for q in self.passenger)"
    ),
}


def objective_code(load_expr: str, weight: float = 100) -> str:
    return (
        HEAD
        + f"    cost1 = {LIN}\n    cost2 = {load_expr}\n"
        + (f"    self.model.setObjective(cost1 + {weight} * cost2, gb.GRB.MINIMIZE)\n")
    )


def brute_optimum(canon) -> float:
    nv, npas = canon.n_taxis, canon.n_passengers
    return min(
        canon.value(assignment_matrix(np.array(c), nv))
        for c in itertools.product(range(nv), repeat=npas)
    )


def test_load_square_spellings_are_one_canonical_term() -> None:
    p = random_problem(np.random.default_rng(3), 4, 6)
    forms = {}
    for name, expr in SQUARE_SPELLINGS.items():
        canon = scalar_canonical(parse_answer(objective_code(expr)), p)
        assert canon.n_pairs == 0 and canon.residual is None, name
        assert len(canon.loads) == 1 and canon.is_uniform_square == pytest.approx(100), name
        assert choose_route(canon)[0] == "load-assignment"
        forms[name] = canon
    # a variable assigned the load and multiplied by itself is the same term
    code = HEAD + (
        f"    cost1 = {LIN}\n    cost2 = 0\n    for v in self.taxi:\n"
        "        load = gb.quicksum(self.y[v, p] for p in self.passenger)\n"
        "        cost2 += load * load\n"
        "    self.model.setObjective(cost1 + 100 * cost2, gb.GRB.MINIMIZE)\n"
    )
    forms["variable"] = scalar_canonical(parse_answer(code), p)
    ref = forms["power"]
    for name, canon in forms.items():
        np.testing.assert_allclose(canon.linear, ref.linear, err_msg=name)
        np.testing.assert_allclose(canon.load_table(), ref.load_table(), err_msg=name)
        assert canon.constant == pytest.approx(ref.constant)


@pytest.mark.parametrize("name", list(MANUAL_OBJECTIVES))
def test_manual_objectives_as_code_take_the_builtin_route(name: str) -> None:
    """The manual objectives written as code (the blueprint's own default included): same
    route at every step and the same simulation as the built-in."""
    sc = suite_scenario("nyc", "S2")
    builtin = simulate(sc, TwoLevelDispatcher(manual_objective(name)))
    texts = [MANUAL_OBJECTIVE_CODE[name]] + ([DEFAULT_OBJECTIVE_CODE] if name == "default" else [])
    for text in texts:
        code = simulate(sc, TwoLevelDispatcher(CodeObjective.from_text(text)))
        routes = [s["level1_route"] for s in code.steps]
        assert routes == [s["level1_route"] for s in builtin.steps]
        assert code.metrics["total_wait_s"] == builtin.metrics["total_wait_s"]
        assert code.metrics["fallbacks"] == 0


# ---------------------------------------------------------------------- canonical == IR


def _random_expression(seed: int, nv: int, npas: int):
    """A random objective over a fresh model's y (loads, products, hinges, residual)."""
    rng = np.random.default_rng(seed)
    model = Model()
    model.add_binaries(nv * npas)
    y = np.arange(nv * npas).reshape(nv, npas)
    var = model.var
    parts = []
    kinds = ["lin", "sq", "prod", "hinge", "min", "abs", "pair", "bin"]
    for _ in range(int(rng.integers(1, 6))):
        kind = kinds[int(rng.integers(len(kinds)))]
        v, u = (int(x) for x in rng.integers(0, nv, 2))
        w = int(rng.integers(-5, 10))
        c = int(rng.integers(-2, 4))
        load_v = quicksum(var(int(i)) for i in y[v])
        load_u = quicksum(var(int(i)) for i in y[u])
        if kind == "lin":
            parts.append(quicksum(int(rng.integers(-5, 10)) * var(int(i)) for i in y.ravel()) + c)
        elif kind == "sq":
            parts.append(w * (load_v - c) ** 2)
        elif kind == "prod":
            parts.append(w * (load_v + c) * (2 * load_u))
        elif kind == "hinge":
            parts.append(w * max_(load_v - c, constant=0))
        elif kind == "min":
            parts.append(w * min_(load_v, constant=c))
        elif kind == "abs":
            parts.append(w * abs_(load_v - c))
        elif kind == "pair":
            i, j = (int(x) for x in rng.integers(0, nv * npas, 2))
            parts.append(w * var(i) * var(j))
        else:  # a function of one binary
            i = int(rng.integers(0, nv * npas))
            parts.append(w * max_(3 * var(i) - 1, constant=0))
    if rng.random() < 0.4:  # a residual: the max of two taxis' loads
        v, u = (int(x) for x in rng.integers(0, nv, 2))
        parts.append(
            max_(quicksum(var(int(i)) for i in y[v]), quicksum(var(int(i)) for i in y[u]) + 1)
        )
    return quicksum(parts)


@settings(max_examples=80, deadline=None)
@given(st.integers(0, 10**6), st.integers(1, 3), st.integers(1, 4), st.booleans())
def test_canonical_form_equals_the_expression(seed: int, nv: int, npas: int, maximize: bool):
    expr = _random_expression(seed, nv, npas)
    canon = from_expression(expr, nv, npas, maximize=maximize)
    sign = -1.0 if maximize else 1.0
    for choice in itertools.product(range(nv), repeat=npas):
        x = assignment_matrix(np.array(choice), nv)
        assert canon.value(x) == pytest.approx(sign * evaluate(expr, x.ravel()), abs=1e-9)


@settings(max_examples=40, deadline=None)
@given(st.integers(0, 10**6), st.integers(1, 3), st.integers(1, 4))
def test_every_route_finds_the_brute_force_optimum(seed: int, nv: int, npas: int) -> None:
    class Fresh:
        """A new canonical form per solve, as level 1 builds one per step."""

        name = "random"

        def canonical(self, problem):
            return from_expression(_random_expression(seed, nv, npas), nv, npas)

    canon = Fresh().canonical(None)
    best = brute_optimum(canon)
    p = random_problem(np.random.default_rng(0), nv, npas)
    routes = ["auto", "milp"] + (["assignment"] if choose_route(canon)[0] != "milp" else [])
    for method in routes:
        res = solve_assignment(p, Fresh(), AssignmentSettings(method=method))
        assert res.status == "optimal", (method, res.info)
        assert canon.value(assignment_matrix(res.taxi_of, nv)) == pytest.approx(best, abs=1e-6)


def test_convex_load_functions_take_the_assignment_route() -> None:
    """Hinges and squares with per-taxi weights are separable and convex: exact assignment."""
    rng = np.random.default_rng(5)
    p = random_problem(rng, 3, 5)
    code = HEAD + (
        f"    cost1 = {LIN}\n"
        "    cost2 = gb.quicksum(gb.max_(gb.quicksum(self.y[v, p] for p in self.passenger) - 1, 0)"
        " for v in self.taxi)\n"
        "    cost3 = gb.quicksum((v % 3 + 1) * gb.quicksum(self.y[v, p] for p in self.passenger)"
        " ** 2 for v in self.taxi)\n"
        "    self.model.setObjective(cost1 + 300 * cost2 + 50 * cost3, gb.GRB.MINIMIZE)\n"
    )
    obj = CodeObjective.from_text(code)
    canon = canonical_objective(obj, p)
    assert choose_route(canon) == ("load-assignment", "linear + convex functions of taxi loads")
    res = solve_assignment(p, obj, AssignmentSettings())
    assert res.info["route"] == "load-assignment"
    assert res.objective == pytest.approx(brute_optimum(canon))
    milp = solve_assignment(p, obj, AssignmentSettings(method="milp"))
    assert milp.objective == pytest.approx(res.objective)


def test_non_convex_objective_goes_to_the_milp_and_is_exact() -> None:
    p = random_problem(np.random.default_rng(9), 3, 5)
    code = objective_code(SQUARE_SPELLINGS["power"], weight=-40)  # rewards stacking: concave
    obj = CodeObjective.from_text(code)
    canon = canonical_objective(obj, p)
    route, why = choose_route(canon)
    assert route == "milp" and "non-convex" in why
    res = solve_assignment(p, obj, AssignmentSettings())
    assert res.info["route"] == "milp" and not res.info["limited"]
    assert res.objective == pytest.approx(brute_optimum(canon))
    with pytest.raises(RouteError, match="non-convex"):
        solve_assignment(p, obj, AssignmentSettings(method="assignment"))


def test_residual_objective_milp_with_node_limit_is_recorded() -> None:
    """max_ over several taxis' loads is residual: MILP, warm-started; a node limit that binds
    is reported (`limited`) and still gives a feasible assignment."""
    p = random_problem(np.random.default_rng(2), 6, 9)
    code = HEAD + (
        f"    cost1 = {LIN}\n"
        "    makespan = gb.max_([gb.quicksum(self.y[v, p] for p in self.passenger)"
        " for v in self.taxi])\n"
        "    self.model.setObjective(cost1 + 500 * makespan, gb.GRB.MINIMIZE)\n"
    )
    obj = CodeObjective.from_text(code)
    exact = solve_assignment(p, obj, AssignmentSettings())
    assert exact.info["route"] == "milp" and exact.status == "optimal"
    again = solve_assignment(p, obj, AssignmentSettings())
    assert np.array_equal(again.taxi_of, exact.taxi_of)  # deterministic
    limited = solve_assignment(p, obj, AssignmentSettings(node_limit=1))
    assert np.bincount(limited.taxi_of, minlength=6).sum() == 9
    if limited.info["limited"]:
        assert limited.status.startswith("work_limit")


def test_summary_counts_routes_and_limited_steps() -> None:
    res = simulate(suite_scenario("nyc", "S2"), TwoLevelDispatcher(manual_objective("default")))
    assert res.metrics["level1_limited_steps"] == 0
    assert res.metrics["level1_routes"] == {"load-assignment": res.metrics["n_decisions"]}


def test_quadratic_assignment_beyond_the_pair_cap_is_refused_with_advice() -> None:
    """Chain costs y[v,p] * y[v,q] over every pair of passengers: refused (too_large) at a step
    where they exceed MAX_PAIRS, with what to write instead; the dispatcher falls back."""
    from modevolve.dispatch.code_objective import MAX_PAIRS
    from modevolve.objective_code import ObjectiveCodeError

    code = HEAD + (
        f"    cost1 = {LIN}\n"
        "    cost2 = gb.quicksum(self.y[v, p] * self.y[v, q] * self.distMatrix"
        "[self.passenger[p].destination][self.passenger[q].origin] for v in self.taxi"
        " for p in self.passenger for q in self.passenger if p != q)\n"
        "    self.model.setObjective(cost1 + cost2, gb.GRB.MINIMIZE)\n"
    )
    obj = CodeObjective.from_text(code)
    small = random_problem(np.random.default_rng(1), 3, 4)
    canon = canonical_objective(obj, small)
    assert 0 < canon.n_pairs <= MAX_PAIRS
    assert solve_assignment(small, obj, AssignmentSettings()).objective == pytest.approx(
        brute_optimum(canon)
    )
    big = random_problem(np.random.default_rng(1), 40, 40)
    with pytest.raises(ObjectiveCodeError, match="load square") as info:
        canonical_objective(obj, big)
    assert info.value.verdict.error_kind == "too_large"
    res = TwoLevelDispatcher(obj).assign(None, big)  # type: ignore[arg-type]
    assert res.fallback is not None and "too_large" in res.fallback


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_fast_load_paths_equal_the_dense_assignment(seed: int, monkeypatch) -> None:
    """The run-transportation LP (hinges) and the sparse candidate matching (more taxis than
    passengers) reach the dense slot assignment's optimum value."""
    import modevolve.dispatch.assignment as level1
    from modevolve.objective_code.canonical import CanonicalObjective, LoadTerm

    rng = np.random.default_rng(seed)
    for nv, npas in ((12, 30), (60, 25)):
        cost = rng.integers(0, 900, size=(nv, npas)).astype(float)
        hinge = LoadTerm("max", np.full(nv, 300.0), ((np.ones(nv), np.full(nv, -2.0)),), 0.0)
        square = LoadTerm("square", np.full(nv, 40.0), ((np.ones(nv), np.zeros(nv)),))
        for loads in ((hinge,), (square,), (hinge, square)):
            canon = CanonicalObjective(nv, npas, 0.0, cost, loads)
            monkeypatch.setattr(level1, "BLOCK_LIMIT", 0)
            monkeypatch.setattr(level1, "DENSE_LIMIT", 0)
            fast = canon.value(assignment_matrix(level1.load_assignment(canon), nv))
            monkeypatch.setattr(level1, "BLOCK_LIMIT", 10**12)
            monkeypatch.setattr(level1, "DENSE_LIMIT", 10**12)
            dense = canon.value(assignment_matrix(level1.load_assignment(canon), nv))
            assert fast == pytest.approx(dense, abs=1e-6)
