"""Gurobi and HiGHS agree on the same compiled models (skipped without gurobipy + licence)."""

from __future__ import annotations

import numpy as np
import pytest

from modevolve.solvers import Model, SolveStatus, abs_, get_backend, gurobi, max_, min_, quicksum

pytestmark = pytest.mark.skipif(not gurobi.available(), reason="gurobipy or licence unavailable")


def random_model(seed: int) -> Model:
    rng = np.random.default_rng(seed)
    n_taxi, n_pass = 4, 5
    m = Model()
    y = m.add_binaries(n_taxi * n_pass).reshape(n_taxi, n_pass)
    m.add_rows(np.arange(0, y.size + 1, n_taxi), y.T.ravel(), 1.0, 1.0, 1.0)
    yv = [[m.var(i) for i in row] for row in y]
    cost = rng.uniform(1, 10, size=y.shape)
    loads = [quicksum(row) for row in yv]
    obj = quicksum(yv[v][p] * cost[v, p] for v in range(n_taxi) for p in range(n_pass))
    obj += rng.uniform(0.5, 3) * quicksum(load**2 for load in loads)
    obj -= rng.uniform(0.5, 2) * (yv[0][0] * yv[0][1] + yv[1][2] * yv[1][3])
    obj += 2 * max_(loads[0] - 2, 0) - min_(loads[1], loads[2]) + abs_(loads[3] - 1)
    m.set_objective(obj)
    return m


@pytest.mark.parametrize("seed", range(5))
def test_gurobi_and_highs_agree(seed: int) -> None:
    m = random_model(seed)
    cm = m.compile()
    a = get_backend("highs").solve(cm, mip_rel_gap=0.0)
    b = get_backend("gurobi").solve(cm, mip_rel_gap=0.0)
    assert a.status is b.status is SolveStatus.OPTIMAL
    assert b.objective == pytest.approx(a.objective, abs=1e-6)
    assert m.objective_value(b.values) == pytest.approx(b.objective, abs=1e-6)
    assert b.backend == "gurobi" and len(b.values) == m.n_vars


def test_gurobi_infeasible() -> None:
    m = Model()
    x, y = m.vars(m.add_binaries(2))
    m.add_constraint(x + y, ">=", 3)
    assert get_backend("gurobi").solve(m).status is SolveStatus.INFEASIBLE
