"""modevolve: LLM-designed assignment objectives, solver-enforced constraints, harmony search.

The small public surface; everything the CLI does is one of these calls. Names are imported on
first use (PEP 562), so `import modevolve` stays cheap and the solver, the LLM client and the
plotting stack load only when a program uses them.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

__version__ = "0.1.0"

#: Public name -> (module, attribute in that module; None: the module itself).
_LAZY: dict[str, tuple[str, str | None]] = {
    "City": ("modevolve.cities", "City"),
    "load_city": ("modevolve.cities", "load_city"),
    "GreedyDispatcher": ("modevolve.dispatch", "GreedyDispatcher"),
    "CodeObjective": ("modevolve.dispatch.code_objective", "CodeObjective"),
    "StepwiseObjective": ("modevolve.dispatch.code_objective", "StepwiseObjective"),
    "MANUAL_OBJECTIVES": ("modevolve.dispatch.objectives", "MANUAL_OBJECTIVES"),
    "manual_objective": ("modevolve.dispatch.objectives", "manual_objective"),
    "TwoLevelDispatcher": ("modevolve.dispatch.two_level", "TwoLevelDispatcher"),
    "DataError": ("modevolve.errors", "DataError"),
    "ModevolveError": ("modevolve.errors", "ModevolveError"),
    "PlanError": ("modevolve.errors", "PlanError"),
    "EvolveResult": ("modevolve.evolve", "EvolveResult"),
    "EvolveSettings": ("modevolve.evolve", "EvolveSettings"),
    "evolve": ("modevolve.evolve", None),  # the package: calling it calls `evolve.run.evolve`
    "METHODS": ("modevolve.registry", "METHODS"),
    "make_planner": ("modevolve.registry", "make_planner"),
    "run_method": ("modevolve.registry", "run_method"),
    "LLMProposer": ("modevolve.proposers", "LLMProposer"),
    "OfflineProposer": ("modevolve.proposers", "OfflineProposer"),
    "RecordedProposer": ("modevolve.proposers", "RecordedProposer"),
    "SUITE": ("modevolve.scenarios", "SUITE"),
    "Request": ("modevolve.scenarios", "Request"),
    "Scenario": ("modevolve.scenarios", "Scenario"),
    "Vehicle": ("modevolve.scenarios", "Vehicle"),
    "load_instance": ("modevolve.scenarios", "load_instance"),
    "load_scenario": ("modevolve.scenarios", "resolve_scenario"),
    "make_scenario": ("modevolve.scenarios", "make_scenario"),
    "resolve_scenario": ("modevolve.scenarios", "resolve_scenario"),
    "save_instance": ("modevolve.scenarios", "save_instance"),
    "suite_scenario": ("modevolve.scenarios", "suite_scenario"),
    "Plan": ("modevolve.sim", "Plan"),
    "Planner": ("modevolve.sim", "Planner"),
    "PlanningState": ("modevolve.sim", "PlanningState"),
    "SimResult": ("modevolve.sim", "SimResult"),
    "check_invariants": ("modevolve.sim", "check_invariants"),
    "simulate": ("modevolve.sim", "simulate"),
}

__all__ = [
    "MANUAL_OBJECTIVES",
    "METHODS",
    "SUITE",
    "City",
    "CodeObjective",
    "DataError",
    "EvolveResult",
    "EvolveSettings",
    "GreedyDispatcher",
    "LLMProposer",
    "ModevolveError",
    "OfflineProposer",
    "Plan",
    "PlanError",
    "Planner",
    "PlanningState",
    "RecordedProposer",
    "Request",
    "Scenario",
    "SimResult",
    "StepwiseObjective",
    "TwoLevelDispatcher",
    "Vehicle",
    "check_invariants",
    "evolve",
    "load_city",
    "load_instance",
    "load_scenario",
    "make_planner",
    "make_scenario",
    "manual_objective",
    "resolve_scenario",
    "run_method",
    "save_instance",
    "simulate",
    "suite_scenario",
]


def __getattr__(name: str) -> Any:
    """Import a public name on first access and keep it as a module attribute."""
    try:
        module, attr = _LAZY[name]
    except KeyError:
        raise AttributeError(f"module 'modevolve' has no attribute {name!r}") from None
    value = importlib.import_module(module)
    if attr is not None:
        value = getattr(value, attr)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted({*globals(), *_LAZY})


if TYPE_CHECKING:
    from modevolve.cities import City, load_city
    from modevolve.dispatch import GreedyDispatcher
    from modevolve.dispatch.code_objective import CodeObjective, StepwiseObjective
    from modevolve.dispatch.objectives import MANUAL_OBJECTIVES, manual_objective
    from modevolve.dispatch.two_level import TwoLevelDispatcher
    from modevolve.errors import DataError, ModevolveError, PlanError
    from modevolve.evolve import EvolveResult, EvolveSettings, evolve
    from modevolve.proposers import LLMProposer, OfflineProposer, RecordedProposer
    from modevolve.registry import METHODS, make_planner, run_method
    from modevolve.scenarios import (
        SUITE,
        Request,
        Scenario,
        Vehicle,
        load_instance,
        make_scenario,
        resolve_scenario,
        save_instance,
        suite_scenario,
    )
    from modevolve.sim import Plan, Planner, PlanningState, SimResult, check_invariants, simulate

    load_scenario = resolve_scenario
