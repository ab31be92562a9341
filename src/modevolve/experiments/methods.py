"""The methods a suite can name: how each is labelled in reports and how a run builds it.

Every method is registered in `modevolve.registry` (label, table category, kind, extra) and a
planner method runs through `modevolve.methods.run_method`, the code path of `modevolve
simulate`; a method that is not available (unregistered, or an optional extra missing) makes
that run fail with status ``missing``, recorded in its result, never a crash of the suite.
Search methods (FunSearch, EoH) receive the suite's search budget.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import TYPE_CHECKING, Any

from modevolve import methods
from modevolve.registry import REGISTRY, Method, MethodUnavailable
from modevolve.scenarios import Scenario
from modevolve.sim import Semantics, SimResult

if TYPE_CHECKING:
    from modevolve.experiments.suites import SearchBudget

__all__ = ["METHOD_CATALOG", "MethodInfo", "MethodUnavailable", "method_info", "run_planner_method"]

#: A method as the experiments see it (the registry's `Method`).
MethodInfo = Method
#: Every registered method by name (a live view of `modevolve.registry.REGISTRY`).
METHOD_CATALOG: Mapping[str, Method] = REGISTRY


def method_info(method: str) -> Method:
    """The registered `method`; an unknown name is an unregistered planner of that name."""
    return REGISTRY.get(method) or Method(method)


def run_planner_method(
    info: Method,
    scenario: Scenario,
    seed: int,
    search: SearchBudget | None,
    semantics: Semantics,
    proposer: str | None = None,
) -> SimResult:
    """One simulation of a planner method through `modevolve.methods.run_method` (the same code
    path as `modevolve simulate`); an unregistered method or missing package is `MethodUnavailable`.
    """
    if info.name not in REGISTRY:
        raise MethodUnavailable(
            f"method {info.name!r} is not one of the registered methods "
            f"(have: {', '.join(REGISTRY)})"
        )
    options: dict[str, Any] = {}
    if info.searches:
        options.update(
            population=search.population if search is not None else None,
            iterations=search.iterations if search is not None else None,
            proposer=proposer or "offline",
        )
    try:
        return methods.run_method(scenario, info.name, semantics=semantics, seed=seed, **options)
    except ImportError as e:
        raise MethodUnavailable(f"method {info.name!r} needs a missing package: {e}") from None
