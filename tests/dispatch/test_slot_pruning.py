"""Level 1 at scale: the slot assignment on the pruned columns has the full problem's optimum."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import modevolve.dispatch.assignment as level1
from modevolve.dispatch.assignment import (
    AssignmentSettings,
    assignment_matrix,
    load_assignment,
    slot_solver,
    solve_assignment,
)
from modevolve.dispatch.objectives import manual_objective
from modevolve.dispatch.slot_pruning import pruned_slot_assignment, slot_bounds
from modevolve.objective_code.canonical import CanonicalObjective, LoadTerm, linear_load
from tests.dispatch.test_assignment import random_problem


def reference_bounds(cost: np.ndarray, marg: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """`slot_bounds` as it was written before pruning (dense: one sort of every taxi's row)."""
    nv, npas = cost.shape
    k = marg.shape[1]
    bound = np.full(npas, np.inf)
    first = 1 if nv > npas else -(-(npas - 1) // max(nv - 2, 1))
    for j in range(max(first, 1), min(k, npas, max(first, 1) + 3) + 1):
        rank = (npas - 1) // j + 1
        if rank >= nv:
            continue
        bound = np.minimum(bound, np.partition(cost + marg[:, j - 1 : j], rank, axis=0)[rank])
    if not np.isfinite(bound).all():
        return bound, np.full(nv, min(k, npas), dtype=np.int64)
    slack = bound[None, :] - cost
    scale = max(1.0, float(np.abs(bound).max()))
    kk = min(k, npas)
    ranked = -np.sort(-slack, axis=1)[:, :kk]
    ok = ranked + 1e-9 * scale >= marg[:, :kk]
    cap = np.where(ok.any(axis=1), kk - np.argmax(ok[:, ::-1], axis=1), 0)
    return bound, cap.astype(np.int64)


def canon_of(rng: np.random.Generator, nv: int, npas: int, kind: str, ties: bool):
    cost = rng.integers(0, 900, size=(nv, npas)).astype(float)
    if not ties:
        cost = cost + rng.random((nv, npas))
    if kind == "square":
        return linear_load(cost, 40.0)
    hinge = LoadTerm("max", np.full(nv, 300.0), ((np.ones(nv), np.full(nv, -2.0)),), 0.0)
    return CanonicalObjective(nv, npas, 0.0, cost, (hinge, *linear_load(cost, 25.0).loads))


def solve(canon: CanonicalObjective, monkeypatch, pruned: bool) -> np.ndarray:
    monkeypatch.setattr(level1, "DENSE_LIMIT", 0 if pruned else 10**12)
    monkeypatch.setattr(level1, "BLOCK_LIMIT", 10**12)
    return load_assignment(canon)


@settings(max_examples=60, deadline=None)
@given(
    st.integers(0, 10**6),
    st.integers(2, 30),
    st.integers(1, 45),
    st.sampled_from(["square", "hinge+square"]),
    st.booleans(),
)
def test_pruned_optimum_is_the_full_optimum(seed, nv, npas, kind, ties) -> None:
    """Pruned and full: the same optimal value (integer costs, many ties), and the very same
    assignment when the optimum is unique (costs with random fractions)."""
    with pytest.MonkeyPatch.context() as mp:
        canon = canon_of(np.random.default_rng(seed), nv, npas, kind, ties)
        full, pruned = solve(canon, mp, False), solve(canon, mp, True)
    value = canon.value(assignment_matrix(full, nv))
    assert canon.value(assignment_matrix(pruned, nv)) == pytest.approx(value, abs=1e-6)
    if not ties:
        assert pruned.tolist() == full.tolist()


@settings(max_examples=60, deadline=None)
@given(
    st.integers(0, 10**6),
    st.integers(2, 40),
    st.integers(1, 60),
    st.sampled_from(["uniform", "sorted", "any"]),
)
def test_slot_bounds_are_the_dense_bounds(seed, nv, npas, marginals) -> None:
    """The sparse caps and the one-partition bound equal the dense computation exactly (also
    for marginals that decrease: the MILP route's warm start)."""
    rng = np.random.default_rng(seed)
    cost = rng.integers(0, 500, size=(nv, npas)).astype(float)
    k = int(rng.integers(1, npas + 1))
    if marginals == "uniform":
        marg = np.broadcast_to(40.0 * (2 * np.arange(1, k + 1) - 1), (nv, k))
    else:
        marg = rng.integers(-100, 300, size=(nv, k)).astype(float)
        marg = np.sort(marg, axis=1) if marginals == "sorted" else marg
    b, c = slot_bounds(cost, marg)
    rb, rc = reference_bounds(cost, np.ascontiguousarray(marg))
    assert np.array_equal(b, rb) and np.array_equal(c, rc)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_sparse_matching_of_the_pruned_columns_is_optimal(seed: int) -> None:
    """Above its dense limit the pruned problem is a sparse matching: the same optimum."""
    rng = np.random.default_rng(seed)
    for nv, npas in ((12, 30), (60, 25), (30, 80)):
        canon = canon_of(rng, nv, npas, "square", ties=True)
        slots = np.broadcast_to(40.0 * (2 * np.arange(1, npas + 1) - 1), (nv, npas))
        sparse = pruned_slot_assignment(canon.linear, slots, slot_solver(), dense_limit=0)
        dense = pruned_slot_assignment(canon.linear, slots, slot_solver(), dense_limit=10**12)
        assert sparse is not None and dense is not None
        assert canon.value(assignment_matrix(sparse, nv)) == pytest.approx(
            canon.value(assignment_matrix(dense, nv)), abs=1e-6
        )


def test_a_step_over_the_dense_cap_is_solved_pruned() -> None:
    """643 passengers x 400 taxis with a wide cost spread: the full slot matrix would be over
    `MAX_LEVEL1_ENTRIES` (the Chicago day's failure); pruned it is solved, each passenger once."""
    problem = random_problem(np.random.default_rng(3), 400, 643, nz=19)
    problem = type(problem)(**{**problem.__dict__, "available": problem.available * 30})
    canon = linear_load(manual_objective("default").cost_matrix(problem), 100.0)
    assert problem.n_passengers * 400 * level1.max_useful_load(canon.linear, 100.0) > (
        level1.MAX_LEVEL1_ENTRIES
    )
    res = solve_assignment(problem, manual_objective("default"), AssignmentSettings())
    assert res.status == "optimal"
    assert np.bincount(res.taxi_of, minlength=400).sum() == 643
