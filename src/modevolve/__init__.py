"""modevolve: LLM-designed assignment objectives, solver-enforced constraints, harmony search.

The small public surface; everything the CLI does is one of these calls.
"""

from modevolve.cities import City, load_city
from modevolve.dispatch import GreedyDispatcher
from modevolve.dispatch.code_objective import CodeObjective, StepwiseObjective
from modevolve.dispatch.objectives import MANUAL_OBJECTIVES, manual_objective
from modevolve.dispatch.two_level import TwoLevelDispatcher
from modevolve.errors import DataError, ModevolveError, PlanError
from modevolve.evolve import EvolveResult, EvolveSettings, evolve
from modevolve.methods import METHODS, make_planner, run_method
from modevolve.proposers import LLMProposer, OfflineProposer, RecordedProposer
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

__version__ = "0.1.0"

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
