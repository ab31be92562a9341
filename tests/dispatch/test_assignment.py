"""Level 1: the exact linear-assignment path equals the MILP; every solution is feasible."""

from __future__ import annotations

import itertools

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from modevolve.dispatch.assignment import (
    AssignmentSettings,
    max_useful_load,
    solve_assignment,
    solve_linear_load,
)
from modevolve.dispatch.objectives import MANUAL_OBJECTIVES, manual_objective
from modevolve.dispatch.problem import AssignmentProblem


def random_problem(rng: np.random.Generator, nv: int, npas: int, nz: int = 5) -> AssignmentProblem:
    tt = rng.integers(1, 900, size=(nz, nz))
    np.fill_diagonal(tt, 0)
    return AssignmentProblem(
        taxi_ids=np.arange(nv) + 10,
        start=rng.integers(0, nz, nv),
        available=rng.integers(0, 600, nv),
        passenger_ids=np.arange(npas) + 100,
        origin=rng.integers(0, nz, npas),
        destination=rng.integers(0, nz, npas),
        request=rng.integers(0, 600, npas),
        tt=tt,
        zone_ids=tuple(range(nz)),
    )


def brute_force(problem: AssignmentProblem, objective) -> float:
    best = np.inf
    nv, npas = problem.n_taxis, problem.n_passengers
    for choice in itertools.product(range(nv), repeat=npas):
        a = np.zeros((nv, npas))
        a[list(choice), list(range(npas))] = 1
        best = min(best, objective.value(problem, a))
    return best


def assign_matrix(problem: AssignmentProblem, taxi_of: np.ndarray) -> np.ndarray:
    a = np.zeros((problem.n_taxis, problem.n_passengers))
    a[taxi_of, np.arange(problem.n_passengers)] = 1
    return a


@settings(max_examples=40, deadline=None)
@given(
    st.integers(0, 10_000),
    st.integers(1, 3),
    st.integers(0, 5),
    st.sampled_from(list(MANUAL_OBJECTIVES)),
)
def test_linear_assignment_is_exact(seed, nv, npas, name) -> None:
    problem = random_problem(np.random.default_rng(seed), nv, npas)
    obj = manual_objective(name)
    res = solve_linear_load(problem, obj)
    a = assign_matrix(problem, res.taxi_of)
    assert a.sum(axis=0).tolist() == [1] * npas  # each passenger exactly one taxi
    assert res.objective == pytest.approx(obj.value(problem, a))
    assert res.objective == pytest.approx(brute_force(problem, obj))


@pytest.mark.parametrize("name", list(MANUAL_OBJECTIVES))
def test_linear_assignment_equals_milp(name) -> None:
    rng = np.random.default_rng(5)
    for nv, npas in ((6, 9), (10, 25), (4, 12)):
        problem = random_problem(rng, nv, npas, nz=8)
        obj = manual_objective(name)
        fast = solve_linear_load(problem, obj)
        milp = solve_assignment(problem, obj, AssignmentSettings(method="milp"))
        assert milp.status == "optimal"
        assert fast.objective == pytest.approx(milp.objective, abs=1e-6)
        assert obj.value(problem, assign_matrix(problem, milp.taxi_of)) == pytest.approx(
            milp.objective
        )


def test_load_bound_is_never_binding() -> None:
    """With the slot bound lifted to P, the optimum is the same."""
    rng = np.random.default_rng(11)
    problem = random_problem(rng, 3, 30, nz=6)
    obj = manual_objective("distance-utilization")
    cost = obj.cost_matrix(problem)
    assert max_useful_load(cost, 100) < 30
    res = solve_linear_load(problem, obj)
    milp = solve_assignment(problem, obj, AssignmentSettings(method="milp"))
    assert res.objective == pytest.approx(milp.objective)


def test_tie_seed_breaks_ties_only() -> None:
    """Identical taxis: every tie seed reaches the same objective value (within 0.25)."""
    rng = np.random.default_rng(3)
    base = random_problem(rng, 1, 8, nz=6)
    problem = AssignmentProblem(
        taxi_ids=np.arange(6),
        start=np.repeat(base.start, 6),
        available=np.zeros(6, dtype=np.int64),
        passenger_ids=base.passenger_ids,
        origin=base.origin,
        destination=base.destination,
        request=base.request,
        tt=base.tt,
        zone_ids=base.zone_ids,
    )
    obj = manual_objective("default")
    plain = solve_linear_load(problem, obj)
    choices = set()
    for seed in range(6):
        res = solve_linear_load(problem, obj, tie_seed=seed)
        a = assign_matrix(problem, res.taxi_of)
        assert obj.value(problem, a) == pytest.approx(plain.objective)
        choices.add(tuple(res.taxi_of))
    assert len(choices) > 1  # different seeds pick different equal optima


def test_ties_spread_without_load_term() -> None:
    """Identical taxis, no load term: the batch is spread, and the choice stays optimal."""
    from modevolve.dispatch.assignment import spread_argmin

    cost = np.array([[5.0, 5.0, 5.0, 1.0], [5.0, 5.0, 5.0, 2.0], [5.0, 5.0, 5.0, 1.0]])
    taxi_of = spread_argmin(cost)
    assert taxi_of.tolist() == [0, 1, 2, 0]
    assert cost[taxi_of, np.arange(4)].sum() == cost.min(axis=0).sum()
