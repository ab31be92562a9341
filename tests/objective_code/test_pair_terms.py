"""`pair_terms`: a proof's linear term, evaluated on a step's arrays, is the compiler's rows bit
for bit where the zone tables apply, and level 1 uses it only once it has been on a step."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from tests.objective_code.test_chain_proof import (
    AVAIL,
    PICKUP,
    REQ,
    SEPARABLE,
    TAXI,
    component_code,
    online_problem,
    program,
)

import modevolve.dispatch.assignment as assignment
from modevolve.dispatch.assignment import code_zone_rows, step_bound
from modevolve.dispatch.code_objective import CodeObjective
from modevolve.dispatch.objectives import MANUAL_OBJECTIVE_CODE
from modevolve.dispatch.problem import AssignmentProblem
from modevolve.objective_code.pair_terms import linear_rows
from modevolve.objective_code.vectorize import vectorize

EVOLVED = Path(__file__).resolve().parents[2] / "benchmarks" / "data" / "offline_best_nyc_s9.txt"


def rows_of(obj: CodeObjective, problem: AssignmentProblem) -> np.ndarray | None:
    assert obj.chain_proof is not None
    return linear_rows(
        obj.chain_proof.linear, problem.start, problem.available, problem.origin,
        problem.destination, problem.request, problem.tt,
    )  # fmt: skip


def exact_program(rng: np.random.Generator) -> CodeObjective:
    """A random weighted sum of zone-separable library components with weights that are
    multiples of 1/2 (exact), a load square and sometimes a constant."""
    names = rng.choice(SEPARABLE, size=int(rng.integers(1, 4)))
    lines = [f"    c{i} = {component_code(n)}" for i, n in enumerate(names)]
    lines.append(f"    c9 = {component_code('load_square')}")
    weights = [float(rng.integers(-40, 400)) / 2 for _ in names]
    total = " + ".join(f"{w!r} * c{i}" for i, w in enumerate(weights)) + " + 50 * c9"
    if rng.random() < 0.5:
        total = f"({total}) / 2 - 7"
    return program("\n".join(lines) + f"\n    self.model.setObjective({total}, gb.GRB.MINIMIZE)\n")


@settings(max_examples=150, deadline=None)
@given(st.integers(0, 10**6), st.integers(1, 40), st.integers(1, 12), st.integers(1, 5))
def test_the_terms_are_the_compiled_rows(seed: int, nv: int, npas: int, nz: int) -> None:
    """On online steps (some taxis idle at the decision, some requests made at it: the zone
    tables' unformed rows too) every proven exact program's term gives the compiler's linear
    costs and constant, bit for bit."""
    rng = np.random.default_rng(seed)
    obj = exact_program(rng)
    proof = obj.chain_proof
    if proof is None or proof.zone_slope is None:
        return
    problem = online_problem(seed, nv, npas, nz)
    if not proof.holds_on(step_bound(problem), float(problem.tt.min())):
        return
    canon = vectorize(obj.program, problem)
    rows = rows_of(obj, problem)
    assert rows is not None
    assert np.array_equal(rows, np.asarray(canon.linear)) and proof.constant == canon.constant


@pytest.mark.parametrize("code", [*MANUAL_OBJECTIVE_CODE.values(), EVOLVED.read_text()])
def test_the_manual_objectives_and_the_evolved_code(code: str) -> None:
    obj = CodeObjective.from_text(code)
    for seed in range(6):
        problem = online_problem(seed, 25, 9, 5)
        canon = vectorize(obj.program, problem)
        assert np.array_equal(rows_of(obj, problem), np.asarray(canon.linear))


@pytest.mark.parametrize(
    "coef",
    [
        f"(0.5 if not {AVAIL} > {REQ} else 2) + abs(min({REQ} - {AVAIL}, 0))",
        f"max({PICKUP}, {AVAIL} - {REQ}, 3) * 2 - min({PICKUP}, 100) / 4",
        f"{PICKUP} ** 2 + {PICKUP} ** 3 / 1024 + {PICKUP} ** 0 + (-{PICKUP}) ** 1",
        f"(1 if {AVAIL} >= {REQ} else 0) * self.M",
        "self.distMatrix[self.passenger[p].origin][self.passenger[p].destination]",
    ],
)
def test_each_kind_of_node(coef: str) -> None:
    """Every node the prover records (not, abs, max/min of three, powers 0-3, /, self.M, a
    travel time between passenger fields) evaluates as the compiler does."""
    obj = program(
        f"    c = gb.quicksum(self.y[v, p] * ({coef}) {TAXI})\n"
        "    self.model.setObjective(3 * c + 1, gb.GRB.MINIMIZE)\n"
    )
    assert obj.chain_proof is not None and obj.chain_proof.linear is not None
    for seed in range(4):
        problem = online_problem(seed, 12, 7, 4)
        canon = vectorize(obj.program, problem)
        assert np.array_equal(rows_of(obj, problem), np.asarray(canon.linear))
        assert obj.chain_proof.constant == canon.constant == 1.0


def test_level_1_evaluates_the_terms_once_they_matched(monkeypatch: pytest.MonkeyPatch) -> None:
    """The first step compiles and compares; later steps evaluate the terms (no compile) and
    give the same tables; an objective whose terms ever differ keeps the compiler."""
    compiles: list[int] = []
    real = assignment.proven_compile

    def counted(*args: object) -> object:
        compiles.append(1)
        return real(*args)  # type: ignore[arg-type]

    monkeypatch.setattr(assignment, "proven_compile", counted)
    obj = CodeObjective.from_file(EVOLVED)
    steps = [online_problem(seed, 30, 11, 5) for seed in range(5)]
    first = code_zone_rows(steps[0], obj)
    assert first is not None and obj.terms_checked is True and len(compiles) == 1
    for problem in steps[1:]:
        tables = code_zone_rows(problem, obj)
        assert tables is not None
        (a, b, pos), _, constant, _ = tables
        whole = obj.canonical(problem)
        assert np.array_equal(np.asarray(whole.linear), a[pos] + b[:, None])
        assert constant == whole.constant
    assert len(compiles) == 1
    # terms that do not match (here: a wrong weight) are found on the first step
    wrong = CodeObjective.from_file(EVOLVED)
    assert wrong.chain_proof is not None
    bad = ("mul", ("lit", 2.0), wrong.chain_proof.linear)
    wrong.chain_proof = dataclasses.replace(wrong.chain_proof, linear=bad)
    for problem in steps:
        tables = code_zone_rows(problem, wrong)
        assert tables is not None
        (a, b, pos), _, _, _ = tables
        assert np.array_equal(np.asarray(wrong.canonical(problem).linear), a[pos] + b[:, None])
    assert wrong.terms_checked is False and len(compiles) == 1 + len(steps)


def test_a_term_that_is_not_finite_or_unknown_is_left_to_the_compiler() -> None:
    problem = online_problem(0, 5, 4, 3)
    pickup = ("dist", ("taxi", "start_pos"), ("passenger", "origin"))
    args = (problem.start, problem.available, problem.origin, problem.destination)
    rest = (problem.request, problem.tt)
    assert linear_rows(("mul", ("lit", 1e300), pickup), *args, *rest) is not None
    huge = ("mul", ("lit", 1e300), ("mul", ("lit", 1e300), pickup))
    assert linear_rows(huge, *args, *rest) is None
    assert linear_rows(None, *args, *rest) is None
