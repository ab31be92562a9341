"""The two-level dispatcher on the released instances against the reference values."""

from __future__ import annotations

import pytest

from modevolve.dispatch.assignment import AssignmentSettings
from modevolve.dispatch.objectives import manual_objective
from modevolve.dispatch.two_level import TwoLevelDispatcher
from modevolve.scenarios import suite_scenario
from modevolve.sim import check_invariants, simulate


def run(city: str, objective: str, **kw) -> float:
    res = simulate(
        suite_scenario(city, "S2"), TwoLevelDispatcher(manual_objective(objective), **kw)
    )
    assert check_invariants(res) == []
    return res.mean_wait_min


def test_default_matches_reference_within_tie_spread() -> None:
    # docs/paper-semantics.md, reference values: default objective over 50 tie draws,
    # NYC 4.78..4.99, Chicago 11.70..15.81
    assert 4.775 <= run("nyc", "default") <= 4.995  # the reference range is rounded
    assert 11.70 <= run("chicago", "default") <= 15.81


def test_first_job_wait_reference() -> None:
    assert run("nyc", "first-job-wait") == pytest.approx(1.19, abs=0.05)
    assert run("chicago", "first-job-wait") == pytest.approx(8.4, abs=0.3)


def test_manual_objectives_order_as_in_paper() -> None:
    for city in ("nyc", "chicago"):
        w = {o: run(city, o) for o in ("distance", "distance-utilization", "default")}
        assert w["distance"] > w["distance-utilization"] > w["default"]
        assert run(city, "temporal-utilization") > w["default"]


def test_milp_path_gives_a_valid_run_of_equal_quality() -> None:
    milp = run("nyc", "default", assignment=AssignmentSettings(method="milp"))
    assert 4.775 <= milp <= 4.995


def test_plan_stats_recorded() -> None:
    res = simulate(suite_scenario("nyc", "S2"), TwoLevelDispatcher())
    assert all("level1_s" in s and "level2_s" in s for s in res.steps)
    assert res.metrics["fallbacks"] == 0
