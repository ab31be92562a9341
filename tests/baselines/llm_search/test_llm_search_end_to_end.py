"""Both searches end to end with the offline proposer: valid runs, determinism, the factory."""

from __future__ import annotations

import pytest

from modevolve.baselines.llm_search import (
    OFFLINE_LABEL,
    PriorityPlanner,
    run_search,
)
from modevolve.baselines.llm_search.eoh import EoHSettings, eoh
from modevolve.baselines.llm_search.funsearch import FunSearchSettings, funsearch
from modevolve.baselines.llm_search.offline import OfflineSearchProposer
from modevolve.baselines.llm_search.search import minutes
from modevolve.errors import ModevolveError
from modevolve.scenarios import Scenario
from modevolve.sim import check_invariants, simulate


@pytest.mark.parametrize("method", ["funsearch", "eoh"])
def test_search_then_simulate(small_nyc: Scenario, method: str) -> None:
    kw = {"population": 3, "iterations": 2} if method == "eoh" else {}
    search = run_search(method, small_nyc, "offline", seed=0, **kw)
    planner = search.planner()
    assert isinstance(planner, PriorityPlanner) and planner.name == method
    result = simulate(small_nyc, planner)
    assert check_invariants(result) == []
    assert not planner.failures
    assert search.proposer == OFFLINE_LABEL
    assert result.metrics["mean_wait_min"] == pytest.approx(search.best_fitness)
    summary = search.summary()
    assert summary["method"] == method and summary["best_code"].startswith("def priority(")


def test_funsearch_is_deterministic(small_nyc: Scenario) -> None:
    a = run_search("funsearch", small_nyc, "offline", seed=2, samples=6)
    b = run_search("funsearch", small_nyc, "offline", seed=2, samples=6)
    c = run_search("funsearch", small_nyc, "offline", seed=3, samples=6)
    assert [s.text for s in a.samples] == [s.text for s in b.samples]
    assert [s.island for s in a.samples] == [s.island for s in b.samples]
    assert (a.best.code, a.best_fitness) == (b.best.code, b.best_fitness)
    assert [s.text for s in a.samples] != [s.text for s in c.samples]


def test_eoh_is_deterministic(small_nyc: Scenario) -> None:
    settings = EoHSettings(population=3, generations=1)
    a = eoh(small_nyc, OfflineSearchProposer(0), seed=1, settings=settings)
    b = eoh(small_nyc, OfflineSearchProposer(0), seed=1, settings=settings)
    assert [s.text for s in a.samples] == [s.text for s in b.samples]
    assert (a.best.code, a.best_fitness, a.history) == (b.best.code, b.best_fitness, b.history)


def test_eoh_paper_budget_on_a_tiny_scenario(hand_scenario: Scenario) -> None:
    res = run_search("eoh", hand_scenario, "offline", seed=0)
    assert len(res.samples) == 205
    assert res.evaluations <= 205
    planner = res.planner()
    assert check_invariants(simulate(hand_scenario, planner)) == []


def test_online_semantics(small_nyc: Scenario) -> None:
    search = run_search("funsearch", small_nyc, samples=3, semantics="online")
    result = simulate(small_nyc, search.planner(), semantics="online")
    assert check_invariants(result) == []
    assert result.metrics["mean_wait_min"] == pytest.approx(search.best_fitness)


def test_unknown_names() -> None:
    with pytest.raises(ModevolveError):
        run_search("alphaevolve", None)  # type: ignore[arg-type]
    with pytest.raises(ModevolveError):
        run_search("eoh", None, proposer="replay")  # type: ignore[arg-type]


def test_fitness_is_total_wait_in_seconds_minutes_only_in_reports(small_nyc: Scenario) -> None:
    res = funsearch(small_nyc, OfflineSearchProposer(0), seed=2, settings=FunSearchSettings(4))
    n = len(small_nyc.requests)
    sim = simulate(small_nyc, res.planner())
    assert res.best_wait_s == float(sim.total_wait_s)
    assert res.best_fitness == minutes(res.best_wait_s, n) == sim.mean_wait_min  # to the bit
    assert res.summary()["best_fitness_min"] == sim.mean_wait_min
    done = [s for s in res.samples if s.fitness is not None]
    assert done and all(s.to_dict()["fitness"] == minutes(s.fitness, n) for s in done)
