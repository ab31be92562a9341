"""Methods resolve at run time; a search method gets the run's budget and proposer."""

from __future__ import annotations

import pytest

from modevolve.experiments import runner
from modevolve.experiments.runner import run_planner_method
from modevolve.experiments.suites import TABLE_METHODS, SearchBudget
from modevolve.registry import REGISTRY, MethodUnavailable, method_info
from modevolve.scenarios import make_scenario


def test_registry_covers_the_tables_and_unknown_names_pass_through() -> None:
    assert set(TABLE_METHODS) <= set(REGISTRY)
    info = method_info("brand-new")
    assert info.name == info.label == "brand-new" and info.category == "Other"


def test_unregistered_method_is_unavailable() -> None:
    sc = make_scenario("nyc", 5, 3, 300, seed=1)
    with pytest.raises(MethodUnavailable, match="not one of"):
        run_planner_method(method_info("no-such"), sc, 0, None, "paper")


def test_search_methods_get_the_budget(monkeypatch) -> None:
    seen = {}

    def run_method(scenario, method, **kw):
        seen.update(method=method, **kw)
        return "result"

    monkeypatch.setattr(runner, "run_method", run_method)
    sc = make_scenario("nyc", 5, 3, 300, seed=1)
    out = run_planner_method(method_info("eoh"), sc, 2, SearchBudget(4, 3), "paper", "offline")
    assert out == "result"
    assert seen == {
        "method": "eoh",
        "semantics": "paper",
        "seed": 2,
        "reposition": "none",  # no repositioning: the paper's behaviour
        "population": 4,
        "iterations": 3,
        "proposer": "offline",
    }
    run_planner_method(method_info("eoh"), sc, 2, SearchBudget(4, 3), "paper", "offline", "lp")
    assert seen["reposition"] == "lp"


def test_missing_dependency_is_unavailable(monkeypatch) -> None:
    def run_method(scenario, method, **_):
        raise ImportError("No module named 'torch'")

    monkeypatch.setattr(runner, "run_method", run_method)
    sc = make_scenario("nyc", 5, 3, 300, seed=1)
    with pytest.raises(MethodUnavailable, match="torch"):
        run_planner_method(method_info("rl-seq"), sc, 0, None, "paper")
