"""Extending from outside the package: a method, a search and a proposer are each one new file
(written here to a temporary folder, as a user's own module) plus one registration line in it;
once imported, each runs through the package's own entry points (docs/howto.md)."""

from __future__ import annotations

import importlib
import math
import sys
import textwrap
from collections.abc import Iterator
from pathlib import Path
from types import ModuleType

import pytest

import modevolve
from modevolve.baselines.llm_search import SEARCHES, run_search
from modevolve.evolve import EvolveSettings
from modevolve.proposers.factory import PROPOSERS, make_proposer
from modevolve.registry import REGISTRY, search_planner
from modevolve.scenarios import Scenario, make_scenario

METHOD = '''
from modevolve.registry import Method, PlannerRequest, register
from modevolve.sim import Plan, PlanningState


class RoundRobin:
    """Hands the step's requests to the taxis in turn (by id)."""

    name = "ext-round-robin"

    def plan(self, state: PlanningState) -> Plan:
        taxis = sorted(v.id for v in state.vehicles)
        reqs = sorted(state.requests, key=lambda q: (q.time, q.id))
        routes = {v: tuple(q.id for q in reqs[i :: len(taxis)]) for i, v in enumerate(taxis)}
        return Plan({v: r for v, r in routes.items() if r}, {})


def round_robin(request: PlannerRequest) -> RoundRobin:
    return RoundRobin()


register(Method("ext-round-robin", "Round robin", "Extensions", factory=round_robin))
'''

SEARCH = '''
from types import MappingProxyType

from modevolve.baselines.llm_search import register_search
from modevolve.baselines.llm_search.priority import SEED_CODE, SEED_THOUGHT, parse_priority_code
from modevolve.baselines.llm_search.search import (
    Evaluator,
    SearchRequest,
    SearchRun,
    data_text,
    problem_text,
)


class RandomSearch:
    """Asks for a fresh priority function `samples` times (default population x iterations) and
    keeps the best, starting from the seed program."""

    name = "ext-random"
    salt = 0x5A
    strategies = MappingProxyType({"fresh": 7})
    answer = "thought"

    def run(self, scenario, proposer, *, seed, population, iterations, samples, sim):
        run = SearchRun(self.name, proposer, seed, Evaluator(scenario, **sim))
        best = parse_priority_code(SEED_CODE, SEED_THOUGHT)
        best_wait = run.evaluate(best)[0].fitness
        n = samples or (population or 2) * (iterations or 2)
        ask = problem_text(scenario) + "\\n" + data_text()
        for k in range(n):
            req = SearchRequest([{"role": "user", "content": ask}], self.name, "fresh", (), k, seed)
            answer, ev = run.query(req, generation=k, island=None)
            if answer.program is not None and ev is not None and ev.valid:
                if ev.fitness < best_wait:
                    best, best_wait = answer.program, ev.fitness
            run.history.append(best_wait)
        return run.result(best, best_wait, {"samples": n}, {})


register_search(RandomSearch(), "Random search", "fresh priority functions, the best kept")
'''

PROPOSER = '''
from modevolve.dispatch.objectives import MANUAL_OBJECTIVE_CODE
from modevolve.baselines.llm_search.priority import SEED_CODE
from modevolve.proposers.base import Proposal
from modevolve.proposers.factory import ProposerKind, register_proposer


class Fixed:
    """Always the same answer: the distance objective, or the seed priority function."""

    name = "ext-fixed"
    label = "fixed answers"
    concurrency = "process"

    def __init__(self, text: str) -> None:
        self.text = text

    def propose(self, req) -> Proposal:
        return Proposal(text=self.text, proposer=self.label)


OBJECTIVE = "```python\\n" + MANUAL_OBJECTIVE_CODE["distance"] + "```\\n"
PRIORITY = "{the nearest taxi}\\n\\n```python\\n" + SEED_CODE + "```\\n"
register_proposer(
    ProposerKind("ext-fixed", "fixed", lambda o: Fixed(OBJECTIVE), lambda o: Fixed(PRIORITY))
)
'''


@pytest.fixture
def extensions(tmp_path: Path) -> Iterator[dict[str, ModuleType]]:
    """The three user modules, each written to its own file and imported."""
    files = {"ext_method": METHOD, "ext_search": SEARCH, "ext_proposer": PROPOSER}
    for name, text in files.items():
        (tmp_path / f"{name}.py").write_text(textwrap.dedent(text), encoding="utf-8")
    sys.path.insert(0, str(tmp_path))
    try:
        yield {name: importlib.import_module(name) for name in files}
    finally:
        sys.path.remove(str(tmp_path))
        for name in files:
            sys.modules.pop(name, None)
        for name in ("ext-round-robin", "ext-random"):
            REGISTRY.unregister(name)
        SEARCHES.unregister("ext-random")
        PROPOSERS.unregister("ext-fixed")


@pytest.fixture
def scenario() -> Scenario:
    return make_scenario("nyc", 12, 4, 600, seed=1)


def test_a_method_is_one_file_and_one_line(extensions, scenario: Scenario) -> None:
    result = modevolve.run_method(scenario, "ext-round-robin")
    assert result.metrics["n_served"] == len(scenario.requests)
    again = modevolve.simulate(scenario, modevolve.make_planner("ext-round-robin"))
    assert again.total_wait_s == result.total_wait_s
    assert REGISTRY["ext-round-robin"].row()["category"] == "Extensions"


def test_a_search_is_one_file_and_one_line(extensions, scenario: Scenario) -> None:
    assert "ext-random" in modevolve.METHODS and REGISTRY["ext-random"].searches
    found = search_planner(
        "ext-random", scenario=scenario, proposer="offline", population=2, iterations=2
    )
    assert len(found.found.samples) == 4
    replay = modevolve.simulate(scenario, found.planner)
    assert float(replay.total_wait_s) == found.found.best_wait_s  # type: ignore[attr-defined]
    result = modevolve.run_method(
        scenario, "ext-random", proposer="offline", population=2, iterations=2
    )
    assert result.total_wait_s == replay.total_wait_s


def test_a_proposer_is_one_file_and_one_line(extensions, scenario: Scenario, tmp_path) -> None:
    proposer = make_proposer("ext-fixed")
    settings = EvolveSettings(population=2, iterations=1, seed=0, workers=1)
    evolved = modevolve.evolve(scenario, proposer, settings, tmp_path / "run")
    distance = modevolve.run_method(scenario, "distance")
    assert evolved.summary["best_fitness"] == float(distance.total_wait_s)
    searched = run_search("funsearch", scenario, "ext-fixed", samples=2)
    assert {s.text for s in searched.samples} == {extensions["ext_proposer"].PRIORITY}
    assert all(s.valid for s in searched.samples) and math.isfinite(searched.best_wait_s)
