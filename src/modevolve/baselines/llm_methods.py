"""Factory of the LLM-only search methods (`funsearch`, `eoh`) of `modevolve.registry`."""

from __future__ import annotations

from modevolve.baselines.llm_search import PriorityPlanner, make_search_planner
from modevolve.registry import PlannerRequest


def search_planner(request: PlannerRequest, method: str) -> PriorityPlanner:
    """Search on `request.scenario` (with its proposer, seed and budget); the best's planner."""
    assert request.scenario is not None
    return make_search_planner(
        method,
        request.scenario,
        request.proposer,
        seed=request.seed,
        population=request.population,
        iterations=request.iterations,
        semantics=request.semantics,
    )


def funsearch_planner(request: PlannerRequest) -> PriorityPlanner:
    """Factory of the `funsearch` method."""
    return search_planner(request, "funsearch")


def eoh_planner(request: PlannerRequest) -> PriorityPlanner:
    """Factory of the `eoh` method."""
    return search_planner(request, "eoh")
