"""Objective code compiled into level 1 equals the same objective written by hand."""

from __future__ import annotations

import numpy as np
import pytest

from modevolve.dispatch.assignment import AssignmentSettings, solve_assignment
from modevolve.dispatch.code_objective import FALLBACK_MARKER, CodeObjective, StepwiseObjective
from modevolve.dispatch.objectives import manual_objective
from modevolve.dispatch.two_level import TwoLevelDispatcher
from modevolve.prompts import DEFAULT_OBJECTIVE_CODE
from modevolve.scenarios import suite_scenario
from modevolve.sim import simulate
from tests.dispatch.test_assignment import assign_matrix, random_problem

FJW = """def dynamic_obj_func(self):
    cost1 = gb.quicksum(self.y[v, p] * max(self.taxi[v].arrival_time + self.distMatrix[self.taxi[v].start_pos][self.passenger[p].origin] - self.passenger[p].arrTime, 0) for v in self.taxi for p in self.passenger)
    cost2 = gb.quicksum(gb.quicksum(self.y[v, p] for p in self.passenger) ** 2 for v in self.taxi)
    weights = [1, 10000]
    costs = [cost1, cost2]
    self.model.setObjective(sum(w * c for w, c in zip(weights, costs)), gb.GRB.MINIMIZE)
"""  # noqa: E501


@pytest.mark.parametrize(
    ("code", "name"), [(DEFAULT_OBJECTIVE_CODE, "default"), (FJW, "first-job-wait")]
)
def test_code_equals_manual_objective(code: str, name: str) -> None:
    rng = np.random.default_rng(8)
    obj = manual_objective(name)
    for nv, npas in ((5, 7), (12, 20)):
        p = random_problem(rng, nv, npas, nz=6)
        via_code = solve_assignment(p, CodeObjective.from_text(code), AssignmentSettings())
        direct = solve_assignment(p, obj, AssignmentSettings())
        assert via_code.objective == pytest.approx(direct.objective)
        assert obj.value(p, assign_matrix(p, via_code.taxi_of)) == pytest.approx(direct.objective)


def test_large_step_is_not_refused() -> None:
    """The interpreter's work cap scales with the step's pairs (200 x 100 here)."""
    p = random_problem(np.random.default_rng(1), 100, 200, nz=8)
    res = solve_assignment(p, CodeObjective.from_text(DEFAULT_OBJECTIVE_CODE), AssignmentSettings())
    assert res.status == "optimal"


def test_refused_code_falls_back_and_is_recorded() -> None:
    bad = "def dynamic_obj_func(self):\n    self.model.setObjective(self.y[0, 0] / self.y[1, 1])\n"
    res = simulate(suite_scenario("nyc", "S2"), TwoLevelDispatcher(CodeObjective.from_text(bad)))
    assert res.metrics["fallbacks"] == res.metrics["n_decisions"]
    assert all("fallback_reason" in s for s in res.steps)


def test_stepwise_folder(tmp_path) -> None:
    (tmp_path / "step_000.txt").write_text(FJW)
    (tmp_path / "step_001.txt").write_text(f"{FALLBACK_MARKER}\n{DEFAULT_OBJECTIVE_CODE}")
    sw = StepwiseObjective(tmp_path)
    assert isinstance(sw.by_step[0], CodeObjective)
    assert sw.by_step[1] is manual_objective("default")
    res = simulate(suite_scenario("nyc", "S2"), TwoLevelDispatcher(sw))
    assert res.metrics["fallbacks"] == 0
