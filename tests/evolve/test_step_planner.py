"""The per-step planner: ask -> check -> compile -> solve, verdicts returned as values."""

from __future__ import annotations

import pytest

from modevolve.evolve import EvolveSettings, StepPlan, StepRecord
from modevolve.evolve.evaluate import CompiledStep, Decision, StepPlanner, Task, settle
from modevolve.objective_code import ObjectiveCodeError, parse_answer
from modevolve.objective_code.verdict import Verdict
from modevolve.prompts import DEFAULT_OBJECTIVE_CODE, Feedback
from modevolve.proposers import OfflineProposer
from modevolve.scenarios import make_scenario
from modevolve.sim import SimSettings, decision_times, simulate


@pytest.fixture(scope="module")
def small():
    return make_scenario("nyc", 24, 12, 600, seed=4)


def _record(**kw: object) -> StepRecord:
    base = dict(step=0, time=0, operator="W1", parent=None, queried=True)
    return StepRecord(**{**base, "objective_code": "code", **kw})  # type: ignore[arg-type]


def _compiled(*outcomes: ObjectiveCodeError | None) -> CompiledStep:
    step = CompiledStep(parse_answer(DEFAULT_OBJECTIVE_CODE))
    step.outcomes.extend(outcomes)
    return step


def test_settle_folds_the_compile_outcomes() -> None:
    old = Feedback("earlier", None, None)
    decision = Decision(None, _record(), old)
    assert settle(decision, None) == (decision.record, old)
    assert settle(decision, _compiled()) == (decision.record, old)  # never compiled
    rec, feedback = settle(decision, _compiled(None))
    assert (rec.ok, rec.fallback, feedback) == (True, False, None)
    refused = ObjectiveCodeError(Verdict.failure("too_large", "too large", line=3))
    rec, feedback = settle(decision, _compiled(refused, refused))
    assert (rec.ok, rec.fallback, rec.error_kind) == (False, True, "too_large")
    assert feedback == Feedback("too large", 3, "code")
    # a round that compiled, then one that did not: not ok (counted), but the program was used
    rec, feedback = settle(decision, _compiled(None, refused))
    assert (rec.ok, rec.fallback, rec.error_kind) == (False, False, "too_large")
    assert feedback == Feedback("too large", 3, "code")
    rec, feedback = settle(decision, _compiled(refused, None))  # the last round decides
    assert (rec.ok, rec.fallback, feedback) == (True, False, None)


def test_planner_records_every_step(small) -> None:
    settings = EvolveSettings(population=1, iterations=0, seed=0)
    n = len(decision_times(small, SimSettings(settings.semantics, settings.interval)))
    task = Task(0, 0, tuple(StepPlan("W1") for _ in range(n)), {})
    planner = StepPlanner(task, OfflineProposer(0), settings, len(small.requests))
    res = simulate(small, planner, settings.semantics)
    assert sorted(planner.records) == list(range(len(planner.records)))
    assert all(r.queried and r.ok and not r.fallback for r in planner.records.values())
    assert res.metrics["method"] == "evolved#0" and res.metrics["fallbacks"] == 0
