"""Make a search proposer, run a registered search on a scenario, and the searcher and the
registration of a search method (`register_search`: one line per new search)."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any, cast

from modevolve.baselines.llm_search.offline import OfflineSearchProposer
from modevolve.baselines.llm_search.priority import MatchSettings
from modevolve.baselines.llm_search.search import (
    SEARCHES,
    LLMSearchProposer,
    SearchMethod,
    SearchProposer,
    SearchResult,
    SetSearchMethod,
    SimOptions,
    get_search,
)
from modevolve.baselines.llm_search.sets import SetEvaluator, SetSearchResult, SetTask, finish
from modevolve.errors import ModevolveError
from modevolve.proposers.factory import PROPOSERS, ProposerOptions, llm_proposer
from modevolve.proposers.llm import LLMProposer
from modevolve.registry import Budget, Method, PlannerRequest, Searched, register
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
    """The registered proposer `kind` (`modevolve.proposers.factory.PROPOSERS`) for FunSearch /
    EoH: `offline` (no LLM), `llm` (needs an endpoint) or `auto` (`llm` when configured)."""
    registered = PROPOSERS.get(kind)
    build = registered.search_builder() if registered is not None else None
    if build is None:
        hint = f" ({registered.search_hint})" if registered and registered.search_hint else ""
        raise ModevolveError(
            f"unknown proposer {kind!r} for FunSearch/EoH; choose "
            f"{', '.join(PROPOSERS.searching())}{hint}"
        )
    options = ProposerOptions(
        seed, llm_config=llm_config, llm_overrides=dict(llm_overrides or {}), cache_dir=cache_dir
    )
    proposer: SearchProposer = build(options)
    return proposer


def offline_search_proposer(options: ProposerOptions) -> OfflineSearchProposer:
    """The `offline` proposer's FunSearch / EoH side."""
    return OfflineSearchProposer(options.seed)


def llm_search_proposer(options: ProposerOptions) -> LLMSearchProposer:
    """The `llm` proposer's FunSearch / EoH side (an error when no endpoint is configured)."""
    base = llm_proposer(options)
    return LLMSearchProposer(base.client, label=base.label)


def auto_search_proposer(options: ProposerOptions) -> SearchProposer:
    """The `auto` proposer's FunSearch / EoH side: `llm` when configured, else `offline`."""
    base = PROPOSERS["auto"].objective(options)
    if isinstance(base, LLMProposer):
        return LLMSearchProposer(base.client, label=base.label)
    return OfflineSearchProposer(options.seed)


def _proposer(
    proposer: str | SearchProposer, seed: int, temperature: float | None
) -> SearchProposer:
    """The proposer a search asks: named (`temperature` overriding the LLM's), or as given."""
    if not isinstance(proposer, str):
        return proposer
    overrides = {} if temperature is None else {"temperature": temperature}
    return make_search_proposer(proposer, seed=seed, llm_overrides=overrides)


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
    """The registered search `method` (`SEARCHES`: FunSearch takes `samples`, default
    population x iterations when both are given, else the paper's 20; EoH `population`, default
    5, and `iterations` generations, default 10) on `scenario`. `proposer`: `offline`, `llm`,
    `auto` or a `SearchProposer`; `temperature` overrides the LLM's sampling temperature (the
    paper: 0.9, the LLM settings' default)."""
    search = get_search(method)
    prop = _proposer(proposer, seed, temperature)
    sim: SimOptions = {"semantics": semantics, "match": match, "interval": interval}
    return search.run(
        scenario,
        prop,
        seed=seed,
        population=population,
        iterations=iterations,
        samples=samples,
        sim=sim,
    )


def run_set_search(
    method: str,
    task: SetTask,
    proposer: str | SearchProposer = "offline",
    seed: int = 0,
    *,
    population: int | None = None,
    iterations: int | None = None,
    semantics: Semantics = "paper",
    interval: int | None = None,
    temperature: float | None = None,
    match: MatchSettings | None = None,
) -> SetSearchResult:
    """The registered search `method` on instance sets (`sets`): searched on `task.train` at
    `task.budget` (None: its own sample or generation count), validated, tested."""
    search = get_search(method)
    if not getattr(search, "takes_sets", False):
        raise ModevolveError(f"search {method!r} does not run on instance sets (--train-seeds)")
    capable = cast(SetSearchMethod, search)
    prop = _proposer(proposer, seed, temperature)
    evaluator = SetEvaluator(task, semantics, match, interval)
    sim: SimOptions = {"semantics": semantics, "match": match, "interval": interval}
    result = capable.run(
        task.train[0],
        prop,
        seed=seed,
        population=population,
        iterations=iterations,
        samples=None,
        sim=sim,
        evaluator=evaluator,
    )
    return finish(result, evaluator)


def searched(request: PlannerRequest) -> Searched:
    """The searcher of a search method (`modevolve.registry.Method.searcher`): run the search
    `request.options["search"]` on the request's scenario (its proposer, seed and budget), or on
    the instance sets of `request.options["sets"]` (a `SetTask`); the returned program's planner
    and the `SearchResult` (a `SetSearchResult` on sets)."""
    task = request.options.get("sets")
    if isinstance(task, SetTask):
        found = run_set_search(
            str(request.options["search"]),
            task,
            request.proposer,
            seed=request.seed,
            population=request.population,
            iterations=request.iterations,
            semantics=request.semantics,
        )
        return Searched(found.planner(), found)
    if request.scenario is None:
        raise ModevolveError("a search needs the scenario to search on")
    result = run_search(
        str(request.options["search"]),
        request.scenario,
        request.proposer,
        seed=request.seed,
        population=request.population,
        iterations=request.iterations,
        semantics=request.semantics,
    )
    return Searched(result.planner(), result)


def register_search(
    search: SearchMethod,
    label: str = "",
    description: str = "",
    *,
    category: str = "LLM methods",
    budget: Budget | None = None,
) -> SearchMethod:
    """Add `search` to `SEARCHES` and register it as a method of the same name (searching on the
    scenario it is simulated on; listed by `modevolve simulate`; in a suite with `budget`,
    default population 5 x 10 iterations). The package's own searches are listed in
    `modevolve.registry` instead, so that listing them imports nothing heavy."""
    SEARCHES.register(search)
    register(
        Method(
            search.name,
            label,
            category,
            description,
            searcher=searched,
            options={"search": search.name},
            budget=budget or Budget(),
            needs_scenario=True,
            cli=True,
        )
    )
    return search
