"""The methods a suite can name: how each is labelled in reports and how a run builds it.

Every name resolves at run time through `modevolve.methods.run_method`, the code path of
`modevolve simulate`; a method that is not available (an optional package missing) makes that run
fail with status ``missing``, recorded in its result, never a crash of the suite. Search methods
(FunSearch, EoH) receive the suite's search budget.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from modevolve.errors import ModevolveError
from modevolve.scenarios import Scenario
from modevolve.sim import SimResult

#: Planner methods that run a search first and take its budget (population, iterations).
SEARCH_PLANNERS = ("funsearch", "eoh")


@dataclass(frozen=True, slots=True)
class MethodInfo:
    """How a method is shown (label, table category) and built (planner name and objective).

    `kind` is ``planner`` (one simulation with `make_planner(planner, objective=...)`),
    ``evolve`` (the paper's method: harmony search over prompts, then a replay of the best) or
    ``transfer`` (replay the best objective of another run on this run's scenario). `searches`
    marks methods whose result depends on a search seed (repeated runs).
    """

    key: str
    label: str
    category: str
    kind: str = "planner"
    planner: str = ""
    objective: str | None = None
    searches: bool = False


_MANUAL = "Manual objectives"
METHOD_CATALOG: dict[str, MethodInfo] = {
    m.key: m
    for m in (
        MethodInfo("distance", "Distance", _MANUAL, planner="two-level", objective="distance"),
        MethodInfo(
            "distance-utilization",
            "Distance x Utilization",
            _MANUAL,
            planner="two-level",
            objective="distance-utilization",
        ),
        MethodInfo(
            "temporal-utilization",
            "Temporal x Utilization",
            _MANUAL,
            planner="two-level",
            objective="temporal-utilization",
        ),
        MethodInfo(
            "default",
            "Distance x Temporal x Utilization (default)",
            _MANUAL,
            planner="two-level",
            objective="default",
        ),
        MethodInfo("rl-seq", "Default + RL-Seq", "RL methods", planner="rl-seq"),
        MethodInfo("full-rl", "Full RL", "RL methods", planner="full-rl"),
        MethodInfo("funsearch", "FunSearch", "LLM methods", planner="funsearch", searches=True),
        MethodInfo("eoh", "EoH", "LLM methods", planner="eoh", searches=True),
        MethodInfo("ours", "Ours (paper)", "Hybrid", kind="evolve", searches=True),
        MethodInfo("ours-best", "Ours (best)", "Hybrid", kind="evolve", searches=True),
        MethodInfo(
            "first-job-wait",
            "First-job wait (manual yardstick)",
            "Beyond the paper",
            planner="two-level",
            objective="first-job-wait",
        ),
        MethodInfo("greedy", "Greedy nearest taxi", "Beyond the paper", planner="greedy"),
        MethodInfo("insertion", "Batch insertion", "Beyond the paper", planner="insertion"),
        MethodInfo(
            "clairvoyant", "Clairvoyant reference", "Beyond the paper", planner="clairvoyant"
        ),
        MethodInfo(
            "transfer",
            "Ours, transferred objective",
            "Hybrid",
            kind="transfer",
            planner="two-level",
            searches=True,
        ),
    )
}


def method_info(method: str) -> MethodInfo:
    """The catalogue entry of `method`; an unknown name is taken as a planner of that name."""
    return METHOD_CATALOG.get(method) or MethodInfo(method, method, "Other", planner=method)


class MethodUnavailable(ModevolveError):
    """The method is not registered (yet) or a dependency it needs is not installed."""


def run_planner_method(
    info: MethodInfo,
    scenario: Scenario,
    seed: int,
    search: Any | None,
    semantics: str,
    proposer: str | None = None,
) -> SimResult:
    """One simulation of a planner method through `modevolve.methods.run_method` (the same code
    path as `modevolve simulate`); an unregistered method or missing package is `MethodUnavailable`.
    """
    from modevolve import methods

    if info.planner not in methods.METHODS:
        raise MethodUnavailable(
            f"method {info.key!r}: {info.planner!r} is not one of modevolve.methods.METHODS "
            f"(have: {', '.join(methods.METHODS)})"
        )
    options: dict[str, Any] = {}
    if info.objective is not None:
        options["objective"] = info.objective
    if info.planner in SEARCH_PLANNERS:
        options.update(
            population=getattr(search, "population", None),
            iterations=getattr(search, "iterations", None),
            proposer=proposer or "offline",
        )
    try:
        return methods.run_method(scenario, info.planner, semantics=semantics, seed=seed, **options)
    except ImportError as e:
        raise MethodUnavailable(f"method {info.key!r} needs a missing package: {e}") from None
