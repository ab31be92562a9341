"""The full method against a real HTTP endpoint (the fake server): answers of every kind, the
fallback when an answer is unusable, and a cached rerun that makes no HTTP request for any query
answered before (zero when every query was answered)."""

from __future__ import annotations

import json
from pathlib import Path

from fake_server import answer, drop, error

from modevolve.evolve import EvolveSettings, LocalExecutor, evolve
from modevolve.llm import LLMCache, LLMClient
from modevolve.prompts import DEFAULT_OBJECTIVE_CODE
from modevolve.proposers import LLMProposer
from modevolve.scenarios import make_scenario

GOOD = json.dumps({"obj_description": "default", "obj_code": DEFAULT_OBJECTIVE_CODE})
FENCED = f"<think>weigh the load</think>\nHere it is:\n```json\n{GOOD}\n```\n"


def test_evolution_over_http_with_fallbacks_and_cache(tmp_path: Path, make_settings, fake_llm):
    sc = make_scenario("nyc", 20, 10, 600, seed=2)
    settings = EvolveSettings(population=2, iterations=1, seed=0)
    # 2 steps x 4 individuals = 8 queries: good, prose + fences, a 500 then good (retried), an
    # answer without code (refused, recorded), an empty answer then good, a dropped connection
    # then good, then good answers.
    fake_llm.script(
        answer(GOOD),
        answer(FENCED),
        error(500),
        answer(GOOD),
        answer("I cannot help."),
        answer(""),
        answer(GOOD),
        drop(),
        answer(GOOD),
    )
    fake_llm.default = answer(GOOD)
    cache = tmp_path / "cache"
    client = LLMClient(make_settings(max_retries=1), LLMCache(cache))
    first = evolve(
        sc, LLMProposer(client), settings, tmp_path / "run1", executor=LocalExecutor("serial")
    )
    s = first.summary
    assert s["queries"] == 8 and s["failed_runs"] == 0
    kinds = s["errors_by_kind"]
    assert kinds.get("extraction", 0) >= 1  # the prose without code, recorded, run goes on
    assert 0 < s["error_rate"] < 1
    n_http = fake_llm.chat_count
    assert n_http >= 8
    again = evolve(
        sc,
        LLMProposer(LLMClient(make_settings(max_retries=1), LLMCache(cache))),
        settings,
        tmp_path / "run2",
        executor=LocalExecutor("serial"),
    )
    assert fake_llm.chat_count == n_http  # a repeated cached run makes zero HTTP requests
    assert again.summary["cached_queries"] == again.summary["queries"] == 8
    assert [p.fitness for p in again.population] == [p.fitness for p in first.population]
