"""Every method of `modevolve simulate --method`: one code path for the CLI, the experiments and
the library. The methods are registered in `modevolve.registry`; this module makes and runs them.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import TYPE_CHECKING, Any

from modevolve.registry import REGISTRY, Method, MethodUnavailable, PlannerRequest, register

if TYPE_CHECKING:
    from modevolve.scenarios import Scenario
    from modevolve.sim import Planner, Semantics, SimResult

__all__ = [
    "DISPATCH_METHODS",
    "MANUAL_OBJECTIVE_NAMES",
    "METHODS",
    "Method",
    "MethodUnavailable",
    "make_planner",
    "register",
    "run_method",
]

#: The methods of `modevolve simulate --method`, name -> description (read from the registry,
#: without importing the solver stack).
METHODS: Mapping[str, str] = REGISTRY.simulated()
#: The dispatch-level methods (`modevolve.dispatch.registry.DISPATCHERS`).
DISPATCH_METHODS: Mapping[str, str] = REGISTRY.provided_by("modevolve.dispatch")
#: The manual objectives' names (`modevolve.dispatch.objectives.MANUAL_OBJECTIVES`, kept equal by
#: a test): each is registered as a two-level variant of that name.
MANUAL_OBJECTIVE_NAMES: tuple[str, ...] = tuple(
    str(m.options["objective"]) for m in REGISTRY.variants_of("two-level")
)


#: The keywords of `make_planner` that set a search (FunSearch, EoH), not the factory's options.
_SEARCH_KEYS = ("proposer", "population", "iterations")


def make_planner(
    method: str = "two-level",
    *,
    scenario: Scenario | None = None,
    seed: int = 0,
    model: str | None = None,
    proposer: str = "auto",
    population: int | None = None,
    iterations: int | None = None,
    semantics: Semantics = "paper",
    **options: Any,
) -> Planner:
    """The planner of a registered method; `options` go to its factory (the two-level
    dispatcher's objective, tie_seed...).

    `model` is a saved Full RL table or RL-Seq policy; without it they train on first use.
    FunSearch and EoH search on `scenario` first (with `proposer`: offline, llm or auto) and
    return a planner with the best priority function found.
    """
    request = PlannerRequest(
        scenario, seed, model, proposer, population, iterations, semantics, options
    )
    return REGISTRY.get_method(method).planner(request)


def run_method(
    scenario: Scenario,
    method: str = "two-level",
    *,
    semantics: Semantics = "paper",
    interval: int | None = None,
    seed: int = 0,
    model: str | None = None,
    **options: Any,
) -> SimResult:
    """Simulate `method` on `scenario`; `options` as for `make_planner` (proposer, population,
    iterations of a search, the rest to the factory). The clairvoyant reference plans once with
    every request known at t=0 (its own simulation); every other method goes through
    `simulate`."""
    search = {k: options.pop(k) for k in _SEARCH_KEYS if k in options}
    request = PlannerRequest(scenario, seed, model, semantics=semantics, options=options, **search)
    return REGISTRY.get_method(method).run(scenario, request, interval)
