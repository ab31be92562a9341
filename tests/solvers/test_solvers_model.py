"""Model API, compile structure, HiGHS statuses and the backend registry."""

from __future__ import annotations

import itertools
import subprocess
import sys

import numpy as np
import pytest

from modevolve.errors import SolverError
from modevolve.solvers import (
    Model,
    NonlinearExpressionError,
    SolveStatus,
    get_backend,
    quicksum,
    solve,
)
from modevolve.solvers.highs import HighsBackend


def assignment(cost: np.ndarray, weight: float = 0.0, fast: bool = True) -> Model:
    """y[v, p] at v * P + p; each passenger exactly one taxi; cost + weight * sum_v load_v^2."""
    n_taxi, n_pass = cost.shape
    m = Model()
    y = m.add_binaries(n_taxi * n_pass).reshape(n_taxi, n_pass)
    if fast:
        m.add_rows(np.arange(0, y.size + 1, n_taxi), y.T.ravel(), 1.0, 1.0, 1.0)
        m.add_linear_objective(y.ravel(), cost.ravel())
        if weight:
            m.add_convex_squares(np.arange(0, y.size + 1, n_pass), y.ravel(), 1.0, weight)
        return m
    yv = [[m.var(i) for i in row] for row in y]
    for p in range(n_pass):
        m.add_constraint(quicksum(yv[v][p] for v in range(n_taxi)), "==", 1)
    obj = quicksum(yv[v][p] * cost[v, p] for v in range(n_taxi) for p in range(n_pass))
    obj += weight * quicksum(quicksum(yv[v]) ** 2 for v in range(n_taxi))
    m.set_objective(obj)
    return m


def brute_assignment(cost: np.ndarray, weight: float) -> float:
    n_taxi, n_pass = cost.shape
    best = np.inf
    for taxis in itertools.product(range(n_taxi), repeat=n_pass):
        load = np.bincount(taxis, minlength=n_taxi)
        val = cost[list(taxis), range(n_pass)].sum() + weight * (load**2).sum()
        best = min(best, val)
    return float(best)


@pytest.mark.parametrize("fast", [True, False])
@pytest.mark.parametrize("weight", [0.0, 7.5, -3.0])
def test_assignment_is_feasible_and_optimal(fast: bool, weight: float) -> None:
    rng = np.random.default_rng(3)
    cost = rng.uniform(1, 20, size=(3, 5))
    m = assignment(cost, weight, fast)
    res = get_backend().solve(m, mip_rel_gap=0.0)
    assert res.status is SolveStatus.OPTIMAL
    y = res.values.reshape(3, 5)
    assert set(np.unique(y)) <= {0.0, 1.0}
    np.testing.assert_array_equal(y.sum(axis=0), np.ones(5))  # each passenger one taxi
    assert res.objective == pytest.approx(brute_assignment(cost, weight))
    assert m.objective_value(res.values) == pytest.approx(res.objective)
    assert len(res.values) == m.n_vars  # auxiliary columns are dropped
    assert res.n_vars >= m.n_vars and res.backend == "highs"


def test_convex_load_squares_keep_the_lp_integral() -> None:
    """Assignment + convex increments is totally unimodular: solved by the LP shortcut."""
    rng = np.random.default_rng(0)
    cost = rng.uniform(1, 60, size=(20, 10))
    m = assignment(cost, 100.0)
    res = get_backend().solve(m)
    assert res.status is SolveStatus.OPTIMAL and res.nodes == 0
    assert "integral LP" in res.message
    assert m.compile().stats["squares_convex"] == 20
    slow = HighsBackend(lp_first=False).solve(m, mip_rel_gap=0.0)
    assert slow.objective == pytest.approx(res.objective)


def test_infeasible_model() -> None:
    m = Model()
    x, y = m.vars(m.add_binaries(2))
    m.add_constraint(x + y, ">=", 3)
    m.set_objective(x - y)
    for backend in (HighsBackend(), HighsBackend(lp_first=False)):
        res = backend.solve(m)
        assert res.status is SolveStatus.INFEASIBLE and not res.has_solution
        assert res.values is None and res.objective is None and res.message


def test_integer_infeasible_but_lp_feasible() -> None:
    m = Model()
    x, y = m.vars(m.add_binaries(2))
    m.add_constraint(2 * x + 2 * y, "==", 1)
    res = get_backend().solve(m)
    assert res.status is SolveStatus.INFEASIBLE


def test_unbounded_model() -> None:
    m = Model()
    c = m.add_var(0.0)
    (y,) = m.vars(m.add_binaries(1))
    m.set_objective(c + y, "max")
    res = get_backend().solve(m)
    assert res.status is SolveStatus.UNBOUNDED and res.values is None


def market_split(n: int = 36, rows: int = 4, seed: int = 1) -> Model:
    """Cornuejols-Dawande market split: tiny, and notoriously hard for branch and bound."""
    rng = np.random.default_rng(seed)
    a = rng.integers(0, 100, size=(rows, n))
    m = Model()
    x = m.add_binaries(n)
    ptr = np.arange(0, rows * n + 1, n)
    m.add_rows(ptr, np.tile(x, rows), a.ravel(), a.sum(axis=1) // 2, a.sum(axis=1) // 2)
    m.add_linear_objective(x, rng.integers(1, 10, size=n))
    return m


def test_time_limit_status() -> None:
    res = get_backend().solve(market_split(), time_limit=0.3, threads=1)
    assert res.status in (SolveStatus.TIME_LIMIT_FEASIBLE, SolveStatus.TIME_LIMIT_NO_SOLUTION)
    assert res.has_solution == (res.values is not None)
    assert res.wall_s < 5.0 and "time limit" in res.message


def test_constant_and_empty_objectives() -> None:
    m = Model()
    x = m.vars(m.add_binaries(2))
    m.add_constraint(x[0] + x[1], "==", 1)
    m.set_objective(5.0)
    res = get_backend().solve(m)
    assert res.status is SolveStatus.OPTIMAL and res.objective == pytest.approx(5.0)
    assert res.values.sum() == 1.0
    empty = Model()
    empty.set_objective(2.5, "max")
    res = get_backend().solve(empty)
    assert res.status is SolveStatus.OPTIMAL and res.objective == 2.5 and len(res.values) == 0


def test_compile_is_cached_until_the_model_changes() -> None:
    m = Model()
    x = m.vars(m.add_binaries(3))
    m.set_objective(x[0] * x[1] - x[2])
    a = m.compile()
    assert m.compile() is a
    m.add_constraint(x[2], "<=", 0)
    b = m.compile()
    assert b is not a and b.n_rows == a.n_rows + 1
    assert a.stats["binary_products"] == 1 and a.n_cols == 4 and a.n_orig == 3


def test_product_sign_decides_the_linearisation() -> None:
    m = Model()
    x = m.vars(m.add_binaries(2))
    m.set_objective(3 * x[0] * x[1])
    assert m.compile().n_rows == 1  # w >= x + y - 1
    m.set_objective(-3 * x[0] * x[1])
    assert m.compile().n_rows == 2  # w <= x, w <= y
    m.set_objective(x[0] * x[1] - x[1] * x[0])
    assert m.compile().n_cols == 2  # merged to zero: no auxiliary at all


def test_add_rows_validation_and_duplicates() -> None:
    m = Model()
    x = m.add_binaries(3)
    with pytest.raises(ValueError):
        m.add_rows([0, 2], [0, 5], [1, 1], 0, 1)  # index out of range
    with pytest.raises(ValueError):
        m.add_rows([0, 3], [0, 1], [1, 1], 0, 1)  # indptr does not end at nnz
    with pytest.raises(ValueError):
        m.add_rows([0, 1], [0], [np.nan], 0, 1)
    with pytest.raises(ValueError):
        m.add_rows([0, 1], [0], [1.0], 2, 1)  # lower > upper
    rows = m.add_rows([0, 2, 3], [x[0], x[0], x[1]], [1.0, 1.0, 1.0], [2.0, 1.0], [2.0, 1.0])
    np.testing.assert_array_equal(rows, [0, 1])
    m.add_linear_objective(x, [1.0, 1.0, 1.0])
    res = get_backend().solve(m)  # the duplicate x0 + x0 == 2 means x0 = 1
    np.testing.assert_array_equal(res.values, [1.0, 1.0, 0.0])


def test_objective_mixes_expression_and_fast_path() -> None:
    m = Model()
    x = m.add_binaries(3)
    xv = m.vars(x)
    m.add_linear_objective(x, [-1.0, -2.0, -3.0])
    m.add_convex_square(x, [1, 1, 1], weight=2.0)
    m.set_objective(4 * xv[0] * xv[2], "min")
    res = get_backend().solve(m, mip_rel_gap=0.0)
    vals = [m.objective_value(np.array(b, float)) for b in itertools.product((0, 1), repeat=3)]
    assert res.objective == pytest.approx(min(vals))


def test_products_beyond_the_cap_are_refused() -> None:
    m = Model()
    x = m.vars(m.add_binaries(50))
    m.max_product_terms = 1000
    m.set_objective(-(quicksum(x) ** 2) - quicksum(i * v for i, v in enumerate(x)) ** 2)
    with pytest.raises(NonlinearExpressionError, match="too large"):
        m.compile()


def test_non_finite_objective_is_refused() -> None:
    m = Model()
    x = m.vars(m.add_binaries(2))
    m.set_objective(np.inf * x[0] + x[1])
    with pytest.raises(NonlinearExpressionError, match="non-finite"):
        m.compile()


def test_variable_api() -> None:
    m = Model()
    c = m.add_var(-1.0, 4.0, name="c")
    b = m.add_var(-3.0, 5.0, binary=True)
    assert (b.lb, b.ub, b.binary) == (0.0, 1.0, True)
    idx = m.add_vars(3, lb=[0, 1, 2], ub=10, name_prefix="z")
    assert m.var(idx[2]).lb == 2.0 and m.var(idx[0]).name == "z[0]" and c.name == "c"
    with pytest.raises(ValueError):
        m.add_var(2.0, 1.0)
    with pytest.raises(ValueError):
        m.add_constraint(c, "<", 1)
    assert not m.lower_bounds.flags.writeable


def test_threads_seed_and_bad_options() -> None:
    m = assignment(np.arange(6.0).reshape(2, 3), 1.0)
    for threads in (1, 2, 1):
        assert get_backend().solve(m, threads=threads, seed=7).status is SolveStatus.OPTIMAL
    with pytest.raises(SolverError):
        get_backend().solve(m, mip_rel_gap=-1.0)


def test_backend_registry() -> None:
    assert get_backend("HiGHS").name == "highs"
    with pytest.raises(SolverError, match="unknown"):
        get_backend("cplex")
    from modevolve.solvers import gurobi

    if not gurobi.available():
        with pytest.raises(SolverError, match="unavailable"):
            get_backend("gurobi")
    m = Model()
    (x,) = m.vars(m.add_binaries(1))
    m.set_objective(x, "max")
    assert solve(m).objective == 1.0


def test_no_banner_on_stdout() -> None:
    code = (
        "from modevolve.solvers import Model, solve\n"
        "m = Model(); x = m.var(m.add_binaries(1)[0]); m.set_objective(x, 'max')\n"
        "assert solve(m).objective == 1.0\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout == ""
