"""Level 1 on the kept taxis (`dispatch.fleet_pruning`) has the whole fleet's optimal value."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import modevolve.dispatch.assignment as level1
import modevolve.dispatch.fleet_pruning as pruning
from modevolve.dispatch.assignment import AssignmentSettings, assignment_matrix, solve_assignment
from modevolve.dispatch.code_objective import CodeObjective
from modevolve.dispatch.fleet_pruning import chains, kept_taxis
from modevolve.dispatch.objectives import (
    MANUAL_OBJECTIVE_CODE,
    LinearLoadObjective,
    manual_objective,
)
from modevolve.dispatch.problem import AssignmentProblem

OBJECTIVES = [
    "default", "first-job-wait", "distance", "temporal-utilization", "code:default", "code:evolved",
]  # fmt: skip
#: The benchmarks' evolved objective (c1, a busy-taxi indicator, first-job wait, load square):
#: proven by `chain_proof`, so compiled on the kept taxis only.
EVOLVED = "benchmarks/data/offline_best_nyc_s9.txt"


def problem_of(seed: int, nv: int, npas: int, nz: int, ties: bool) -> AssignmentProblem:
    """Few zones and available times (long chains, many equal taxis) or spread ones."""
    rng = np.random.default_rng(seed)
    tt = rng.integers(1, 900, size=(nz, nz))
    np.fill_diagonal(tt, 0)
    avail = rng.integers(0, 4, nv) * 60 if ties else rng.integers(0, 2000, nv)
    return AssignmentProblem(
        taxi_ids=np.arange(nv) + 10,
        start=rng.integers(0, nz, nv),
        available=avail,
        passenger_ids=np.arange(npas) + 100,
        origin=rng.integers(0, nz, npas),
        destination=rng.integers(0, nz, npas),
        request=rng.integers(0, 600, npas),
        tt=tt,
        zone_ids=tuple(range(nz)),
    )


def objective_of(name: str):  # type: ignore[no-untyped-def]
    if name == "code:evolved":
        return CodeObjective.from_file(EVOLVED)
    if name.startswith("code:"):
        return CodeObjective.from_text(MANUAL_OBJECTIVE_CODE[name[5:]], name)
    return manual_objective(name)


def full_value(problem: AssignmentProblem, objective, taxi_of: np.ndarray) -> float:  # type: ignore[no-untyped-def]
    canon = level1.canonical_objective(objective, problem)
    return canon.value(assignment_matrix(taxi_of, problem.n_taxis))


#: (taxis, passengers, zones): short chains (many steps skip the sample) and long ones (the
#: path big steps take: T first bounded on a sample of each chain).
SIZES = st.tuples(st.integers(1, 90), st.integers(0, 25), st.integers(1, 6)) | st.tuples(
    st.integers(100, 400), st.integers(5, 40), st.integers(3, 8)
)


@settings(max_examples=200, deadline=None)
@given(
    st.integers(0, 10**6),
    SIZES,
    st.booleans(),
    st.sampled_from(OBJECTIVES),
    st.sampled_from([1, 2, 4]),
)
def test_kept_taxis_keep_the_optimal_value(seed, sizes, ties, name, sample) -> None:
    """Pruned (FLEET_LIMIT 0; T bounded on a sample of `sample` (P + 1) taxis wherever that is
    at most half of the first P + 1 of each chain, and that path taken there) and unpruned: the
    same optimal value of the whole problem, the reported value is the whole problem's value
    of the assignment, every taxi index is valid."""
    nv, npas, nz = sizes
    problem = problem_of(seed, nv, npas, nz, ties)
    objective = objective_of(name)
    _, rank = chains(problem.start, problem.available)
    taken: list[int] = []

    class Spy(pruning._Known):
        def __init__(self, n_taxis, rows, costs_of) -> None:  # type: ignore[no-untyped-def]
            if rows.size < int((rank <= npas).sum()):  # a sample, not the first P + 1
                taken.append(1)
            super().__init__(n_taxis, rows, costs_of)

    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(level1, "FLEET_LIMIT", 10**12)
        full = solve_assignment(problem, objective, AssignmentSettings())
        mp.setattr(level1, "FLEET_LIMIT", 0)
        mp.setattr(pruning, "SAMPLE_MIN_ENTRIES", 0)
        mp.setattr(pruning, "SAMPLE_FACTOR", sample)
        mp.setattr(pruning, "_Known", Spy)
        pruned = solve_assignment(problem, objective, AssignmentSettings())
    assert pruned.status == full.status == "optimal"
    assert "fleet_kept" not in full.info
    assert pruned.taxi_of.shape == (npas,) and ((pruned.taxi_of >= 0) & (pruned.taxi_of < nv)).all()
    value = full_value(problem, objective, pruned.taxi_of)
    assert value == pytest.approx(full.objective, abs=1e-6)
    assert pruned.objective == pytest.approx(value, abs=1e-6)
    if npas and nv > 0:
        depth = -(-sample * (npas + 1) // int((rank == 0).sum()))
        if npas < int((rank < depth).sum()) <= int((rank <= npas).sum()) // 2:
            assert taken


def test_a_busy_step_keeps_few_taxis() -> None:
    """Many equal idle taxis per zone: at most P + 1 of each zone survive, far fewer in all."""
    problem = problem_of(3, 4000, 40, 19, True)
    kept = level1.manual_kept_taxis(problem, manual_objective("default"))
    assert kept is not None and kept[0].size <= 19 * 41
    keep = kept[0]
    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(level1, "FLEET_LIMIT", 10**12)
        full = solve_assignment(problem, manual_objective("default"), AssignmentSettings())
    pruned = solve_assignment(problem, manual_objective("default"), AssignmentSettings())
    assert pruned.info["fleet_kept"] == keep.size
    assert pruned.objective == pytest.approx(full.objective, abs=1e-6)


def test_unsorted_costs_are_not_pruned() -> None:
    """A negative weight on the temporal cost (cheaper when later) breaks the chains: no
    pruning for the manual objective, and the check refuses it as objective code."""
    problem = problem_of(5, 300, 30, 3, False)
    later_is_cheaper = LinearLoadObjective("neg", {"c1": 1.0, "c3": -1.0}, 100.0)
    assert level1.manual_kept_taxis(problem, later_is_cheaper) is None
    code = MANUAL_OBJECTIVE_CODE["temporal-utilization"].replace("1 * c3", "-1 * c3")
    assert "-1 * c3" in code
    canon = level1.canonical_objective(CodeObjective.from_text(code, "neg"), problem)
    assert level1.code_kept_taxis(canon, problem) is None


def test_chains_order_each_zone_by_available_time() -> None:
    start, avail = np.array([1, 0, 1, 0, 1]), np.array([5, 7, 5, 3, 1])
    order, rank = chains(start, avail)
    assert order.tolist() == [3, 1, 4, 0, 2] and rank.tolist() == [0, 1, 0, 1, 2]
    costs = np.array([[0.0], [9.0], [0.0], [9.0], [0.0]])
    assert kept_taxis(start, avail, 0, 0.0, lambda r: costs[r]) is None


@settings(max_examples=60, deadline=None)
@given(st.integers(0, 10**6), st.integers(1, 30), st.integers(1, 30), st.booleans())
def test_assignment_value_is_the_matrix_value(seed, nv, npas, fractions) -> None:
    """The value without the matrix is bit-identical (integer costs), and equal otherwise."""
    rng = np.random.default_rng(seed)
    cost = rng.integers(-500, 900, size=(nv, npas)).astype(float)
    if fractions:
        cost += rng.random((nv, npas))
    canon = level1.linear_load(cost, float(rng.integers(0, 200)), float(rng.integers(-9, 9)))
    taxi_of = rng.integers(0, nv, npas)
    want = canon.value(assignment_matrix(taxi_of, nv))
    got = level1.assignment_value(canon, taxi_of)
    assert got == want if not fractions else got == pytest.approx(want)


def test_proven_code_is_compiled_on_the_kept_taxis_only() -> None:
    """A busy step of the evolved code objective: the program is compiled on a sample and the
    taxis its bound adds, never on the whole fleet, and the optimum is the whole fleet's."""
    problem = problem_of(11, 4000, 150, 19, False)
    objective = CodeObjective.from_file(EVOLVED)
    assert objective.chain_proof is not None
    sizes: list[int] = []
    compile_step = objective.canonical

    def spy(p: AssignmentProblem):  # type: ignore[no-untyped-def]
        sizes.append(p.n_taxis)
        return compile_step(p)

    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(objective, "canonical", spy)
        pruned = solve_assignment(problem, objective, AssignmentSettings())
        compiled = list(sizes)
        mp.setattr(level1, "FLEET_LIMIT", 10**12)
        full = solve_assignment(problem, objective, AssignmentSettings())
    assert max(compiled) < 4000 and sum(compiled) < 4000, compiled
    assert pruned.info["fleet_kept"] < sum(compiled)
    assert full_value(problem, objective, pruned.taxi_of) == pytest.approx(full.objective, abs=1e-6)


def test_the_sample_bound_computes_fewer_rows_than_the_exact_one() -> None:
    """`kept_taxis` bounds T on a sample first: fewer cost rows than the first P + 1 of each
    chain, at least the taxis the exact T keeps, and the same optimal value."""
    problem = problem_of(12, 4000, 120, 19, False)
    objective = manual_objective("first-job-wait")
    cost = objective.cost_matrix(problem)
    asked: list[int] = []

    def costs_of(rows: np.ndarray) -> np.ndarray:
        asked.append(rows.size)
        return cost[rows]

    kept = kept_taxis(problem.start, problem.available, 120, 1e4, costs_of)
    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(pruning, "SAMPLE_FACTOR", 10**9)  # never smaller: the exact T
        exact = kept_taxis(problem.start, problem.available, 120, 1e4, lambda r: cost[r])
    _, rank = chains(problem.start, problem.available)
    assert kept is not None and exact is not None and len(asked) == 2
    assert sum(asked) < int((rank <= 120).sum())
    assert set(exact[0]) <= set(kept[0])
    assert np.array_equal(kept[1], cost[kept[0]])
