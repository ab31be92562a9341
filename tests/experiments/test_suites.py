"""Suites expand to deterministic, content-addressed runs with the paper's budgets."""

from __future__ import annotations

import pytest

from modevolve.errors import ModevolveError
from modevolve.experiments.suites import (
    PAPER_SEARCH,
    QUICK_SEARCH,
    SUITES,
    TABLE_METHODS,
    RunSpec,
    SearchBudget,
    get_suite,
    unique_runs,
)
from modevolve.scenarios import SUITE


@pytest.mark.parametrize("name", list(SUITES))
def test_every_suite_is_deterministic_and_smaller_when_quick(name: str) -> None:
    s = get_suite(name)
    full, quick = s.runs(), s.runs(quick=True)
    assert [r.run_id for r in full] == [r.run_id for r in s.runs()]
    assert 0 < len(unique_runs(quick)) <= len(unique_runs(full))
    for spec in full + quick:
        assert RunSpec.from_dict(spec.to_dict()) == spec
        assert RunSpec.from_dict(spec.to_dict()).run_id == spec.run_id


def test_table1_has_every_method_scenario_and_three_llm_runs() -> None:
    runs = unique_runs(get_suite("table1").runs())
    assert {r.method for r in runs} == set(TABLE_METHODS)
    assert {r.scenario for r in runs} == set(SUITE)
    assert {r.city for r in runs} == {"nyc"}
    for m in ("funsearch", "eoh", "ours"):
        assert sorted({r.run for r in runs if r.method == m}) == [0, 1, 2]
        assert all(r.search is not None for r in runs if r.method == m)
    assert all(r.search is None and r.run == 0 for r in runs if r.method == "default")
    # Full RL: training seeds 0, 1, 2 (run r is `simulate --method full-rl --seed r`), no search
    full_rl = [r for r in runs if r.method == "full-rl"]
    assert sorted({r.run for r in full_rl}) == [0, 1, 2] and len(full_rl) == 27
    assert all(r.search is None for r in full_rl)
    assert len(runs) == 9 * (9 + 5 * 3)
    ours = next(r for r in runs if r.method == "ours")
    assert ours.search == PAPER_SEARCH and ours.proposer == "offline"


def test_quick_budget_and_chicago() -> None:
    runs = unique_runs(get_suite("table2").runs(quick=True))
    assert {r.city for r in runs} == {"chicago"}
    assert {r.scenario for r in runs} == {"S1", "S5", "S9"}
    assert {r.search for r in runs if r.search is not None} == {QUICK_SEARCH}


def test_ablation_suites_follow_the_paper() -> None:
    comp = unique_runs(get_suite("prompt-composition").runs())
    assert len(comp) == 3 * 4 * 3
    assert {r.scenario for r in comp} == {"P50_C30_T300", "P70_C60_T600", "S5", "S8"}
    grid = unique_runs(get_suite("hmcr-par").runs())
    assert {(r.search.hmcr, r.search.par) for r in grid if r.search} == {
        (h, p) for h in (0.1, 0.5, 0.9) for p in (0.2, 0.5, 0.8)
    }
    temps = {r.search.temperature for r in get_suite("temperature").runs() if r.search}
    assert temps == {0.1, 0.5, 0.9, 1.3}
    loops = {r.search.loop for r in get_suite("query-mechanism").runs() if r.search}
    assert loops == {"open", "closed"}


def test_transfer_depends_on_its_training_run() -> None:
    runs = get_suite("transfer").runs(quick=True)
    ids = {r.run_id for r in runs}
    transfers = [r for r in runs if r.method == "transfer"]
    assert transfers and all(r.depends_on[0] in ids for r in transfers)
    assert {r.city for r in transfers} == {"nyc", "chicago"}


def test_run_id_is_content_not_tags() -> None:
    a = RunSpec("ours", "nyc", "S1", search=SearchBudget(3, 2), proposer="offline")
    assert a.with_tags(x="1").run_id == a.run_id
    assert (
        RunSpec("ours", "nyc", "S1", search=SearchBudget(3, 3), proposer="offline").run_id
        != a.run_id
    )
    assert RunSpec("ours", "nyc", "S1", run=1, search=SearchBudget(3, 2)).run_id != a.run_id
    assert a.run_id.startswith("ours_nyc_S1_r0_")
    # shared between suites: the heat-map suite reuses Table 1's S9 runs
    t1 = {r.run_id for r in get_suite("table1").runs()}
    assert {r.run_id for r in get_suite("heatmaps").runs() if r.city == "nyc"} <= t1


@pytest.mark.parametrize(
    "kwargs",
    [
        {"scenario": "S10"},
        {"scenario": "S1", "scenario_seed": 3},
        {"semantics": "fast"},
        {"method": "transfer"},
        {"proposer": "gpt"},
    ],
)
def test_bad_specs_are_refused(kwargs: dict) -> None:
    base = {"method": "default", "city": "nyc", "scenario": "S1"}
    with pytest.raises(ModevolveError):
        RunSpec(**{**base, **kwargs})


def test_unknown_suite() -> None:
    with pytest.raises(ModevolveError, match="table1"):
        get_suite("table9")
    with pytest.raises(ModevolveError):
        get_suite("table1").runs(proposer="gpt")
