"""Make a search proposer, run a search on a scenario and hand back its best priority function
as a planner."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any, TypedDict, Unpack

from modevolve.baselines.llm_search.eoh import EoHSettings, eoh
from modevolve.baselines.llm_search.funsearch import FunSearchSettings, funsearch
from modevolve.baselines.llm_search.offline import OfflineSearchProposer
from modevolve.baselines.llm_search.priority import MatchSettings, PriorityPlanner
from modevolve.baselines.llm_search.search import (
    METHODS,
    LLMSearchProposer,
    SearchProposer,
    SearchResult,
)
from modevolve.errors import ModevolveError
from modevolve.proposers.factory import make_proposer
from modevolve.proposers.llm import LLMProposer
from modevolve.scenarios import Scenario
from modevolve.sim import Semantics


def make_search_proposer(
    kind: str = "offline",
    *,
    seed: int = 0,
    llm_config: str | None = None,
    llm_overrides: Mapping[str, Any] | None = None,
    cache_dir: str | None = None,
) -> SearchProposer:
    """`offline` (no LLM), `llm` (needs an endpoint) or `auto` (`llm` when configured)."""
    if kind == "offline":
        return OfflineSearchProposer(seed)
    if kind not in ("llm", "auto"):
        raise ModevolveError(
            f"unknown proposer {kind!r} for FunSearch/EoH; choose offline, llm or auto "
            "(to replay, point the LLM cache at recorded answers)"
        )
    base = make_proposer(
        kind,
        seed=seed,
        llm_config=llm_config,
        llm_overrides=dict(llm_overrides or {}),
        cache_dir=cache_dir,
    )
    if isinstance(base, LLMProposer):
        return LLMSearchProposer(base.client, label=base.label)
    return OfflineSearchProposer(seed)


def run_search(
    method: str,
    scenario: Scenario,
    proposer: str | SearchProposer = "offline",
    seed: int = 0,
    samples: int | None = None,
    *,
    population: int | None = None,
    iterations: int | None = None,
    semantics: Semantics = "paper",
    interval: int | None = None,
    temperature: float | None = None,
    match: MatchSettings | None = None,
) -> SearchResult:
    """FunSearch (`samples`, default population x iterations when both are given, else the
    paper's 20) or EoH (`population`, default 5, and `iterations` generations, default 10) on
    `scenario`. `proposer`: `offline`, `llm`, `auto` or a `SearchProposer`; `temperature`
    overrides the LLM's sampling temperature (the paper: 0.9, the LLM settings' default)."""
    if method not in METHODS:
        raise ModevolveError(f"unknown LLM search {method!r}; choose one of {', '.join(METHODS)}")
    if isinstance(proposer, str):
        overrides = {} if temperature is None else {"temperature": temperature}
        prop = make_search_proposer(proposer, seed=seed, llm_overrides=overrides)
    else:
        prop = proposer
    if method == "funsearch":
        if samples is None:
            samples = population * iterations if population and iterations else 20
        return funsearch(
            scenario,
            prop,
            seed=seed,
            settings=FunSearchSettings(samples=samples),
            semantics=semantics,
            match=match,
            interval=interval,
        )
    return eoh(
        scenario,
        prop,
        seed=seed,
        settings=EoHSettings(population=population or 5, generations=iterations or 10),
        semantics=semantics,
        match=match,
        interval=interval,
    )


class SearchOptions(TypedDict, total=False):
    """The keyword options of `run_search` (and so of `make_search_planner`)."""

    population: int | None
    iterations: int | None
    semantics: Semantics
    interval: int | None
    temperature: float | None
    match: MatchSettings | None


def make_search_planner(
    method: str,
    scenario: Scenario,
    proposer: str | SearchProposer = "offline",
    seed: int = 0,
    samples: int | None = None,
    **options: Unpack[SearchOptions],
) -> PriorityPlanner:
    """Search on `scenario` first (see `run_search`), then return the best program's planner
    (named `method`; the search result is its `search` attribute)."""
    result = run_search(method, scenario, proposer, seed, samples, **options)
    planner = result.planner(options.get("match"))
    planner.search = result
    return planner
