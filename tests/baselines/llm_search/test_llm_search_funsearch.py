"""FunSearch: the programs database (islands, capacity, resets), best-shot prompts, the budget."""

from __future__ import annotations

import numpy as np
import pytest
from llm_search_programs import FIRST_JOB_WAIT, LATENESS, fenced

from modevolve.baselines.llm_search.funsearch import (
    Entry,
    FunSearchSettings,
    ProgramsDatabase,
    best_shot_prompt,
    funsearch,
)
from modevolve.baselines.llm_search.offline import OfflineSearchProposer
from modevolve.baselines.llm_search.priority import SEED_CODE, parse_priority_code
from modevolve.baselines.llm_search.search import LLMSearchProposer, SearchRequest
from modevolve.errors import ModevolveError
from modevolve.llm import LLMConnectionError
from modevolve.proposers.base import Proposal
from modevolve.scenarios import Scenario


def _entry(weight: float, sample: int) -> Entry:
    code = SEED_CODE.replace("return 1 * c1", f"return {weight} * c1 + 1")
    return Entry(parse_priority_code(code), fitness=weight, sample=sample)


def _db(**kw: int | float) -> ProgramsDatabase:
    return ProgramsDatabase(FunSearchSettings(**kw), np.random.default_rng(0))  # type: ignore[arg-type]


def test_islands_keep_their_best_programs_sorted() -> None:
    db = _db(islands=3, island_capacity=3)
    for k, w in enumerate([5.0, 1.0, 4.0, 2.0, 3.0]):
        db.register(_entry(w, k), 0)
    db.register(_entry(9.0, 9), 1)
    assert [e.fitness for e in db.islands[0]] == [1.0, 2.0, 3.0]
    assert [e.fitness for e in db.islands[1]] == [9.0]
    assert db.islands[2] == []
    assert db.best().fitness == 1.0
    assert not db.register(_entry(2.0, 20), 0)  # same code: refused
    assert not db.register(_entry(7.0, 21), 0)  # worse than the island's kept programs


def test_reset_refounds_the_worse_half_from_survivors() -> None:
    db = _db(islands=4, reset_fraction=0.5)
    scores = {0: 3.0, 1: 1.0, 2: 4.0, 3: 2.0}
    for i, s in scores.items():
        db.register(_entry(s, i), i)
        db.register(_entry(s + 10, 10 + i), i)
    reset = db.reset()
    assert reset == [0, 2]  # the two islands with the highest best wait
    for i in reset:
        assert len(db.islands[i]) == 1
        assert db.islands[i][0].fitness in (1.0, 2.0)
    assert [e.fitness for e in db.islands[1]] == [1.0, 11.0]  # survivors untouched
    assert db.resets == 1


def test_best_shot_prompt_shows_top_programs_worst_to_best(small_nyc: Scenario) -> None:
    db = _db(islands=1, shots=2)
    for k, w in enumerate([3.0, 1.0, 2.0]):
        db.register(_entry(w, k), 0)
    shown = db.prompt_programs(0)
    assert [e.fitness for e in shown] == [2.0, 1.0]
    messages, target = best_shot_prompt(small_nyc, shown)
    user = messages[1]["content"]
    assert target == "priority_v2"
    v0, v1, v2 = (user.index(f"def priority_v{i}(self, v, p):") for i in range(3))
    assert v0 < v1 < v2
    assert "return 2.0 * c1 + 1" in user[v0:v1]
    assert "return 1.0 * c1 + 1" in user[v1:v2]
    assert "Improved version of `priority_v1`" in user[v2:]
    assert "LOWEST score" in user and "self.distMatrix[o][d]" in user


class Counting:
    """A proposer that records the requests it gets (answers like the offline proposer)."""

    name = "counting"
    label = "counting"

    def __init__(self, inner: object | None = None) -> None:
        self.inner = inner or OfflineSearchProposer(1)
        self.requests: list[SearchRequest] = []

    def propose(self, req: SearchRequest) -> Proposal:
        self.requests.append(req)
        return self.inner.propose(req)  # type: ignore[attr-defined]


def test_twenty_samples_budget_and_resets(small_nyc: Scenario) -> None:
    prop = Counting()
    res = funsearch(small_nyc, prop, seed=0)
    assert FunSearchSettings().samples == 20
    assert len(prop.requests) == 20 and len(res.samples) == 20
    assert [r.sample for r in prop.requests] == list(range(20))
    assert all(r.method == "funsearch" and r.strategy == "best-shot" for r in prop.requests)
    for r in prop.requests:  # shown programs sorted worst to best, target names the next one
        fits = [p.fitness for p in r.parents]
        assert fits == sorted(fits, reverse=True)
        assert r.target == f"priority_v{len(r.parents)}"
        assert 1 <= len(r.parents) <= 2
    assert res.settings["resets"] == 1
    assert res.evaluations <= 21
    fits = [s.fitness for s in res.samples if s.valid]  # total waits (s), as `history_s`
    assert res.best_wait_s == min([res.history_s[0], *fits])
    assert list(res.history_s) == sorted(res.history_s, reverse=True)
    assert res.best_fitness == res.best_wait_s / len(small_nyc.requests) / 60  # minutes, reports


def test_samples_setting_is_the_budget(small_nyc: Scenario) -> None:
    prop = Counting()
    res = funsearch(small_nyc, prop, settings=FunSearchSettings(samples=7, reset_period=0))
    assert len(prop.requests) == 7 and res.settings["resets"] == 0
    with pytest.raises(ModevolveError):
        FunSearchSettings(samples=0)


class FakeReply:
    def __init__(self, text: str) -> None:
        self.text = text
        self.prompt_tokens = 100
        self.completion_tokens = 50
        self.latency_s = 0.1
        self.cached = False


class FakeClient:
    """An LLMClient stand-in: answers in turn, one of them a connection failure."""

    def __init__(self, answers: list[str | Exception]) -> None:
        self.answers = answers
        self.calls: list[tuple[list[dict[str, str]], int]] = []

    def complete(self, messages: list[dict[str, str]], *, sample: int = 0) -> FakeReply:
        self.calls.append((messages, sample))
        a = self.answers[len(self.calls) % len(self.answers)]
        if isinstance(a, Exception):
            raise a
        return FakeReply(a)


def test_llm_path_with_fake_client(small_nyc: Scenario) -> None:
    hostile = "```python\ndef priority_v1(self, v, p):\n    return __import__('os')\n```"
    client = FakeClient(
        [
            fenced(FIRST_JOB_WAIT.replace("def priority(", "def priority_v1(")),
            LLMConnectionError("down"),
            hostile,
            "I cannot help with that.",
            fenced(LATENESS),
        ]
    )
    res = funsearch(
        small_nyc, LLMSearchProposer(client), settings=FunSearchSettings(samples=5, islands=2)
    )
    assert len(client.calls) == 5
    assert [s for _, s in client.calls] == list(range(5))
    kinds = [s.verdict.error_kind for s in res.samples]
    assert kinds.count(None) == 2
    assert {"forbidden", "extraction"} <= set(kinds)
    assert any(s.error and "down" in s.error for s in res.samples)
    assert res.tally.total == 5 and res.tally.invalid == 3
    assert res.proposer == "LLM"
    assert res.best.function_name == "priority"
