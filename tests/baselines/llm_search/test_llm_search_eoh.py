"""EoH: each strategy's prompt, parent selection, population management, thought + code."""

from __future__ import annotations

import numpy as np
import pytest
from llm_search_programs import FIRST_JOB_WAIT, LATENESS

from modevolve.baselines.llm_search.eoh import (
    EoHSettings,
    Individual,
    eoh,
    eoh_prompt,
    manage,
    select_parents,
)
from modevolve.baselines.llm_search.offline import (
    OFFLINE_LABEL,
    OfflineSearchProposer,
    Term,
    read,
    render,
)
from modevolve.baselines.llm_search.priority import SEED_CODE, parse_priority, parse_priority_code
from modevolve.baselines.llm_search.search import SearchRequest, Shown
from modevolve.errors import ModevolveError
from modevolve.scenarios import Scenario

A = Shown(LATENESS, "serve the earliest reachable pair", 2.0)
B = Shown(FIRST_JOB_WAIT, "minimise the first-job wait", 3.0)


@pytest.mark.parametrize(
    ("strategy", "parents", "phrases"),
    [
        ("I1", (), ["inside a brace", "function named priority"]),
        ("E1", (A, B), ["I have 2 existing algorithms", "totally different form"]),
        ("E2", (A, B), ["common backbone idea", "motivated from them"]),
        ("M1", (A,), ["one algorithm with its code", "modified version"]),
        ("M2", (A,), ["main algorithm parameters", "different parameter settings"]),
        ("M3", (A,), ["overfit", "simplify the components"]),
    ],
)
def test_strategy_prompts(
    small_nyc: Scenario, strategy: str, parents: tuple[Shown, ...], phrases: list[str]
) -> None:
    messages = eoh_prompt(small_nyc, strategy, parents)
    user = messages[1]["content"]
    for phrase in phrases:
        assert phrase in user
    assert "The description must be inside a brace" in user
    assert "'self', 'v', 'p'" in user
    for p in parents:
        assert p.thought in user and p.code.strip() in user
    if strategy.startswith("M"):
        assert B.code.strip() not in user


def test_parent_selection_by_rank() -> None:
    pop = [Individual(parse_priority_code(SEED_CODE), f, i) for i, f in enumerate([4, 1, 3, 2, 5])]
    rng = np.random.default_rng(0)
    counts = np.zeros(5)
    for _ in range(2000):
        for ind in select_parents(pop, 1, rng):
            counts[int(ind.fitness) - 1] += 1
        pair = select_parents(pop, 2, rng)
        assert len({id(x) for x in pair}) == 2
    assert counts[0] > counts[2] > counts[4]  # rank weights 1/6 > 1/8 > 1/10


def test_manage_keeps_best_distinct() -> None:
    a = parse_priority_code(LATENESS)
    b = parse_priority_code(FIRST_JOB_WAIT)
    pop = [Individual(a, 2.0, 0), Individual(a, 2.0, 1), Individual(b, 1.0, 2)]
    kept = manage(pop, 5)
    assert [i.fitness for i in kept] == [1.0, 2.0]


def test_population_and_budget(small_nyc: Scenario) -> None:
    settings = EoHSettings(population=3, generations=2, strategies=("E1", "E2", "M1", "M2", "M3"))
    res = eoh(small_nyc, OfflineSearchProposer(0), seed=0, settings=settings)
    assert len(res.settings["population_fitness"]) == 3
    assert len(res.samples) == settings.queries == 3 + 2 * 5 * 3
    by_gen: dict[int, list[str]] = {}
    for s in res.samples:
        by_gen.setdefault(s.generation, []).append(s.strategy)
    assert by_gen[0] == ["I1"] * 3
    assert by_gen[1] == by_gen[2] == [x for x in ("E1", "E2", "M1", "M2", "M3") for _ in range(3)]
    assert list(res.history) == sorted(res.history, reverse=True)
    assert res.best_fitness == res.history[-1]
    assert res.best.thought.startswith(f"[{OFFLINE_LABEL}]")
    assert all(s.thought for s in res.samples if s.valid)


def test_paper_defaults() -> None:
    s = EoHSettings()
    assert (s.population, s.generations, s.offspring, s.parents) == (5, 10, 5, 2)
    assert s.queries == 5 + 10 * 4 * 5
    with pytest.raises(ModevolveError):
        EoHSettings(strategies=("X1",))


def _req(strategy: str, parents: tuple[Shown, ...], method: str = "eoh") -> SearchRequest:
    return SearchRequest([], method, strategy, parents, sample=3, target="priority_v2")


def test_offline_answers_parse_as_thought_and_code() -> None:
    prop = OfflineSearchProposer(0)
    parent = Shown(render((Term("pickup_distance", 0.5), Term("trip_length", 0.1))), "x", 1.0)
    for strategy in ("I1", "E1", "E2", "M1", "M2", "M3"):
        text = prop.propose(
            _req(strategy, (parent, parent) if strategy[0] == "E" else (parent,))
        ).text
        prog = parse_priority(text)
        assert prog.thought.startswith(f"[{OFFLINE_LABEL}] {strategy}")
        assert read(prog.code) is not None
    fs = parse_priority(prop.propose(_req("best-shot", (parent,), "funsearch")).text)
    assert fs.function_name == "priority_v2" and fs.thought == ""


def test_offline_operators_follow_the_strategy() -> None:
    prop = OfflineSearchProposer(0)
    rng = np.random.default_rng(0)
    p1 = (Term("first_job_wait", 1.0), Term("trip_length", 0.1), Term("earliness", 0.2))
    p2 = (Term("first_job_wait", 1.2), Term("availability", 0.3))
    s1, s2 = Shown(render(p1)), Shown(render(p2))
    for _ in range(20):
        e1, _, _ = prop.draw("E1", (s1, s2), rng)
        assert not {t.name for t in e1} & {"first_job_wait", "trip_length", "earliness",
                                            "availability"}  # fmt: skip
        e2, _, _ = prop.draw("E2", (s1, s2), rng)
        assert "first_job_wait" in {t.name for t in e2} and len(e2) >= 2
        m2, _, _ = prop.draw("M2", (s1,), rng)
        assert [t.name for t in m2] == [t.name for t in p1]
        m1, _, _ = prop.draw("M1", (s1,), rng)
        assert [t.name for t in m1] != [t.name for t in p1]
        m3, _, _ = prop.draw("M3", (s1,), rng)
        assert len(m3) == 2 and "first_job_wait" in {t.name for t in m3}
    _, how, notes = prop.draw("M1", (Shown(LATENESS),), rng)
    assert "new combination" in how and notes  # an unreadable parent is noted, not read


def test_offline_is_deterministic() -> None:
    req = _req("E2", (Shown(SEED_CODE), Shown(SEED_CODE)))
    assert OfflineSearchProposer(4).propose(req).text == OfflineSearchProposer(4).propose(req).text
    assert OfflineSearchProposer(4).propose(req).text != OfflineSearchProposer(5).propose(req).text
    assert OfflineSearchProposer(0).propose(req).proposer == OFFLINE_LABEL
